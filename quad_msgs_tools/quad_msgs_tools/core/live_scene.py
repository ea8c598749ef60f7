"""The live 3D view's scene as plain data: vehicle model, trail, references, wind (no ROS).

The live_view node turns flight messages into the entities built here and hands them to
Foxglove (``quad_msgs_tools.live.foxglove_out`` converts them). Everything here is numpy and the
standard library, so it is unit-tested without DDS or a WebSocket.

An *entity* is a dict shaped like Foxglove's ``SceneEntity`` schema, with the same field names:
``id``, ``frame_id``, ``timestamp_ns``, ``frame_locked`` and lists of primitives under
``cubes``, ``spheres``, ``cylinders``, ``arrows``, ``lines``, ``texts``. A primitive's ``pose``
is ``{'position': (x, y, z) [m], 'orientation': (x, y, z, w)}`` in the entity's frame; colours
are ``(r, g, b, a)`` in [0, 1]; line ``points`` is an ``(N, 3)`` array [m]. Foxglove draws a
cylinder along its z axis and an arrow along its x axis.

Frames (DESIGN.md, REP-103): ``world`` ENU, ``base_link`` FLU. Rotor numbering and hub positions
come from ``quad_plant.core.layout.rotor_geometry`` (1 front-left, 2 front-right, 3 rear-right,
4 rear-left in the X configuration), so the model is the simulated vehicle, not a copy of it.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np

from quad_plant.core.layout import rotor_geometry
from quad_plant.core.params import VehicleParams

Entity = dict[str, Any]

IDENTITY_XYZW = (0.0, 0.0, 0.0, 1.0)

# Colours (r, g, b, a).
BODY_GREY = (0.25, 0.25, 0.28, 1.0)
ARM_GREY = (0.45, 0.45, 0.48, 1.0)
NOSE_RED = (0.9, 0.15, 0.1, 1.0)
TRAIL_BLUE = (0.1, 0.45, 0.95, 0.9)
REF_RED = (0.95, 0.2, 0.2, 0.55)
TRAJ_ORANGE = (1.0, 0.6, 0.0, 0.8)
PATH_ORANGE = (1.0, 0.6, 0.0, 0.9)
WAYPOINT_PURPLE = (0.6, 0.25, 0.85, 0.8)
WIND_CYAN = (0.0, 0.8, 0.8, 0.9)
VELOCITY_GREEN = (0.1, 0.75, 0.25, 0.9)
TEXT_WHITE = (1.0, 1.0, 1.0, 1.0)
ROTOR_IDLE = (0.55, 0.55, 0.6, 0.55)


def pose(position=(0.0, 0.0, 0.0), orientation_xyzw=IDENTITY_XYZW) -> dict[str, tuple]:
    """A primitive pose: position [m] and orientation quaternion (x, y, z, w)."""
    return {'position': tuple(float(v) for v in position),
            'orientation': tuple(float(v) for v in orientation_xyzw)}


def quat_yaw_xyzw(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) quaternion of a rotation by ``yaw_rad`` about z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


def quat_x_to(direction: Sequence[float]) -> tuple[float, float, float, float]:
    """(x, y, z, w) quaternion that turns the x axis onto ``direction`` (3,), any length > 0.

    Foxglove arrows point along their pose's x axis. A zero vector gives the identity.
    """
    d = np.asarray(direction, dtype=float)
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return IDENTITY_XYZW
    d = d / n
    c = float(d[0])                          # cos of the angle between x and d
    axis = np.array([0.0, -d[2], d[1]])      # x cross d
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return IDENTITY_XYZW if c > 0 else (0.0, 0.0, 1.0, 0.0)  # d = -x: half turn about z
    half = math.atan2(s, c) / 2.0
    axis = axis / s * math.sin(half)
    return (float(axis[0]), float(axis[1]), float(axis[2]), math.cos(half))


def rotate_wxyz(q_wxyz: Sequence[float], v: Sequence[float]) -> np.ndarray:
    """Rotate vector ``v`` (3,) by the unit quaternion ``q_wxyz`` [w, x, y, z] (body -> world)."""
    w, x, y, z = (float(a) for a in q_wxyz)
    vx, vy, vz = (float(a) for a in v)
    # v + 2 u x (u x v + w v), u = (x, y, z); plain floats (numpy's cross costs ~50 us)
    cx, cy, cz = y * vz - z * vy + w * vx, z * vx - x * vz + w * vy, x * vy - y * vx + w * vz
    return np.array([vx + 2.0 * (y * cz - z * cy), vy + 2.0 * (z * cx - x * cz),
                     vz + 2.0 * (x * cy - y * cx)])


@dataclass(frozen=True)
class VehicleModel:
    """What the 3D model is drawn from: hub positions, rotor radius, voltage limit.

    Attributes:
        hubs_b_m: (4, 3) rotor hub positions in base_link [m], rotor order 1..4.
        spins: (4,) spin directions (+1 counter-clockwise seen from above).
        rotor_radius_m: rotor radius R [m].
        u_max_v: motor supply limit [V] (the top of the rotor colour scale).
    """

    hubs_b_m: np.ndarray
    spins: np.ndarray
    rotor_radius_m: float
    u_max_v: float

    @classmethod
    def from_params(cls, params: VehicleParams) -> 'VehicleModel':
        """The model of a vehicle parameter set (the plant's own geometry)."""
        hubs, spins = rotor_geometry(params)
        return cls(hubs_b_m=np.asarray(hubs, dtype=float), spins=np.asarray(spins, dtype=float),
                   rotor_radius_m=float(params.rotor_radius_m), u_max_v=float(params.u_max_v))

    @property
    def arm_length_m(self) -> float:
        """Distance CoG -> hub, D [m]."""
        return float(np.mean(np.linalg.norm(self.hubs_b_m[:, :2], axis=1)))


def rotor_color(voltage_v: float | None, u_max_v: float) -> tuple[float, float, float, float]:
    """Rotor disc colour: blue at 0 V through green to red at ``u_max_v``; grey if unknown.

    A saturated command (at or beyond 0 or U_max) is drawn fully opaque so it stands out.
    """
    if voltage_v is None or not math.isfinite(voltage_v):
        return ROTOR_IDLE
    f = min(max(voltage_v / u_max_v, 0.0), 1.0)
    if f < 0.5:
        r, g, b = 0.0, 2.0 * f, 1.0 - 2.0 * f
    else:
        r, g, b = 2.0 * f - 1.0, 2.0 - 2.0 * f, 0.0
    saturated = voltage_v <= 0.0 or voltage_v >= u_max_v
    return (r, g, b, 1.0 if saturated else 0.7)


def vehicle_entity(model: VehicleModel, t_ns: int, frame_id: str,
                   voltages_v: Sequence[float] | None = None, label: str = '') -> Entity:
    """The vehicle in its body frame: body, arms, four rotor discs, nose arrow, rotor numbers.

    Args:
        model: geometry from the vehicle parameters.
        t_ns: stamp [ns] (sim time).
        frame_id: the body frame (``base_link``); the entity is frame-locked to it, so it moves
            with the world -> base_link transform.
        voltages_v: (4,) motor voltages [V] in rotor order, or None (discs drawn grey).
        label: text shown above the vehicle (the mode).

    Returns:
        Entity dict (module docstring).
    """
    d = model.arm_length_m
    body = 0.35 * d
    cubes = [{'pose': pose(), 'size': (body, body, 0.35 * body), 'color': BODY_GREY}]
    hubs = model.hubs_b_m
    for a, b in ((0, 2), (1, 3)):   # opposite rotors share an arm: 1-3 and 2-4
        mid = (hubs[a] + hubs[b]) / 2.0
        vec = hubs[a] - hubs[b]
        length = float(np.linalg.norm(vec[:2]))
        cubes.append({'pose': pose(mid, quat_yaw_xyzw(math.atan2(vec[1], vec[0]))),
                      'size': (length, 0.06 * d, 0.06 * d), 'color': ARM_GREY})
    volts = list(voltages_v) if voltages_v is not None else [None] * 4
    cylinders = [{'pose': pose(hubs[i] + np.array([0.0, 0.0, 0.02 * d])),
                  'size': (2.0 * model.rotor_radius_m, 2.0 * model.rotor_radius_m, 0.01),
                  'bottom_scale': 1.0, 'top_scale': 1.0,
                  'color': rotor_color(volts[i], model.u_max_v)} for i in range(4)]
    # the nose: above the discs and out past their front edge, so the heading reads from afar
    arrows = [{'pose': pose((0.5 * body, 0.0, 0.03)), 'shaft_length': 1.3 * d,
               'shaft_diameter': 0.05 * d, 'head_length': 0.25 * d, 'head_diameter': 0.14 * d,
               'color': NOSE_RED}]
    texts = [{'pose': pose(hubs[i] + np.array([0.0, 0.0, 0.08])), 'billboard': True,
              'font_size': 14.0, 'scale_invariant': True, 'color': TEXT_WHITE,
              'text': str(i + 1)} for i in range(4)]
    if label:
        texts.append({'pose': pose((0.0, 0.0, 0.45)), 'billboard': True, 'font_size': 16.0,
                      'scale_invariant': True, 'color': TEXT_WHITE, 'text': label})
    return {'id': 'vehicle', 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
            'frame_locked': True, 'cubes': cubes, 'cylinders': cylinders, 'arrows': arrows,
            'texts': texts}


def line_entity(entity_id: str, points_m: np.ndarray, t_ns: int, frame_id: str, color,
                thickness_m: float = 0.02) -> Entity:
    """A line strip through ``points_m`` (N, 3) [m] in ``frame_id`` (empty if N < 2)."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    lines = [] if len(pts) < 2 else [{'type': 'line_strip', 'pose': pose(),
                                      'thickness': thickness_m, 'scale_invariant': False,
                                      'points': pts, 'color': color}]
    return {'id': entity_id, 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
            'frame_locked': False, 'lines': lines}


def reference_entity(ref_position_m: Sequence[float], ref_yaw_rad: float,
                     vehicle_position_m: Sequence[float] | None, t_ns: int,
                     frame_id: str) -> Entity:
    """The position reference: a sphere, a yaw arrow, and a thin line from the vehicle to it."""
    ref = np.asarray(ref_position_m, dtype=float)
    ent: Entity = {
        'id': 'reference', 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
        'frame_locked': False,
        'spheres': [{'pose': pose(ref), 'size': (0.12, 0.12, 0.12), 'color': REF_RED}],
        'arrows': [{'pose': pose(ref, quat_yaw_xyzw(ref_yaw_rad)), 'shaft_length': 0.25,
                    'shaft_diameter': 0.015, 'head_length': 0.08, 'head_diameter': 0.05,
                    'color': REF_RED}],
        'lines': []}
    if vehicle_position_m is not None:
        seg = np.vstack([np.asarray(vehicle_position_m, dtype=float), ref])
        ent['lines'].append({'type': 'line_list', 'pose': pose(), 'thickness': 0.006,
                             'scale_invariant': False, 'points': seg, 'color': REF_RED})
    return ent


def trajectory_ref_entity(position_m: Sequence[float], t_ns: int, frame_id: str) -> Entity:
    """The instantaneous trajectory reference (``trajectory_ref``): a small orange sphere."""
    return {'id': 'trajectory_ref', 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
            'frame_locked': False,
            'spheres': [{'pose': pose(position_m), 'size': (0.08, 0.08, 0.08),
                         'color': TRAJ_ORANGE}]}


def waypoints_entity(points_m: np.ndarray, t_ns: int, frame_id: str) -> Entity:
    """A waypoint mission: a sphere and its 1-based number at each point (N, 3) [m]."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    return {'id': 'waypoints', 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
            'frame_locked': False,
            'spheres': [{'pose': pose(p), 'size': (0.1, 0.1, 0.1), 'color': WAYPOINT_PURPLE}
                        for p in pts],
            'texts': [{'pose': pose(p + np.array([0.0, 0.0, 0.15])), 'billboard': True,
                       'font_size': 14.0, 'scale_invariant': True, 'color': WAYPOINT_PURPLE,
                       'text': f'WP{i + 1}'} for i, p in enumerate(pts)]}


