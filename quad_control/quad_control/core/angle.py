"""Layer 1: angle cascade P-P for roll and pitch, and the yaw cascade (MODEL_SPEC 6.2).

Per axis alpha in (roll, pitch)::

    omega_ref = K_alpha (alpha_ref - alpha),    u_alpha = K_omega (omega_ref - omega_body)

with alpha_ref clamped to +-8 deg (paper Table 2). Yaw::

    r_ref = sat_{+-1 rad/s}( K_alpha_psi wrap(psi_ref - psi) )
    u_psi = sat_{+-2 V}( K_omega_psi (r_ref - r) )

u_alpha, u_psi are differential volts per rotor, mixed by :class:`quad_control.core.mixer.Mixer`.
The per-tick path uses ``math`` on floats only (no numpy arrays, no python-control).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np

from quad_control.core.mixer import Mixer, MixResult
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_plant.core.rotation import tilt_error_body, wrap_angle  # noqa: F401 (re-exported)

ANGLE_LIMIT_RAD = math.radians(TILT_LIMIT_DEG)  # paper Table 2


@dataclass(frozen=True)
class AngleGains:
    """Gains and limits of the angle layer (derived by ``design.design_angle``)."""

    k_rate_roll_v_per_rad_s: float
    k_angle_roll_per_s: float
    k_rate_pitch_v_per_rad_s: float
    k_angle_pitch_per_s: float
    k_rate_yaw_v_per_rad_s: float
    k_angle_yaw_per_s: float
    angle_limit_rad: float = ANGLE_LIMIT_RAD
    yaw_rate_limit_rad_s: float = 1.0   # MODEL_SPEC 6.2 [PROP]
    yaw_voltage_limit_v: float = 2.0    # MODEL_SPEC 6.2 [PROP]


def _sat(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class AngleController:
    """Roll/pitch/yaw cascade plus mixer; call :meth:`update` at the angle rate (500 Hz).

    Args:
        gains: :class:`AngleGains`.
        mixer: the :class:`Mixer` turning (thrust, u_phi, u_theta, u_psi) into voltages.
    """

    def __init__(self, gains: AngleGains, mixer: Mixer) -> None:
        self.gains = gains
        self.mixer = mixer
        self.last_refs_rad = (0.0, 0.0, 0.0)
        self.ref_clamped = False
        self.last_result: Optional[MixResult] = None

    def torque_commands(self, roll_rad: float, pitch_rad: float, yaw_rad: float,
                        omega_b_rad_s: Sequence[float], roll_ref_rad: float,
                        pitch_ref_rad: float, yaw_ref_rad: float) -> tuple:
        """Differential commands (u_phi, u_theta, u_psi) [V per rotor], before mixing.

        Args:
            roll_rad, pitch_rad, yaw_rad: measured ZYX Euler angles [rad].
            omega_b_rad_s: (3,) body rates p, q, r [rad/s] (FLU).
            roll_ref_rad, pitch_ref_rad: references, clamped to +-angle_limit_rad here.
            yaw_ref_rad: yaw reference [rad] (any value; the error is wrapped).
        """
        g = self.gains
        lim = g.angle_limit_rad
        rr = _sat(roll_ref_rad, lim)
        pr = _sat(pitch_ref_rad, lim)
        self.ref_clamped = (rr != roll_ref_rad) or (pr != pitch_ref_rad)
        self.last_refs_rad = (rr, pr, yaw_ref_rad)
        p = omega_b_rad_s[0]
        q = omega_b_rad_s[1]
        r = omega_b_rad_s[2]
        u_phi = g.k_rate_roll_v_per_rad_s * (g.k_angle_roll_per_s * (rr - roll_rad) - p)
        u_theta = g.k_rate_pitch_v_per_rad_s * (g.k_angle_pitch_per_s * (pr - pitch_rad) - q)
        r_ref = _sat(g.k_angle_yaw_per_s * wrap_angle(yaw_ref_rad - yaw_rad),
                     g.yaw_rate_limit_rad_s)
        u_psi = _sat(g.k_rate_yaw_v_per_rad_s * (r_ref - r), g.yaw_voltage_limit_v)
        return u_phi, u_theta, u_psi

    def update(self, roll_rad: float, pitch_rad: float, yaw_rad: float,
               omega_b_rad_s: Sequence[float], roll_ref_rad: float, pitch_ref_rad: float,
               yaw_ref_rad: float, thrust_n: float) -> MixResult:
        """One angle-layer tick: cascade + mixer.

        Args:
            roll_rad, pitch_rad, yaw_rad, omega_b_rad_s, *_ref_rad: see :meth:`torque_commands`.
            thrust_n: collective thrust command [N] (from the height layer).

        Returns:
            MixResult with the four rotor voltages [V].
        """
        u_phi, u_theta, u_psi = self.torque_commands(roll_rad, pitch_rad, yaw_rad, omega_b_rad_s,
                                                     roll_ref_rad, pitch_ref_rad, yaw_ref_rad)
        res = self.mixer.mix(thrust_n, u_phi, u_theta, u_psi)
        self.last_result = res
        return res

    def level_first(self, q_wxyz: Sequence[float], omega_b_rad_s: Sequence[float],
                    thrust_n: float) -> MixResult:
        """The flip's control activation (MODEL_SPEC 6.9 step 6): level first, on the
        quaternion tilt error (valid through 90 deg of pitch, unlike Euler-angle errors).

        The same P-P cascade and gains as :meth:`update`, with e = tilt_error_body(q) (the body
        rotation vector taking body z onto world z; (-phi, -theta, 0) for small angles, so it
        is the Euler law with zero references) and the yaw rate only damped::

            u_phi = K_w (K_a e_x - p),  u_theta = K_w (K_a e_y - q),  u_psi = sat(-K_wpsi r)

        Args:
            q_wxyz: (4,) attitude quaternion [w, x, y, z] body -> world.
            omega_b_rad_s: (3,) body rates p, q, r [rad/s].
            thrust_n: collective thrust command [N].
        """
        g = self.gains
        e = tilt_error_body(q_wxyz)
        u_phi = g.k_rate_roll_v_per_rad_s * (g.k_angle_roll_per_s * e[0] - omega_b_rad_s[0])
        u_theta = g.k_rate_pitch_v_per_rad_s * (g.k_angle_pitch_per_s * e[1]
                                                - omega_b_rad_s[1])
        u_psi = _sat(-g.k_rate_yaw_v_per_rad_s * omega_b_rad_s[2], g.yaw_voltage_limit_v)
        self.ref_clamped = False
        res = self.mixer.mix(thrust_n, u_phi, u_theta, u_psi)
        self.last_result = res
        return res

    def level_descent(self, roll_rad: float, pitch_rad: float, yaw_rad: float,
                      omega_b_rad_s: Sequence[float], hover_thrust_n: float,
                      thrust_fraction: float = 0.9) -> MixResult:
        """Safe mode with a (possibly old) attitude: level refs, yaw held, reduced thrust.

        Use when the outer references or odometry are stale but the attitude/rate stream is alive.
        """
        return self.update(roll_rad, pitch_rad, yaw_rad, omega_b_rad_s, 0.0, 0.0, yaw_rad,
                           thrust_fraction * hover_thrust_n)


def safe_descent_voltages(mixer: Mixer, hover_thrust_n: float,
                          thrust_fraction: float = 0.9) -> np.ndarray:
    """Open-loop safe command for a stale *attitude* state: four equal voltages, reduced thrust.

    No differential is applied (level in the absence of disturbances); the collective is
    ``thrust_fraction`` x hover thrust through the inverse static characteristic, which gives a
    slow descent (0.9 -> about -1 m/s^2 initially, limited by heave damping). [PROP]

    Args:
        mixer: the mixer (for the inverse characteristic).
        hover_thrust_n: total hover thrust [N] (m g).
        thrust_fraction: fraction of hover thrust, in (0, 1].

    Returns:
        (4,) voltages [V].
    """
    if not 0.0 < thrust_fraction <= 1.0:
        raise ValueError('thrust_fraction must be in (0, 1]')
    return mixer.hold_voltages(thrust_fraction * hover_thrust_n)
