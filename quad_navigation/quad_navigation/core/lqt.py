"""Finite-horizon discrete linear-quadratic tracker (MODEL_SPEC section 8).

Per horizontal axis the model is the double integrator of the paper's eq. (7-8),
x = [p, p_dot] (m, m/s), u = commanded tilt in DEGREES, T_u = g*pi/180 m/s^2 per degree
(section 8.3), discretised with a zero-order hold at T_s = 0.01 s. The index (9) in discrete
form is

    J = sum_{k=0}^{N-1} [ Q_d (r_k - p_k)^2 + R_d u_k^2 ] + P (r_N - p_N)^2,
    Q_d = Q T_s, R_d = R T_s, P unchanged,

solved by the backward Riccati recursion plus the feed-forward sweep of v_k; online
u_k = -K_k x_k + K^v_k v_{k+1}. The +-8 degree clamp is applied after the LQT (the LQ design
itself is unconstrained) and saturation is reported. Weights default to Table 3; Bryson's
rule (10) and the iteration (11) are provided as tools that take a simulate callback.

Pure numpy; never imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_plant.core.params import VehicleParams

__all__ = [
    'G_M_S2',
    'T_U_M_S2_PER_DEG',
    'TS_S',
    'TILT_LIMIT_DEG',
    'TABLE3_Q',
    'TABLE3_R',
    'TABLE3_P',
    'HOLD_S',
    'FADE_GAIN_RTOL',
    'LqtWeights',
    'LqtAxisPlan',
    'LqtPlan',
    'LqtControl',
    'WeightIterationResult',
    'SimulationMaxima',
    'double_integrator_zoh',
    'plan_lqt_axis',
    'plan_lqt',
    'extend_with_hold',
    'batch_least_squares_lqt',
    'simulate_linear',
    'steady_state_gain',
    'closed_loop_natural_frequency',
    'bryson_weights',
    'iterate_weights',
]

#: Gravity [m/s^2] (MODEL_SPEC section 1).
G_M_S2 = VehicleParams.gravity_m_s2
#: Double-integrator gain per degree of tilt, T_u = g*pi/180 [m/s^2/deg] (section 8.3).
T_U_M_S2_PER_DEG = G_M_S2 * np.pi / 180.0
#: LQT sample time [s] (section 6: LQT at 100 Hz).
TS_S = 0.01
#: Tilt clamp applied after the LQT [deg] (Table 2).
#: Table 3 weights (x, y).
TABLE3_Q = (0.6569, 0.6569)
TABLE3_R = (0.0328, 0.0318)
TABLE3_P = (0.0328, 0.0318)
#: Hold appended after the reference (section 8.2: >= 8 s) [s].
HOLD_S = 8.0
#: Relative deviation of the gains from their steady-state value that marks the start of the
#: end-of-horizon fade (the terminal weight P is small, so K_k falls to ~0 over the last ~3 s).
FADE_GAIN_RTOL = 0.05
#: Relative change below which the backward Riccati recursion is taken as converged; all
#: earlier gains then equal the converged ones (exactly, up to rounding).
RICCATI_CONVERGED_RTOL = 1e-15


def double_integrator_zoh(ts_s: float = TS_S,
                          t_u: float = T_U_M_S2_PER_DEG) -> Tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of p_ddot = T_u u.

    Returns:
        (A_d (2, 2), B_d (2,)) with A_d = [[1, T_s], [0, 1]], B_d = T_u [T_s^2/2, T_s].
    """
    a_d = np.array([[1.0, ts_s], [0.0, 1.0]])
    b_d = t_u * np.array([0.5 * ts_s ** 2, ts_s])
    return a_d, b_d


@dataclass(frozen=True)
class LqtWeights:
    """Per-axis LQT weights (continuous Q, R; terminal P) for the x and y axes."""

    q: Tuple[float, float] = TABLE3_Q
    r: Tuple[float, float] = TABLE3_R
    p: Tuple[float, float] = TABLE3_P


@dataclass(frozen=True, eq=False)
class LqtControl:
    """One control evaluation.

    Attributes:
        u_deg: (n_axes,) clamped control [deg].
        u_unclamped_deg: (n_axes,) LQT output before the clamp [deg].
        saturated: True if any axis hit the clamp.
    """

    u_deg: np.ndarray
    u_unclamped_deg: np.ndarray
    saturated: bool


