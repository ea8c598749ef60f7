"""Layer 2: height automaton CHANGE / SETTLE / HOVER (paper section 4.2, MODEL_SPEC 6.4-6.5).

e = z_ref - z; I is the integrator, never reset, integrating only in SETTLE::

    CHANGE : u_z = u_H + I + sat_{+-sat}(K_p1 e) - K_dc zdot
    SETTLE : u_z = u_H + I + K_p2 e - K_d zdot,     dI/dt = K_i2 e
    HOVER  : u_z = u_H + I + K_p3 e - K_d3 zdot

Transitions (thresholds in :class:`HeightGains`):

- any state -> CHANGE when the reference moves by more than ``ref_change_m`` and |e| > e1;
  -> SETTLE when it moves but |e| <= e1. The first reference counts as a change.
- CHANGE -> SETTLE when |e| < e1.
- SETTLE -> HOVER when |e| < hover_enter_err_m and |zdot| < hover_enter_vel_m_s held for
  hover_dwell_s.
- HOVER -> SETTLE when |e| > hover_exit_err_m (hysteresis 0.05 / 0.15 m).

A moving reference (a planned z ramp, issue 14): :meth:`HeightAutomaton.update` takes the
reference's rate ``vz_ref_m_s``; the damping terms then act on the speed error,
``-K_d (zdot - zdot_ref)`` (the same in CHANGE, SETTLE and HOVER), and a reference move that comes
with a rate (a ramp) enters SETTLE, never CHANGE: CHANGE's saturated climb is for steps; a
planned ramp is followed by the linear law at the planned speed. ``vz_ref_m_s = 0`` (every
step reference) gives the laws above unchanged.

CHANGE law option (``change_law``): the default, :attr:`ChangeLaw.SPEED_FEEDBACK`, is the law
above (MODEL_SPEC 6.4-6.5: the -K_dc zdot term caps the climb rate, so the motors leave the
limit within a fraction of a second). :attr:`ChangeLaw.PURE_P` is the paper's high-gain
saturating P alone, ``u_H + I + sat(K_p1 e)``: the rotors stay at the limit (bang-bang) until
|e| < sat / K_p1. It exists to compare the two (paper Fig. 9); nothing selects it by default.

Output unit: the law is evaluated in volts per rotor (the unit of the ITAE design), clamped to
[0, U_max], and converted to a collective thrust in newtons through the static characteristic,
``F = 4 T(u_z)`` (optionally divided by cos(phi) cos(theta), tilt compensation), because the
``thrust_cmd`` topic carries N. The mixer inverts the same table, so u_z round-trips exactly.
"""
from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import List, Optional, Tuple

from quad_control.core.mixer import StaticCharacteristic


class ChangeLaw(str, enum.Enum):
    """The CHANGE-state law: the project's (with vertical-speed feedback) or the paper's."""

    SPEED_FEEDBACK = 'speed_feedback'   # u_H + I + sat(K_p1 e) - K_dc zdot (MODEL_SPEC 6.5)
    PURE_P = 'pure_p'                   # u_H + I + sat(K_p1 e) (paper section 4.2, Fig. 9)


class HeightState(str, enum.Enum):
    """Automaton states; ``IDLE`` only until the first reference arrives."""

    IDLE = 'IDLE'
    CHANGE = 'CHANGE'
    SETTLE = 'SETTLE'
    HOVER = 'HOVER'


HEIGHT_STATE_CODES = {HeightState.IDLE: 0, HeightState.CHANGE: 1, HeightState.SETTLE: 2,
                      HeightState.HOVER: 3}


@dataclass(frozen=True)
class HeightGains:
    """Gains [V per rotor] and thresholds of the height automaton (``design.design_height``)."""

    hover_voltage_v: float              # u_H, gravity feed-forward from the trim
    k_p1_v_per_m: float                 # CHANGE P gain
    change_sat_v: float                 # CHANGE P saturation (U_max - u_H)
    k_dc_v_per_m_s: float               # CHANGE vertical-speed feedback
    k_p2_v_per_m: float                 # SETTLE
    k_i2_v_per_m_s: float
    k_d_v_per_m_s: float
    k_p3_v_per_m: float                 # HOVER
    k_d3_v_per_m_s: float
    u_max_v: float
    change_exit_err_m: float = 0.25     # e1 [PROP]
    ref_change_m: float = 0.02          # [PROP]
    hover_enter_err_m: float = 0.05     # [PROP]
    hover_enter_vel_m_s: float = 0.1    # [PROP]
    hover_dwell_s: float = 0.5          # [PROP]
    hover_exit_err_m: float = 0.15      # [PROP]
    integrator_limit_v: float = 3.0     # safety clamp of I (never a reset) [PROP]


@dataclass(frozen=True)
class HeightOutput:
    """One height tick: collective thrust [N] (published), u_z [V] (law output), state."""

    thrust_n: float
    voltage_v: float
    state: HeightState
    error_m: float
    integrator_v: float


