"""Gain design for layers 1-3 from the vehicle parameters (MODEL_SPEC 6.2-6.6).

Every gain is computed from :class:`quad_plant.core.params.VehicleParams` through
``quad_plant.core.trim.propulsion_linearization`` and ``hover_trim``; nothing is hand-typed except
the design *targets* (:class:`DesignTargets`: rise time, overshoot, ITAE frequencies, thresholds).

- Angle (roll, pitch): plant alpha/u = K / (s (s + d) (tau s + 1)) (:class:`AxisModel`); cascade P-P;
  the two gains solve t_r(10-90 %) = 0.255 s and OS = 12 % (log grid search, then least squares).
  :func:`angle_closed_loop`. MODEL_SPEC 6.2 uses K = K_Trq / I, d = 0, tau = tau_m
  (``rate_model='spec'``). The blade-element plant adds a body-rate damping d (the rotor heave
  damping, (D^2/2) c_z / I_xx = 3.41 1/s for OS4) with which the spec's gains give t_r 0.40 s and
  0 % overshoot; and its carried inflow makes the rotors respond a little faster than the quasi-static
  tau_m. The default ``rate_model='identified'`` therefore fits (K, d, tau) per axis to a 0.4 s
  open-loop differential-voltage step of the nonlinear plant itself (:func:`identify_axis`);
  ``'linearized'`` takes K from ``propulsion_linearization``, d from ``Plant.derivative`` and tau_m
  [DER deviation, docs/control.md].
- Yaw: the same structure plus a zero, (K_psi + b s)/(s (s + d_r)(tau s + 1)), K_psi = 4 dQ/du / I_zz,
  b = 4 J_r dOmega/du / I_zz (rotor-acceleration reaction torque; 0.775 rad/s/V for OS4, which
  the spec's yaw design leaves out: its gains give t_r 0.85 s on the plant); t_r 0.6 s,
  OS 4 % (<= 5 %).
- Height: ITAE standard forms on z/u = K_z / (s (tau_z s + 1)), K_z = 4 dT/du / c_z, tau_z = m /
  c_z, with vertical-speed feedback (MODEL_SPEC 6.4-6.5); CHANGE gains from U_max - u_H and a
  climb-rate cap. The predicted 1 m climb is simulated with the real :class:`HeightAutomaton` on
  the linear plant with motor lag and voltage limits.
- Position: PDT1 with D on the measurement, T_F = 0.1 T_D, on x/theta_ref = g G_alpha(s) / (s (s +
  d_v)) (d_v = -d(xddot)/dxdot at hover: rotor H-force and body drag, OS4 0.15 1/s; 0 in the spec).
  For each T_D on a grid the K_P that gives 10 % linear overshoot is found (brentq); among that 10
  % family the member whose *saturated* 5 m step (+-8 deg clamp, simulated with the real
  :class:`PositionPDT1` at 100 Hz) also overshoots 10 % is chosen [PROP criterion: the same
  overshoot for small and large steps].

Step metrics used inside the solvers come from an eigen-decomposition step response with
interpolated crossings (smooth, so least squares converges); the reported metrics are
python-control ``step_info`` on a 1 ms grid. ``control`` is imported only here, never by the
per-tick classes.

Run ``python -m quad_control.core.design [--vehicle NAME|FILE]`` to print the design.
"""
from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, field
import math
import sys
from typing import Optional, Tuple

import numpy as np

from quad_control.core.angle import AngleGains, ANGLE_LIMIT_RAD
from quad_control.core.height import HeightAutomaton, HeightGains, HeightState
from quad_control.core.mixer import StaticCharacteristic
from quad_control.core.position import PositionGains, PositionPDT1
from quad_plant.core.params import Effects, VehicleParams
from quad_plant.core.trim import hover_trim, propulsion_linearization