WIND_ARROW_M_PER_M_S = 0.25   # drawn arrow length per m/s of wind


def vector_arrow_entity(entity_id: str, origin_m: Sequence[float], vector: Sequence[float],
                        scale: float, t_ns: int, frame_id: str, color, label: str = '',
                        min_norm: float = 1e-3) -> Entity:
    """An arrow of length ``scale * |vector|`` from ``origin_m`` (world), with a label.

    A vector shorter than ``min_norm`` gives an entity with no arrow (only the label), so the
    previous arrow disappears in the viewer.
    """
    v = np.asarray(vector, dtype=float)
    o = np.asarray(origin_m, dtype=float)
    n = float(np.linalg.norm(v))
    ent: Entity = {'id': entity_id, 'frame_id': frame_id, 'timestamp_ns': int(t_ns),
                   'frame_locked': False, 'arrows': [], 'texts': []}
    if n >= min_norm:
        length = scale * n
        head = min(0.3 * length, 0.12)
        ent['arrows'].append({'pose': pose(o, quat_x_to(v)), 'shaft_length': length - head,
                              'shaft_diameter': 0.02, 'head_length': head,
                              'head_diameter': 0.06, 'color': color})
    if label:
        ent['texts'].append({'pose': pose(o + np.array([0.0, 0.0, 0.12])), 'billboard': True,
                             'font_size': 13.0, 'scale_invariant': True, 'color': color,
                             'text': label})
    return ent


