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

    def reset(self, x_m: float, y_m: float) -> None:
        """Start the filter at the measured position (no derivative kick)."""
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
        roll_ref, pitch_ref, sat = rotate_world_command(ax, ay, yaw_rad, g.angle_limit_rad)
        return PositionOutput(roll_ref, pitch_ref, yaw_ref_rad, ax, ay, sat)