@dataclass(frozen=True)
class DesignTargets:
    """Design specification (targets, not gains). [PROP] items per MODEL_SPEC section 12."""

    angle_rise_time_s: float = 0.255          # paper, 10-90 %
    angle_overshoot_pct: float = 12.0         # paper
    yaw_rise_time_s: float = 0.6              # [PROP]
    yaw_overshoot_pct: float = 4.0            # [PROP] (spec: <= 5 %)
    position_overshoot_pct: float = 10.0      # paper
    position_tf_ratio: float = 0.1            # T_F = 0.1 T_D [PROP]
    position_sat_step_m: float = 5.0          # saturated-step check [PROP]
    # family choice criterion [PROP]: the saturated 5 m step predicted on the linear model with
    # the 8 deg clamp overshoots ~2.5 points less than the nonlinear plant does (12.7 % measured
    # for a 10 % prediction), so 8 % predicted gives the paper's ~10 % on the plant.
    position_sat_overshoot_pct: float = 8.0
    position_td_grid_s: Tuple[float, ...] = (0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.4, 2.8)
    height_omega_settle_rad_s: float = 3.0    # ITAE 3rd order [PROP]
    height_omega_hover_rad_s: float = 2.0     # ITAE 2nd order [PROP]
    height_kp_change_v_per_m: float = 20.0    # [PROP]
    height_climb_rate_cap_m_s: float = 2.0    # CHANGE speed cap [PROP]
    height_climb_step_m: float = 1.0          # predicted climb


@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics: 10-90 % rise time [s], overshoot [%], 2 % settling time [s]."""

    rise_time_s: float
    overshoot_pct: float
    settling_time_s: float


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


@dataclass(frozen=True)
class ClimbPrediction:
    """Predicted 1 m climb on the linear vertical model with the automaton."""

    step_m: float
    time_to_settle_s: float      # first entry into HOVER
    overshoot_m: float
    state_sequence: Tuple[str, ...]
    peak_climb_rate_m_s: float


@dataclass(frozen=True)
class PositionPrediction:
    """Predicted position responses (linear, and saturated step on the linear model)."""

    linear: StepMetrics
    saturated_step_m: float
    saturated_overshoot_pct: float
    saturated_peak_speed_m_s: float
    family: Tuple[Tuple[float, float, float], ...]  # (T_D, K_P, saturated OS %) of the 10 % family


@dataclass(frozen=True)
class ControllerDesign:
    """All gains and the predicted metrics."""

    models: LinearModels
    angle: AngleGains
    height: HeightGains
    position: PositionGains
    roll_metrics: StepMetrics
    pitch_metrics: StepMetrics
    yaw_metrics: StepMetrics
    position_prediction: PositionPrediction
    climb_prediction: ClimbPrediction
    targets: DesignTargets = field(default_factory=DesignTargets)



def _optimize():
    """scipy.optimize, imported when a design is derived (0.5-1.2 s; a cached design never
    needs it)."""
    from scipy import optimize  # noqa: PLC0415
    return optimize


def _linalg():
    """scipy.linalg, imported when a design is derived."""
    from scipy import linalg  # noqa: PLC0415
    return linalg

# ---------------------------------------------------------------------------------------------
# linear closed loops (state space) and step metrics

def angle_closed_loop(k_plant: float, tau_m_s: float, k_rate: float,
                      k_angle: float, damping_per_s: float = 0.0, zero_gain: float = 0.0
                      ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of the P-P cascade on (K + b s)/(s (s + d) (tau s + 1)).

    States (alpha, omega, u_motor). With d = b = 0 the transfer function is
    K_a K_w K / (tau s^3 + s^2 + K_w K s + K_a K_w K) (MODEL_SPEC 6.2).
    """
    bt = zero_gain / tau_m_s
    u_row = np.array([-k_rate * k_angle, -k_rate, 0.0])  # u = u_row x + k_rate k_angle r
    a = np.array([[0.0, 1.0, 0.0],
                  [0.0, -damping_per_s, k_plant - bt],
                  [0.0, 0.0, -1.0 / tau_m_s]])
    a[1] += bt * u_row
    a[2] += u_row / tau_m_s
    kr = k_rate * k_angle
    b = np.array([0.0, bt * kr, kr / tau_m_s])
    c = np.array([1.0, 0.0, 0.0])
    return a, b, c