def wind_entity(wind_w_m_s: Sequence[float], vehicle_position_m: Sequence[float], t_ns: int,
                frame_id: str) -> Entity:
    """The wind (world, m/s) as an arrow blowing onto the vehicle, labelled with its speed."""
    w = np.asarray(wind_w_m_s, dtype=float)
    speed = float(np.linalg.norm(w))
    origin = np.asarray(vehicle_position_m, dtype=float) + np.array([0.0, 0.0, 0.6])
    return vector_arrow_entity('wind', origin, w, WIND_ARROW_M_PER_M_S, t_ns, frame_id,
                               WIND_CYAN, label=f'wind {speed:.1f} m/s')


def velocity_entity(velocity_w_m_s: Sequence[float], vehicle_position_m: Sequence[float],
                    t_ns: int, frame_id: str) -> Entity:
    """The vehicle's velocity (world, m/s) as a green arrow from its centre (0.5 s ahead)."""
    return vector_arrow_entity('velocity', vehicle_position_m, velocity_w_m_s, 0.5, t_ns,
                               frame_id, VELOCITY_GREEN, min_norm=0.05)


def frame_transform(t_ns: int, parent: str, child: str, position_m: Sequence[float],
                    q_wxyz: Sequence[float]) -> dict[str, Any]:
    """The parent -> child transform (Foxglove ``FrameTransform`` fields, rotation x, y, z, w)."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return {'timestamp_ns': int(t_ns), 'parent_frame_id': parent, 'child_frame_id': child,
            'translation': tuple(float(v) for v in position_m), 'rotation': (x, y, z, w)}


class Trail:
    """The recent path of the vehicle, thinned for drawing.

    A sample is kept when it lies ``min_spacing_m`` from the last kept one, or ``max_gap_s``
    after it (so a hover still refreshes the end of the trail); the trail keeps at most
    ``max_points`` samples and none older than ``length_s`` before the newest. Time running
    backwards by more than ``restart_s`` (a bag replayed again, a new flight) clears it.
    """

    def __init__(self, length_s: float = 30.0, min_spacing_m: float = 0.02,
                 max_gap_s: float = 0.5, max_points: int = 1500, restart_s: float = 0.5):
        if not (length_s > 0 and min_spacing_m >= 0 and max_gap_s > 0 and max_points >= 2):
            raise ValueError('Trail: length_s, max_gap_s > 0, min_spacing_m >= 0, '
                             'max_points >= 2 required')
        self.length_s = float(length_s)
        self.min_spacing_m = float(min_spacing_m)
        self.max_gap_s = float(max_gap_s)
        self.restart_s = float(restart_s)
        self._t: deque[float] = deque(maxlen=int(max_points))
        self._p: deque[tuple[float, float, float]] = deque(maxlen=int(max_points))
        self.added = 0        # samples kept since the start: the index of the next one

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        self._t.clear()
        self._p.clear()
        self.added = 0

    def add(self, t_s: float, position_m: Sequence[float]) -> bool:
        """Offer a sample (time [s], position (3,) [m]); True if it was kept.

        Non-finite samples are ignored.
        """
        p = tuple(float(v) for v in position_m)
        if not (math.isfinite(t_s) and all(math.isfinite(v) for v in p)):
            return False
        if self._t and t_s < self._t[-1] - self.restart_s:
            self.clear()
        if self._t:
            if t_s < self._t[-1]:
                return False
            last = self._p[-1]
            dist = math.sqrt(sum((a - b) ** 2 for a, b in zip(p, last)))
            if dist < self.min_spacing_m and t_s - self._t[-1] < self.max_gap_s:
                return False
        self._t.append(float(t_s))
        self._p.append(p)
        self.added += 1
        while self._t and self._t[0] < t_s - self.length_s:
            self._t.popleft()
            self._p.popleft()
        return True

    def points(self) -> np.ndarray:
        """The kept positions, oldest first, (N, 3) [m]."""
        return np.array(self._p, dtype=float).reshape(-1, 3)

    def times(self) -> np.ndarray:
        """The kept sample times, oldest first, (N,) [s]."""
        return np.array(self._t, dtype=float)

    def chunks(self, size: int, last: int | None = None) -> list[tuple[int, np.ndarray]]:
        """The trail cut into numbered pieces of ``size`` samples, for drawing in parts.

        Piece k holds samples k*size .. (k+1)*size (one shared with the next piece, so the
        pieces join up), counted since the start; a viewer redraws only the pieces that change
        (the newest) instead of the whole trail. Aged-out samples are gone from the pieces.

        Args:
            size: samples per piece, >= 1.
            last: only the newest ``last`` pieces (None: all).

        Returns:
            [(k, points (N, 3) [m])], oldest piece first; no piece has fewer than 2 points
            unless the trail has only one.
        """
        n = len(self._p)
        if n == 0:
            return []
        first_index = self.added - n           # global index of the oldest kept sample
        k_first = first_index // size
        k_last = max(self.added - 2, 0) // size  # the piece holding the newest segment
        if last is not None:
            k_first = max(k_first, k_last - last + 1)
        pts = self._p
        out = []
        for k in range(k_first, k_last + 1):
            a = max(k * size, first_index) - first_index
            b = min((k + 1) * size, self.added - 1) - first_index
            out.append((k, np.array([pts[i] for i in range(a, b + 1)], dtype=float)))
        return out


class RateLimiter:
    """Lets an action through at most ``rate_hz`` times per second of the given clock."""

    def __init__(self, rate_hz: float):
        if not rate_hz > 0:
            raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
        self.period_s = 1.0 / float(rate_hz)
        self._next: float | None = None

    def ready(self, now_s: float) -> bool:
        """True (and the next slot is booked) if an action may run at ``now_s``."""
        if self._next is not None and now_s < self._next:
            return False
        # book from the slot, not from now, so jitter does not lower the rate; resync on a gap
        nxt = (self._next if self._next is not None else now_s) + self.period_s
        self._next = nxt if nxt > now_s else now_s + self.period_s
        return True
