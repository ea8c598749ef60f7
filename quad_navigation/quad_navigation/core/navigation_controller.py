"""Layer 4's navigation behaviour, ROS-free: one implementation for the node and the batch twin.

:class:`NavigationController` is what the navigation node does between its messages: it
validates a waypoint mission (finite, inside the envelope, not too many, none while a mission is
flown), prepends the vehicle's position when the first waypoint is away from it (the LQT
reference must start where the vehicle is), plans it (Ho-Cook + LQT, :mod:`.mission`), and then,
while enabled, tracks it in TRAJECTORY (the LQT, attitude references clamped to 8 deg) or runs
the fly-by-wire velocity loop in FLY_BY_WIRE (MODEL_SPEC 6.7, from the executive's velocity
reference). Its state -- IDLE, PLANNED, TRACKING, DONE, REFUSED -- is what the node publishes on
``navigation/state`` and what the executive's mission guards read.

The navigation node (quad_navigation/navigation_node.py) and the batch twin
(:mod:`.batch_mission`) both drive it; effects (state changes, diagnostics) are drained like
the executive's.

Units: SI, angles in rad, world ENU. Pure numpy; never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from quad_msgs_tools.core.flight_envelope import Envelope
from quad_plant.core.rotation import world_to_yaw_frame

from .executive_controller import Effect, VehicleSample
from .fly_by_wire import FlyByWireConfig, velocity_controller
from .lqt import TABLE3_P, TABLE3_Q, TABLE3_R
from .mission import MissionPlan, MissionTracker, MissionVariant, prepare_mission

__all__ = ['NavigationConfig', 'NavigationController', 'AttitudeCommand', 'ReferencePoint',
           'MISSION_Z_CHOICES']


@dataclass(frozen=True)
class NavigationConfig:
    """The navigation layer's settings (the node's parameters, copied once).

    Attributes:
        variant: MissionVariant (LQT: the Ho-Cook plan; LQT_STAR: the straight legs).
        v_nom_m_s, v_max_m_s, a_max_m_s2: planner timing and limits (MODEL_SPEC 7).
        refine_eps_m: midpoint insertion tolerance [m] (0 = off).
        line_speed_m_s: LQT* speed along the legs [m/s].
        max_points: most waypoints in one mission.
        envelope: the flight envelope every waypoint must lie in
            (quad_msgs_tools.core.flight_envelope, the graph's one definition).
        prepend_tolerance_m: prepend the vehicle's position when the first waypoint is farther.
        velocity_ref_timeout_s: an older velocity reference counts as zero (brake) [s].
        workspace_limit_m: the planned reference must stay in |x|, |y| <= this (Table 2's
            workspace; the plan is refined where it bulges out, else refused); None: not checked.
        handover: the mission is done at the start of the LQT's end-of-horizon gain fade, and
            the executive holds the final waypoint from there (MODEL_SPEC 8.2; issue 16).
        lqt_q, lqt_r, lqt_p: LQT weights per axis (Table 3).
        fbw: FlyByWireConfig of the velocity loop (K_v, tilt limit).
        mission_z: 'plan' (default): a mission's waypoint z is planned with x and y (the
            height layer follows the planned z in TRAJECTORY); 'hold': the paper's planar
            mission at the held height, a waypoint z that differs from it by more than
            ``z_hold_tolerance_m`` is ignored with a WARN naming it.
        z_hold_tolerance_m: see mission_z [m].
    """

    variant: MissionVariant = MissionVariant.LQT
    v_nom_m_s: float = 1.0
    v_max_m_s: float = 2.0
    a_max_m_s2: float = 0.5
    refine_eps_m: float = 0.0
    line_speed_m_s: float = 2.0
    max_points: int = 50
    envelope: Envelope = field(default_factory=Envelope)
    prepend_tolerance_m: float = 0.05
    velocity_ref_timeout_s: float = 0.5
    workspace_limit_m: Optional[float] = None
    handover: bool = True
    lqt_q: Tuple[float, float] = TABLE3_Q
    lqt_r: Tuple[float, float] = TABLE3_R
    lqt_p: Tuple[float, float] = TABLE3_P
    fbw: FlyByWireConfig = field(default_factory=FlyByWireConfig)
    mission_z: str = 'plan'
    z_hold_tolerance_m: float = 0.05

    def __post_init__(self) -> None:
        if self.mission_z not in MISSION_Z_CHOICES:
            raise ValueError(f'mission_z must be one of {MISSION_Z_CHOICES}, got '
                             f'{self.mission_z!r}')


#: the mission_z settings: plan z with x and y, or hold the height (the paper's planar mission)
MISSION_Z_CHOICES = ('plan', 'hold')


@dataclass(frozen=True)
class ReferencePoint:
    """The instantaneous reference layer 4 tracks (published as ``trajectory_ref``).

    Attributes:
        position_m: (3,) world position [m] (z: the planned z, else the held height).
        velocity_m_s: (3,) world velocity [m/s].
        accel_m_s2: (3,) world acceleration [m/s^2] (0 in FLY_BY_WIRE: the velocity loop has
            no acceleration reference).
        yaw_rad: yaw held [rad].
        source: 'plan' (the timed Ho-Cook point, LQT), 'line' (the straight-line ideal, LQT*)
            or 'velocity' (the integrated fly-by-wire velocity reference).
    """

    position_m: Tuple[float, float, float]
    velocity_m_s: Tuple[float, float, float]
    accel_m_s2: Tuple[float, float, float]
    yaw_rad: float
    source: str


@dataclass(frozen=True)
class AttitudeCommand:
    """An attitude reference of the navigation layer.

    Attributes:
        roll_rad, pitch_rad, yaw_rad: ZYX references [rad] (roll/pitch clamped).
        saturated: a tilt reference hit the clamp.
        u_deg: (u_x, u_y) world tilt command [deg] (LQT output after the clamp; the velocity
            loop's equivalent in FLY_BY_WIRE).
        reference_xy: the LQT reference at this instant (None in FLY_BY_WIRE).
        done: the mission's horizon is over (TRAJECTORY).
        reference: the instantaneous reference tracked (ReferencePoint): the plan's point in
            TRAJECTORY, the integrated velocity reference in FLY_BY_WIRE.
    """

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    saturated: bool
    u_deg: Tuple[float, float]
    reference_xy: Optional[Tuple[float, float]] = None
    done: bool = False
    reference: Optional[ReferencePoint] = None


class NavigationController:
    """Plans missions and produces layer 4's attitude references (see the module docstring)."""

    def __init__(self, config: Optional[NavigationConfig] = None) -> None:
        self.cfg = config if config is not None else NavigationConfig()
        self.state = ''
        self.plan: Optional[MissionPlan] = None
        self.tracker: Optional[MissionTracker] = None
        self.hold_yaw: Optional[float] = None
        self.ref_yaw: Optional[float] = None
        self.ref_z: Optional[float] = None
        self.v_ref: Tuple[float, float] = (0.0, 0.0)
        self.v_ref_t: Optional[float] = None
        self.fbw_ref_xy: Optional[np.ndarray] = None     # integrated velocity reference
        self.fbw_ref_t: Optional[float] = None
        self.fbw_v_world: Tuple[float, float] = (0.0, 0.0)
        self.hold_z: Optional[float] = None
        self.ticks = 0
        self.saturated_ticks = 0
        self._effects: List[Effect] = []
        self.set_state('IDLE')

    # --- bookkeeping ---------------------------------------------------------------------------
    def drain(self) -> List[Effect]:
        """Effects since the last drain: 'nav_state' (value), 'diag', 'log'."""
        out, self._effects = self._effects, []
        return out

    def _diag(self, level: str, name: str, message: str, **values: Any) -> None:
        self._effects.append(Effect('diag', (level, name, message, values)))

    def set_state(self, state: str) -> None:
        if state != self.state:
            self.state = state
            self._effects.append(Effect('nav_state', state))

    def refuse(self, what: str, reason: str) -> None:
        self._effects.append(Effect('log', ('warning', f'{what} refused: {reason}')))
        self._diag('ERROR', what, f'{what} refused: {reason}')

    # --- inputs --------------------------------------------------------------------------------
    def set_reference(self, z_m: float, yaw_rad: float) -> None:
        """The executive's position reference: the yaw to hold and the mission's z."""
        self.ref_z, self.ref_yaw = float(z_m), float(yaw_rad)

    def set_velocity_ref(self, vx_m_s: float, vy_m_s: float, t_s: float) -> bool:
        """The executive's fly-by-wire velocity reference (yaw-aligned frame); False if refused."""
        if not (math.isfinite(vx_m_s) and math.isfinite(vy_m_s)):
            self.refuse('velocity_ref', 'not finite')
            return False
        self.v_ref = (float(vx_m_s), float(vy_m_s))
        self.v_ref_t = float(t_s)
        return True

    def velocity_ref_fresh(self, t_s: float) -> bool:
        return self.v_ref_t is not None and t_s - self.v_ref_t <= self.cfg.velocity_ref_timeout_s

    def disabled(self) -> None:
        """The executive switched the layer off: a mission is cancelled and the integrated
        fly-by-wire reference starts again at the vehicle on the next enable."""
        self.stop_tracking('disabled')
        self.fbw_ref_xy = None

    def stop_tracking(self, why: str) -> None:
        """Cancel a mission being flown (disabled, mode left TRAJECTORY)."""
        if self.tracker is not None:
            self.tracker = None
            if self.state == 'TRACKING':
                self._diag('WARN', 'mission', f'mission cancelled ({why})')
                self.plan = None
                self.set_state('IDLE')

    # --- missions ------------------------------------------------------------------------------
    def validate(self, points_xyz: Sequence[Sequence[float]]) -> np.ndarray:
        """The mission's (m, 3) points, checked (ValueError naming the bad entry)."""
        c = self.cfg
        if self.state == 'TRACKING':
            raise ValueError('a mission is being flown (cancel it first)')
        n = len(points_xyz)
        if n == 0:
            raise ValueError('no waypoints')
        if n > c.max_points:
            raise ValueError(f'{n} waypoints, more than max_points={c.max_points}')
        pts = []
        for i, p in enumerate(points_xyz):
            x, y, z = (float(v) for v in p)
            if not all(math.isfinite(v) for v in (x, y, z)):
                raise ValueError(f'waypoint {i} has a NaN or Inf coordinate')
            why = c.envelope.violation(x, y, z)
            if why:
                raise ValueError(f'waypoint {i}: {why}')
            pts.append((x, y, z))
        return np.array(pts, dtype=float)

    def plan_mission(self, points_xyz: Sequence[Sequence[float]],
                     here_xy: Optional[Sequence[float]]) -> Optional[MissionPlan]:
        """Validate, prepend the vehicle's position if needed, plan; None when refused.

        ``here_xy``: the vehicle's position (x, y[, z]) or None. With ``mission_z: plan`` the
        waypoints' z is planned: the prepended point sits at the held height (the height
        layer's reference, continuous with it), else at the vehicle's z. With ``hold`` the
        mission is planar and a waypoint z away from the held height is reported (WARN)."""
        c = self.cfg
        try:
            pts = self.validate(points_xyz)
            z_held = self.ref_z
            if z_held is None and here_xy is not None and len(here_xy) > 2:
                z_held = float(here_xy[2])
            if c.mission_z == 'hold':
                self._warn_ignored_z(pts, z_held)
                wp = pts[:, :2]
            else:
                wp = pts
            if here_xy is not None:
                here = np.asarray(here_xy, dtype=float)
                if wp.shape[1] == 3:
                    here = np.array([here[0], here[1],
                                     z_held if z_held is not None else pts[0, 2]])
                else:
                    here = here[:2]
                if float(np.linalg.norm(wp[0] - here)) > c.prepend_tolerance_m:
                    wp = np.vstack([here, wp])
            if wp.shape[0] < 2:
                raise ValueError('the mission needs a waypoint away from the current position')
            plan = prepare_mission(wp, variant=c.variant, v_nom=c.v_nom_m_s, v_max=c.v_max_m_s,
                                   a_max=c.a_max_m_s2,
                                   refine_eps_m=c.refine_eps_m if c.refine_eps_m > 0.0 else None,
                                   line_speed_m_s=c.line_speed_m_s, q=c.lqt_q, r=c.lqt_r,
                                   p=c.lqt_p, workspace_limit_m=c.workspace_limit_m,
                                   handover=c.handover)
        except ValueError as exc:   # PlannerError is a ValueError
            self.refuse('waypoints', str(exc))
            if self.state != 'TRACKING':
                self.set_state('REFUSED')
            return None
        self.plan = plan
        self.set_state('PLANNED')
        return plan

    def _warn_ignored_z(self, pts: np.ndarray, z_held: Optional[float]) -> None:
        """mission_z: hold -- name every waypoint z the planar mission ignores."""
        if z_held is None:
            return
        tol = self.cfg.z_hold_tolerance_m
        off = [(i, float(z)) for i, z in enumerate(pts[:, 2]) if abs(z - z_held) > tol]
        if off:
            listed = ', '.join(f'waypoint {i} z={z:g} m' for i, z in off)
            msg = (f'mission_z hold: the mission is flown at the held height {z_held:g} m; '
                   f'ignored: {listed}')
            self._effects.append(Effect('log', ('warning', msg)))
            self._diag('WARN', 'mission', msg, held_z_m=z_held,
                       ignored_z_m=','.join(f'{z:g}' for _, z in off))

    def planned_path_z(self, here_z: Optional[float]) -> float:
        """The z drawn on planned_path: the held reference, else the vehicle's height."""
        return self.ref_z if self.ref_z is not None else (here_z if here_z is not None else 0.0)

    # --- the 100 Hz step -----------------------------------------------------------------------
    def update(self, mode_label: str, sample: VehicleSample) -> Optional[AttitudeCommand]:
        """One step on a state sample while enabled: the attitude reference, or None."""
        if not mode_label.startswith('FLY_BY_WIRE'):
            self.fbw_ref_xy = None       # the integrated reference starts again on entry
        if mode_label.startswith('TRAJECTORY'):
            return self._track(sample)
        if mode_label.startswith('FLY_BY_WIRE'):
            return self._velocity_loop(sample)
        return None

    def _yaw(self, o: VehicleSample) -> float:
        return self.ref_yaw if self.ref_yaw is not None else float(o.yaw_rad)

    def _track(self, o: VehicleSample) -> Optional[AttitudeCommand]:
        if self.tracker is None:
            if self.plan is None or self.state != 'PLANNED':
                return None
            self.tracker = MissionTracker(self.plan, o.t_s)
            self.hold_yaw = self._yaw(o)
            self.hold_z = self.ref_z if self.ref_z is not None else float(o.position_m[2])
            self.set_state('TRACKING')
            self._diag('OK', 'mission', 'mission started', t_s=o.t_s)
        cmd = self.tracker.update(o.t_s, o.position_m[:2], o.velocity_m_s[:2], self.hold_yaw)
        self.ticks += 1
        self.saturated_ticks += int(cmd.saturated)
        if cmd.done and self.state == 'TRACKING':
            self.set_state('DONE')
            ref = cmd.reference_xy
            err = float(np.hypot(ref[0] - o.position_m[0], ref[1] - o.position_m[1]))
            self._diag('OK', 'mission', f'mission done, final error {err:.3f} m',
                       saturated_steps=self.tracker.saturated_steps, steps=self.tracker.steps)
        pos, vel, acc = cmd.reference
        if not math.isfinite(pos[2]):          # a planar plan: the held height
            pos = pos.copy()
            pos[2] = self.hold_z
        source = 'plan' if self.tracker.mission.variant is MissionVariant.LQT else 'line'
        point = ReferencePoint(tuple(float(v) for v in pos), tuple(float(v) for v in vel),
                               tuple(float(v) for v in acc), float(self.hold_yaw), source)
        return AttitudeCommand(cmd.roll_ref_rad, cmd.pitch_ref_rad, self.hold_yaw,
                               bool(cmd.saturated), tuple(cmd.u_deg),
                               tuple(cmd.reference_xy), bool(cmd.done), point)

    def _velocity_loop(self, o: VehicleSample) -> AttitudeCommand:
        v_ref = self.v_ref if self.velocity_ref_fresh(o.t_s) else (0.0, 0.0)
        v_body = world_to_yaw_frame(o.velocity_m_s[:2], o.yaw_rad)
        roll, pitch, sat = velocity_controller(v_ref, v_body, self.cfg.fbw)
        self.ticks += 1
        self.saturated_ticks += int(sat)
        point = self._integrate_velocity_ref(o, v_ref)
        return AttitudeCommand(roll, pitch, self._yaw(o), bool(sat),
                               (math.degrees(pitch), math.degrees(-roll)), reference=point)

    def _integrate_velocity_ref(self, o: VehicleSample,
                                v_ref_yaw: Tuple[float, float]) -> ReferencePoint:
        """FLY_BY_WIRE's implied position: the world velocity reference integrated from the
        vehicle's position at the entry (forward Euler over the ticks, a gap counted at most
        0.1 s); z is the executive's height reference."""
        c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
        vw = (c * v_ref_yaw[0] - s * v_ref_yaw[1], s * v_ref_yaw[0] + c * v_ref_yaw[1])
        if self.fbw_ref_xy is None:
            self.fbw_ref_xy = np.array(o.position_m[:2], dtype=float)
        else:
            dt = min(max(o.t_s - self.fbw_ref_t, 0.0), 0.1)
            self.fbw_ref_xy = self.fbw_ref_xy + dt * np.asarray(self.fbw_v_world)
        self.fbw_ref_t = float(o.t_s)
        self.fbw_v_world = vw
        z = self.ref_z if self.ref_z is not None else float(o.position_m[2])
        return ReferencePoint((float(self.fbw_ref_xy[0]), float(self.fbw_ref_xy[1]), float(z)),
                              (float(vw[0]), float(vw[1]), 0.0), (0.0, 0.0, 0.0),
                              float(self._yaw(o)), 'velocity')