def angle_closed_loop_tf(k_plant: float, tau_m_s: float, k_rate: float, k_angle: float,
                         damping_per_s: float = 0.0, zero_gain: float = 0.0
                         ) -> Tuple[list, list]:
    """(num, den) of the angle closed loop on (K + b s)/(s (s + d)(tau s + 1))::

        K_a K_w (b s + K) / (tau s^3 + (1 + tau d + K_w b) s^2 + (d + K_w K + K_a K_w b) s
                             + K_a K_w K)
    """
    kk = k_angle * k_rate * k_plant
    d, b = damping_per_s, zero_gain
    num = [k_angle * k_rate * b, kk] if b != 0.0 else [kk]
    return num, [tau_m_s, 1.0 + tau_m_s * d + k_rate * b,
                 d + k_rate * k_plant + k_angle * k_rate * b, kk]


def position_closed_loop(models: LinearModels, angle_gains: Tuple[float, float],
                         k_p: float, t_d: float, t_f: float
                         ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of x/x_ref with the PDT1 (D on x) around g G_alpha(s)/s^2 (pitch axis).

    States (theta, q, u_motor, x, v, x_f).
    """
    kw, ka = angle_gains
    pm = models.pitch
    aa, ba, _ = angle_closed_loop(pm.gain_rad_s2_per_v, pm.time_constant_s, kw, ka,
                                  pm.damping_per_s)
    rho = t_d / t_f
    a = np.zeros((6, 6))
    a[:3, :3] = aa
    # theta_ref = k_p (r - rho x - (1 - rho) x_f)
    a[:3, 3] += -ba * k_p * rho
    a[:3, 5] += -ba * k_p * (1.0 - rho)
    a[3, 4] = 1.0
    a[4, 0] = models.gravity_m_s2
    a[4, 4] = -models.horizontal_drag_per_s
    a[5, 3] = 1.0 / t_f
    a[5, 5] = -1.0 / t_f
    b = np.zeros(6)
    b[:3] = ba * k_p
    c = np.zeros(6)
    c[3] = 1.0
    return a, b, c


def _step_ss(a: np.ndarray, b: np.ndarray, c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Step response of a stable diagonalisable (A, B, C) on times t (eigen-decomposition)."""
    lam, v = np.linalg.eig(a)
    if np.max(lam.real) >= 0.0:
        return np.full_like(t, np.nan)
    w = np.linalg.solve(v, b.astype(complex))
    cv = c @ v
    coef = cv * w / lam
    y = (np.exp(np.outer(t, lam)) - 1.0) @ coef
    return y.real


def smooth_metrics(t: np.ndarray, y: np.ndarray, final: float = 1.0) -> StepMetrics:
    """Rise time (interpolated 10/90 % crossings), overshoot (%), 2 % settling time."""
    if not np.all(np.isfinite(y)):
        return StepMetrics(math.inf, math.inf, math.inf)
    yn = y / final

    def cross(level: float) -> float:
        idx = np.nonzero(yn >= level)[0]
        if idx.size == 0:
            return math.inf
        k = int(idx[0])
        if k == 0:
            return float(t[0])
        return float(t[k - 1] + (level - yn[k - 1]) * (t[k] - t[k - 1]) / (yn[k] - yn[k - 1]))

    k = int(np.argmax(yn))
    peak = yn[k]
    if 0 < k < len(yn) - 1:  # parabolic refinement of the peak
        y0, y1, y2 = yn[k - 1], yn[k], yn[k + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            peak = y1 - 0.125 * (y2 - y0) ** 2 / den
    os_pct = max(0.0, (peak - 1.0) * 100.0)
    outside = np.nonzero(np.abs(yn - 1.0) > 0.02)[0]
    ts = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < len(t) else (
        math.inf if outside.size else 0.0)
    return StepMetrics(cross(0.9) - cross(0.1), float(os_pct), ts)


def step_info_metrics(num: list, den: list, t_end_s: float, dt_s: float = 1e-3) -> StepMetrics:
    """python-control ``step_info`` on a fixed grid (the reported metrics)."""
    import control  # noqa: PLC0415  (1.5 s import: design-time only)
    sys_ = control.tf(num, den)
    t = np.arange(0.0, t_end_s + dt_s / 2, dt_s)
    info = control.step_info(sys_, T=t, SettlingTimeThreshold=0.02)
    return StepMetrics(float(info['RiseTime']), float(info['Overshoot']),
                       float(info['SettlingTime']))


def step_info_ss(a: np.ndarray, b: np.ndarray, c: np.ndarray, t_end_s: float,
                 dt_s: float = 1e-3) -> StepMetrics:
    """python-control ``step_info`` of a state-space SISO system on a fixed grid."""
    import control  # noqa: PLC0415
    sys_ = control.ss(a, b.reshape(-1, 1), c.reshape(1, -1), 0.0)
    t = np.arange(0.0, t_end_s + dt_s / 2, dt_s)
    info = control.step_info(sys_, T=t, SettlingTimeThreshold=0.02)
    return StepMetrics(float(info['RiseTime']), float(info['Overshoot']),
                       float(info['SettlingTime']))


# ---------------------------------------------------------------------------------------------
# designs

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
        return _step_ss(a, np.array([b_ / tau_ * du_v, du_v / tau_]), np.array([1.0, 0.0]), t)

    z0 = [guess.gain_rad_s2_per_v, max(guess.damping_per_s, 1e-3), guess.time_constant_s]
    lo, hi = [1e-6, 0.0, 1e-4], [np.inf, 100.0, 1.0]
    if fit_zero:
        z0.append(guess.zero_gain_rad_s_per_v)
        lo.append(-100.0)
        hi.append(100.0)
    sol = _optimize().least_squares(lambda z: (model(z) - w) / scale, np.array(z0), bounds=(lo, hi))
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


def design_cascade(k_plant: float, tau_m_s: float, rise_time_s: float,
                   overshoot_pct: float, damping_per_s: float = 0.0,
                   zero_gain: float = 0.0) -> Tuple[float, float]:
    """Solve (K_omega, K_alpha) for a 10-90 % rise time and overshoot on (K + b s)/(s (s + d)(tau s+1)).

    Log-spaced grid search for a start, then ``scipy.optimize.least_squares`` on the two relative
    errors in log-gain space.

    Returns:
        (k_rate [V/(rad/s)], k_angle [1/s]).

    Raises:
        RuntimeError: if the targets cannot be met to 0.5 %.
    """
    t_end = 12.0 * rise_time_s
    t = np.linspace(0.0, t_end, 3001)

    def metrics(kw: float, ka: float) -> StepMetrics:
        return smooth_metrics(t, _step_ss(*angle_closed_loop(k_plant, tau_m_s, kw, ka,
                                                             damping_per_s, zero_gain), t))

    def resid(z: np.ndarray) -> np.ndarray:
        m = metrics(math.exp(z[0]), math.exp(z[1]))
        if not math.isfinite(m.rise_time_s):
            return np.array([10.0, 10.0])
        return np.array([m.rise_time_s / rise_time_s - 1.0,
                         (m.overshoot_pct - overshoot_pct) / max(overshoot_pct, 1.0)])

    # grid: K_omega K = rate-loop bandwidth [1/s], K_alpha ~ angle bandwidth [1/s]
    wn = 2.0 / rise_time_s
    best: Tuple[float, np.ndarray] = (math.inf, np.zeros(2))
    for bw in np.geomspace(0.5 * wn, 20.0 * wn, 24):
        kw = bw / k_plant
        for ka in np.geomspace(0.1 * wn, 3.0 * wn, 24):
            z = np.array([math.log(kw), math.log(ka)])
            r = resid(z)
            cost = float(r @ r)
            if cost < best[0]:
                best = (cost, z)
    sol = _optimize().least_squares(resid, best[1], xtol=1e-12, ftol=1e-12, diff_step=1e-4)
    r = resid(sol.x)
    if np.max(np.abs(r)) > 5e-3:
        raise RuntimeError(f'design_cascade: targets not met (residuals {r})')
    return math.exp(sol.x[0]), math.exp(sol.x[1])


def design_angle(models: LinearModels, targets: DesignTargets) -> AngleGains:
    """Roll, pitch and yaw cascades (MODEL_SPEC 6.2)."""
    def solve(m: AxisModel, t_r: float, os_pct: float) -> Tuple[float, float]:
        return design_cascade(m.gain_rad_s2_per_v, m.time_constant_s, t_r, os_pct,
                              m.damping_per_s, m.zero_gain_rad_s_per_v)
    kw_r, ka_r = solve(models.roll, targets.angle_rise_time_s, targets.angle_overshoot_pct)
    if models.pitch == models.roll:
        kw_p, ka_p = kw_r, ka_r
    else:
        kw_p, ka_p = solve(models.pitch, targets.angle_rise_time_s, targets.angle_overshoot_pct)
    kw_y, ka_y = solve(models.yaw, targets.yaw_rise_time_s, targets.yaw_overshoot_pct)
    return AngleGains(kw_r, ka_r, kw_p, ka_p, kw_y, ka_y, angle_limit_rad=ANGLE_LIMIT_RAD)


def design_height(models: LinearModels, targets: DesignTargets) -> HeightGains:
    """ITAE gains of SETTLE and HOVER, CHANGE gains (MODEL_SPEC 6.5).

    SETTLE matches s^3 + 1.75 w s^2 + 2.15 w^2 s + w^3, HOVER s^2 + 1.4 w s + w^2, on
    z/u = K_z / (s (tau_z s + 1)) with u = K_p e - K_d zdot (+ I); CHANGE: sat = U_max - u_H (the P
    term alone drives the motors to the limit), K_dc = sat / v_cap - 1/K_z (climb-rate cap).
    """
    kz, tz = models.k_z_m_per_v_s, models.tau_z_s
    ws, wh = targets.height_omega_settle_rad_s, targets.height_omega_hover_rad_s
    k_d = (1.75 * ws * tz - 1.0) / kz
    k_p2 = 2.15 * ws ** 2 * tz / kz
    k_i2 = ws ** 3 * tz / kz
    k_p3 = wh ** 2 * tz / kz
    k_d3 = (1.4 * wh * tz - 1.0) / kz
    if k_d <= 0.0 or k_d3 <= 0.0:
        raise RuntimeError('design_height: ITAE needs more damping than the heave damping gives; '
                           'raise omega_s / omega_h')
    sat = models.u_max_v - models.hover_voltage_v
    k_dc = sat / targets.height_climb_rate_cap_m_s - 1.0 / kz
    return HeightGains(hover_voltage_v=models.hover_voltage_v,
                       k_p1_v_per_m=targets.height_kp_change_v_per_m, change_sat_v=sat,
                       k_dc_v_per_m_s=max(k_dc, 0.0), k_p2_v_per_m=k_p2, k_i2_v_per_m_s=k_i2,
                       k_d_v_per_m_s=k_d, k_p3_v_per_m=k_p3, k_d3_v_per_m_s=k_d3,
                       u_max_v=models.u_max_v)


def predict_climb(models: LinearModels, gains: HeightGains, characteristic: StaticCharacteristic,
                  step_m: float = 1.0, t_end_s: float = 15.0) -> ClimbPrediction:
    """Simulate a climb on the linear vertical model with motor lag and voltage limits.

    Plant: tau_m du_f/dt = u - u_f, m zddot = 4 dT/du (u_f - u_H) - c_z zdot; automaton at 100 Hz,
    plant at 1 kHz (explicit Euler on this stiff-free 3-state model).
    """
    auto = HeightAutomaton(gains, characteristic, rate_hz=100.0, tilt_compensation=False)
    z, vz, uf = 0.0, 0.0, gains.hover_voltage_v
    dt = 1e-3
    u = uf
    z_max, v_max = 0.0, 0.0
    t_hover = math.inf
    n = int(round(t_end_s / dt))
    for k in range(n):
        t = k * dt
        if k % 10 == 0:
            out = auto.update(t, step_m, z, vz)
            u = out.voltage_v
            if out.state is HeightState.HOVER and not math.isfinite(t_hover):
                t_hover = t
        acc = (4.0 * models.thrust_gain_n_per_v * (uf - gains.hover_voltage_v)
               - models.heave_damping_n_per_m_s * vz) / models.mass_kg
        uf += dt * (u - uf) / models.motor_time_constant_s
        z += dt * vz
        vz += dt * acc
        z_max = max(z_max, z)
        v_max = max(v_max, vz)
    seq = tuple(['IDLE'] + [tr[2] for tr in auto.transitions])
    return ClimbPrediction(step_m, t_hover, max(0.0, z_max - step_m), seq, v_max)


def _position_discrete_plant(models: LinearModels, angle_gains: Tuple[float, float],
                             dt_s: float) -> Tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of theta_ref -> (theta, q, u_f, x, v)."""
    kw, ka = angle_gains
    pm = models.pitch
    aa, ba, _ = angle_closed_loop(pm.gain_rad_s2_per_v, pm.time_constant_s, kw, ka,
                                  pm.damping_per_s)
    a = np.zeros((5, 5))
    a[:3, :3] = aa
    a[3, 4] = 1.0
    a[4, 0] = models.gravity_m_s2
    a[4, 4] = -models.horizontal_drag_per_s
    b = np.zeros(5)
    b[:3] = ba
    m = np.zeros((6, 6))
    m[:5, :5] = a * dt_s
    m[:5, 5] = b * dt_s
    e = _linalg().expm(m)
    return e[:5, :5], e[:5, 5]


def simulate_saturated_step(models: LinearModels, angle_gains: Tuple[float, float],
                            gains: PositionGains, step_m: float,
                            t_end_s: float = 30.0) -> Tuple[float, float]:
    """Position step with the +-8 deg clamp: real PositionPDT1 at 100 Hz on the linear model.

    Returns:
        (overshoot [%], peak speed [m/s]).
    """
    dt = 0.01
    ad, bd = _position_discrete_plant(models, angle_gains, dt)
    ctrl = PositionPDT1(gains, rate_hz=100.0)
    xs = np.zeros(5)
    x_max, v_max = 0.0, 0.0
    for _ in range(int(round(t_end_s / dt))):
        out = ctrl.update(float(xs[3]), 0.0, 0.0, step_m, 0.0, 0.0)
        xs = ad @ xs + bd * out.pitch_ref_rad
        x_max = max(x_max, float(xs[3]))
        v_max = max(v_max, abs(float(xs[4])))
    return max(0.0, (x_max - step_m) / step_m * 100.0), v_max


def _position_linear_metrics(models: LinearModels, angle_gains: Tuple[float, float], k_p: float,
                             t_d: float, t_f: float, t: np.ndarray) -> StepMetrics:
    return smooth_metrics(t, _step_ss(*position_closed_loop(models, angle_gains, k_p, t_d, t_f),
                                      t))


def _kp_for_overshoot(models: LinearModels, angle_gains: Tuple[float, float], t_d: float,
                      t_f: float, os_pct: float, t: np.ndarray) -> Optional[float]:
    """K_P on the low-gain branch whose linear overshoot equals os_pct (brentq refined).

    OS(K_P) is U-shaped: small K_P gives a lightly damped PD double integrator, large K_P excites
    the angle-loop poles and leaves a slow tail. The design takes the first *downward* crossing of
    the target on a log scan (the well-damped, fast-settling branch; MODEL_SPEC's K_P = 0.0916 at
    T_D = 1.4 s is on it).
    """
    def f(kp: float) -> float:
        m = _position_linear_metrics(models, angle_gains, kp, t_d, t_f, t)
        return (m.overshoot_pct if math.isfinite(m.overshoot_pct) else 1e3) - os_pct
    kps = np.geomspace(0.005, 2.0, 60)
    prev_kp, prev_f = None, None
    for kp in kps:
        fk = f(float(kp))
        if prev_f is not None and prev_f > 0.0 >= fk:
            return float(_optimize().brentq(f, prev_kp, float(kp), xtol=1e-7))
        prev_kp, prev_f = float(kp), fk
    return None


def design_position(models: LinearModels, angle: AngleGains, targets: DesignTargets
                    ) -> Tuple[PositionGains, PositionPrediction]:
    """PDT1 on x/theta_ref = g G_alpha / s^2 with D on the measurement (MODEL_SPEC 6.6)."""
    ag = (angle.k_rate_pitch_v_per_rad_s, angle.k_angle_pitch_per_s)
    t = np.linspace(0.0, 40.0, 8001)
    fam = []
    for t_d in targets.position_td_grid_s:
        t_f = targets.position_tf_ratio * t_d
        kp = _kp_for_overshoot(models, ag, t_d, t_f, targets.position_overshoot_pct, t)
        if kp is None:
            continue
        os_sat, _ = simulate_saturated_step(models, ag, PositionGains(kp, t_d, t_f),
                                            targets.position_sat_step_m)
        fam.append((t_d, kp, os_sat))
    if not fam:
        raise RuntimeError('design_position: no PDT1 gains reach the overshoot target')
    target = targets.position_sat_overshoot_pct

    def sat_err(t_d: float) -> float:
        t_f = targets.position_tf_ratio * t_d
        kp = _kp_for_overshoot(models, ag, t_d, t_f, targets.position_overshoot_pct, t)
        if kp is None:
            return math.nan
        return simulate_saturated_step(models, ag, PositionGains(kp, t_d, t_f),
                                       targets.position_sat_step_m)[0] - target

    t_d_best = min(fam, key=lambda r: abs(r[2] - target))[0]
    for (td0, _, o0), (td1, _, o1) in zip(fam[:-1], fam[1:]):
        if (o0 - target) * (o1 - target) < 0.0:  # first bracket: fastest member meeting it
            try:
                t_d_best = float(_optimize().brentq(sat_err, td0, td1, xtol=1e-3))
            except ValueError:
                t_d_best = td0 if abs(o0 - target) < abs(o1 - target) else td1
            break
    t_f = targets.position_tf_ratio * t_d_best
    kp = _kp_for_overshoot(models, ag, t_d_best, t_f, targets.position_overshoot_pct, t)
    if kp is None:
        raise RuntimeError('design_position: the chosen T_D has no 10 % K_P')
    gains = PositionGains(kp, t_d_best, t_f)
    os_sat, v_sat = simulate_saturated_step(models, ag, gains, targets.position_sat_step_m)
    lin = step_info_ss(*position_closed_loop(models, ag, kp, t_d_best, t_f), 40.0)
    return gains, PositionPrediction(lin, targets.position_sat_step_m, os_sat, v_sat, tuple(fam))


def design_controllers(params: VehicleParams, targets: Optional[DesignTargets] = None,
                       effects: Optional[Effects] = None,
                       rate_model: str = 'identified') -> ControllerDesign:
    """Derive every layer-1..3 gain from the vehicle parameters.

    Args:
        params: vehicle parameters (e.g. ``os4_params()``, ``hummingbird_params()``).
        targets: design targets (defaults: :class:`DesignTargets`).
        effects: plant effects the damping derivatives are taken with (default all on).
        rate_model: 'identified' (default), 'linearized' or 'spec' (see :func:`linear_models`).

    Returns:
        ControllerDesign with gains and predicted metrics.
    """
    tg = targets or DesignTargets()
    models = linear_models(params, effects, rate_model)
    angle = design_angle(models, tg)
    height = design_height(models, tg)
    position, pos_pred = design_position(models, angle, tg)
    def info(m: AxisModel, kw: float, ka: float, tr: float) -> StepMetrics:
        num, den = angle_closed_loop_tf(m.gain_rad_s2_per_v, m.time_constant_s, kw, ka,
                                        m.damping_per_s, m.zero_gain_rad_s_per_v)
        return step_info_metrics(num, den, 15.0 * tr)

    roll_m = info(models.roll, angle.k_rate_roll_v_per_rad_s, angle.k_angle_roll_per_s,
                  tg.angle_rise_time_s)
    pitch_m = info(models.pitch, angle.k_rate_pitch_v_per_rad_s, angle.k_angle_pitch_per_s,
                   tg.angle_rise_time_s)
    yaw_m = info(models.yaw, angle.k_rate_yaw_v_per_rad_s, angle.k_angle_yaw_per_s,
                 tg.yaw_rise_time_s)
    climb = predict_climb(models, height, StaticCharacteristic(params), tg.height_climb_step_m)
    return ControllerDesign(models, angle, height, position, roll_m, pitch_m, yaw_m, pos_pred,
                            climb, tg)


def cached_design(params: VehicleParams,
                  targets: Optional[DesignTargets] = None) -> ControllerDesign:
    """:func:`design_controllers`, through the one design cache (memory + disk, keyed by the
    parameters' content, the targets and the design sources: :mod:`.design_cache`)."""
    from quad_control.core.design_cache import cached_design as _cached  # noqa: PLC0415
    return _cached(params, targets)


def format_design(d: ControllerDesign) -> str:
    """Human-readable report of a design."""
    lines = []
    m = d.models
    lines.append('linear models (from VehicleParams):')
    for k, v in asdict(m).items():
        if isinstance(v, dict):
            lines.append(f'  {k:28s} K {v["gain_rad_s2_per_v"]:.4g} rad/s^2/V, '
                         f'd {v["damping_per_s"]:.4g} 1/s, tau {v["time_constant_s"]:.4g} s, '
                         f'b {v["zero_gain_rad_s_per_v"]:.4g} rad/s/V ({v["source"]})')
        else:
            lines.append(f'  {k:28s} {v:.6g}')
    a = d.angle
    lines.append('angle layer (cascade P-P):')
    for name, kw, ka, met in (
            ('roll ', a.k_rate_roll_v_per_rad_s, a.k_angle_roll_per_s, d.roll_metrics),
            ('pitch', a.k_rate_pitch_v_per_rad_s, a.k_angle_pitch_per_s, d.pitch_metrics),
            ('yaw  ', a.k_rate_yaw_v_per_rad_s, a.k_angle_yaw_per_s, d.yaw_metrics)):
        lines.append(f'  {name}: K_w {kw:.4f} V/(rad/s)  K_a {ka:.4f} 1/s  -> '
                     f't_r {met.rise_time_s:.3f} s, OS {met.overshoot_pct:.2f} %, '
                     f't_s(2%) {met.settling_time_s:.3f} s')
    h = d.height
    lines.append('height automaton [V per rotor]:')
    lines.append(f'  u_H {h.hover_voltage_v:.4f} V; CHANGE K_p1 {h.k_p1_v_per_m:.2f}, '
                 f'sat {h.change_sat_v:.3f} V, K_dc {h.k_dc_v_per_m_s:.3f}')
    lines.append(f'  SETTLE K_p2 {h.k_p2_v_per_m:.3f}, K_i2 {h.k_i2_v_per_m_s:.3f}, '
                 f'K_d {h.k_d_v_per_m_s:.3f};  HOVER K_p3 {h.k_p3_v_per_m:.3f}, '
                 f'K_d3 {h.k_d3_v_per_m_s:.3f}')
    c = d.climb_prediction
    lines.append(f'  predicted {c.step_m:g} m climb: {" -> ".join(c.state_sequence)}, HOVER at '
                 f'{c.time_to_settle_s:.2f} s, overshoot {c.overshoot_m * 100:.1f} cm, '
                 f'peak climb rate {c.peak_climb_rate_m_s:.2f} m/s')
    p = d.position
    pp = d.position_prediction
    lines.append('position PDT1 (D on measurement):')
    lines.append(f'  K_P {p.k_p_rad_per_m:.4f} rad/m, T_D {p.t_d_s:.3f} s, T_F {p.t_f_s:.4f} s')
    lines.append(f'  linear: t_r {pp.linear.rise_time_s:.3f} s, '
                 f'OS {pp.linear.overshoot_pct:.2f} %, t_s(2%) {pp.linear.settling_time_s:.2f} s')
    lines.append(f'  saturated {pp.saturated_step_m:g} m step: '
                 f'OS {pp.saturated_overshoot_pct:.2f} %, '
                 f'v_max {pp.saturated_peak_speed_m_s:.2f} m/s')
    lines.append('  10 % family (T_D, K_P, saturated OS %): ' + ', '.join(
        f'({a_:.2f}, {b_:.4f}, {c_:.1f})' for a_, b_, c_ in pp.family))
    return '\n'.join(lines)


def main(argv: Optional[list] = None) -> int:
    """CLI: print the design derived from a vehicle file."""
    from quad_plant.core.vehicle_file import load_vehicle, VehicleFileError  # noqa: PLC0415
    ap = argparse.ArgumentParser(description='Design layers 1-3 from the vehicle parameters.')
    ap.add_argument('--vehicle', default='os4',
                    help='a vehicle file: a name on the vehicle search path (os4, hummingbird, '
                         'os4_thesis, ...) or a path (default os4)')
    args = ap.parse_args(argv)
    try:
        vf = load_vehicle(args.vehicle)
    except VehicleFileError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    print(f'vehicle {vf.name} ({vf.path}, hash {vf.hash})')
    print(format_design(design_controllers(vf.params)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
