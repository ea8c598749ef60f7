"""Looping (flip) automaton (MODEL_SPEC section 6.9, paper section 4.5).

Six states: DORMANT -> LIFT_OFF (all rotors U_max, height layer off, until z_dot >= 2.6 m/s)
-> SPIN (rotors 1, 2 at 0 V, rotors 3, 4 at U_max for tau_1) -> SPINNING (all motors 0 V until
the pitch rotation integral of omega_y since the start of SPIN reaches 2 pi) -> COUNTER_SPIN
(rotors 1, 2 at U_max, 3, 4 at 0 V for tau_1, [PROP] ended early when omega_y <= 0)
-> CONTROL_ACTIVATION ([PROP] level first: angle + height layers on, position off, until the
quaternion tilt < 5 deg and |omega_y| < 0.5 rad/s) -> DORMANT, handing control back to the
executive at the pre-flip position.

Rotors are numbered 1..4 as MODEL_SPEC section 1 ('x' layout): 1 front-left, 2 front-right,
3 rear-right, 4 rear-left; the voltage arrays are ordered [u_1, u_2, u_3, u_4] [V]. Switching
the front pair off pitches the nose down, i.e. positive omega_y (FLU body y, left).

[PROP] safety items: the flip is refused below a safe altitude and when the height automaton
is not in HOVER; if lift-off does not reach the trigger speed, the rotation stalls in SPINNING
(omega_y below stall_rate_rad_s), or the rotation is not complete within a timeout, the
automaton aborts to CONTROL_ACTIVATION and reports ABORTED.

Pure numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Optional, Sequence, Tuple

import numpy as np

from quad_plant.core.rotation import tilt_angle, tilt_error_body  # noqa: F401 (re-exported)

__all__ = [
    'LoopState',
    'LoopEvent',
    'LoopingConfig',
    'LoopingOutput',
    'FlipRequestResult',
    'LoopingAutomaton',
    'tau1_analytic',
    'tau1_with_lag',
    'tilt_angle_rad',
    'tilt_error_body',
    'LoopingController',
]


class LoopState(enum.Enum):
    """The six states of section 6.9."""

    DORMANT = 'DORMANT'
    LIFT_OFF = 'LIFT_OFF'
    SPIN = 'SPIN'
    SPINNING = 'SPINNING'
    COUNTER_SPIN = 'COUNTER_SPIN'
    CONTROL_ACTIVATION = 'CONTROL_ACTIVATION'


class LoopEvent(enum.Enum):
    """Events reported by update()."""

    SPIN_STARTED = 'SPIN_STARTED'
    STATE_CHANGED = 'STATE_CHANGED'
    ROTATION_COMPLETE = 'ROTATION_COMPLETE'
    COUNTER_SPIN_EARLY_END = 'COUNTER_SPIN_EARLY_END'
    LEVELED = 'LEVELED'
    LOOP_DONE = 'LOOP_DONE'
    ABORTED = 'ABORTED'            # raised once, when the abort path is taken
    STALLED = 'STALLED'            # SPINNING: omega_y fell below the stall rate (then ABORTED)
    RECOVERED = 'RECOVERED'        # an aborted flip has levelled (instead of LOOP_DONE)


def tau1_analytic(omega_flip_rad_s: float, inertia_yy_kg_m2: float, arm_length_m: float,
                  thrust_max_n: float) -> float:
    """tau_1 = Omega_flip I_yy / (sqrt(2) D T_max) [s], air resistance neglected.

    Two rotors at T_max on a lever D/sqrt(2) give the pitch acceleration
    alpha = sqrt(2) D T_max / I_yy (208 rad/s^2 for OS4 at 12 V climbing: T_max 3.95 N).
    """
    if min(omega_flip_rad_s, inertia_yy_kg_m2, arm_length_m, thrust_max_n) <= 0.0:
        raise ValueError('tau1_analytic needs positive arguments')
    return omega_flip_rad_s * inertia_yy_kg_m2 / (math.sqrt(2.0) * arm_length_m * thrust_max_n)


def tau1_with_lag(omega_flip_rad_s: float, inertia_yy_kg_m2: float, arm_length_m: float,
                  thrust_max_n: float, motor_time_constant_s: float,
                  lag_factor: float = 0.5) -> float:
    """[PROP] motor-lag corrected tau_1 = Omega_flip / alpha + lag_factor tau_m [s]."""
    return (tau1_analytic(omega_flip_rad_s, inertia_yy_kg_m2, arm_length_m, thrust_max_n)
            + lag_factor * motor_time_constant_s)


def tilt_angle_rad(q_wxyz: Sequence[float]) -> float:
    """Angle between body z and world z [rad] (quad_plant.core.rotation.tilt_angle)."""
    return tilt_angle(q_wxyz)


@dataclass(frozen=True)
class LoopingConfig:
    """Flip parameters.

    Attributes:
        u_max_v: motor voltage at full power [V] ([PROP] 12 V).
        trigger_climb_rate_m_s: z_dot that ends LIFT_OFF [m/s] (paper: 2.6).
        tau1_s: spin / counter-spin duration [s].
        rotation_target_rad: pitch rotation that ends SPINNING [rad] (2 pi).
        safe_altitude_m: flips are refused below this height [m] ([PROP] 3.0).
        level_tilt_rad: CONTROL_ACTIVATION ends below this tilt [rad] (5 deg).
        level_rate_rad_s: ... and below this |omega_y| [rad/s] (0.5).
        lift_off_timeout_s: abort if the trigger speed is not reached in time [s] ([PROP] 2).
        rotation_timeout_s: abort if 2 pi is not reached this long after SPIN starts [s]
            ([PROP] 1.5; the nominal loop takes about 0.6 s).
        counter_spin_early_end: end COUNTER_SPIN when omega_y <= 0 ([PROP] True).
        stall_rate_rad_s: abort SPINNING when omega_y falls below this rate before 2 pi
            ([PROP] 0.5 rad/s). In SPINNING the motors are off, so omega_y can only decay; a
            stalled rotation would otherwise keep the motors off (free fall) until
            rotation_timeout_s. 0 disables the rule.
    """

    u_max_v: float = 12.0
    trigger_climb_rate_m_s: float = 2.6
    tau1_s: float = 0.060
    rotation_target_rad: float = 2.0 * math.pi
    safe_altitude_m: float = 3.0
    level_tilt_rad: float = math.radians(5.0)
    level_rate_rad_s: float = 0.5
    lift_off_timeout_s: float = 2.0
    rotation_timeout_s: float = 1.5
    counter_spin_early_end: bool = True
    stall_rate_rad_s: float = 0.5

    def __post_init__(self) -> None:
        for name in ('u_max_v', 'trigger_climb_rate_m_s', 'tau1_s', 'rotation_target_rad',
                     'level_tilt_rad', 'level_rate_rad_s', 'lift_off_timeout_s',
                     'rotation_timeout_s'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')
        if not self.stall_rate_rad_s >= 0.0:
            raise ValueError(f'stall_rate_rad_s must be >= 0, got {self.stall_rate_rad_s}')


@dataclass(frozen=True)
class FlipRequestResult:
    """Answer to a flip request: accepted, and the reason if refused."""

    accepted: bool
    reason: str


@dataclass(frozen=True, eq=False)
class LoopingOutput:
    """One update of the automaton.

    Attributes:
        state: LoopState after the update.
        motor_voltages_v: (4,) [u_1..u_4] open-loop command [V], or None when the closed loop
            (angle + height layers) is in charge (DORMANT, CONTROL_ACTIVATION).
        events: events raised in this update.
        rotation_rad: integral of omega_y since SPIN started [rad].
        tilt_rad: current quaternion tilt [rad].
        aborted: the current / last flip was aborted.
        return_position_m: (x, y, z) pre-flip position, set while a flip is in progress.
        return_yaw_rad: pre-flip yaw.
        layers: requested layer enables in this state (angle, height, position).
    """

    state: LoopState
    motor_voltages_v: Optional[np.ndarray]
    events: Tuple[LoopEvent, ...]
    rotation_rad: float
    tilt_rad: float
    aborted: bool
    return_position_m: Optional[Tuple[float, float, float]]
    return_yaw_rad: Optional[float]
    layers: Tuple[Tuple[str, bool], ...]


_LAYERS = {
    LoopState.DORMANT: (('angle', True), ('height', True), ('position', True)),
    LoopState.LIFT_OFF: (('angle', False), ('height', False), ('position', False)),
    LoopState.SPIN: (('angle', False), ('height', False), ('position', False)),
    LoopState.SPINNING: (('angle', False), ('height', False), ('position', False)),
    LoopState.COUNTER_SPIN: (('angle', False), ('height', False), ('position', False)),
    LoopState.CONTROL_ACTIVATION: (('angle', True), ('height', True), ('position', False)),
}


class LoopingAutomaton:
    """Pure six-state flip automaton. request() arms it, update() steps it."""

    def __init__(self, config: Optional[LoopingConfig] = None) -> None:
        self.config = config if config is not None else LoopingConfig()
        self._state = LoopState.DORMANT
        self._t_entry = 0.0
        self._t_spin_start = 0.0
        self._t_request = 0.0
        self._t_last: Optional[float] = None
        self._omega_last = 0.0
        self._rotation = 0.0
        self._aborted = False
        self._return_pos: Optional[Tuple[float, float, float]] = None
        self._return_yaw: Optional[float] = None

    @property
    def state(self) -> LoopState:
        """Current state."""
        return self._state

    @property
    def active(self) -> bool:
        """A flip (or its recovery) is in progress."""
        return self._state is not LoopState.DORMANT

    def request(self, t_s: float, position_m: Sequence[float], yaw_rad: float,
                hovering: bool) -> FlipRequestResult:
        """Arm a flip.

        Args:
            t_s: time [s].
            position_m: (3,) current world position [m] (also the return position).
            yaw_rad: current yaw [rad].
            hovering: the height automaton reports HOVER.

        Returns:
            FlipRequestResult; refused when busy, below the safe altitude or not hovering.
        """
        cfg = self.config
        if self._state is not LoopState.DORMANT:
            return FlipRequestResult(False, f'flip already in progress ({self._state.value})')
        z = float(position_m[2])
        if z < cfg.safe_altitude_m:
            return FlipRequestResult(
                False, f'altitude {z:.2f} m below the safe altitude {cfg.safe_altitude_m:.2f} m')
        if not hovering:
            return FlipRequestResult(False, 'not hovering (height automaton not in HOVER)')
        self._return_pos = (float(position_m[0]), float(position_m[1]), z)
        self._return_yaw = float(yaw_rad)
        self._rotation = 0.0
        self._aborted = False
        self._t_request = float(t_s)
        self._enter(LoopState.LIFT_OFF, t_s)
        self._t_last = None
        return FlipRequestResult(True, 'flip started')

    def _enter(self, state: LoopState, t_s: float) -> None:
        self._state = state
        self._t_entry = float(t_s)

    def _voltages(self) -> Optional[np.ndarray]:
        u = self.config.u_max_v
        s = self._state
        if s is LoopState.LIFT_OFF:
            return np.full(4, u)
        if s is LoopState.SPIN:
            return np.array([0.0, 0.0, u, u])
        if s is LoopState.SPINNING:
            return np.zeros(4)
        if s is LoopState.COUNTER_SPIN:
            return np.array([u, u, 0.0, 0.0])
        return None

    def update(self, t_s: float, z_m: float, vz_m_s: float, omega_y_rad_s: float,
               q_wxyz: Sequence[float]) -> LoopingOutput:
        """Step the automaton.

        Args:
            t_s: time [s] (monotonic; the omega_y integral uses the trapezoid rule).
            z_m: height [m] (reported only; kept for logging and guards).
            vz_m_s: world vertical speed [m/s].
            omega_y_rad_s: body pitch rate [rad/s].
            q_wxyz: attitude quaternion [w, x, y, z], body -> world.

        Returns:
            LoopingOutput.
        """
        cfg = self.config
        t = float(t_s)
        events = []
        if self._t_last is not None and self._state in (
                LoopState.SPIN, LoopState.SPINNING, LoopState.COUNTER_SPIN):
            self._rotation += 0.5 * (omega_y_rad_s + self._omega_last) * (t - self._t_last)
        self._t_last = t
        self._omega_last = float(omega_y_rad_s)
        tilt = tilt_angle_rad(q_wxyz)
        start_state = self._state
        # at most one transition chain per update, evaluated in order
        s = self._state
        if s is LoopState.LIFT_OFF:
            if vz_m_s >= cfg.trigger_climb_rate_m_s:
                self._enter(LoopState.SPIN, t)
                self._t_spin_start = t
                self._rotation = 0.0
            elif t - self._t_entry > cfg.lift_off_timeout_s:
                self._abort(t, events)
        elif s is LoopState.SPIN:
            if self._rotation >= cfg.rotation_target_rad:
                events.append(LoopEvent.ROTATION_COMPLETE)
                self._enter(LoopState.COUNTER_SPIN, t)
            elif t - self._t_entry >= cfg.tau1_s:
                self._enter(LoopState.SPINNING, t)
        elif s is LoopState.SPINNING:
            if self._rotation >= cfg.rotation_target_rad:
                events.append(LoopEvent.ROTATION_COMPLETE)
                self._enter(LoopState.COUNTER_SPIN, t)
            elif t - self._t_spin_start > cfg.rotation_timeout_s:
                self._abort(t, events)
            elif omega_y_rad_s < cfg.stall_rate_rad_s:
                events.append(LoopEvent.STALLED)
                self._abort(t, events)
        elif s is LoopState.COUNTER_SPIN:
            if t - self._t_entry >= cfg.tau1_s:
                self._enter(LoopState.CONTROL_ACTIVATION, t)
            elif cfg.counter_spin_early_end and omega_y_rad_s <= 0.0:
                events.append(LoopEvent.COUNTER_SPIN_EARLY_END)
                self._enter(LoopState.CONTROL_ACTIVATION, t)
        elif s is LoopState.CONTROL_ACTIVATION:
            if tilt < cfg.level_tilt_rad and abs(omega_y_rad_s) < cfg.level_rate_rad_s:
                events.append(LoopEvent.LEVELED)
                events.append(LoopEvent.RECOVERED if self._aborted else LoopEvent.LOOP_DONE)
                self._enter(LoopState.DORMANT, t)
        if self._state is not start_state:
            events.insert(0, LoopEvent.STATE_CHANGED)
            if start_state is LoopState.LIFT_OFF and self._state is LoopState.SPIN:
                events.append(LoopEvent.SPIN_STARTED)
        in_flip = self._state is not LoopState.DORMANT or bool(
            {LoopEvent.LOOP_DONE, LoopEvent.RECOVERED} & set(events))
        return LoopingOutput(
            state=self._state, motor_voltages_v=self._voltages(), events=tuple(events),
            rotation_rad=self._rotation, tilt_rad=tilt, aborted=self._aborted,
            return_position_m=self._return_pos if in_flip else None,
            return_yaw_rad=self._return_yaw if in_flip else None,
            layers=_LAYERS[self._state])

    def _abort(self, t_s: float, events: list) -> None:
        self._aborted = True
        events.append(LoopEvent.ABORTED)
        self._enter(LoopState.CONTROL_ACTIVATION, t_s)


class LoopingController:
    """The looping node's behaviour around the automaton, ROS-free (the node and the batch
    twin both drive it).

    - ``set_enabled(on, t_s)``: the executive's ``looping/enable``. Disabling abandons a flip in
      progress (reported) and resets the automaton (state DORMANT).
    - ``step(t_s, position_m, yaw_rad, hovering, vz_m_s, omega_y_rad_s, q_wxyz)``: at the angle
      rate (500 Hz) while enabled. The first step after an enable makes the flip request (the
      guards: altitude, hovering); then the automaton runs. Returns the open-loop rotor voltages
      (4,) [V] or None when the closed loop is in charge; on entering CONTROL_ACTIVATION it
      returns once the torque-free hover voltage (the handover: the motors hold the last command
      until the angle layer answers).

    Effects (``drain()``): 'loop_state' (the string published on ``looping/state``: DORMANT,
    LIFT_OFF, SPIN, SPINNING, COUNTER_SPIN, CONTROL_ACTIVATION, ABORTED (control activation after
    an abort), DONE, RECOVERED, 'REFUSED: <reason>'), 'loop_event' ((LoopEvent, rotation_rad)),
    'diag' and 'log' (as the executive controller's).
    """

    def __init__(self, config: LoopingConfig, hover_voltage_v: float) -> None:
        self.config = config
        self.hover_voltage_v = float(hover_voltage_v)
        self.automaton = LoopingAutomaton(config)
        self.enabled = False
        self.armed = False
        self.state = ''
        self.peak_rate = 0.0
        self.last: Optional[LoopingOutput] = None
        self._effects: list = []
        self._set_state('DORMANT')

    def drain(self) -> list:
        out, self._effects = self._effects, []
        return out

    def _emit(self, kind: str, value) -> None:
        from .executive_controller import Effect  # noqa: PLC0415
        self._effects.append(Effect(kind, value))

    def _set_state(self, state: str) -> None:
        if state != self.state:
            self.state = state
            self._emit('loop_state', state)

    def set_enabled(self, on: bool, t_s: float) -> None:
        on = bool(on)
        if on == self.enabled:
            return
        self.enabled = on
        if on:
            self.armed = False
            return
        if self.automaton.active:
            self._emit('diag', ('WARN', 'flip', f'disabled during '
                                f'{self.automaton.state.value}: flip abandoned', {}))
        self.automaton = LoopingAutomaton(self.config)
        self._set_state('DORMANT')

    def step(self, t_s: float, position_m, yaw_rad: float, hovering: bool, vz_m_s: float,
             omega_y_rad_s: float, q_wxyz) -> Optional[np.ndarray]:
        if not self.enabled:
            return None
        if not self.armed:
            self.armed = True
            res = self.automaton.request(t_s, position_m, yaw_rad, hovering)
            if not res.accepted:
                self._emit('diag', ('WARN', 'flip', f'flip refused: {res.reason}', {}))
                self._emit('log', ('warning', f'flip refused: {res.reason}'))
                self._set_state(f'REFUSED: {res.reason}')
                return None
            self.peak_rate = 0.0
            self._emit('loop_event', ('REQUEST', 0.0))
            self._emit('diag', ('OK', 'flip', 'flip started',
                                {'t_s': t_s, 'tau1_s': self.config.tau1_s}))
        if not self.automaton.active:
            return None
        self.peak_rate = max(self.peak_rate, abs(float(omega_y_rad_s)))
        before = self.automaton.state
        out = self.automaton.update(t_s, float(position_m[2]), float(vz_m_s),
                                    float(omega_y_rad_s), q_wxyz)
        self.last = out
        for ev in out.events:
            self._emit('loop_event', (ev.value, out.rotation_rad))
        ev = set(out.events)
        if LoopEvent.ABORTED in ev:
            self._emit('diag', ('ERROR', 'flip', f'flip aborted in {before.value} '
                                f'(rotation {math.degrees(out.rotation_rad):.0f} deg)', {}))
        if LoopEvent.LOOP_DONE in ev or LoopEvent.RECOVERED in ev:
            done = 'DONE' if LoopEvent.LOOP_DONE in ev else 'RECOVERED'
            self._emit('diag', ('OK', 'flip', f'flip {done.lower()}: rotation '
                                f'{math.degrees(out.rotation_rad):.0f} deg, peak omega_y '
                                f'{self.peak_rate:.1f} rad/s', {'t_s': t_s}))
            self._set_state(done)
        elif out.state is LoopState.CONTROL_ACTIVATION and out.aborted:
            self._set_state('ABORTED')
        elif out.state is not before or self.state != out.state.value:
            self._set_state(out.state.value)
        if out.motor_voltages_v is not None:
            return out.motor_voltages_v
        if before is not LoopState.CONTROL_ACTIVATION and \
                out.state is LoopState.CONTROL_ACTIVATION:
            return np.full(4, self.hover_voltage_v)
        return None