class HeightAutomaton:
    """Three-state height controller; call :meth:`update` at the outer rate (100 Hz).

    Args:
        gains: :class:`HeightGains`.
        characteristic: static characteristic for the V -> N conversion.
        rate_hz: call rate (integrator step dt = 1 / rate_hz).
        tilt_compensation: divide the thrust by cos(phi) cos(theta) (bounded at 0.5) [PROP].
        change_law: :class:`ChangeLaw` of the CHANGE state (default SPEED_FEEDBACK).

    Attributes:
        state: current :class:`HeightState` (``state.value`` is the topic string).
        transitions: list of (t_s, from_state, to_state, reason).
        integrator_v: I [V].
    """

    def __init__(self, gains: HeightGains, characteristic: StaticCharacteristic,
                 rate_hz: float = 100.0, tilt_compensation: bool = True,
                 change_law: ChangeLaw = ChangeLaw.SPEED_FEEDBACK) -> None:
        self.gains = gains
        self.change_law = ChangeLaw(change_law)
        self.characteristic = characteristic
        self.dt_s = 1.0 / rate_hz
        self.tilt_compensation = tilt_compensation
        self.state = HeightState.IDLE
        self.integrator_v = 0.0
        self.transitions: List[Tuple[float, str, str, str]] = []
        self._last_ref: Optional[float] = None
        self._dwell_s = 0.0

    def reset(self) -> None:
        """Forget the integrator and the last reference: the next update starts as on a first
        reference (CHANGE or SETTLE by the error), from the state it is in."""
        self.integrator_v = 0.0
        self._last_ref = None
        self._dwell_s = 0.0

    @property
    def state_name(self) -> str:
        """State as the ``height/state`` topic string."""
        return self.state.value

    def _go(self, t_s: float, new: HeightState, reason: str) -> None:
        if new != self.state:
            self.transitions.append((t_s, self.state.value, new.value, reason))
            self.state = new
        self._dwell_s = 0.0

    def update(self, t_s: float, z_ref_m: float, z_m: float, vz_m_s: float,
               roll_rad: float = 0.0, pitch_rad: float = 0.0,
               vz_ref_m_s: float = 0.0) -> HeightOutput:
        """One tick.

        Args:
            t_s: time [s] (for the transition log only).
            z_ref_m: height reference [m] (world z, up).
            z_m, vz_m_s: measured height [m] and vertical speed [m/s] (world).
            roll_rad, pitch_rad: attitude for the tilt compensation.
            vz_ref_m_s: rate of a moving reference [m/s] (a planned ramp; 0 for a step).

        Returns:
            HeightOutput.
        """
        g = self.gains
        e = z_ref_m - z_m
        ae = abs(e)
        if self._last_ref is None or abs(z_ref_m - self._last_ref) > g.ref_change_m:
            what = 'first reference' if self._last_ref is None else 'new reference'
            ramp = vz_ref_m_s != 0.0 and self._last_ref is not None
            self._last_ref = z_ref_m
            if ramp:
                if self.state is not HeightState.SETTLE:
                    self._go(t_s, HeightState.SETTLE, 'reference ramp')
            elif ae > g.change_exit_err_m:
                self._go(t_s, HeightState.CHANGE, what)
            else:
                self._go(t_s, HeightState.SETTLE, what + ', small error')
        st = self.state
        if st is HeightState.CHANGE:
            if ae < g.change_exit_err_m:
                self._go(t_s, HeightState.SETTLE, '|e| < e1')
        elif st is HeightState.SETTLE:
            if ae < g.hover_enter_err_m and abs(vz_m_s) < g.hover_enter_vel_m_s:
                self._dwell_s += self.dt_s
                if self._dwell_s >= g.hover_dwell_s - 1e-9:
                    self._go(t_s, HeightState.HOVER, 'settled')
            else:
                self._dwell_s = 0.0
        elif st is HeightState.HOVER:
            if ae > g.hover_exit_err_m:
                self._go(t_s, HeightState.SETTLE, 'disturbance')
        st = self.state
        i_v = self.integrator_v
        vz_m_s = vz_m_s - vz_ref_m_s      # the damping acts on the speed error
        if st is HeightState.CHANGE:
            p = g.k_p1_v_per_m * e
            if p > g.change_sat_v:
                p = g.change_sat_v
            elif p < -g.change_sat_v:
                p = -g.change_sat_v
            u = g.hover_voltage_v + i_v + p
            if self.change_law is ChangeLaw.SPEED_FEEDBACK:
                u -= g.k_dc_v_per_m_s * vz_m_s
        elif st is HeightState.SETTLE:
            u = g.hover_voltage_v + i_v + g.k_p2_v_per_m * e - g.k_d_v_per_m_s * vz_m_s
            i_new = i_v + g.k_i2_v_per_m_s * e * self.dt_s
            lim = g.integrator_limit_v
            self.integrator_v = lim if i_new > lim else (-lim if i_new < -lim else i_new)
        else:  # HOVER (IDLE cannot occur after the first update)
            u = g.hover_voltage_v + i_v + g.k_p3_v_per_m * e - g.k_d3_v_per_m_s * vz_m_s
        if u < 0.0:
            u = 0.0
        elif u > g.u_max_v:
            u = g.u_max_v
        thrust = 4.0 * self.characteristic.thrust(u)
        if self.tilt_compensation:
            c = math.cos(roll_rad) * math.cos(pitch_rad)
            thrust /= max(c, 0.5)
        return HeightOutput(thrust, u, st, e, i_v)
