"""Flight metrics of a loaded bag (``load.Flight``) as typed results (pure Python: numpy).

    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag.metrics import flight_metrics
    m = flight_metrics(load_flight('ros2_ws/bags/20260101_120000'))
    m.overall.tracking.rms_m, m.segments[1].electrical_energy_j
    m.as_dict()      # the JSON of ``quad-bag metrics --json``

- segmentation: ``segments`` (the windows of the ``mode`` topic), ``segment_reference`` (what
  a segment tracks), ``transitions`` (``Transition``);
- over a window [t0, t1): ``tracking_error`` (``TrackingError``), ``electrical_energy`` and
  ``diag_energy`` [J], ``control_effort`` (``ControlEffort``), ``motor_saturation``
  (``MotorSaturation``), ``path_deviation`` (``ErrorStats``), ``estimation_error``
  (``EstimationError``: a flight on the state estimator); all of them: ``window_metrics``
  (``WindowMetrics``);
- the flight: ``waypoint_reach`` (``WaypointReach``), ``flight_metrics`` (``FlightMetrics``);
- signal helpers: ``max_hold``, ``hold_intervals``, ``zoh_lookup``.

Field names carry their unit (``rms_m``, ``electrical_energy_j``, ``e_u_deg2_s``). Every
result's ``as_dict()`` is JSON-serialisable (a non-finite number becomes None) and keeps the
keys and order ``quad-bag metrics --json`` prints.

A flight on the state estimator (``estimator: ekf``) records the plant's exact state on
``ground_truth/odom``: tracking, speed, waypoints and path deviation are then the truth's
(``Flight.vehicle``), and ``estimation`` holds the estimate's (odom's) error against it.

Signals are held (zero-order hold) between samples; a hold never lasts longer than
``max_hold`` (a disabled layer publishes nothing, and a gap must not count as a long constant
command).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
import math
from typing import Any, Sequence

import numpy as np

from quad_msgs_tools.bag.load import Flight, Series
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_msgs_tools.topics import MODE, POSITION_REF, TRAJECTORY_REF

U_MAX_V = 12.0          # motor voltage limit (MODEL_SPEC 4.1)
SAT_EPS_V = 1e-3        # a voltage within this of 0 or U_max counts as saturated
TILT_EPS_DEG = 1e-3

# What each segment tracks (issue 14): the modes in which layer 4 follows a moving reference
# are scored against ``trajectory_ref`` (the timed plan point, the integrated fly-by-wire
# velocity reference); every other mode against ``position_ref`` (the goal).
MOVING_REFERENCE_MODES = ('TRAJECTORY', 'FLY_BY_WIRE')
PER_SEGMENT = 'per segment'   # TrackingError.reference of the pooled segments


# -- typed results ------------------------------------------------------------------------

def _plain(obj: Any) -> Any:
    """JSON-ready: results as dicts, tuples as lists, numpy scalars as Python, NaN/inf None."""
    if isinstance(obj, _Result):
        return obj.as_dict()
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


class _Result:
    """``as_dict()``: the fields in order, nested results as dicts; ``_JSON_KEYS`` renames."""

    _JSON_KEYS: dict[str, str] = {}

    def as_dict(self) -> dict[str, Any]:
        return {self._JSON_KEYS.get(f.name, f.name): _plain(getattr(self, f.name))
                for f in fields(self)}


@dataclass(frozen=True)
class ErrorStats(_Result):
    """RMS and max of an error's magnitude [m] over ``n`` samples (None without samples)."""

    rms_m: float | None
    max_m: float | None
    n: int

    @classmethod
    def of(cls, err: np.ndarray) -> ErrorStats:
        if err.size == 0:
            return cls(None, None, 0)
        return cls(float(np.sqrt(np.mean(err ** 2))), float(np.max(err)), int(err.size))


@dataclass(frozen=True)
class TrackingError(_Result):
    """|odom - reference| [m]: 3D (``rms_m``, ``max_m`` over ``n`` samples), horizontal
    (``xy``) and vertical (``z``); ``reference``: 'position_ref', 'trajectory_ref' or
    'per segment' (each segment against its own, pooled)."""

    rms_m: float | None
    max_m: float | None
    n: int
    xy: ErrorStats
    z: ErrorStats
    reference: str

    @classmethod
    def of(cls, d: np.ndarray, reference: str) -> TrackingError:
        """From the (N,3) offsets odom - reference [m]."""
        s = ErrorStats.of(np.linalg.norm(d, axis=1))
        return cls(s.rms_m, s.max_m, s.n, ErrorStats.of(np.linalg.norm(d[:, :2], axis=1)),
                   ErrorStats.of(np.abs(d[:, 2])), reference)


