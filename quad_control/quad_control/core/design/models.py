"""The plant models the design works on, derived from the vehicle parameters (MODEL_SPEC 4.2,
6.2, 6.3).

Every constant is computed from :class:`quad_plant.core.params.VehicleParams` through
``quad_plant.core.trim.propulsion_linearization`` and ``hover_trim`` (:func:`linear_models`).

- Rate dynamics of each axis, omega/u = (K + b s)/((s + d)(tau s + 1)) (:class:`AxisModel`).
  MODEL_SPEC 6.2 uses K = K_Trq / I, d = 0, tau = tau_m (``rate_model='spec'``). The
  blade-element plant adds a body-rate damping d (the rotor heave damping, (D^2/2) c_z / I_xx =
  3.41 1/s for OS4) with which the spec's gains give t_r 0.40 s and 0 % overshoot; and its
  carried inflow makes the rotors respond a little faster than the quasi-static tau_m. The
  default ``rate_model='identified'`` therefore fits (K, d, tau) per axis to a 0.4 s open-loop
  differential-voltage step of the nonlinear plant itself (:func:`identify_axis`);
  ``'linearized'`` takes K from ``propulsion_linearization``, d from ``Plant.derivative``
  (:func:`plant_damping`) and tau_m [DER deviation, docs/control.md].
- Yaw: K_psi = 4 dQ/du / I_zz and the zero b = 4 J_r dOmega/du / I_zz (rotor-acceleration
  reaction torque; 0.775 rad/s/V for OS4).
- Vertical: K_z = 4 dT/du / c_z, tau_z = m / c_z; horizontal: d_v = -d(xddot)/dxdot at hover
  (rotor H-force and body drag, OS4 0.15 1/s; 0 in the spec).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from quad_control.core.design.loops import scipy_optimize, step_response
from quad_plant.core.params import Effects, VehicleParams
from quad_plant.core.trim import hover_trim, propulsion_linearization


@dataclass(frozen=True)
class AxisModel:
    """Rate dynamics of one axis: omega/u = (gain + zero_gain s) / ((s + damping)(tau s + 1)).

    zero_gain is the direct rate kick of the rotor-acceleration reaction torque on yaw,
    4 J_r dOmega/du / I_zz (0.775 rad/s per V for OS4); 0 for roll and pitch.
    """

    gain_rad_s2_per_v: float
    damping_per_s: float
    time_constant_s: float
    zero_gain_rad_s_per_v: float = 0.0
    source: str = 'spec'  # 'identified', 'linearized' or 'spec'


@dataclass(frozen=True)
class LinearModels:
    """Linear plant constants the designs use (all derived from VehicleParams).

    The scalar fields are the quasi-static linearisation (propulsion_linearization and
    Plant.derivative); ``roll``, ``pitch``, ``yaw`` are the axis models the angle design uses.
    """

    hover_voltage_v: float
    thrust_gain_n_per_v: float
    drag_torque_gain_nm_per_v: float
    motor_time_constant_s: float
    k_trq_nm_per_v: float
    k_roll_rad_s2_per_v: float     # K_A roll
    k_pitch_rad_s2_per_v: float    # K_A pitch
    k_yaw_rad_s2_per_v: float      # 4 dQ/du / I_zz
    roll_damping_per_s: float      # d_w = -d(pdot)/dp at hover (0 in MODEL_SPEC 6.2)
    pitch_damping_per_s: float
    yaw_damping_per_s: float
    horizontal_drag_per_s: float   # d_v = -d(xddot)/dxdot at hover (0 in MODEL_SPEC 6.3)
    heave_damping_n_per_m_s: float
    k_z_m_per_v_s: float
    tau_z_s: float
    gravity_m_s2: float
    mass_kg: float
    u_max_v: float
    roll: AxisModel
    pitch: AxisModel
    yaw: AxisModel



def plant_damping(params: VehicleParams, effects: Optional[Effects] = None,
                  altitude_m: float = 5.0) -> Tuple[float, float, float, float, float]:
    """Hover damping derivatives of the nonlinear plant by central differences.

    Evaluated with ``Plant.derivative`` (numpy backend, converged inflow) at hover, out of ground
    effect, with the hover voltage on all rotors.

    Returns:
        (d_p, d_q, d_r, d_vx, d_vz) [1/s]: -d(pdot)/dp, -d(qdot)/dq, -d(rdot)/dr, -d(xddot)/dxdot,
        -d(zddot)/dzdot.
    """
    from quad_plant.core.plant import Plant  # noqa: PLC0415
    plant = Plant(params, effects=effects or Effects(), backend='numpy')
    x0 = plant.initial_state(position_m=(0.0, 0.0, altitude_m), rotors_at_hover=True)
    u = np.full(4, float(hover_trim(params).voltage_v))
    out = []
    for idx, h in ((10, 1e-4), (11, 1e-4), (12, 1e-4), (3, 1e-4), (5, 1e-4)):
        xp, xm = x0.copy(), x0.copy()
        xp[idx] += h
        xm[idx] -= h
        dp = plant.derivative(xp, u)
        dm = plant.derivative(xm, u)
        out.append(-float(dp[idx] - dm[idx]) / (2.0 * h))
    return out[0], out[1], out[2], out[3], out[4]


_AXIS_SIGNS = {0: (1.0, -1.0, -1.0, 1.0), 1: (-1.0, -1.0, 1.0, 1.0), 2: (-1.0, 1.0, -1.0, 1.0)}


def identify_axis(params: VehicleParams, axis: int, guess: AxisModel,
                  effects: Optional[Effects] = None, du_v: float = 0.01,
                  duration_s: float = 0.4, backend: str = 'numba',
                  fit_zero: bool = False) -> AxisModel:
    """Fit omega/u = (K + b s) / ((s + d)(tau s + 1)) to the nonlinear plant's open-loop step.

    From hover at 5 m (out of ground effect), a differential voltage du_v with the mixer signs of
    MODEL_SPEC 6.1 is applied on the given axis (0 roll, 1 pitch, 2 yaw) and the body rate is
    recorded at 1 kHz for duration_s; (K, d, tau) and, with fit_zero (yaw), b are fitted by least
    squares from the linearised guess.

    Returns:
        AxisModel with source 'identified'.

    Raises:
        RuntimeError: if the fit residual exceeds 1 % of the response.
    """
    from quad_plant.core.plant import Plant  # noqa: PLC0415
    plant = Plant(params, effects=effects or Effects(), backend=backend)
    x = plant.initial_state(position_m=(0.0, 0.0, 5.0), rotors_at_hover=True)
    u = float(hover_trim(params).voltage_v) + du_v * np.array(_AXIS_SIGNS[axis])
    n = int(round(duration_s / 1e-3))
    w = np.empty(n)
    for k in range(n):
        x = plant.step(x, u, 1e-3)
        w[k] = x[10 + axis]
    t = np.arange(1, n + 1) * 1e-3
    scale = float(np.max(np.abs(w)))

    def model(z: np.ndarray) -> np.ndarray:
        k_, d_, tau_ = z[0], z[1], z[2]
        b_ = z[3] if fit_zero else 0.0
        a = np.array([[-d_, k_ - b_ / tau_], [0.0, -1.0 / tau_]])
        return step_response(a, np.array([b_ / tau_ * du_v, du_v / tau_]),
                             np.array([1.0, 0.0]), t)

    z0 = [guess.gain_rad_s2_per_v, max(guess.damping_per_s, 1e-3), guess.time_constant_s]
    lo, hi = [1e-6, 0.0, 1e-4], [np.inf, 100.0, 1.0]
    if fit_zero:
        z0.append(guess.zero_gain_rad_s_per_v)
        lo.append(-100.0)
        hi.append(100.0)
    sol = scipy_optimize().least_squares(lambda z: (model(z) - w) / scale, np.array(z0),
                                         bounds=(lo, hi))
    rms = float(np.sqrt(np.mean(sol.fun ** 2)))
    if not sol.success or rms > 0.01:
        raise RuntimeError(f'identify_axis({axis}): poor fit (rms {rms:.3g})')
    return AxisModel(float(sol.x[0]), float(sol.x[1]), float(sol.x[2]),
                     float(sol.x[3]) if fit_zero else 0.0, 'identified')


def linear_models(params: VehicleParams, effects: Optional[Effects] = None,
                  rate_model: str = 'identified') -> LinearModels:
    """Derive the linear design plants (MODEL_SPEC 4.2, 6.2, 6.3) from the parameters.

    Args:
        params: vehicle parameters.
        effects: plant effects for the damping derivatives and the identification (default all).
        rate_model: 'identified' (default: fitted to the nonlinear plant, :func:`identify_axis`),
            'linearized' (propulsion_linearization + Plant.derivative damping) or 'spec'
            (MODEL_SPEC 6.2: no damping, tau_m). Also selects the horizontal drag (0 for 'spec').
    """
    if rate_model not in ('identified', 'linearized', 'spec'):
        raise ValueError(f'rate_model: unknown {rate_model!r}')
    lin = propulsion_linearization(params)
    trim = hover_trim(params)
    k_trq = float(lin.k_trq_nm_per_v)
    c_z = float(lin.heave_damping_n_per_m_s)
    dtdu = float(lin.thrust_gain_n_per_v)
    tau = float(lin.motor_time_constant_s)
    d_p, d_q, d_r, d_vx, _ = plant_damping(params, effects)
    k_roll = k_trq / params.inertia_xx_kg_m2
    k_pitch = k_trq / params.inertia_yy_kg_m2
    k_yaw = 4.0 * float(lin.drag_torque_gain_nm_per_v) / params.inertia_zz_kg_m2
    if rate_model == 'spec':
        axes = [AxisModel(k, 0.0, tau, 0.0, 'spec') for k in (k_roll, k_pitch, k_yaw)]
    else:
        # yaw zero: the rotor-acceleration reaction -J_r sum s_i dOmega_i/dt (MODEL_SPEC 3.2)
        eff = effects or Effects()
        b_yaw = (4.0 * params.rotor_inertia_kg_m2 * float(lin.speed_gain_rad_s_per_v)
                 / params.inertia_zz_kg_m2) if eff.gyroscopic else 0.0
        axes = [AxisModel(k_roll, d_p, tau, 0.0, 'linearized'),
                AxisModel(k_pitch, d_q, tau, 0.0, 'linearized'),
                AxisModel(k_yaw, d_r, tau, b_yaw, 'linearized')]
        if rate_model == 'identified':
            axes[0] = identify_axis(params, 0, axes[0], effects)
            if params.inertia_yy_kg_m2 == params.inertia_xx_kg_m2:
                axes[1] = axes[0]
            else:
                axes[1] = identify_axis(params, 1, axes[1], effects)
            axes[2] = identify_axis(params, 2, axes[2], effects, duration_s=0.8, fit_zero=True)
    return LinearModels(
        hover_voltage_v=float(trim.voltage_v),
        thrust_gain_n_per_v=dtdu,
        drag_torque_gain_nm_per_v=float(lin.drag_torque_gain_nm_per_v),
        motor_time_constant_s=tau,
        k_trq_nm_per_v=k_trq,
        k_roll_rad_s2_per_v=k_roll,
        k_pitch_rad_s2_per_v=k_pitch,
        k_yaw_rad_s2_per_v=k_yaw,
        roll_damping_per_s=d_p,
        pitch_damping_per_s=d_q,
        yaw_damping_per_s=d_r,
        horizontal_drag_per_s=0.0 if rate_model == 'spec' else d_vx,
        heave_damping_n_per_m_s=c_z,
        k_z_m_per_v_s=4.0 * dtdu / c_z,
        tau_z_s=params.mass_kg / c_z,
        gravity_m_s2=params.gravity_m_s2,
        mass_kg=params.mass_kg,
        u_max_v=params.u_max_v,
        roll=axes[0],
        pitch=axes[1],
        yaw=axes[2],
    )