@dataclass(frozen=True, eq=False)
class LqtAxisPlan:
    """Offline LQT solution for one axis.

    Attributes:
        reference: (N+1,) reference r_0..r_N [m] (hold included).
        gains: (N, 2) K_k [deg/m, deg/(m/s)].
        gains_v: (N, 2) K^v_k.
        v: (N+1, 2) feed-forward states v_0..v_N.
        feedforward_deg: (N,) K^v_k v_{k+1} [deg].
        riccati: (N+1, 3) S_k as (s11, s12, s22).
        ts_s, q, r, p, t_u: the design data.
    """

    reference: np.ndarray
    gains: np.ndarray
    gains_v: np.ndarray
    v: np.ndarray
    feedforward_deg: np.ndarray
    riccati: np.ndarray
    ts_s: float
    q: float
    r: float
    p: float
    t_u: float

    @property
    def horizon(self) -> int:
        """Number of control steps N."""
        return int(self.gains.shape[0])

    def fade_start_step(self, rtol: float = FADE_GAIN_RTOL) -> int:
        """First step of the end-of-horizon fade: from it on the gains K_k (and with them the
        feed-forward K^v_k v_{k+1}, which comes from the same closed-loop sweep) leave the
        steady-state gain by more than rtol and do not come back.

        The steady state is the infinite-horizon gain of the same weights (solve_discrete_are).
        Returns the horizon N if the gains never leave the band.
        """
        k_ss = steady_state_gain(self.q, self.r, self.ts_s, self.t_u)
        dev = np.max(np.abs(self.gains / k_ss[None, :] - 1.0), axis=1)
        inside = np.nonzero(dev <= rtol)[0]
        if inside.size == 0:
            return 0
        return int(inside[-1]) + 1

    def control(self, k: int, x_k) -> float:
        """Unclamped u_k = -K_k x_k + K^v_k v_{k+1} [deg]; after the horizon, the last gain."""
        kk = min(max(int(k), 0), self.horizon - 1)
        x = np.asarray(x_k, dtype=float)
        g = self.gains[kk]
        return float(-(g[0] * x[0] + g[1] * x[1]) + self.feedforward_deg[kk])


@dataclass(frozen=True, eq=False)
class LqtPlan:
    """Per-axis plans for a planar (x, y) mission.

    Attributes:
        axes: one LqtAxisPlan per axis (x, y).
        ts_s: sample time [s].
        tilt_limit_deg: clamp applied in control() [deg].
        n_reference: samples of the reference before the hold.
    """

    axes: Tuple[LqtAxisPlan, ...]
    ts_s: float
    tilt_limit_deg: float
    n_reference: int

    @property
    def horizon(self) -> int:
        """Control steps N (reference + hold)."""
        return self.axes[0].horizon

    @property
    def duration_s(self) -> float:
        """Horizon length N T_s [s]."""
        return self.horizon * self.ts_s

    @property
    def gains(self) -> np.ndarray:
        """(n_axes, N, 2) feedback gains."""
        return np.stack([a.gains for a in self.axes])

    @property
    def feedforward_deg(self) -> np.ndarray:
        """(n_axes, N) feed-forward terms [deg]."""
        return np.stack([a.feedforward_deg for a in self.axes])

    @property
    def reference(self) -> np.ndarray:
        """(N+1, n_axes) reference including the hold [m]."""
        return np.stack([a.reference for a in self.axes], axis=1)

    def fade_start_step(self, rtol: float = FADE_GAIN_RTOL) -> int:
        """Earliest fade start over the axes (LqtAxisPlan.fade_start_step)."""
        return min(a.fade_start_step(rtol) for a in self.axes)

    def step_index(self, t_s: float) -> int:
        """Control index for mission time t_s (k = round(t / T_s), clamped)."""
        return int(min(max(round(t_s / self.ts_s), 0), self.horizon - 1))

    def control(self, k: int, x_k) -> LqtControl:
        """Clamped control at step k.

        Args:
            k: step index (0..N-1; later steps reuse the last gain).
            x_k: (n_axes, 2) measured [p, p_dot] per axis [m, m/s].

        Returns:
            LqtControl with the clamped and unclamped tilt commands [deg].
        """
        x = np.asarray(x_k, dtype=float).reshape(len(self.axes), 2)
        raw = np.array([a.control(k, x[i]) for i, a in enumerate(self.axes)])
        lim = self.tilt_limit_deg
        clamped = np.clip(raw, -lim, lim)
        return LqtControl(u_deg=clamped, u_unclamped_deg=raw,
                          saturated=bool(np.any(np.abs(raw) > lim)))


