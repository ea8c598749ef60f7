"""The node graph's twin in one process: layer 4 and the executive around the batch runner.

:class:`MissionRunner` drives the same cores the nodes wrap -- ExecutiveController (the
executive node), NavigationController (the navigation node), LoopingController (the looping
node) -- around :class:`quad_control.core.batch.BatchRunner` (layers 1-3 and the plant, with the
angle layer's level-first law in the flip's control activation, as the angle node), from a
timetable. It is what the experiments (``experiments/``) and the closed-loop tests use, and a
test flies the same timetable here and through the node graph and compares them. Every call is
direct and deterministic; the effects the cores return are applied as the nodes publish them.

Schedule (per 10 ms navigation tick, at the start of the tick, i.e. before the runner's outer
layers at the same time -- the same order as a BatchRunner hook):

1. timetable entries due at t (goal / mission / POS waypoints / flip / take-off / land ...)
   -> the executive's requests (a mission is validated and planned by the navigation core
   first, as the navigation node does on ``waypoints``);
2. every 2nd tick (the executive node's 50 Hz): the executive's tick with the joystick profile;
   its effects: position references -> the height and position layers, velocity references ->
   the navigation core, ``<layer>/enable`` -> the layers;
3. the navigation core's attitude reference (TRAJECTORY: LQT, FLY_BY_WIRE: velocity loop) while
   enabled; its state (PLANNED, TRACKING, DONE) back to the executive;
4. a log row (aligned with the runner's 100 Hz log rows).

While the looping layer is enabled the looping core is stepped every 2 ms (the angle-layer
rate) and the runner is advanced in 2 ms chunks, so the SPIN / COUNTER_SPIN durations tau_1 are
resolved to 2 ms; its open-loop voltages override the angle layer.

``thrust_max_climbing`` gives the per-rotor thrust at U_max in a steady climb, for tau_1.

Units: SI, angles in rad (the LQT output u in deg, as in ``mission``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .executive import Event, Mode, PositionRequest
from .executive_controller import ExecutiveConfig, ExecutiveController, VehicleSample
from .fly_by_wire import FlyByWireConfig, StickInput
from .looping import LoopingConfig, LoopingController, tau1_analytic, tau1_with_lag
from .mission import MissionVariant, PositionWaypointStepper
from .navigation_controller import NavigationConfig, NavigationController
from .supervision import expected_streams, StreamMonitor, Supervised
from quad_plant.core.wind import describe_wind

__all__ = [
    'TimetableEntry',
    'goal',
    'flip',
    'mission',
    'pos_waypoints',
    'request',
    'timetable_from_scenario',
    'MissionLog',
    'MissionRunner',
    'thrust_max_climbing',
    'flip_tau1',
    'NAV_DT_S',
    'LOOP_DT_S',
]

NAV_DT_S = 0.01     # layer-4 rate (100 Hz, DESIGN timing)
LOOP_DT_S = 0.002   # looping automaton rate while a flip runs (angle-layer rate)

#: the fault that loses the position sensor's stream (the plant node's sensors.position_stream
#: false); with sensors and an estimator only
POSITION_SENSOR = 'position_sensor'


# ------------------------------------------------------------------------------ timetable
@dataclass
class TimetableEntry:
    """One timed operator request.

    Attributes:
        t_s: time at which the request is sent [s].
        kind: 'goal', 'mission', 'pos_waypoints', 'flip', 'takeoff', 'land', 'failsafe',
            'set_position', 'set_fly_by_wire' (requests) or 'wind' (the world changes).
        data: kind-specific arguments.
        retry: keep the request pending while it is refused (e.g. "not hovering") and resend
            it every tick; otherwise a refusal is final (logged).
    """

    t_s: float
    kind: str
    data: Dict[str, Any] = field(default_factory=dict)
    retry: bool = False
    retry_for_s: float = math.inf
    retry_period_s: float = 0.0
    first_t_s: Optional[float] = None
    next_t_s: float = -math.inf

    def may_retry(self, t_s: float) -> bool:
        """A refused request is sent again (the scenario player's rule: every
        ``retry_period_s`` for ``retry_for_s`` after the first attempt; the experiments'
        ``retry`` entries: every tick, without limit)."""
        if self.first_t_s is None:
            self.first_t_s = t_s
        self.next_t_s = t_s + self.retry_period_s
        return self.retry and t_s - self.first_t_s + self.retry_period_s <= self.retry_for_s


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


def request(t_s: float, kind: str, retry_for_s: float = 0.0) -> TimetableEntry:
    """A service request of the executive: 'takeoff', 'land', 'failsafe', 'set_position',
    'set_fly_by_wire' (retried every 0.5 s for retry_for_s, as the scenario player does)."""
    return TimetableEntry(t_s, kind, retry=retry_for_s > 0.0, retry_for_s=retry_for_s,
                          retry_period_s=0.5)


def timetable_from_scenario(scenario) -> Tuple[List[TimetableEntry],
                                               Optional[Callable[[float], Optional[StickInput]]]]:
    """The twin's timetable of a scenario file (quad_msgs_tools.operator.scenario.Scenario),
    with the player's semantics: a refused service call is repeated every 0.5 s for the entry's
    ``retry_for_s``; a mission is planned then executed (executions retried likewise).

    Returns:
        (entries, joystick): the joystick profile as a function of time (None if none).
    """
    out: List[TimetableEntry] = []
    profiles = []
    for e in scenario.entries:
        r = dict(retry=e.retry_for_s > 0.0, retry_for_s=e.retry_for_s, retry_period_s=0.5)
        if e.request == 'goal':
            g = e.goal
            out.append(goal(e.t_s, g.x, g.y, g.z, g.yaw_rad))
        elif e.request == 'mission':
            pts = np.array([[w.x, w.y, w.z] for w in e.points], dtype=float)
            out.append(TimetableEntry(e.t_s, 'mission', {'waypoints': pts,
                                                         'variant': None, 'planner': {}}, **r))
        elif e.request == 'mode':
            out.append(TimetableEntry(e.t_s, 'set_position' if e.mode == 'position'
                                      else 'set_fly_by_wire', **r))
        elif e.request in ('takeoff', 'land', 'failsafe', 'flip'):
            out.append(TimetableEntry(e.t_s, e.request, **r))
        elif e.request == 'joystick_profile':
            profiles.append((e.t_s, e.profile))
        elif e.request == 'wind':
            out.append(wind(e.t_s, e.wind_block))
        else:
            raise ValueError(f'{e.label}: request {e.request!r} has no batch twin')
    if not profiles:
        return out, None

    def joystick(t: float) -> Optional[StickInput]:
        active = [(t0, pr) for t0, pr in profiles if t >= t0]
        if not active:
            return None
        t0, pr = active[-1]
        frame, _ = pr.sample(t - t0)
        ax = list(frame.axes) + [0.0] * 4
        return StickInput(x=float(ax[1]), y=float(ax[0]), throttle=float(ax[3]))
    return out, joystick


def wind(t_s: float, block) -> TimetableEntry:
    """A wind change at t_s (``block``: a mapping of quad_plant.core.wind.WIND_KEYS that
    modifies the wind in force; its gusts start relative to t_s)."""
    return TimetableEntry(t_s, 'wind', {'block': dict(block)})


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
    from quad_plant.core.roots import brentq  # noqa: PLC0415  (scipy's, without scipy)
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
        trajectory_ref: (N, 6) the instantaneous reference the navigation layer tracks, as the
            navigation node publishes it on ``trajectory_ref``: world position (3) [m] and
            velocity (3) [m/s] (TRAJECTORY: the plan's point; FLY_BY_WIRE: the integrated
            velocity reference); NaN when the layer computes nothing.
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
    trajectory_ref: Optional[np.ndarray] = None

    def event_times(self, what: str, accepted: Optional[bool] = True) -> List[float]:
        """Times of logged events named `what` (e.g. 'FLIP', 'LOOP_DONE', 'SPIN_STARTED')."""
        return [e[0] for e in self.events
                if e[2] == what and (accepted is None or e[3] == accepted)]


# ------------------------------------------------------------------------------ runner
class MissionRunner:
    """The node graph's layer 4 and executive around a BatchRunner, driven by a timetable.

    The same cores the nodes wrap, on a fixed schedule: ExecutiveController (the executive
    node), NavigationController (the navigation node), LoopingController (the looping node);
    the layers 1-3 are the BatchRunner's, with the angle layer's level-first law in the flip's
    control activation as in the angle node.

    Args:
        params: vehicle parameters (quad_plant VehicleParams).
        timetable: TimetableEntry list (any order).
        joystick: optional profile t_s -> StickInput (or None = no joystick message).
        design: controller design (default cached_design(params)).
        rotor_scale: plant thrust scale per rotor (imbalance, E3).
        initial_position_m, initial_yaw_rad: start pose (hovering, unless initial_mode LANDED).
        looping_config: LoopingConfig; default: tau_1 = flip_tau1(params)['tau1_s'] (motor-lag
            corrected, Omega_flip = 4 pi) and the automaton's other defaults.
        fbw_config: FlyByWireConfig.
        level_first: the angle layer levels on the quaternion tilt error in CONTROL_ACTIVATION
            (False: the Euler angle layer with zero references -- the negative case of
            MODEL_SPEC 9.5).
        executive_config: ExecutiveConfig (default: the executive node's defaults).
        navigation_config: NavigationConfig (default: the navigation node's defaults).
        initial_mode: Mode.POSITION (the paper's airborne start, holding the initial pose) or
            Mode.LANDED (a take-off entry flies it up, as in the node graph).
        faults: (t_kill_s, node, t_restart_s or None): the node ('angle', 'height',
            'position', 'navigation', 'looping', 'executive') dies at t_kill_s -- its output
            freezes, as a killed process's last message stays applied -- and, if given, is
            restarted (fresh state) at t_restart_s; 'position_sensor' (with sensors and an
            estimator) loses the position sensor's stream until t_restart_s. The supervision (quad_navigation.core.supervision) detects the
            loss from the frozen stream exactly as the executive node does, and the executive
            applies the fault table; the restart is reported back as the node's lifecycle
            reaching 'active' again. A dead executive ticks nothing (the layers keep their last
            enables and references); restarted, it resumes from the vehicle's state
            (ExecutiveController.resume).
        executive_rate_hz: the executive's tick rate (the node's 50 Hz).
        runner_kwargs: passed to BatchRunner.
    """

    def __init__(self, params, timetable: Sequence[TimetableEntry] = (),
                 joystick: Optional[Callable[[float], Optional[StickInput]]] = None,
                 design: Any = None, rotor_scale: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
                 initial_position_m: Sequence[float] = (0.0, 0.0, 1.0),
                 initial_yaw_rad: float = 0.0, looping_config: Optional[LoopingConfig] = None,
                 fbw_config: Optional[FlyByWireConfig] = None, level_first: bool = True,
                 executive_config: Optional[ExecutiveConfig] = None,
                 navigation_config: Optional[NavigationConfig] = None,
                 initial_mode: Mode = Mode.POSITION, executive_rate_hz: float = 50.0,
                 faults: Sequence[Tuple[float, str, Optional[float]]] = (),
                 **runner_kwargs: Any) -> None:
        from quad_control.core.batch import BatchRunner  # noqa: PLC0415
        from quad_plant.core.trim import hover_trim  # noqa: PLC0415

        self.params = params
        if initial_mode is Mode.LANDED:
            runner_kwargs.setdefault('rotors_at_hover', False)
        runner_kwargs.setdefault('angle_off', 'no_command')   # the graph: no motor_cmd
        self.runner = BatchRunner(params, design=design, rotor_scale=tuple(rotor_scale),
                                  initial_position_m=tuple(initial_position_m),
                                  initial_yaw_rad=initial_yaw_rad, **runner_kwargs)
        self.angle = self.runner.angle
        self.level_first = bool(level_first)
        if looping_config is None:
            tau = flip_tau1(params, motor_time_constant_s=self.runner.design.models
                            .motor_time_constant_s)
            looping_config = LoopingConfig(u_max_v=params.u_max_v, tau1_s=tau['tau1_s'])
        self.loop = LoopingController(looping_config, hover_trim(params).voltage_v)
        self.loop.drain()
        fbw = fbw_config if fbw_config is not None else FlyByWireConfig()
        ecfg = executive_config if executive_config is not None else ExecutiveConfig(
            weight_n=params.mass_kg * params.gravity_m_s2, fbw=fbw,
            safe_altitude_m=looping_config.safe_altitude_m)
        p0 = [float(v) for v in initial_position_m] + [float(initial_yaw_rad)]
        self.executive = ExecutiveController(
            ecfg, initial_mode=initial_mode,
            initial_ref=p0 if initial_mode is not Mode.LANDED else None)
        ncfg = navigation_config if navigation_config is not None else NavigationConfig(fbw=fbw)
        self.navigation = NavigationController(ncfg)
        self.navigation.drain()
        self.fbw = self.executive.fbw
        self.sequencer = self.executive.seq
        self.timetable = sorted(timetable, key=lambda e: e.t_s)
        self._pending: List[TimetableEntry] = []
        self._next_entry = 0
        self.joystick = joystick
        self.missions: List[Tuple[float, Any]] = []   # (t_start, MissionPlan)
        self._mission_started = False
        self.stepper: Optional[PositionWaypointStepper] = None
        self._stepper_target: Optional[np.ndarray] = None
        self._exec_div = max(1, int(round(1.0 / (executive_rate_hz * NAV_DT_S))))
        self._ticks = 0
        self._enables = {name: None for name in ('angle', 'height', 'position', 'navigation',
                                                 'looping')}
        self._nav_u = (math.nan, math.nan)
        self._nav_sat = False
        self._nav_ref = (math.nan, math.nan)
        self._traj_ref = _NO_REF
        self._v_ref = (math.nan, math.nan)
        self._thr = False
        self._rows: List[tuple] = []
        self.events: List[Tuple[float, str, str, bool, str]] = []
        self.mode_labels: List[Tuple[float, str]] = []
        self.faults = sorted((float(a), str(b), None if c is None else float(c))
                             for a, b, c in faults)
        self.dead: set = set()
        self.monitor = StreamMonitor()
        self._killed: List[Tuple[float, str]] = []
        self.losses: List[Tuple[float, str, str]] = []    # (t detected, node, why)
        if initial_mode is not Mode.LANDED:
            self.runner.set_position_ref(*p0)
        self._sample(0.0)
        self._apply_executive(0.0)

    # -------------------------------------------------------------- state
    def _meas(self):
        s = self.runner.nav_state       # the truth, or the estimate with an estimator
        return s[0:3].copy(), s[3:6].copy(), self.runner.nav_euler()

    def _sample(self, t: float) -> VehicleSample:
        """What odom carries (the true state: the batch twin has no estimator)."""
        pos, vel, eul = self._meas()
        smp = VehicleSample(t, pos, vel, float(eul[2]))
        self.executive.set_state(smp)
        # height/state as the height node publishes it: the automaton's state, also while the
        # layer is disabled (frozen)
        self.executive.set_height_state(self.runner.height.state_name)
        return smp

    @property
    def hovering(self) -> bool:
        """The height automaton reports HOVER (and the height layer is on)."""
        return self.executive.hovering()

    @property
    def mode(self) -> Mode:
        return self.executive.mode

    @property
    def tracker(self):
        """The navigation layer's mission tracker (None when no mission is flown)."""
        return self.navigation.tracker

    @property
    def looping(self):
        """The looping automaton (the looping node's)."""
        return self.loop.automaton

    # -------------------------------------------------------------- the executive's effects
    def _apply_executive(self, t: float) -> None:
        r = self.runner
        for e in self.executive.drain():
            if e.kind == 'position_ref':
                r.set_position_ref(*e.value)
                self.navigation.set_reference(e.value[2], e.value[3])
            elif e.kind == 'velocity_ref':
                self.navigation.set_velocity_ref(e.value[0], e.value[1], t)
                self._v_ref = (e.value[0], e.value[1])
            elif e.kind == 'attitude_cmd':
                r.set_attitude_ref(*e.value)
            elif e.kind == 'thrust_cmd':
                r.set_thrust(e.value)
            elif e.kind == 'event':
                self.events.append((t, 'executive', e.value[0], e.value[1], e.value[2]))
        en = self.executive.enables()
        for name in ('angle', 'height', 'position', 'navigation', 'looping'):
            if name in self.dead:
                en[name] = False         # a dead node computes nothing (its output froze)
            if self._enables[name] != en[name]:
                self._enables[name] = en[name]
                if name in ('angle', 'height', 'position'):
                    r.enable(**{name: en[name]})
                elif name == 'navigation' and not en[name]:
                    self.navigation.disabled()
                elif name == 'looping':
                    self.loop.set_enabled(en[name], t)
                    self._apply_loop(t)
        label = self.executive.label()
        if not self.mode_labels or self.mode_labels[-1][1] != label:
            self.mode_labels.append((t, label))
            if not label.startswith('TRAJECTORY'):
                self.navigation.stop_tracking(f'mode {label}')
        self._apply_navigation(t)

    def _apply_navigation(self, t: float) -> None:
        for e in self.navigation.drain():
            if e.kind == 'nav_state':
                self.events.append((t, 'navigation', 'STATE', True, e.value))
                self.executive.set_nav_state(e.value, t)
                self._apply_executive(t)

    def _apply_loop(self, t: float) -> None:
        for e in self.loop.drain():
            if e.kind == 'loop_state':
                self.events.append((t, 'looping', 'STATE', True, e.value))
                self.runner.level_first = self.level_first and e.value in LEVEL_FIRST_STATES
                self.executive.set_loop_state(e.value, t)
                self._apply_executive(t)
            elif e.kind == 'loop_event':
                name, _ = e.value
                if name != 'STATE_CHANGED':
                    self.events.append((t, 'looping', name, True, self.loop.automaton.state
                                        .value))

    # -------------------------------------------------------------- timetable
    def _handle(self, t: float, entry: TimetableEntry) -> bool:
        """Send one timetable request; True when done (accepted, or refused and no retry)."""
        kind = entry.kind
        ex = self.executive
        if kind == 'wind':          # the world, not a request: plant_sim's wind.update
            cfg = self.runner.change_wind(entry.data['block'])
            self.events.append((t, 'plant', 'WIND', True, describe_wind(cfg)))
            return True
        if kind == 'goal':
            ok, _ = ex.goal(entry.data['request'], t)
            if ok:
                self.stepper = None
        elif kind == 'pos_waypoints':
            ok, _ = ex.request(Event.SET_POSITION, t)
            if ok:
                self.stepper = PositionWaypointStepper(entry.data['waypoints'],
                                                       entry.data['reach_m'],
                                                       entry.data['speed_m_s'])
                self._stepper_target = None
        elif kind == 'mission':
            if 'plan' not in entry.data:
                pos, _, _ = self._meas()
                wps = np.asarray(entry.data['waypoints'], dtype=float)
                if wps.shape[1] == 3:       # a 3-D mission (waypoint z given)
                    pts = [tuple(float(v) for v in w) for w in wps]
                else:                       # xy waypoints: at the held height
                    z = float(ex.ref_or_pose()[2])
                    pts = [(float(x), float(y), z) for x, y in wps]
                nav = self.navigation
                cfg = nav.cfg
                nav.cfg = replace(cfg, variant=entry.data['variant'] or cfg.variant,
                                  **_planner_overrides(entry.data['planner']))
                plan = nav.plan_mission(pts, pos)
                nav.cfg = cfg
                self._apply_navigation(t)
                if plan is None:
                    return not entry.may_retry(t)
                entry.data['plan'] = plan
                ex.set_plan_path(plan.planned_path_3d())
            ok, _ = ex.execute_mission(t)
            if ok:
                self.stepper = None
                self.missions.append((t, entry.data['plan']))
        elif kind == 'flip':
            ok, _ = ex.flip(t)
            if ok:
                self.stepper = None
        elif kind in ('takeoff', 'land', 'failsafe', 'set_position', 'set_fly_by_wire'):
            if kind == 'takeoff':
                ok, _ = ex.takeoff(t)
            else:
                ok, _ = ex.request({'land': Event.LAND, 'failsafe': Event.FAILSAFE,
                                    'set_position': Event.SET_POSITION,
                                    'set_fly_by_wire': Event.SET_FLY_BY_WIRE}[kind], t)
        else:
            raise ValueError(f'unknown timetable entry kind {kind!r}')
        self._apply_executive(t)
        return ok or not entry.may_retry(t)

    # -------------------------------------------------------------- looping (500 Hz)
    def _loop_step(self, t: float) -> None:
        r = self.runner
        s = r.nav_state      # what the looping node sees (the estimate, with an estimator)
        u = self.loop.step(t, s[0:3], r.nav_euler()[2], self.hovering, float(s[5]),
                           float(s[11]), s[6:10])
        if u is not None:
            r.set_motor_override(u)
        else:
            r.clear_motor_override()
        self._apply_loop(t)

    # -------------------------------------------------------------- faults and supervision
    def _faults(self, t: float) -> None:
        r = self.runner
        for t_kill, node, t_back in self.faults:
            if node not in self.dead and t_kill <= t + 1e-9 and (t_back is None or t < t_back):
                if not any(e[1] == node and e[0] == t_kill for e in self._killed):
                    self._killed.append((t_kill, node))
                    self.dead.add(node)
                    self.events.append((t, 'fault', 'KILL', True, node))
                    if node == POSITION_SENSOR:  # the plant node's sensors.position_stream
                        self._position_stream(False)
                        continue
                    if node == 'height':         # its last thrust_cmd stays applied
                        r.set_thrust(r.thrust_cmd_n)
                    elif node in ('position', 'navigation'):    # its last attitude_cmd
                        r.set_attitude_ref(*r.attitude_ref)
                    self._apply_executive(t)
            if node in self.dead and t_back is not None and t >= t_back - 1e-9:
                self.dead.discard(node)
                self.events.append((t, 'fault', 'RESTART', True, node))
                if node == POSITION_SENSOR:
                    self._position_stream(True)
                    continue
                if node == 'height':             # a new process: a fresh automaton
                    h = r.height
                    r.height = type(h)(h.gains, h.characteristic, rate_hz=1.0 / h.dt_s,
                                       tilt_compensation=h.tilt_compensation)
                if node == 'executive':          # a new process: it starts from the state
                    self._restart_executive(t)
                    continue
                self.executive.node_back(Supervised(node), t)
                self._apply_executive(t)

    def _position_stream(self, on: bool) -> None:
        sensors = self.runner.sensors
        if sensors is None or self.runner.estimator is None:
            raise ValueError(f'fault {POSITION_SENSOR!r}: needs sensors and an estimator')
        sensors.position.enabled = on

    def _restart_executive(self, t: float) -> None:
        """The executive node restarted: ExecutiveController.resume from the first state
        sample (LANDED on the ground, else POSITION:HOLD where it is), the layers' latched
        states as a new subscriber receives them, a fresh supervision."""
        old = self.executive
        self.executive = ExecutiveController.resume(old.cfg, self._sample(t), t)
        for attr in ('nav_state', 'loop_state', 'plan_start', 'plan_end'):
            setattr(self.executive, attr, getattr(old, attr))
        self._sample(t)
        self.fbw = self.executive.fbw
        self.sequencer = self.executive.seq
        self.monitor = StreamMonitor()
        self._apply_executive(t)

    def _supervise(self, t: float) -> None:
        """The executive node's supervision, on the twin's streams (wall time = sim time)."""
        en = self._enables            # what runs (a dead layer never does)
        self.monitor.expect(expected_streams(self.executive.enables(),  # what should run
                                             self.executive.label()), t, t)
        producing = {Supervised.PLANT: True,
                     Supervised.ANGLE: bool(en['angle']) and 'angle' not in self.dead,
                     Supervised.HEIGHT: bool(en['height']) and 'height' not in self.dead,
                     Supervised.POSITION: bool(en['position']) and 'position' not in self.dead,
                     Supervised.NAVIGATION: bool(en['navigation'])
                     and 'navigation' not in self.dead,
                     Supervised.LOOPING: self.loop.automaton.active
                     and 'looping' not in self.dead}
        for node, on in producing.items():
            if on:
                self.monitor.sample(node, t, t)
        for node, why in self.monitor.check(t, t):
            self.losses.append((t, node.value, why))
            self.events.append((t, 'supervision', 'LOST', True, node.value))
            self.executive.node_lost(node, t, why)
            self._apply_executive(t)

    def _supervise_estimator(self, t: float) -> None:
        """The executive node's estimator/state rule (ExecutiveController.estimator_health)."""
        est = self.runner.estimator
        if est is None or not self.executive.estimator_health(est.health.value, t):
            return
        why = self.executive.lost.get(Supervised.ESTIMATOR)
        if why is not None:
            self.losses.append((t, Supervised.ESTIMATOR.value, why))
            self.events.append((t, 'supervision', 'LOST', True, Supervised.ESTIMATOR.value))
        self._apply_executive(t)

    # -------------------------------------------------------------- one navigation tick
    def _nav_tick(self, t: float) -> None:
        if self.faults:
            self._faults(t)
            if 'executive' in self.dead:
                # no executive: the layers fly on their last enables and references, the
                # operator's requests wait (the player's calls find no service)
                self._nav_layer(t, self._sample(t))
                return
            self._supervise(t)
        if 'executive' not in self.dead:
            self._supervise_estimator(t)
        # 1. the operator: timetable entries due, the joystick
        while self._next_entry < len(self.timetable) and \
                self.timetable[self._next_entry].t_s <= t + 1e-9:
            self._pending.append(self.timetable[self._next_entry])
            self._next_entry += 1
        smp = self._sample(t)
        still = []
        for entry in self._pending:
            if t < entry.next_t_s - 1e-9:
                still.append(entry)       # waiting to be sent again
            elif not self._handle(t, entry):
                still.append(entry)
        self._pending = still
        sticks = self.joystick(t) if self.joystick is not None else None
        if self.stepper is not None and self.mode is Mode.POSITION:
            target = self.stepper.update(smp.position_m, smp.velocity_m_s)
            if target is not None and (self._stepper_target is None or
                                       not np.array_equal(target, self._stepper_target)):
                self._stepper_target = np.array(target)
                ref = self.executive.ref_or_pose()
                self.executive.goal(PositionRequest(float(target[0]), float(target[1]),
                                                    ref[2], ref[3]), t)
                self._apply_executive(t)
        # 2. the executive's tick (50 Hz, as the node); its outputs hold until the next one
        if self._ticks % self._exec_div == 0:
            self._thr = False
            self._v_ref = (math.nan, math.nan)
            yaw = 0.0
            self.executive.tick(t, sticks if sticks is not None else StickInput(), yaw,
                                state_fresh=True)
            fb = self.executive.last_fbw
            if self.mode is Mode.FLY_BY_WIRE and fb is not None:
                self._thr = bool(fb.throttle_applied)
            self._apply_executive(t)
        self._ticks += 1
        self._nav_layer(t, smp)

    def _nav_layer(self, t: float, smp: VehicleSample) -> None:
        """3. the navigation layer (100 Hz on the state, while enabled)."""
        r = self.runner
        self._nav_u = (math.nan, math.nan)
        self._nav_sat = False
        self._nav_ref = (math.nan, math.nan)
        self._traj_ref = _NO_REF
        if self._enables['navigation'] and 'navigation' not in self.dead:
            cmd = self.navigation.update(self.executive.label(), smp)
            if cmd is not None:
                r.set_attitude_ref(cmd.roll_rad, cmd.pitch_rad, cmd.yaw_rad)
                self._nav_u = cmd.u_deg
                self._nav_sat = cmd.saturated
                if cmd.reference_xy is not None:
                    self._nav_ref = cmd.reference_xy
                ref = cmd.reference
                if ref is not None:     # trajectory_ref
                    self._traj_ref = ref.position_m + ref.velocity_m_s
                    if self.mode is Mode.TRAJECTORY and self._enables['height']:
                        # the height node follows trajectory_ref's z in TRAJECTORY
                        r.set_height_ref(ref.position_m[2], ref.velocity_m_s[2])
                if self.mode is Mode.TRAJECTORY and not self._mission_started:
                    self._mission_started = True
            self._apply_navigation(t)
        if self.mode is not Mode.TRAJECTORY:
            self._mission_started = False

    def _log_row(self, t: float) -> None:
        lo = self.loop.last
        mode = self.mode
        sub = self.executive.substate() if mode is not Mode.LOOPING else \
            self.loop.automaton.state.value
        if mode is Mode.POSITION and sub == 'HOLD':
            sub = self.sequencer.substate.value
        self._rows.append((t, mode.value, sub, self.loop.automaton.state.value,
                           lo.rotation_rad if lo is not None else 0.0, self._nav_u,
                           self._nav_sat, self._nav_ref, self._v_ref, self._thr,
                           self._traj_ref))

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
            if self.loop.enabled:
                if not self.loop.armed:      # the first step after the enable: the request
                    self._loop_step(t)
                for _ in range(n_sub):
                    r.run(LOOP_DT_S)
                    if self.loop.enabled:
                        self._loop_step(r.t_s)
            else:
                r.run(NAV_DT_S)

    def run(self, duration_s: float) -> None:
        self.run_until(self.t_s + duration_s)

    def log(self) -> MissionLog:
        """Layer-4 log as numpy arrays."""
        rows = self._rows
        cols = list(zip(*rows)) if rows else [()] * 11
        arr2 = (lambda c: np.array(c, dtype=float).reshape(-1, 2))
        return MissionLog(t_s=np.array(cols[0], dtype=float), mode=np.array(cols[1], dtype=object),
                          substate=np.array(cols[2], dtype=object),
                          loop_state=np.array(cols[3], dtype=object),
                          rotation_rad=np.array(cols[4], dtype=float), u_deg=arr2(cols[5]),
                          nav_saturated=np.array(cols[6], dtype=bool),
                          reference_xy=arr2(cols[7]), v_ref_body=arr2(cols[8]),
                          throttle_applied=np.array(cols[9], dtype=bool),
                          trajectory_ref=np.array(cols[10], dtype=float).reshape(-1, 6),
                          events=list(self.events))


_NO_REF = (math.nan,) * 6

#: looping/state values in which the angle layer levels first (as the angle node)
LEVEL_FIRST_STATES = ('CONTROL_ACTIVATION', 'ABORTED')


def _planner_overrides(planner: Dict[str, Any]) -> Dict[str, Any]:
    """prepare_mission keywords of a timetable mission entry -> NavigationConfig fields."""
    names = {'v_nom': 'v_nom_m_s', 'v_max': 'v_max_m_s', 'a_max': 'a_max_m_s2',
             'refine_eps_m': 'refine_eps_m', 'line_speed_m_s': 'line_speed_m_s',
             'workspace_limit_m': 'workspace_limit_m', 'handover': 'handover', 'q': 'lqt_q',
             'r': 'lqt_r', 'p': 'lqt_p'}
    out = {}
    for k, v in planner.items():
        if k not in names:
            raise ValueError(f'mission planner option {k!r} not one of {sorted(names)}')
        if k == 'refine_eps_m':
            v = 0.0 if v is None else float(v)
        elif k in ('q', 'r', 'p'):
            v = tuple(float(x) for x in np.broadcast_to(np.asarray(v, dtype=float), (2,)))
        elif k not in ('workspace_limit_m', 'handover'):
            v = float(v)
        out[names[k]] = v
    return out
