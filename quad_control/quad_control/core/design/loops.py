"""Closed loops of the design and their step metrics (MODEL_SPEC 6.2, 6.6).

- :func:`angle_closed_loop` / :func:`angle_closed_loop_tf`: the P-P angle cascade on
  (K + b s)/(s (s + d)(tau s + 1)) (MODEL_SPEC 6.2), as (A, B, C) and as (num, den).
- :func:`position_plant` / :func:`position_closed_loop`: theta_ref -> x through the closed pitch
  loop, and the PDT1 with D on the measurement around it (MODEL_SPEC 6.6);
  :func:`position_discrete_plant` is its ZOH discretisation at the controller's rate
  (``scipy.signal.cont2discrete``, method 'zoh').

Step metrics used inside the solvers come from an eigen-decomposition step response with
interpolated crossings (smooth, so least squares converges; :func:`smooth_metrics`); the reported
metrics are python-control ``step_info`` on a 1 ms grid (:func:`step_info`, the one wrapper every
reported rise time, overshoot and settling time goes through). ``control`` is imported only here,
never by the per-tick classes; scipy only when a design is derived (:func:`scipy_optimize`).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import TYPE_CHECKING, Sequence, Tuple

import numpy as np

if TYPE_CHECKING:
    from quad_control.core.design.models import LinearModels


@dataclass(frozen=True)
class StepMetrics:
    """Step-response metrics: 10-90 % rise time [s], overshoot [%], 2 % settling time [s]."""

    rise_time_s: float
    overshoot_pct: float
    settling_time_s: float


def scipy_optimize():
    """scipy.optimize, imported when a design is derived (0.5-1.2 s; a cached design never
    needs it)."""
    from scipy import optimize  # noqa: PLC0415
    return optimize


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


def position_plant(models: LinearModels, angle_gains: Tuple[float, float]
                   ) -> Tuple[np.ndarray, np.ndarray]:
    """(A, B) of theta_ref -> (theta, q, u_f, x, v) through the closed pitch loop (pitch axis)."""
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
    return a, b


def position_closed_loop(models: LinearModels, angle_gains: Tuple[float, float],
                         k_p: float, t_d: float, t_f: float
                         ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of x/x_ref with the PDT1 (D on x) around g G_alpha(s)/s^2 (pitch axis).

    States (theta, q, u_motor, x, v, x_f).
    """
    ap, bp = position_plant(models, angle_gains)
    rho = t_d / t_f
    a = np.zeros((6, 6))
    a[:5, :5] = ap
    # theta_ref = k_p (r - rho x - (1 - rho) x_f)
    a[:5, 3] += -bp * k_p * rho
    a[:5, 5] += -bp * k_p * (1.0 - rho)
    a[5, 3] = 1.0 / t_f
    a[5, 5] = -1.0 / t_f
    b = np.zeros(6)
    b[:5] = bp * k_p
    c = np.zeros(6)
    c[3] = 1.0
    return a, b, c


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> Tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of x' = A x + B u with u held over dt_s (``scipy.signal.cont2discrete``,
    'zoh': the exponential of [[A, B], [0, 0]] dt)."""
    from scipy import signal  # noqa: PLC0415  (design-time only)
    n = a.shape[0]
    ad, bd, _, _, _ = signal.cont2discrete((a, b.reshape(n, 1), np.zeros((1, n)), 0.0), dt_s,
                                           method='zoh')
    return ad, bd[:, 0]


def position_discrete_plant(models: LinearModels, angle_gains: Tuple[float, float],
                            dt_s: float) -> Tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of theta_ref -> (theta, q, u_f, x, v)."""
    return zoh(*position_plant(models, angle_gains), dt_s)


def step_response(a: np.ndarray, b: np.ndarray, c: np.ndarray, t: np.ndarray) -> np.ndarray:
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


def step_info(system: Sequence[np.ndarray], t_end_s: float, dt_s: float = 1e-3) -> StepMetrics:
    """python-control ``step_info`` on a fixed grid, 2 % settling (the reported metrics).

    Args:
        system: (num, den) of a transfer function or (A, B, C) of a SISO state space.
        t_end_s: end of the grid [s]; dt_s: its step [s].
    """
    import control  # noqa: PLC0415  (1.5 s import: design-time only)
    if len(system) == 2:
        sys_ = control.tf(*system)
    else:
        a, b, c = system
        sys_ = control.ss(a, b.reshape(-1, 1), c.reshape(1, -1), 0.0)
    t = np.arange(0.0, t_end_s + dt_s / 2, dt_s)
    info = control.step_info(sys_, T=t, SettlingTimeThreshold=0.02)
    return StepMetrics(float(info['RiseTime']), float(info['Overshoot']),
                       float(info['SettlingTime']))