def extend_with_hold(reference, hold_s: float = HOLD_S, ts_s: float = TS_S) -> np.ndarray:
    """Append ceil(hold_s / ts_s) copies of the last sample (the section 8.2 hold).

    Args:
        reference: (M,) or (M, n) samples at ts_s.

    Returns:
        (M + n_hold, ...) reference.
    """
    r = np.asarray(reference, dtype=float)
    n_hold = int(np.ceil(hold_s / ts_s - 1e-9))
    if n_hold <= 0:
        return r.copy()
    tail = np.repeat(r[-1:], n_hold, axis=0)
    return np.concatenate([r, tail], axis=0)


def plan_lqt_axis(reference, q: float, r: float, p: float, ts_s: float = TS_S,
                  t_u: float = T_U_M_S2_PER_DEG) -> LqtAxisPlan:
    """Backward Riccati + feed-forward sweep for one axis (MODEL_SPEC 8.2, discrete form).

    Args:
        reference: (N+1,) position reference r_0..r_N [m] (include the hold yourself, or
            use plan_lqt which adds it).
        q, r: continuous weights Q, R (Q_d = Q T_s, R_d = R T_s).
        p: terminal weight P (not scaled).
        ts_s: sample time [s].
        t_u: double-integrator gain [m/s^2 per unit u].

    Returns:
        LqtAxisPlan.
    """
    ref = np.ascontiguousarray(reference, dtype=float).ravel()
    n = ref.size - 1
    if n < 1:
        raise ValueError('reference needs at least two samples')
    if not (q >= 0.0 and r > 0.0 and p >= 0.0):
        raise ValueError(f'weights must satisfy Q >= 0, R > 0, P >= 0 (got {q}, {r}, {p})')
    a12 = ts_s
    b1 = t_u * 0.5 * ts_s ** 2
    b2 = t_u * ts_s
    qd = q * ts_s
    rd = r * ts_s
    gains = np.empty((n, 2))
    gains_v = np.empty((n, 2))
    ric = np.empty((n + 1, 3))
    # S_N = C^T P C
    s11, s12, s22 = p, 0.0, 0.0
    ric[n] = (s11, s12, s22)
    k = n - 1
    converged_at = -1
    while k >= 0:
        # S B and B^T S B
        sb1 = s11 * b1 + s12 * b2
        sb2 = s12 * b1 + s22 * b2
        g = 1.0 / (b1 * sb1 + b2 * sb2 + rd)
        # B^T S A = [sb1, sb1*a12 + sb2]
        k1 = g * sb1
        k2 = g * (sb1 * a12 + sb2)
        gains[k, 0] = k1
        gains[k, 1] = k2
        gains_v[k, 0] = g * b1
        gains_v[k, 1] = g * b2
        # F = A - B K
        f11 = 1.0 - b1 * k1
        f12 = a12 - b1 * k2
        f21 = -b2 * k1
        f22 = 1.0 - b2 * k2
        # S_k = A^T S (A - B K) + C^T Qd C ; A^T S = [[s11, s12], [a12 s11 + s12, a12 s12 + s22]]
        m21 = a12 * s11 + s12
        m22 = a12 * s12 + s22
        n11 = s11 * f11 + s12 * f21 + qd
        n12 = s11 * f12 + s12 * f22
        n22 = m21 * f12 + m22 * f22
        # symmetrise (the product is symmetric in exact arithmetic)
        n12 = 0.5 * (n12 + (m21 * f11 + m22 * f21))
        done = (abs(n11 - s11) <= RICCATI_CONVERGED_RTOL * abs(n11)
                and abs(n12 - s12) <= RICCATI_CONVERGED_RTOL * abs(n12)
                and abs(n22 - s22) <= RICCATI_CONVERGED_RTOL * abs(n22))
        s11, s12, s22 = n11, n12, n22
        ric[k] = (s11, s12, s22)
        k -= 1
        if done:
            converged_at = k
            break
    if converged_at >= 0:
        # S is at its fixed point: every earlier step has the same S, K, K^v.
        sb1 = s11 * b1 + s12 * b2
        sb2 = s12 * b1 + s22 * b2
        g = 1.0 / (b1 * sb1 + b2 * sb2 + rd)
        gains[:converged_at + 1] = (g * sb1, g * (sb1 * a12 + sb2))
        gains_v[:converged_at + 1] = (g * b1, g * b2)
        ric[:converged_at + 1] = (s11, s12, s22)
    # feed-forward sweep: v_N = C^T P r_N; v_k = (A - B K_k)^T v_{k+1} + C^T Qd r_k
    v = np.empty((n + 1, 2))
    ff = np.empty(n)
    v1 = p * ref[n]
    v2 = 0.0
    v[n] = (v1, v2)
    kg = gains.tolist()
    kv = gains_v.tolist()
    rl = ref.tolist()
    for k in range(n - 1, -1, -1):
        k1, k2 = kg[k]
        ff[k] = kv[k][0] * v1 + kv[k][1] * v2
        f11 = 1.0 - b1 * k1
        f12 = a12 - b1 * k2
        f21 = -b2 * k1
        f22 = 1.0 - b2 * k2
        v1, v2 = f11 * v1 + f21 * v2 + qd * rl[k], f12 * v1 + f22 * v2
        v[k, 0] = v1
        v[k, 1] = v2
    return LqtAxisPlan(reference=ref, gains=gains, gains_v=gains_v, v=v, feedforward_deg=ff,
                       riccati=ric, ts_s=float(ts_s), q=float(q), r=float(r), p=float(p),
                       t_u=float(t_u))


