"""Layer 3: position PDT1 (paper section 4.3, MODEL_SPEC 6.6).

Per world axis, derivative on the measurement only::

    a_x = K_P [ x_ref - ((1 + T_D s) / (1 + T_F s)) x ]
    ((1 + T_D s)/(1 + T_F s)) x = (T_D/T_F) x + (1 - T_D/T_F) x_f,   dx_f/dt = (x - x_f) / T_F

x_f is discretised ramp-invariantly (exact for x varying linearly between samples), using the
current sample: with h = dt/T_F, E = exp(-h)::

    x_f[k] = x[k] - E (x[k-1] - x_f[k-1]) - (x[k] - x[k-1]) (1 - E) / h

A zero-order-hold discretisation that uses only past samples lags x_f by about dt/2, which the
T_D/T_F = 10 weighting turns into extra damping (7.8 % instead of 10 % overshoot at 100 Hz). The
world outputs are rotated by the current yaw::

    theta_ref = sat_8deg( c_psi a_x + s_psi a_y ),   phi_ref = -sat_8deg( -s_psi a_x + c_psi a_y )

and the yaw reference is passed through.

Optional outer integral [PROP, off by default: ``k_i_rad_per_m_s = 0`` leaves the paper's PDT1
exactly as it was]. The PDT1 has no integral action (MODEL_SPEC 6.6), so a steady force (a side
wind, an accelerometer-bias tilt of the estimate) leaves a steady position offset, about
a_wind / (K_P g). With K_I > 0 the law becomes ``a_x = K_P [...] + I_x``,
``I_x += K_I (x_ref - x) dt``, with anti-windup: the integral only runs while the output is not
clamped, the horizontal error is below ``integral_zone_m``, the horizontal speed (the PDT1's
own filtered derivative, ``(x - x_f) / T_F``) is below ``integral_speed_m_s`` and the reference
has not moved (by more than 2 cm) for ``integral_hold_s`` -- so, like the height automaton's
integrator (frozen in CHANGE), it acts on a steady offset and not during a manoeuvre -- and it
is bounded by ``integral_limit_rad``. :meth:`PositionPDT1.reset` clears it.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from quad_control.core.angle import ANGLE_LIMIT_RAD


def rotate_world_command(a_x_rad: float, a_y_rad: float, yaw_rad: float,
                         limit_rad: float = ANGLE_LIMIT_RAD) -> Tuple[float, float, bool]:
    """World-frame tilt commands -> clamped (roll_ref, pitch_ref) [rad] (MODEL_SPEC 6.6, 6.10).

    ``theta_ref = sat(c a_x + s a_y)``, ``phi_ref = -sat(-s a_x + c a_y)``; also used by layer 4
    (LQT, whose u_x, u_y must first be converted from degrees).

    Returns:
        (roll_ref_rad, pitch_ref_rad, saturated).
    """
    c = math.cos(yaw_rad)
    s = math.sin(yaw_rad)
    pb = c * a_x_rad + s * a_y_rad
    rb = -s * a_x_rad + c * a_y_rad
    sat = abs(pb) > limit_rad or abs(rb) > limit_rad
    pb = limit_rad if pb > limit_rad else (-limit_rad if pb < -limit_rad else pb)
    rb = limit_rad if rb > limit_rad else (-limit_rad if rb < -limit_rad else rb)
    return -rb, pb, sat


@dataclass(frozen=True)
class PositionGains:
    """PDT1 gains (``design.design_position``)."""

    k_p_rad_per_m: float
    t_d_s: float
    t_f_s: float
    angle_limit_rad: float = ANGLE_LIMIT_RAD
    k_i_rad_per_m_s: float = 0.0                    # [PROP] outer integral, 0 = paper's PDT1
    integral_limit_rad: float = ANGLE_LIMIT_RAD / 2.0  # [PROP] bound of each integral
    integral_zone_m: float = 1.0                    # [PROP] integrate only within this error
    integral_speed_m_s: float = 0.2                 # [PROP] ... and below this speed
    integral_hold_s: float = 2.0                    # [PROP] frozen this long after a new ref


@dataclass(frozen=True)
class PositionOutput:
    """Attitude reference [rad] plus the world-frame law outputs a_x, a_y [rad]."""

    roll_ref_rad: float
    pitch_ref_rad: float
    yaw_ref_rad: float
    a_x_rad: float
    a_y_rad: float
    saturated: bool


class PositionPDT1:
    """World-frame PDT1 with yaw-rotated, clamped outputs; call :meth:`update` at 100 Hz.

    Args:
        gains: :class:`PositionGains`.
        rate_hz: call rate.
    """

    def __init__(self, gains: PositionGains, rate_hz: float = 100.0) -> None:
        if gains.t_f_s <= 0.0 or gains.t_d_s < 0.0:
            raise ValueError('PositionGains: need t_f_s > 0 and t_d_s >= 0')
        if not (gains.k_i_rad_per_m_s >= 0.0 and gains.integral_limit_rad >= 0.0
                and gains.integral_zone_m > 0.0 and gains.integral_speed_m_s > 0.0
                and gains.integral_hold_s >= 0.0):
            raise ValueError('PositionGains: need k_i >= 0, integral_limit >= 0, zone > 0, '
                             'speed > 0, hold >= 0')
        self.gains = gains
        self.dt_s = 1.0 / rate_hz
        h = self.dt_s / gains.t_f_s
        self._e = math.exp(-h)
        self._ramp = (1.0 - self._e) / h
        self._ratio = gains.t_d_s / gains.t_f_s
        self._xf: Optional[float] = None
        self._yf = 0.0
        self._xp = 0.0
        self._yp = 0.0
        self.integral_rad = [0.0, 0.0]      # world-frame integrals I_x, I_y (K_I > 0 only)
        self._ref = (math.nan, math.nan)
        self._ref_age_s = 0.0

    def reset(self, x_m: float, y_m: float) -> None:
        """Start the filter at the measured position (no derivative kick); clear the integral."""
        self.integral_rad = [0.0, 0.0]
        self._ref = (math.nan, math.nan)
        self._ref_age_s = 0.0
        self._xf = x_m
        self._yf = y_m
        self._xp = x_m
        self._yp = y_m

    def update(self, x_m: float, y_m: float, yaw_rad: float, x_ref_m: float, y_ref_m: float,
               yaw_ref_rad: float) -> PositionOutput:
        """One tick.

        Args:
            x_m, y_m: measured world position [m] (ENU).
            yaw_rad: measured yaw [rad], used to rotate the outputs.
            x_ref_m, y_ref_m: world reference [m].
            yaw_ref_rad: yaw reference, passed through.

        Returns:
            PositionOutput.
        """
        if self._xf is None:
            self.reset(x_m, y_m)
        g = self.gains
        e, ramp = self._e, self._ramp
        xf = x_m - e * (self._xp - float(self._xf)) - (x_m - self._xp) * ramp
        yf = y_m - e * (self._yp - self._yf) - (y_m - self._yp) * ramp
        self._xf, self._yf, self._xp, self._yp = xf, yf, x_m, y_m
        ratio = self._ratio
        ax = g.k_p_rad_per_m * (x_ref_m - (ratio * x_m + (1.0 - ratio) * xf))
        ay = g.k_p_rad_per_m * (y_ref_m - (ratio * y_m + (1.0 - ratio) * yf))
        if g.k_i_rad_per_m_s > 0.0:
            rx, ry = self._ref
            if not (abs(x_ref_m - rx) <= 0.02 and abs(y_ref_m - ry) <= 0.02):
                self._ref = (x_ref_m, y_ref_m)
                self._ref_age_s = 0.0
            else:
                self._ref_age_s += self.dt_s
            ax, ay = self._integrate(ax, ay, x_ref_m - x_m, y_ref_m - y_m, yaw_rad,
                                     (x_m - xf) / g.t_f_s, (y_m - yf) / g.t_f_s)
        roll_ref, pitch_ref, sat = rotate_world_command(ax, ay, yaw_rad, g.angle_limit_rad)
        return PositionOutput(roll_ref, pitch_ref, yaw_ref_rad, ax, ay, sat)

    def _integrate(self, ax: float, ay: float, ex: float, ey: float, yaw_rad: float,
                   vx: float, vy: float) -> Tuple[float, float]:
        g = self.gains
        i = self.integral_rad
        _, _, sat = rotate_world_command(ax + i[0], ay + i[1], yaw_rad, g.angle_limit_rad)
        if not sat and self._ref_age_s >= g.integral_hold_s - 1e-9 and \
                ex * ex + ey * ey < g.integral_zone_m * g.integral_zone_m and \
                vx * vx + vy * vy < g.integral_speed_m_s * g.integral_speed_m_s:
            lim = g.integral_limit_rad
            for j, e in ((0, ex), (1, ey)):
                v = i[j] + g.k_i_rad_per_m_s * e * self.dt_s
                i[j] = lim if v > lim else (-lim if v < -lim else v)
        return ax + i[0], ay + i[1]