@dataclass(frozen=True)
class EstimationError(_Result):
    """The state estimator's error: odom (the estimate) against ground_truth/odom (the plant's
    exact state) at the same header stamps, ``n`` pairs: position (3D ``position``, ``xy``,
    ``z``) [m], world velocity [m/s], attitude (the angle of the rotation between the two)
    [deg]."""

    position: ErrorStats
    xy: ErrorStats
    z: ErrorStats
    velocity_rms_m_s: float | None
    velocity_max_m_s: float | None
    attitude_rms_deg: float | None
    attitude_max_deg: float | None
    n: int


@dataclass(frozen=True)
class ControlEffort(_Result):
    """E_u = ∫ (u_x² + u_y²) dt [deg²·s] of the tilt commands, the time at the tilt limit [s]
    and its fraction of ``covered_s`` (the time attitude_cmd covers [s]); None without it."""

    e_u_deg2_s: float | None
    tilt_saturated_s: float | None
    tilt_saturated_frac: float | None
    covered_s: float


@dataclass(frozen=True)
class MotorSaturation(_Result):
    """Time with any motor voltage at 0 or U_max [s], its fraction of ``covered_s`` (the time
    motor_cmd covers [s]) and the time per rotor [s]; None without motor_cmd."""

    any_s: float | None
    any_frac: float | None
    per_rotor_s: list[float] | None
    covered_s: float


@dataclass(frozen=True)
class WindowMetrics(_Result):
    """The metrics over [t_start_s, t_end_s): of a segment (``mode`` set) or of the whole
    flight (``mode`` None, no ``mode`` key in ``as_dict()``). Energies [J] (None without the
    streams), ``peak_speed_xy_m_s`` [m/s]; ``path_deviation``: TRAJECTORY only."""

    t_start_s: float
    t_end_s: float
    duration_s: float
    tracking: TrackingError
    electrical_energy_j: float | None
    electrical_energy_diag_j: float | None
    control_effort: ControlEffort
    motor_saturation: MotorSaturation
    peak_speed_xy_m_s: float | None
    mode: str | None = None
    path_deviation: ErrorStats | None = None
    estimation: EstimationError | None = None

    def as_dict(self) -> dict[str, Any]:
        d = super().as_dict()
        if self.mode is None:
            del d['mode']
        return d


@dataclass(frozen=True)
class WaypointApproach(_Result):
    """The closest approach of odom to one waypoint: 3D and horizontal distance [m], its time
    [s] (None when no odom sample falls in the window)."""

    _JSON_KEYS = {'waypoint_m': 'waypoint'}

    index: int
    waypoint_m: tuple[float, ...]
    min_dist_m: float | None
    min_dist_xy_m: float | None
    t_s: float | None


@dataclass(frozen=True)
class WaypointReach(_Result):
    """One waypoints message (sent at ``t_s`` [s], ``n`` waypoints) and each approach."""

    t_s: float
    n: int
    points: list[WaypointApproach]


@dataclass(frozen=True)
class Transition(_Result):
    """A change of a String state topic at ``t_s`` [s] (``from_state`` None: the first)."""

    _JSON_KEYS = {'from_state': 'from', 'to_state': 'to'}

    t_s: float
    topic: str
    from_state: str | None
    to_state: str


@dataclass(frozen=True)
class FlightMetrics(_Result):
    """All metrics of a flight (see ``flight_metrics``)."""

    bag: str
    duration_s: float
    start_ns: int
    namespace: str
    time_base: dict[str, str]
    diagnostics_energy_key: str | None
    overall: WindowMetrics
    segments: list[WindowMetrics]
    waypoints: list[WaypointReach]
    transitions: list[Transition]
    diagnostics_energy: dict[str, float]


# -- signal helpers -----------------------------------------------------------------------