def plan_lqt(reference_xy, q: Sequence[float] = TABLE3_Q, r: Sequence[float] = TABLE3_R,
             p: Sequence[float] = TABLE3_P, ts_s: float = TS_S, hold_s: float = HOLD_S,
             t_u: float = T_U_M_S2_PER_DEG,
             tilt_limit_deg: float = TILT_LIMIT_DEG) -> LqtPlan:
    """Precompute the LQT for a planar mission.

    Args:
        reference_xy: (M, n_axes) position reference sampled at ts_s [m] (n_axes = 2 for x, y;
            1 works too). A hold of hold_s at the last sample is appended.
        q, r, p: per-axis weights (scalars are broadcast); default Table 3.
        ts_s: sample time [s].
        hold_s: hold appended after the reference [s] (>= 8 s per section 8.2).
        t_u: double-integrator gain [m/s^2/deg].
        tilt_limit_deg: clamp applied in LqtPlan.control [deg].

    Returns:
        LqtPlan.
    """
    ref = np.asarray(reference_xy, dtype=float)
    if ref.ndim == 1:
        ref = ref[:, None]
    n_axes = ref.shape[1]
    qa = np.broadcast_to(np.asarray(q, dtype=float), (n_axes,))
    ra = np.broadcast_to(np.asarray(r, dtype=float), (n_axes,))
    pa = np.broadcast_to(np.asarray(p, dtype=float), (n_axes,))
    full = extend_with_hold(ref, hold_s, ts_s)
    axes = tuple(plan_lqt_axis(full[:, i], qa[i], ra[i], pa[i], ts_s, t_u)
                 for i in range(n_axes))
    return LqtPlan(axes=axes, ts_s=float(ts_s), tilt_limit_deg=float(tilt_limit_deg),
                   n_reference=int(ref.shape[0]))


