"""In-process composition of the layer-4 cores around the batch runner (no ROS, no DDS).

:class:`MissionRunner` wires the executive (transition table + position sequencer), the
fly-by-wire layer, the mission tracker (LQT / LQT* / POS waypoint stepping) and the looping
automaton around :class:`quad_control.core.batch.BatchRunner`, and drives them from a
timetable. It is what the experiments (``experiments/e*.py``) and the closed-loop tests use.
The node wrappers do the same switching over topics; here every call is direct and
deterministic.

Schedule (per 10 ms navigation tick, at the start of the tick, i.e. before the runner's outer
layers at the same time -- the same order as a BatchRunner hook):

1. timetable entries due at t (goal / mission / POS waypoints / flip) -> executive events;
2. joystick profile -> JOY_ACTIVE / fly-by-wire;
3. the current mode's layer-4 output (sequencer references, LQT or FBW attitude references),
   ``<layer>/enable`` as ``layer_enables(mode)``;
4. a log row (aligned with the runner's 100 Hz log rows).

While a flip is running the looping automaton is stepped every 2 ms (the angle-layer rate) and
the runner is advanced in 2 ms chunks, so the SPIN / COUNTER_SPIN durations tau_1 are resolved
to 2 ms (the runner's hooks only run at 100 Hz, which would quantise tau_1 to 10 ms).

What the runner does not provide and is added here (thin wrappers, quad_control untouched):

- :class:`LevelFirstAngle` replaces ``runner.angle`` during CONTROL_ACTIVATION: the same P-P
  cascade and gains, but on the quaternion tilt error (``looping.tilt_error_body``, valid
  through 90 deg pitch) instead of Euler-angle errors, yaw rate damped only (MODEL_SPEC 6.9
  step 6). The mixer (attitude priority, MODEL_SPEC 6.1) is the runner's.
- ``thrust_max_climbing`` : the per-rotor thrust at U_max in a steady climb, for tau_1.

Units: SI, angles in rad (the LQT output u in deg, as in ``mission``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .executive import Event, Executive, Mode, PositionRequest, PositionSequencer, layer_enables
from .fly_by_wire import FlyByWire, FlyByWireConfig, StickInput
from .looping import (LoopEvent, LoopingAutomaton, LoopingConfig, LoopState, tau1_analytic,
                      tau1_with_lag, tilt_error_body)
from .mission import MissionTracker, MissionVariant, PositionWaypointStepper, prepare_mission

__all__ = [
    'TimetableEntry',
    'goal',
    'flip',
    'mission',
    'pos_waypoints',
    'MissionLog',
    'MissionRunner',
    'LevelFirstAngle',
    'thrust_max_climbing',
    'flip_tau1',
    'NAV_DT_S',
    'LOOP_DT_S',
]

NAV_DT_S = 0.01     # layer-4 rate (100 Hz, DESIGN timing)
LOOP_DT_S = 0.002   # looping automaton rate while a flip runs (angle-layer rate)
_OPEN_LOOP_STATES = (LoopState.LIFT_OFF, LoopState.SPIN, LoopState.SPINNING,
                     LoopState.COUNTER_SPIN)


# ------------------------------------------------------------------------------ timetable
@dataclass
class TimetableEntry:
    """One timed operator request.

    Attributes:
        t_s: time at which the request is sent [s].
        kind: 'goal', 'mission', 'pos_waypoints' or 'flip'.
        data: kind-specific arguments.
        retry: keep the request pending while it is refused (e.g. "not hovering") and resend
            it every tick; otherwise a refusal is final (logged).
    """

    t_s: float
    kind: str
    data: Dict[str, Any] = field(default_factory=dict)
    retry: bool = False


def goal(t_s: float, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> TimetableEntry:
    """A `goal_pose` request (POSITION mode, sequenced z -> xy -> yaw)."""
    return TimetableEntry(t_s, 'goal', {'request': PositionRequest(x_m, y_m, z_m, yaw_rad)})


def flip(t_s: float, retry: bool = False) -> TimetableEntry:
    """A flip request (service call)."""
    return TimetableEntry(t_s, 'flip', retry=retry)


def mission(t_s: float, waypoints_xy, variant: MissionVariant = MissionVariant.LQT,
            retry: bool = True, **planner: Any) -> TimetableEntry:
    """Plan (waypoints, variant, planner keywords of prepare_mission) and execute a mission."""
    return TimetableEntry(t_s, 'mission', {'waypoints': np.asarray(waypoints_xy, dtype=float),
                                           'variant': variant, 'planner': planner}, retry=retry)


def pos_waypoints(t_s: float, waypoints_xy, reach_m: float = 0.1,
                  speed_m_s: float = 0.2) -> TimetableEntry:
    """E2 "POS": waypoints sent one by one as goals (next when |e| < reach, |v| < speed)."""
    return TimetableEntry(t_s, 'pos_waypoints', {'waypoints': np.asarray(waypoints_xy, float),
                                                 'reach_m': reach_m, 'speed_m_s': speed_m_s})


# ------------------------------------------------------------------------------ helpers
def thrust_max_climbing(params, climb_m_s: float = 2.6, u_v: Optional[float] = None) -> float:
    """Steady per-rotor thrust [N] at voltage u_v (default U_max) in an axial climb.

    Motor torque balance eta r_g k_m (u - k_e Omega) / R_a = Q(Omega, v_c) solved for Omega
    with the blade-element rotor of quad_plant (MODEL_SPEC 2, 4.1).
    """
    from scipy.optimize import brentq  # noqa: PLC0415
    from quad_plant.core.rotor import rotor_loads  # noqa: PLC0415

    u = params.u_max_v if u_v is None else float(u_v)
    kemf = params.back_emf_v_s_per_rad
    ktq = params.gear_efficiency * kemf

    def residual(om: float) -> float:
        return (ktq * (u - kemf * om) / params.motor_resistance_ohm
                - rotor_loads(params, om, v_c_m_s=climb_m_s).drag_torque_nm)
    om = brentq(residual, 10.0, u / kemf, xtol=1e-10)
    return float(rotor_loads(params, om, v_c_m_s=climb_m_s).thrust_n)


def flip_tau1(params, omega_flip_rad_s: float = 4.0 * math.pi, climb_m_s: float = 2.6,
              motor_time_constant_s: Optional[float] = None,
              lag_factor: float = 0.5) -> Dict[str, float]:
    """tau_1 from the vehicle parameters (MODEL_SPEC 6.9): analytic and motor-lag corrected.

    Returns:
        dict with thrust_max_n, alpha_rad_s2, tau1_analytic_s, tau1_s (lag corrected),
        motor_time_constant_s.
    """
    t_max = thrust_max_climbing(params, climb_m_s)
    if motor_time_constant_s is None:
        from quad_control.core.design import cached_design  # noqa: PLC0415
        motor_time_constant_s = cached_design(params).models.motor_time_constant_s
    t_an = tau1_analytic(omega_flip_rad_s, params.inertia_yy_kg_m2, params.arm_length_m, t_max)
    t_lag = tau1_with_lag(omega_flip_rad_s, params.inertia_yy_kg_m2, params.arm_length_m, t_max,
                          motor_time_constant_s, lag_factor)
    return {'thrust_max_n': t_max,
            'alpha_rad_s2': math.sqrt(2.0) * params.arm_length_m * t_max / params.inertia_yy_kg_m2,
            'tau1_analytic_s': t_an, 'tau1_s': t_lag,
            'motor_time_constant_s': float(motor_time_constant_s)}


def _sat(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class LevelFirstAngle:
    """Stand-in for ``runner.angle``: the runner's cascade, or (while ``active``) the
    level-first law on the quaternion tilt error (MODEL_SPEC 6.9 step 6).

    Level-first law, with e = tilt_error_body(q) (body rotation vector taking body z onto world
    z; e = (-phi, -theta, 0) for small angles, so it is the Euler law with zero references)::

        u_phi   = K_w (K_a e_x - p),   u_theta = K_w (K_a e_y - q),   u_psi = sat(K_wpsi (0 - r))

    The quaternion is read from ``runner.nav_state`` (the plant state, or the estimate when the
    runner has an estimator); :class:`MissionRunner` advances the runner in
    2 ms chunks while a flip runs, so that state is the one of the current angle tick.
    """

    def __init__(self, runner) -> None:
        self.runner = runner
        self.inner = runner.angle
        self.gains = self.inner.gains
        self.mixer = self.inner.mixer
        self.active = False
        self.last_result = None

    def update(self, roll_rad, pitch_rad, yaw_rad, omega_b_rad_s, roll_ref_rad, pitch_ref_rad,
               yaw_ref_rad, thrust_n):
        if not self.active:
            res = self.inner.update(roll_rad, pitch_rad, yaw_rad, omega_b_rad_s, roll_ref_rad,
                                    pitch_ref_rad, yaw_ref_rad, thrust_n)
        else:
            g = self.gains
            e = tilt_error_body(self.runner.nav_state[6:10])
            u_phi = g.k_rate_roll_v_per_rad_s * (g.k_angle_roll_per_s * e[0] - omega_b_rad_s[0])
            u_theta = g.k_rate_pitch_v_per_rad_s * (g.k_angle_pitch_per_s * e[1]
                                                    - omega_b_rad_s[1])
            u_psi = _sat(-g.k_rate_yaw_v_per_rad_s * omega_b_rad_s[2], g.yaw_voltage_limit_v)
            res = self.mixer.mix(thrust_n, u_phi, u_theta, u_psi)
        self.last_result = res
        return res


# ------------------------------------------------------------------------------ log
@dataclass
class MissionLog:
    """Layer-4 log, one row per 10 ms navigation tick (same times as the runner log rows).

    Attributes:
        t_s: (N,) time [s].
        mode: (N,) executive mode names.
        substate: (N,) sequencer sub-state (POSITION), FBW phase, loop state or ''.
        loop_state: (N,) looping automaton state names.
        rotation_rad: (N,) integral of omega_y since SPIN (looping automaton).
        u_deg: (N, 2) commanded world tilt of the navigation layer [deg] (LQT after the clamp,
            FBW velocity loop; the position layer's output in POSITION), NaN when none.
        nav_saturated: (N,) the navigation layer's command hit the 8 deg clamp.
        reference_xy: (N, 2) LQT reference at this step (NaN outside TRAJECTORY).
        v_ref_body: (N, 2) fly-by-wire velocity reference (NaN outside FLY_BY_WIRE).
        throttle_applied: (N,) the throttle changed z_ref in this tick.
        events: list of (t_s, source, what, accepted, reason).
    """

    t_s: np.ndarray
    mode: np.ndarray
    substate: np.ndarray
    loop_state: np.ndarray
    rotation_rad: np.ndarray
    u_deg: np.ndarray
    nav_saturated: np.ndarray
    reference_xy: np.ndarray
    v_ref_body: np.ndarray
    throttle_applied: np.ndarray
    events: List[Tuple[float, str, str, bool, str]]

    def event_times(self, what: str, accepted: Optional[bool] = True) -> List[float]:
        """Times of logged events named `what` (e.g. 'FLIP', 'LOOP_DONE', 'SPIN_STARTED')."""
        return [e[0] for e in self.events
                if e[2] == what and (accepted is None or e[3] == accepted)]


# ------------------------------------------------------------------------------ runner
class MissionRunner:
    """Executive + navigation + looping around a BatchRunner, driven by a timetable.

    Args:
        params: vehicle parameters (quad_plant VehicleParams).
        timetable: TimetableEntry list (any order).
        joystick: optional profile t_s -> StickInput (or None = no joystick message).
        design: controller design (default cached_design(params)).
        rotor_scale: plant thrust scale per rotor (imbalance, E3).
        initial_position_m, initial_yaw_rad: hovering start pose.
        looping_config: LoopingConfig; default: tau_1 = flip_tau1(params)['tau1_s'] (motor-lag
            corrected, Omega_flip = 4 pi) and the automaton's other defaults.
        fbw_config: FlyByWireConfig.
        level_first: use the quaternion level-first law in CONTROL_ACTIVATION (False: the
            Euler angle layer with zero references -- the negative case of MODEL_SPEC 9.5).
        runner_kwargs: passed to BatchRunner.
    """

    def __init__(self, params, timetable: Sequence[TimetableEntry] = (),
                 joystick: Optional[Callable[[float], Optional[StickInput]]] = None,
                 design: Any = None, rotor_scale: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
                 initial_position_m: Sequence[float] = (0.0, 0.0, 1.0),
                 initial_yaw_rad: float = 0.0, looping_config: Optional[LoopingConfig] = None,
                 fbw_config: Optional[FlyByWireConfig] = None, level_first: bool = True,
                 **runner_kwargs: Any) -> None:
        from quad_control.core.batch import BatchRunner  # noqa: PLC0415
        from quad_control.core.height import HeightState  # noqa: PLC0415

        self._hover_state = HeightState.HOVER
        self.params = params
        self.runner = BatchRunner(params, design=design, rotor_scale=tuple(rotor_scale),
                                  initial_position_m=tuple(initial_position_m),
                                  initial_yaw_rad=initial_yaw_rad, **runner_kwargs)
        self.angle = LevelFirstAngle(self.runner)
        self.runner.angle = self.angle
        self.level_first = bool(level_first)
        if looping_config is None:
            tau = flip_tau1(params, motor_time_constant_s=self.runner.design.models
                            .motor_time_constant_s)
            looping_config = LoopingConfig(u_max_v=params.u_max_v, tau1_s=tau['tau1_s'])
        self.looping = LoopingAutomaton(looping_config)
        self.fbw = FlyByWire(fbw_config)
        self.executive = Executive(initial_mode=Mode.POSITION)
        p0 = PositionRequest(*[float(v) for v in initial_position_m], float(initial_yaw_rad))
        self.sequencer = PositionSequencer(p0)
        self.timetable = sorted(timetable, key=lambda e: e.t_s)
        self._pending: List[TimetableEntry] = []
        self._next_entry = 0
        self.joystick = joystick
        self.tracker: Optional[MissionTracker] = None
        self.missions: List[Tuple[float, Any]] = []   # (t_start, MissionPlan)
        self.stepper: Optional[PositionWaypointStepper] = None
        self._stepper_target: Optional[np.ndarray] = None
        self._hold_yaw = float(initial_yaw_rad)
        self._hold_z = float(initial_position_m[2])
        self._loop_out = None
        self._nav_u = (math.nan, math.nan)
        self._nav_sat = False
        self._nav_ref = (math.nan, math.nan)
        self._v_ref = (math.nan, math.nan)
        self._thr = False
        self._rows: List[tuple] = []
        self.events: List[Tuple[float, str, str, bool, str]] = []
        self._apply_enables()

    # -------------------------------------------------------------- measurements
    def _meas(self):
        s = self.runner.nav_state       # the truth, or the estimate with an estimator
        return s[0:3].copy(), s[3:6].copy(), self.runner.nav_euler()

    @property
    def hovering(self) -> bool:
        """The height automaton reports HOVER (and the height layer is on)."""
        return self.runner.enabled['height'] and self.runner.height.state is self._hover_state

    @property
    def mode(self) -> Mode:
        return self.executive.mode

    # -------------------------------------------------------------- executive plumbing
    def _event(self, t: float, event: Event, **ctx: Any):
        res = self.executive.process(event, **ctx)
        self.events.append((t, 'executive', event.value, res.accepted, res.reason))
        return res

    def _apply_enables(self) -> None:
        st = self.looping.state.value if self.looping.active else None
        en = layer_enables(self.executive.mode, st)
        r = self.runner
        r.enable(angle=en['angle'], height=en['height'], position=en['position'])

    def _handle(self, t: float, entry: TimetableEntry) -> bool:
        """Send one timetable request; True when done (accepted, or refused and no retry)."""
        pos, vel, eul = self._meas()
        kind = entry.kind
        if kind == 'goal':
            res = self._event(t, Event.GOAL)
            if res.accepted:
                self.tracker = None
                self.stepper = None
                self.sequencer.set_request(entry.data['request'])
            return res.accepted or not entry.retry
        if kind == 'pos_waypoints':
            res = self._event(t, Event.SET_POSITION)
            if res.accepted:
                self.stepper = PositionWaypointStepper(entry.data['waypoints'],
                                                       entry.data['reach_m'],
                                                       entry.data['speed_m_s'])
                self._stepper_target = None
                self._hold_z = float(self.runner.position_ref[2])
                self._hold_yaw = float(self.runner.position_ref[3])
            return res.accepted or not entry.retry
        if kind == 'mission':
            if 'plan' not in entry.data:
                entry.data['plan'] = prepare_mission(entry.data['waypoints'],
                                                     variant=entry.data['variant'],
                                                     **entry.data['planner'])
            res = self._event(t, Event.MISSION_EXECUTE, plan_ready=True, hovering=self.hovering)
            if res.accepted:
                self.stepper = None
                self.tracker = MissionTracker(entry.data['plan'], t)
                self.missions.append((t, entry.data['plan']))
                self._hold_z = float(self.runner.position_ref[2])
                self._hold_yaw = float(self.runner.position_ref[3])
            return res.accepted or not entry.retry
        if kind == 'flip':
            cfg = self.looping.config
            res = self._event(t, Event.FLIP, hovering=self.hovering, altitude_m=float(pos[2]),
                              safe_altitude_m=cfg.safe_altitude_m)
            if res.accepted:
                lr = self.looping.request(t, pos, eul[2], self.hovering)
                self.events.append((t, 'looping', 'REQUEST', lr.accepted, lr.reason))
                if not lr.accepted:  # cannot happen with the same guards; leave LOOPING
                    self._event(t, Event.LOOP_ABORTED)
                else:
                    self.stepper = None
                    self._loop_step(t)
            return res.accepted or not entry.retry
        raise ValueError(f'unknown timetable entry kind {kind!r}')

    # -------------------------------------------------------------- looping
    def _loop_step(self, t: float) -> None:
        r = self.runner
        s = r.nav_state
        out = self.looping.update(t, float(s[2]), float(s[5]), float(s[11]), s[6:10])
        self._loop_out = out
        for ev in out.events:
            name = 'STATE' if ev is LoopEvent.STATE_CHANGED else ev.value
            self.events.append((t, 'looping', name, True, out.state.value))
        if out.motor_voltages_v is not None:
            r.set_motor_override(out.motor_voltages_v)
        else:
            r.clear_motor_override()
        if out.state is LoopState.CONTROL_ACTIVATION:
            self.angle.active = self.level_first
            rp = out.return_position_m
            r.set_position_ref(rp[0], rp[1], rp[2], out.return_yaw_rad)
            r.set_attitude_ref(0.0, 0.0, out.return_yaw_rad)
        done = ({LoopEvent.LOOP_DONE, LoopEvent.RECOVERED} & set(out.events))
        if done:
            self.angle.active = False
            ev = Event.LOOP_DONE if LoopEvent.LOOP_DONE in out.events else Event.LOOP_ABORTED
            res = self._event(t, ev)
            if res.accepted:
                rp = out.return_position_m
                self.sequencer.reset(PositionRequest(rp[0], rp[1], rp[2], out.return_yaw_rad))
                r.set_position_ref(rp[0], rp[1], rp[2], out.return_yaw_rad)
        self._apply_enables()

    # -------------------------------------------------------------- one navigation tick
    def _nav_tick(self, t: float) -> None:
        r = self.runner
        # 1. timetable
        while self._next_entry < len(self.timetable) and \
                self.timetable[self._next_entry].t_s <= t + 1e-9:
            self._pending.append(self.timetable[self._next_entry])
            self._next_entry += 1
        still = []
        for entry in self._pending:
            if not self._handle(t, entry):
                still.append(entry)
        self._pending = still
        pos, vel, eul = self._meas()
        yaw = eul[2]
        # 2. joystick
        sticks = self.joystick(t) if self.joystick is not None else None
        self._thr = False
        self._v_ref = (math.nan, math.nan)
        if sticks is not None:
            db = self.fbw.config.deadband
            deflected = max(abs(sticks.x), abs(sticks.y), abs(sticks.throttle)) > db
            if deflected and self.mode in (Mode.POSITION, Mode.TRAJECTORY):
                res = self._event(t, Event.JOY_ACTIVE)
                if res.accepted:
                    self.tracker = None
                    self.stepper = None
                    self.fbw.reset(float(r.position_ref[2]))
                    self._hold_yaw = float(r.position_ref[3])
        # 3. mode outputs
        mode = self.mode
        self._nav_u = (math.nan, math.nan)
        self._nav_sat = False
        self._nav_ref = (math.nan, math.nan)
        if mode is Mode.FLY_BY_WIRE:
            cmd = self.fbw.update(t, sticks if sticks is not None else StickInput(), pos, vel,
                                  yaw)
            self._v_ref = cmd.v_ref_body_m_s
            self._thr = cmd.throttle_applied
            r.set_position_ref(pos[0], pos[1], cmd.z_ref_m, self._hold_yaw)
            r.set_attitude_ref(cmd.roll_ref_rad, cmd.pitch_ref_rad, self._hold_yaw,
                               disable_position=True)
            self._nav_u = (math.degrees(cmd.pitch_ref_rad), math.degrees(-cmd.roll_ref_rad))
            self._nav_sat = cmd.saturated
            if cmd.hold_request is not None:
                res = self._event(t, Event.SET_POSITION)
                if res.accepted:
                    h = cmd.hold_request
                    ref = PositionRequest(h.position_m[0], h.position_m[1], h.position_m[2],
                                          h.yaw_rad)
                    self.sequencer.reset(ref)
                    r.set_position_ref(ref.x_m, ref.y_m, ref.z_m, ref.yaw_rad)
        elif mode is Mode.TRAJECTORY and self.tracker is not None:
            cmd = self.tracker.update(t, pos[:2], vel[:2], yaw)
            if cmd.done:
                res = self._event(t, Event.MISSION_DONE)
                if res.accepted:
                    fx, fy = cmd.reference_xy
                    ref = PositionRequest(fx, fy, self._hold_z, self._hold_yaw)
                    self.sequencer.reset(ref)
                    r.set_position_ref(fx, fy, self._hold_z, self._hold_yaw)
                    self.tracker = None
            else:
                r.set_position_ref(cmd.reference_xy[0], cmd.reference_xy[1], self._hold_z,
                                   self._hold_yaw)
                r.set_attitude_ref(cmd.roll_ref_rad, cmd.pitch_ref_rad, self._hold_yaw,
                                   disable_position=True)
                self._nav_u = cmd.u_deg
                self._nav_sat = cmd.saturated
                self._nav_ref = cmd.reference_xy
        mode = self.mode
        if mode is Mode.POSITION:
            if self.stepper is not None:
                target = self.stepper.update(pos, vel)
                if target is not None and (self._stepper_target is None or
                                           not np.array_equal(target, self._stepper_target)):
                    self._stepper_target = np.array(target)
                    res = self._event(t, Event.GOAL)
                    if res.accepted:
                        self.sequencer.set_request(PositionRequest(
                            float(target[0]), float(target[1]), self._hold_z, self._hold_yaw))
            hs = r.height.state.value if r.enabled['height'] else 'OFF'
            out = self.sequencer.update(None, pos, vel, yaw, hs)
            x, y, z = out.position_ref_m
            r.set_position_ref(x, y, z, out.yaw_ref_rad)
        self._apply_enables()

    def _log_row(self, t: float) -> None:
        lo = self._loop_out
        mode = self.mode
        if mode is Mode.POSITION:
            sub = self.sequencer.substate.value
        elif mode is Mode.FLY_BY_WIRE:
            sub = self.fbw.phase.value
        elif mode is Mode.LOOPING:
            sub = self.looping.state.value
        else:
            sub = ''
        self._rows.append((t, mode.value, sub, self.looping.state.value,
                           lo.rotation_rad if lo is not None else 0.0, self._nav_u,
                           self._nav_sat, self._nav_ref, self._v_ref, self._thr))

    # -------------------------------------------------------------- public
    @property
    def t_s(self) -> float:
        return self.runner.t_s

    def run_until(self, t_end_s: float) -> None:
        """Advance the closed loop to t_end_s [s] in 10 ms navigation ticks."""
        r = self.runner
        n_sub = int(round(NAV_DT_S / LOOP_DT_S))
        while r.t_s < t_end_s - 1e-9:
            t = r.t_s
            self._nav_tick(t)
            self._log_row(t)
            if self.looping.active:
                r.run(LOOP_DT_S)
                for _ in range(n_sub - 1):
                    if self.looping.active:
                        self._loop_step(r.t_s)
                    r.run(LOOP_DT_S)
                if self.looping.active:
                    self._loop_step(r.t_s)
            else:
                r.run(NAV_DT_S)

    def run(self, duration_s: float) -> None:
        self.run_until(self.t_s + duration_s)

    def log(self) -> MissionLog:
        """Layer-4 log as numpy arrays."""
        rows = self._rows
        cols = list(zip(*rows)) if rows else [()] * 10
        arr2 = (lambda c: np.array(c, dtype=float).reshape(-1, 2))
        return MissionLog(t_s=np.array(cols[0], dtype=float), mode=np.array(cols[1], dtype=object),
                          substate=np.array(cols[2], dtype=object),
                          loop_state=np.array(cols[3], dtype=object),
                          rotation_rad=np.array(cols[4], dtype=float), u_deg=arr2(cols[5]),
                          nav_saturated=np.array(cols[6], dtype=bool),
                          reference_xy=arr2(cols[7]), v_ref_body=arr2(cols[8]),
                          throttle_applied=np.array(cols[9], dtype=bool),
                          events=list(self.events))
