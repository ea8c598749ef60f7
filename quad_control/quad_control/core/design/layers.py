"""The per-layer gain designs for layers 1-3 and their results (MODEL_SPEC 6.2-6.6).

Nothing is hand-typed except the design *targets* (:class:`DesignTargets`: rise time,
overshoot, ITAE frequencies, thresholds); the plants come from :mod:`.models`, the closed loops
and the step metrics from :mod:`.loops`.

- Angle (roll, pitch): plant alpha/u = K / (s (s + d) (tau s + 1)) (:class:`AxisModel`);
  cascade P-P; the two gains solve t_r(10-90 %) = 0.255 s and OS = 12 % (log grid search, then
  least squares). :func:`angle_closed_loop`.
- Yaw: the same structure plus a zero, (K_psi + b s)/(s (s + d_r)(tau s + 1)),
  K_psi = 4 dQ/du / I_zz, b = 4 J_r dOmega/du / I_zz (rotor-acceleration reaction torque;
  0.775 rad/s/V for OS4, which the spec's yaw design leaves out: its gains give t_r 0.85 s on
  the plant); t_r 0.6 s, OS 4 % (<= 5 %).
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

:func:`design_controllers` runs them all; :func:`cached_design` is the same through the design
cache.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Optional, Tuple

import numpy as np

from quad_control.core.angle import AngleGains, ANGLE_LIMIT_RAD
from quad_control.core.design.loops import (
    StepMetrics, angle_closed_loop, angle_closed_loop_tf, position_closed_loop,
    position_discrete_plant, scipy_optimize, smooth_metrics, step_info, step_response)
from quad_control.core.design.models import AxisModel, LinearModels, linear_models
from quad_control.core.height import HeightAutomaton, HeightGains, HeightState
from quad_control.core.mixer import StaticCharacteristic
from quad_control.core.position import PositionGains, PositionPDT1
from quad_plant.core.params import Effects, VehicleParams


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


def design_cascade(k_plant: float, tau_m_s: float, rise_time_s: float,
                   overshoot_pct: float, damping_per_s: float = 0.0,
                   zero_gain: float = 0.0) -> Tuple[float, float]:
    """Solve (K_omega, K_alpha) for a 10-90 % rise time and overshoot on
    (K + b s)/(s (s + d)(tau s + 1)).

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
        return smooth_metrics(t, step_response(*angle_closed_loop(k_plant, tau_m_s, kw, ka,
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
    sol = scipy_optimize().least_squares(resid, best[1], xtol=1e-12, ftol=1e-12, diff_step=1e-4)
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


def simulate_saturated_step(models: LinearModels, angle_gains: Tuple[float, float],
                            gains: PositionGains, step_m: float,
                            t_end_s: float = 30.0) -> Tuple[float, float]:
    """Position step with the +-8 deg clamp: real PositionPDT1 at 100 Hz on the linear model.

    Returns:
        (overshoot [%], peak speed [m/s]).
    """
    dt = 0.01
    ad, bd = position_discrete_plant(models, angle_gains, dt)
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
    return smooth_metrics(t, step_response(*position_closed_loop(models, angle_gains, k_p, t_d,
                                                                 t_f), t))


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
            return float(scipy_optimize().brentq(f, prev_kp, float(kp), xtol=1e-7))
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
                t_d_best = float(scipy_optimize().brentq(sat_err, td0, td1, xtol=1e-3))
            except ValueError:
                t_d_best = td0 if abs(o0 - target) < abs(o1 - target) else td1
            break
    t_f = targets.position_tf_ratio * t_d_best
    kp = _kp_for_overshoot(models, ag, t_d_best, t_f, targets.position_overshoot_pct, t)
    if kp is None:
        raise RuntimeError('design_position: the chosen T_D has no 10 % K_P')
    gains = PositionGains(kp, t_d_best, t_f)
    os_sat, v_sat = simulate_saturated_step(models, ag, gains, targets.position_sat_step_m)
    lin = step_info(position_closed_loop(models, ag, kp, t_d_best, t_f), 40.0)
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
        return step_info(angle_closed_loop_tf(m.gain_rad_s2_per_v, m.time_constant_s, kw, ka,
                                              m.damping_per_s, m.zero_gain_rad_s_per_v),
                         15.0 * tr)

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
    parameters' content, the targets and the design sources:
    :mod:`quad_control.core.design_cache`)."""
    from quad_control.core.design_cache import cached_design as _cached  # noqa: PLC0415
    return _cached(params, targets)