def batch_least_squares_lqt(reference, x0, q: float, r: float, p: float, ts_s: float = TS_S,
                            t_u: float = T_U_M_S2_PER_DEG) -> np.ndarray:
    """Solve the same discrete index as plan_lqt_axis by stacked least squares (U5 oracle).

    Args:
        reference: (N+1,) r_0..r_N [m].
        x0: (2,) initial state [m, m/s].
        q, r, p, ts_s, t_u: as plan_lqt_axis.

    Returns:
        (N,) optimal open-loop controls u_0..u_{N-1}.
    """
    ref = np.asarray(reference, dtype=float).ravel()
    n = ref.size - 1
    a_d, b_d = double_integrator_zoh(ts_s, t_u)
    x0 = np.asarray(x0, dtype=float)
    # p_k = C A^k x0 + sum_{j<k} C A^{k-1-j} B u_j, with C A^i B = b1 + i a12 b2
    k_idx = np.arange(n + 1)
    p_free = x0[0] + k_idx * ts_s * x0[1]
    lag = k_idx[:, None] - 1 - np.arange(n)[None, :]
    gamma = np.where(lag >= 0, b_d[0] + lag * ts_s * b_d[1], 0.0)
    w = np.full(n + 1, q * ts_s)
    w[0] = 0.0                       # e_0 does not depend on u (constant term)
    w[n] = p
    sw = np.sqrt(w)
    a_ls = np.vstack([sw[:, None] * gamma, np.sqrt(r * ts_s) * np.eye(n)])
    b_ls = np.concatenate([sw * (ref - p_free), np.zeros(n)])
    u, *_ = np.linalg.lstsq(a_ls, b_ls, rcond=None)
    return u


def simulate_linear(plan: LqtPlan, x0, n_steps: Optional[int] = None,
                    clamp: bool = True) -> dict:
    """Close the LQT around the ZOH double integrator (per axis).

    Args:
        plan: LqtPlan.
        x0: (n_axes, 2) initial [p, p_dot].
        n_steps: steps to run (default the plan horizon).
        clamp: apply the tilt clamp (True) or feed the raw LQT output (False).

    Returns:
        dict with 't_s' (n+1,), 'x' (n+1, n_axes, 2), 'u_deg' (n, n_axes) applied,
        'u_raw_deg' (n, n_axes), 'saturated' (n,) bool.
    """
    n_axes = len(plan.axes)
    n = plan.horizon if n_steps is None else int(n_steps)
    a_d, b_d = double_integrator_zoh(plan.ts_s, plan.axes[0].t_u)
    x = np.zeros((n + 1, n_axes, 2))
    x[0] = np.asarray(x0, dtype=float).reshape(n_axes, 2)
    u_app = np.zeros((n, n_axes))
    u_raw = np.zeros((n, n_axes))
    sat = np.zeros(n, dtype=bool)
    for k in range(n):
        c = plan.control(k, x[k])
        u_raw[k] = c.u_unclamped_deg
        u_app[k] = c.u_deg if clamp else c.u_unclamped_deg
        sat[k] = c.saturated
        x[k + 1] = x[k] @ a_d.T + u_app[k][:, None] * b_d[None, :]
    return {'t_s': np.arange(n + 1) * plan.ts_s, 'x': x, 'u_deg': u_app,
            'u_raw_deg': u_raw, 'saturated': sat}


def steady_state_gain(q: float = TABLE3_Q[0], r: float = TABLE3_R[0], ts_s: float = TS_S,
                      t_u: float = T_U_M_S2_PER_DEG) -> np.ndarray:
    """Infinite-horizon gain K [deg/m, deg/(m/s)] (the LQT gain far from the horizon end)."""
    from scipy.linalg import solve_discrete_are
    a_d, b_d = double_integrator_zoh(ts_s, t_u)
    cq = np.array([[q * ts_s, 0.0], [0.0, 0.0]])
    b = b_d[:, None]
    s = solve_discrete_are(a_d, b, cq, np.array([[r * ts_s]]))
    return np.linalg.solve(b.T @ s @ b + r * ts_s, b.T @ s @ a_d).ravel()


def closed_loop_natural_frequency(gain, ts_s: float = TS_S,
                                  t_u: float = T_U_M_S2_PER_DEG) -> Tuple[float, float]:
    """(omega_n [rad/s], zeta) of A_d - B_d K mapped to continuous time."""
    a_d, b_d = double_integrator_zoh(ts_s, t_u)
    f = a_d - np.outer(b_d, np.asarray(gain, dtype=float))
    z = np.linalg.eigvals(f)
    s = np.log(z.astype(complex)) / ts_s
    wn = float(np.mean(np.abs(s)))
    zeta = float(-np.mean(s.real) / wn)
    return wn, zeta


