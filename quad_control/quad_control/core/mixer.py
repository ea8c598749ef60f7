"""Layer 1 output stage: collective thrust + three torque commands -> four rotor voltages.

X layout of MODEL_SPEC section 6.1 (rotor 1 front-left, 2 front-right, 3 rear-right, 4 rear-left;
rotors 1 and 3 spin counter-clockwise seen from above)::

    d_1 = +u_phi - u_theta - u_psi      d_2 = -u_phi - u_theta + u_psi
    d_3 = -u_phi + u_theta - u_psi      d_4 = +u_phi + u_theta + u_psi
    u_i = u_z + d_i

Domain choice [PROP, documented in docs/control.md]: the *collective* arrives as a thrust in
newtons (the ``thrust_cmd`` topic carries N) and goes through the inverse static propulsion
characteristic, ``u_z = V(F / 4)``, so a collective request is exact over the whole 0..U_max range
(the hover-air characteristic is strongly nonlinear: 4.95 N at 12 V against 4.15 N from the hover
slope). The three attitude commands u_phi, u_theta, u_psi are *differential volts per rotor*, the
unit the angle cascade is designed in (MODEL_SPEC 6.2: alpha/u_alpha = K_A / (s^2 (tau_m s + 1))),
i.e. the spec's linearised volt domain around the operating point.

Desaturation (attitude priority, MODEL_SPEC 6.1): (1) if the roll/pitch part spans more than U_max
it is scaled down; (2) the yaw part is reduced until the differential fits; (3) the collective is
clamped to ``[-min d_i, U_max - max d_i]``. :class:`MixResult` reports how much of each was given
up.

Optional per-rotor scale factors k_i (a known thrust imbalance ``T_i = k_i T(u_i)``) are
compensated after desaturation by ``u_i <- V(T(u_i) / k_i)`` (off by default so the paper's
imbalance study sees the raw effect).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import Optional, Sequence, Tuple

import numpy as np

from quad_plant.core.params import VehicleParams
from quad_plant.core.trim import static_characteristic, voltage_for_thrust

# Mixer sign matrix, rows = rotors 1..4, columns = (u_phi, u_theta, u_psi)  [MODEL_SPEC 6.1]
MIX_SIGNS = np.array([
    [+1.0, -1.0, -1.0],
    [-1.0, -1.0, +1.0],
    [-1.0, +1.0, -1.0],
    [+1.0, +1.0, +1.0],
])
_SR = (1.0, -1.0, -1.0, 1.0)   # roll signs per rotor
_SP = (-1.0, -1.0, 1.0, 1.0)   # pitch signs per rotor
_SY = (-1.0, 1.0, -1.0, 1.0)   # yaw signs per rotor


def _thrust_table(params: VehicleParams, u: np.ndarray) -> np.ndarray:
    """Steady thrust per rotor on the voltage grid u, made strictly increasing (read-only)."""
    _, thrust = static_characteristic(params, u)
    thrust = np.maximum.accumulate(np.asarray(thrust, dtype=float))
    # strictly increasing for the inverse (T(0) = 0 plateau guard)
    thrust = thrust + np.arange(u.size) * 1e-12
    thrust.setflags(write=False)
    return thrust


class StaticCharacteristic:
    """Tabulated steady-state thrust per rotor T(u) in hover air, and its inverse V(T).

    The table is built once from ``quad_plant.core.trim.static_characteristic`` on a fine voltage
    grid (a root solve per point, 0.4-2 s) and kept in the design cache
    (``design_cache.cached``: memory and disk, keyed by the full parameters, the grid and the
    sources), and checked against ``voltage_for_thrust`` at the hover point; per-tick look-ups
    are then a scalar linear interpolation (about 1 us), so forward and inverse are exact
    inverses of each other (a thrust command round-trips to the same voltage).

    Args:
        params: vehicle parameters.
        n_points: table size over [0, U_max].
        cache: take the table from the design cache (False: always compute it).
    """

    def __init__(self, params: VehicleParams, n_points: int = 481, cache: bool = True) -> None:
        self.u_max_v = float(params.u_max_v)
        u = np.linspace(0.0, self.u_max_v, n_points)
        if cache:     # the table depends on params and n_points only: one disk cache entry
            from quad_control.core.design_cache import cached  # noqa: PLC0415
            thrust = cached('characteristic', params, ('static_characteristic', n_points),
                            lambda: _thrust_table(params, u))
        else:
            thrust = _thrust_table(params, u)
        self.u_grid_v = u
        self.thrust_grid_n = thrust
        self.thrust_max_n = float(thrust[-1])
        self._u_list = u.tolist()
        self._t_list = thrust.tolist()
        self._du = float(u[1] - u[0])
        self._params = params

    def thrust(self, u_v: float) -> float:
        """Steady thrust of one rotor [N] at voltage u_v [V] (clamped to [0, U_max])."""
        if u_v <= 0.0:
            return self._t_list[0]
        if u_v >= self.u_max_v:
            return self._t_list[-1]
        k = int(u_v / self._du)
        t0 = self._t_list[k]
        return t0 + (self._t_list[k + 1] - t0) * (u_v - self._u_list[k]) / self._du

    def voltage(self, thrust_n: float) -> float:
        """Voltage [V] giving a steady thrust thrust_n [N] on one rotor (clamped to [0, U_max])."""
        tl = self._t_list
        if thrust_n <= tl[0]:
            return 0.0
        if thrust_n >= tl[-1]:
            return self.u_max_v
        k = bisect.bisect_right(tl, thrust_n) - 1
        t0 = tl[k]
        return self._u_list[k] + self._du * (thrust_n - t0) / (tl[k + 1] - t0)

    def slope(self, u_v: float) -> float:
        """Local dT/du [N/V] of the table at u_v."""
        k = min(max(int(u_v / self._du), 0), len(self._t_list) - 2)
        return (self._t_list[k + 1] - self._t_list[k]) / self._du

    def check_against_inverse(self, thrust_n: float) -> float:
        """Difference [V] between the table inverse and ``voltage_for_thrust`` at thrust_n."""
        return self.voltage(thrust_n) - float(voltage_for_thrust(self._params, thrust_n))


@dataclass(slots=True)
class MixResult:
    """One mixer output with its saturation report.

    Attributes:
        voltages_v: (4,) rotor voltages [V], rotors 1..4, within [0, U_max].
        collective_v: applied collective u_z [V].
        collective_requested_v: u_z from the inverse static characteristic before clamping [V].
        u_roll_v, u_pitch_v, u_yaw_v: applied differential commands [V per rotor].
        roll_pitch_scale: factor applied to (u_phi, u_theta); 1 = nothing given up.
        yaw_scale: factor applied to u_psi; 1 = nothing given up.
        collective_shift_v: u_z applied minus requested [V] (negative: collective reduced).
        saturated: True if any of the three steps gave something up, the collective request lies
            outside the characteristic's [0, 4 T(U_max)] range, or the compensation clipped.
    """

    voltages_v: np.ndarray
    collective_v: float
    collective_requested_v: float
    u_roll_v: float
    u_pitch_v: float
    u_yaw_v: float
    roll_pitch_scale: float
    yaw_scale: float
    collective_shift_v: float
    saturated: bool


class Mixer:
    """X-layout mixer with attitude-priority desaturation (MODEL_SPEC 6.1).

    Args:
        params: vehicle parameters (configuration must be 'x').
        rotor_scale_compensation: optional (4,) known thrust scale factors k_i to compensate; None
            (default) = no compensation.
        characteristic: a shared :class:`StaticCharacteristic` (built from params if None).

    Raises:
        ValueError: for a '+' configuration or non-positive scale factors.
    """

    def __init__(self, params: VehicleParams,
                 rotor_scale_compensation: Optional[Sequence[float]] = None,
                 characteristic: Optional[StaticCharacteristic] = None) -> None:
        configuration = getattr(params, 'configuration', 'x')
        if configuration != 'x':
            # The plant simulates '+', but the mixer signs (MODEL_SPEC 6.1) and the angle design
            # (K_A with the D/sqrt(2) arm) are the 'x' layout's: refuse rather than fly it wrong.
            raise ValueError(
                f"vehicle.configuration: {configuration!r} is not supported by the controllers "
                "(the mixer of MODEL_SPEC 6.1 and the angle design are for the 'x' layout); "
                "use 'x'")
        self.u_max_v = float(params.u_max_v)
        self.characteristic = characteristic or StaticCharacteristic(params)
        if rotor_scale_compensation is not None:
            k = tuple(float(v) for v in rotor_scale_compensation)
            if len(k) != 4 or min(k) <= 0.0 or not all(math.isfinite(v) for v in k):
                raise ValueError('rotor_scale_compensation: need four finite values > 0')
            self.rotor_scale_compensation: Optional[Tuple[float, ...]] = k
        else:
            self.rotor_scale_compensation = None

    def collective_voltage(self, thrust_n: float) -> float:
        """Inverse static characteristic of the collective: u_z = V(F/4) [V]."""
        return self.characteristic.voltage(0.25 * thrust_n)

    def mix(self, thrust_n: float, u_roll_v: float, u_pitch_v: float,
            u_yaw_v: float) -> MixResult:
        """Mix a collective thrust [N] and three differential volts into four voltages.

        Args:
            thrust_n: total collective thrust [N] along +z_B.
            u_roll_v, u_pitch_v, u_yaw_v: differential commands [V per rotor]; positive gives
                positive body torque about x, y, z (FLU).

        Returns:
            MixResult.
        """
        u_max = self.u_max_v
        uz_req = self.collective_voltage(thrust_n)
        ur, up, uy = u_roll_v, u_pitch_v, u_yaw_v
        # (1) roll/pitch span: d_rp_i = +-ur +-up, span = 2(|ur| + |up|)
        span_rp = 2.0 * (abs(ur) + abs(up))
        rp_scale = 1.0
        if span_rp > u_max:
            rp_scale = u_max / span_rp
            ur *= rp_scale
            up *= rp_scale
        drp = [_SR[i] * ur + _SP[i] * up for i in range(4)]
        # (2) yaw: largest lam in [0, 1] with span(drp + lam * s * uy) <= U_max. Only pairs
        # (i with s_i uy > 0, j with s_j uy < 0) tighten: drp_i - drp_j + 2 lam |uy| <= U_max.
        yaw_scale = 1.0
        if uy != 0.0:
            if uy > 0.0:  # rotors 2, 4 go up, 1, 3 go down
                gap = max(drp[1], drp[3]) - min(drp[0], drp[2])
            else:
                gap = max(drp[0], drp[2]) - min(drp[1], drp[3])
            lam = (u_max - gap) / (2.0 * abs(uy))
            if lam < 1.0:
                yaw_scale = lam if lam > 0.0 else 0.0
                uy *= yaw_scale
        d = [drp[i] + _SY[i] * uy for i in range(4)]
        # (3) collective clamp
        lo = -min(d)
        hi = u_max - max(d)
        uz = uz_req
        if uz < lo:
            uz = lo
        elif uz > hi:
            uz = hi
        volts = [uz + d[i] for i in range(4)]
        clipped = False
        if self.rotor_scale_compensation is not None:
            ch = self.characteristic
            k = self.rotor_scale_compensation
            for i in range(4):
                v = ch.voltage(ch.thrust(volts[i]) / k[i])
                if v >= u_max - 1e-9 or v <= 1e-9:
                    clipped = True
                volts[i] = v
        for i in range(4):  # round-off guard
            if volts[i] < 0.0:
                volts[i] = 0.0
            elif volts[i] > u_max:
                volts[i] = u_max
        shift = uz - uz_req
        beyond = 0.25 * thrust_n > self.characteristic.thrust_max_n or thrust_n < 0.0
        saturated = (rp_scale < 1.0 or yaw_scale < 1.0 or abs(shift) > 1e-9 or clipped or beyond)
        return MixResult(np.array(volts), uz, uz_req, ur, up, uy, rp_scale, yaw_scale, shift,
                         saturated)

    def hold_voltages(self, thrust_n: float) -> np.ndarray:
        """Four equal voltages for a collective thrust [N] with no attitude command (open loop)."""
        return self.mix(thrust_n, 0.0, 0.0, 0.0).voltages_v