def _median_dt(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.0


def max_hold(t: np.ndarray, factor: float = 5.0, floor_s: float = 0.05) -> float:
    """The longest zero-order hold of a sampled signal: ``factor`` x its median period."""
    return max(floor_s, factor * _median_dt(t))


def hold_intervals(t: np.ndarray, t0: float, t1: float, hold_s: float) -> np.ndarray:
    """(N,) duration [s] each sample holds inside [t0, t1) (zero-order hold, capped at hold_s)."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0)
    nxt = np.append(t[1:], np.inf)
    end = np.minimum(nxt, t + hold_s)
    lo = np.maximum(t, t0)
    hi = np.minimum(end, t1)
    return np.clip(hi - lo, 0.0, None)


def zoh_lookup(t_ref: np.ndarray, y_ref: np.ndarray, t: np.ndarray) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """The latest ``y_ref`` at or before each ``t`` -> (values (N,...), valid mask (N,))."""
    idx = np.searchsorted(t_ref, t, side='right') - 1
    valid = idx >= 0
    idx = np.clip(idx, 0, max(0, len(t_ref) - 1))
    if len(t_ref) == 0:
        return np.zeros((len(t),) + y_ref.shape[1:]), np.zeros(len(t), dtype=bool)
    return y_ref[idx], valid


# -- segments -----------------------------------------------------------------------------

def segments(flight: Flight, topic: str = MODE) -> list[tuple[str, float, float]]:
    """Flight segments from a String topic (default ``mode``): (value, t_start, t_end) [s].

    Time before the first message is the segment ``'(none)'`` (only if it lasts >= 0.1 s; the
    first segment otherwise starts at 0).
    Consecutive equal values are merged.
    """
    end = flight.duration_s
    msgs = flight.strings.get(topic, [])
    out: list[list] = []
    if not msgs:
        return [('(all)', 0.0, end)]
    if msgs[0][0] >= 0.1:  # shorter lead-ins are discovery noise, not a flight segment
        out.append(['(none)', 0.0, msgs[0][0]])
    for t, v in msgs:
        if out and out[-1][0] == v:
            continue
        if out:
            out[-1][2] = t
        out.append([v, t if out else 0.0, end])
    return [(v, a, b) for v, a, b in out if b > a or (b == a == end and len(out) == 1)]


def transitions(flight: Flight) -> list[Transition]:
    """Every change of a String state topic (mode, <layer>/state), time ordered."""
    out = []
    for topic, msgs in flight.strings.items():
        prev = None
        for t, v in msgs:
            if v != prev:
                out.append(Transition(t, topic, prev, v))
                prev = v
    out.sort(key=lambda x: (x.t_s, x.topic))
    return out


def segment_reference(mode: str) -> str:
    """The reference a segment of ``mode`` tracks: 'trajectory_ref' or 'position_ref'."""
    top = str(mode).split(':')[0].upper()
    return TRAJECTORY_REF if top in MOVING_REFERENCE_MODES else POSITION_REF


# -- metrics ------------------------------------------------------------------------------

def _reference_at(r: Series, t: np.ndarray, moving: bool) -> tuple[np.ndarray, np.ndarray]:
    """The reference position at each instant: the latest sample at or before it (a moving
    reference: stamped like the odom it was computed on -- 1 ns of rounding allowed -- and
    valid only for ``max_hold``, it is never held over a gap)."""
    if not moving:
        return zoh_lookup(r.t, r['pos'], t)
    rt = r.t - 1e-9
    vals, valid = zoh_lookup(rt, r['pos'], t)
    idx = np.clip(np.searchsorted(rt, t, side='right') - 1, 0, max(0, len(r) - 1))
    if len(r):
        valid &= t - r.t[idx] <= max_hold(r.t)
    return vals, valid


def _offsets(flight: Flight, t0: float, t1: float, reference: str) -> np.ndarray:
    """(K,3) odom - ``reference`` [m] at the odom samples in [t0, t1) that have one."""
    o = flight.vehicle
    r = flight.trajectory_ref if reference == TRAJECTORY_REF else flight.position_ref
    if len(o) == 0 or len(r) == 0:
        return np.zeros((0, 3))
    sel = (o.t >= t0) & (o.t < t1)
    ref, valid = _reference_at(r, o.t[sel], reference == TRAJECTORY_REF)
    return o['pos'][sel][valid] - ref[valid]


#: an estimate and a truth sample this close in header time are the same instant [s]
SAME_STAMP_S = 5e-4


def estimation_error(flight: Flight, t0: float, t1: float) -> EstimationError | None:
    """odom (the estimate) against ground_truth over [t0, t1), at the stamps both have; None
    for a bag without ground_truth (odom is the truth)."""
    g, o = flight.ground_truth, flight.odom
    if len(g) == 0:
        return None
    sel = np.flatnonzero((g.t >= t0) & (g.t < t1))
    k = np.zeros(0, dtype=int)
    if len(o) and sel.size:        # the odom sample nearest in time to each truth sample
        tg = g.t[sel]
        hi = np.clip(np.searchsorted(o.t, tg), 0, len(o) - 1)
        lo = np.clip(hi - 1, 0, len(o) - 1)
        k = np.where(np.abs(o.t[lo] - tg) < np.abs(o.t[hi] - tg), lo, hi)
        same = np.abs(o.t[k] - tg) <= SAME_STAMP_S
        sel, k = sel[same], k[same]
    else:
        sel = k
    d = o['pos'][k] - g['pos'][sel]
    dv = np.linalg.norm(o['vel_w'][k] - g['vel_w'][sel], axis=1)
    dot = np.clip(np.abs(np.sum(o['quat'][k] * g['quat'][sel], axis=1)), 0.0, 1.0)
    ang = np.degrees(2.0 * np.arccos(dot))
    v, a = ErrorStats.of(dv), ErrorStats.of(ang)
    return EstimationError(ErrorStats.of(np.linalg.norm(d, axis=1)),
                           ErrorStats.of(np.linalg.norm(d[:, :2], axis=1)),
                           ErrorStats.of(np.abs(d[:, 2])), v.rms_m, v.max_m, a.rms_m, a.max_m,
                           int(sel.size))


def tracking_error(flight: Flight, t0: float, t1: float,
                   reference: str = POSITION_REF) -> TrackingError:
    """RMS and max of |vehicle - reference| (the vehicle: ground_truth when recorded, else
    odom) (3D, horizontal, vertical) over odom samples in
    [t0, t1) that have a reference: the latest ``position_ref`` at or before the sample, or
    for ``reference='trajectory_ref'`` the ``trajectory_ref`` sample of the same instant (the
    latest at or before it, at most ``max_hold`` old: it is published with the odom stamp)."""
    return TrackingError.of(_offsets(flight, t0, t1, reference), reference)


def tracking_by_segment(flight: Flight, windows: Sequence[tuple[str, float, float]]
                        ) -> TrackingError:
    """tracking_error over several (mode, t0, t1) windows, each against its own reference
    (segment_reference), pooled."""
    d = [_offsets(flight, a, b, segment_reference(mode)) for mode, a, b in windows]
    return TrackingError.of(np.concatenate(d) if d else np.zeros((0, 3)), PER_SEGMENT)


def electrical_energy(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V) -> (
        float | None):
    """∫ Σ_rotors max(V·I, 0) dt [J] over [t0, t1): V = motor_cmd effort clamped to [0, U_max]
    (held at each rotor_state sample), I = rotor_state effort [A]."""
    rs, mc = flight.rotor_state, flight.motor_cmd
    if len(rs) == 0 or len(mc) == 0:
        return None
    v, valid = zoh_lookup(mc.t, np.clip(mc['v'], 0.0, u_max_v), rs.t)
    p = np.clip(v * rs['current'], 0.0, None).sum(axis=1) * valid
    dt = hold_intervals(rs.t, t0, t1, max_hold(rs.t))
    return float(np.sum(p * dt))


def control_effort(flight: Flight, t0: float, t1: float,
                   tilt_limit_deg: float = TILT_LIMIT_DEG) -> ControlEffort:
    """E_u = ∫ (u_x² + u_y²) dt [deg²·s] from attitude_cmd (u_x = pitch, u_y = roll command
    in degrees) and the time with a tilt command at its limit (|roll| or |pitch| >= limit)."""
    a = flight.attitude_cmd
    if len(a) == 0:
        return ControlEffort(None, None, None, 0.0)
    deg = np.degrees(a['rpy'][:, :2])
    dt = hold_intervals(a.t, t0, t1, max_hold(a.t))
    covered = float(dt.sum())
    sat = np.max(np.abs(deg), axis=1) >= tilt_limit_deg - TILT_EPS_DEG
    sat_s = float(np.sum(dt * sat))
    return ControlEffort(float(np.sum((deg ** 2).sum(axis=1) * dt)), sat_s,
                         sat_s / covered if covered > 0 else None, covered)


def motor_saturation(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V
                     ) -> MotorSaturation:
    """Time with any motor voltage command at 0 or U_max (or beyond), and per rotor [s]."""
    m = flight.motor_cmd
    if len(m) == 0:
        return MotorSaturation(None, None, None, 0.0)
    v = m['v']
    sat = (v <= SAT_EPS_V) | (v >= u_max_v - SAT_EPS_V)
    dt = hold_intervals(m.t, t0, t1, max_hold(m.t))
    covered = float(dt.sum())
    any_s = float(np.sum(dt * sat.any(axis=1)))
    return MotorSaturation(any_s, any_s / covered if covered > 0 else None,
                           [float(x) for x in (sat * dt[:, None]).sum(axis=0)], covered)


def waypoint_reach(flight: Flight) -> list[WaypointReach]:
    """For each waypoints message: per waypoint, the closest approach of odom after it was sent
    (until the next waypoints message): 3D and horizontal distance [m] and its time [s]."""
    out = []
    o = flight.vehicle
    for k, (tw, pos, _yaw) in enumerate(flight.waypoints):
        t_end = flight.waypoints[k + 1][0] if k + 1 < len(flight.waypoints) else math.inf
        sel = (o.t >= tw) & (o.t < t_end)
        pts = []
        for i, wp in enumerate(pos):
            if not sel.any():
                pts.append(WaypointApproach(i, tuple(wp.tolist()), None, None, None))
                continue
            d = np.linalg.norm(o['pos'][sel] - wp, axis=1)
            dxy = np.linalg.norm(o['pos'][sel][:, :2] - wp[:2], axis=1)
            j = int(np.argmin(d))
            pts.append(WaypointApproach(i, tuple(wp.tolist()), float(d[j]), float(np.min(dxy)),
                                        float(o.t[sel][j])))
        out.append(WaypointReach(tw, int(len(pos)), pts))
    return out


def diag_energy_series(flight: Flight) -> tuple[str, np.ndarray, np.ndarray] | None:
    """The plant's cumulative electrical energy from /diagnostics, if it reports one: a key
    ending in ``energy_j_total`` (else the only energy key) -> (name, t (N,), J (N,))."""
    keys = [k for k in flight.diag_values if k.endswith('energy_j_total')]
    if not keys and len(flight.diag_values) == 1:
        keys = list(flight.diag_values)
    if not keys:
        return None
    t, v = zip(*flight.diag_values[keys[0]])
    return keys[0], np.asarray(t, dtype=float), np.asarray(v, dtype=float)


def diag_energy(flight: Flight, t0: float, t1: float) -> float | None:
    """Energy [J] the plant's own counter (/diagnostics) grew by over [t0, t1) (interpolated);
    None without a counter or when the window lies outside its samples."""
    series = diag_energy_series(flight)
    if series is None:
        return None
    _, t, v = series
    if t1 < t[0] or t0 > t[-1]:
        return None
    return float(np.interp(min(t1, t[-1]), t, v) - np.interp(max(t0, t[0]), t, v))


def _polyline_distance(p: np.ndarray, poly: np.ndarray, block: int = 512) -> np.ndarray:
    """(N,) distance of points (N,3) to a polyline (M,3) [m]."""
    if len(poly) == 1:
        return np.linalg.norm(p - poly[0], axis=1)
    a, b = poly[:-1], poly[1:]
    ab = b - a
    den = np.maximum((ab ** 2).sum(axis=1), 1e-12)
    out = np.empty(len(p))
    for i in range(0, len(p), block):
        q = p[i:i + block, None, :]
        u = np.clip(((q - a) * ab).sum(axis=2) / den, 0.0, 1.0)
        d = np.linalg.norm(q - (a + u[..., None] * ab), axis=2)
        out[i:i + block] = d.min(axis=1)
    return out


def path_deviation(flight: Flight, windows: Sequence[tuple[float, float]]) -> ErrorStats:
    """Spatial deviation [m] of odom from the planned_path polyline (the latest one sent before
    each sample) over the odom samples inside ``windows``: RMS, max, n."""
    o = flight.vehicle
    if len(o) == 0 or not flight.planned_path:
        return ErrorStats.of(np.zeros(0))
    sel = np.zeros(len(o), dtype=bool)
    for a, b in windows:
        sel |= (o.t >= a) & (o.t < b)
    dists = []
    for k, (tp, pos, _yaw) in enumerate(flight.planned_path):
        t_next = flight.planned_path[k + 1][0] if k + 1 < len(flight.planned_path) else math.inf
        m = sel & (o.t >= tp) & (o.t < t_next)
        if m.any() and len(pos):
            dists.append(_polyline_distance(o['pos'][m], pos))
    return ErrorStats.of(np.concatenate(dists) if dists else np.zeros(0))


def window_metrics(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V,
                   tilt_limit_deg: float = TILT_LIMIT_DEG, reference: str = POSITION_REF
                   ) -> WindowMetrics:
    """Tracking error (against ``reference``), electrical energy, E_u, saturation and peak
    speed over [t0, t1) (no ``mode``, no ``path_deviation``: flight_metrics sets them)."""
    o = flight.vehicle
    sel = (o.t >= t0) & (o.t < t1) if len(o) else np.zeros(0, dtype=bool)
    speed = (float(np.max(np.linalg.norm(o['vel_w'][sel][:, :2], axis=1)))
             if len(o) and sel.any() else None)
    return WindowMetrics(t0, t1, t1 - t0, tracking_error(flight, t0, t1, reference),
                         electrical_energy(flight, t0, t1, u_max_v), diag_energy(flight, t0, t1),
                         control_effort(flight, t0, t1, tilt_limit_deg),
                         motor_saturation(flight, t0, t1, u_max_v), speed,
                         estimation=estimation_error(flight, t0, t1))


def flight_metrics(flight: Flight, u_max_v: float = U_MAX_V,
                   tilt_limit_deg: float = TILT_LIMIT_DEG, segment_topic: str = MODE
                   ) -> FlightMetrics:
    """All metrics of a flight: overall, per segment of ``mode``, waypoints, transitions.

    Returns:
        ``bag``, ``duration_s``, ``start_ns``, ``time_base``, ``overall`` and each
        ``segments[i]`` (window_metrics with its ``mode``, against the segment's reference,
        ``tracking.reference`` naming it: ``trajectory_ref`` in TRAJECTORY and FLY_BY_WIRE,
        ``position_ref`` (the goal) elsewhere; a bag without trajectory_ref has no tracking
        numbers (None) for those segments; + ``path_deviation`` for TRAJECTORY segments: odom
        vs the planned_path polyline; overall: each segment against its own reference,
        pooled), ``waypoints`` (waypoint_reach), ``transitions``, ``diagnostics_energy``
        ({name: last value}). ``as_dict()``: the JSON form.
    """
    end = flight.duration_s + 1e-9
    segs = []
    traj = []
    windows = []
    for mode, a, b in segments(flight, segment_topic):
        b = b if b < flight.duration_s else end
        m = window_metrics(flight, a, b, u_max_v, tilt_limit_deg,
                           segment_reference(mode) if segment_topic == MODE else POSITION_REF)
        windows.append((mode if segment_topic == MODE else '', a, b))
        deviation = None
        if 'TRAJECTORY' in str(mode).upper():
            deviation = path_deviation(flight, [(a, b)])
            traj.append((a, b))
        segs.append(replace(m, mode=mode, path_deviation=deviation))
    overall = replace(window_metrics(flight, 0.0, end, u_max_v, tilt_limit_deg),
                      tracking=tracking_by_segment(flight, windows),
                      path_deviation=path_deviation(flight, traj) if traj else None)
    series = diag_energy_series(flight)
    return FlightMetrics(
        bag=str(flight.path), duration_s=flight.duration_s, start_ns=flight.start_ns,
        namespace=flight.namespace, time_base=dict(flight.time_base),
        diagnostics_energy_key=series[0] if series else None,
        overall=overall, segments=segs, waypoints=waypoint_reach(flight),
        transitions=transitions(flight),
        diagnostics_energy={k: v[-1][1] for k, v in flight.diag_values.items()})