@dataclass(frozen=True, eq=False)
class SimulationMaxima:
    """What a simulate callback reports for the weight iteration (per axis).

    Attributes:
        max_abs_error_m: (n_axes,) largest |e_i| over the run (the quantity compared with
            error_limit_m; the caller decides which error it is, see docs/navigation.md).
        max_abs_u_deg: (n_axes,) largest |u_i| (unclamped LQT output) [deg].
        final_abs_error_m: (n_axes,) |e_i| at the end of the horizon [m].
    """

    max_abs_error_m: np.ndarray
    max_abs_u_deg: np.ndarray
    final_abs_error_m: np.ndarray


@dataclass(frozen=True, eq=False)
class WeightIterationResult:
    """Result of iterate_weights.

    Attributes:
        weights: final LqtWeights.
        history: list of (LqtWeights, SimulationMaxima), one per simulation.
        within_limits: the last simulation kept every maximum within its limit.
        converged: the last update changed no weight ratio by more than rtol.
    """

    weights: LqtWeights
    history: List[Tuple[LqtWeights, SimulationMaxima]] = field(default_factory=list)
    within_limits: bool = False
    converged: bool = False


def bryson_weights(error_limit_m: float = 5.25, u_limit_deg: float = TILT_LIMIT_DEG,
                   n_axes: int = 2) -> LqtWeights:
    """Initial weights by the paper's rule (10): Q = 1/e_max, R = 1/u_max, P = Q.

    The paper's form uses 1/max (not 1/max^2): Q_0 = 1/5.25 = 0.190, R_0 = 1/8 = 0.125.
    P_0 = Q_0 is [PROP] (the terminal weight matters little).
    """
    qv = 1.0 / error_limit_m
    rv = 1.0 / u_limit_deg
    return LqtWeights(q=(qv,) * n_axes, r=(rv,) * n_axes, p=(qv,) * n_axes)


def iterate_weights(simulate: Callable[[LqtWeights], SimulationMaxima],
                    initial: Optional[LqtWeights] = None, error_limit_m: float = 5.25,
                    u_limit_deg: float = TILT_LIMIT_DEG, max_iter: int = 20,
                    rtol: float = 0.02) -> WeightIterationResult:
    """The paper's iteration (11) on the weights.

    After each simulation: Q_ii <- Q_ii |max e_i / e_allowed|, R_ii <- R_ii |max u_i / u_allowed|,
    and [PROP] P_ii <- P_ii |final e_i / e_allowed|. Only the ratios Q/R, P/R change the gains.
    Stops when the last run is within the limits and the ratios Q/R changed by less than rtol,
    or after max_iter simulations.

    Args:
        simulate: callback weights -> SimulationMaxima (the linear double integrator in unit
            tests, the nonlinear batch runner in experiments).
        initial: starting weights (default bryson_weights()).
        error_limit_m, u_limit_deg: allowed maxima.
        max_iter: simulation budget.
        rtol: convergence tolerance on Q/R.

    Returns:
        WeightIterationResult (the weights of the last simulation within limits, if any).
    """
    w = bryson_weights(error_limit_m, u_limit_deg) if initial is None else initial
    history: List[Tuple[LqtWeights, SimulationMaxima]] = []
    best: Optional[LqtWeights] = None
    converged = False
    within = False
    for _ in range(max_iter):
        res = simulate(w)
        history.append((w, res))
        e_max = np.asarray(res.max_abs_error_m, dtype=float)
        u_max = np.asarray(res.max_abs_u_deg, dtype=float)
        e_fin = np.asarray(res.final_abs_error_m, dtype=float)
        within = bool(np.all(e_max <= error_limit_m) and np.all(u_max <= u_limit_deg))
        if within:
            best = w
        eps = 1e-12
        q_new = np.asarray(w.q) * np.maximum(np.abs(e_max / error_limit_m), eps)
        r_new = np.asarray(w.r) * np.maximum(np.abs(u_max / u_limit_deg), eps)
        p_new = np.asarray(w.p) * np.maximum(np.abs(e_fin / error_limit_m), eps)
        ratio_old = np.asarray(w.q) / np.asarray(w.r)
        ratio_new = q_new / r_new
        change = float(np.max(np.abs(ratio_new / ratio_old - 1.0)))
        if within and change < rtol:
            converged = True
            break
        w = LqtWeights(q=tuple(q_new), r=tuple(r_new), p=tuple(p_new))
    final = best if best is not None else w
    return WeightIterationResult(weights=final, history=history, within_limits=within,
                                 converged=converged)
