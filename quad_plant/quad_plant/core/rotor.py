"""Per-rotor aerodynamics, plain-Python/numpy reference (MODEL_SPEC section 2).

Blade-element coefficients (2.2), induced velocity from Glauert momentum theory with the Johnson
VRS / WBS branches and the mu* fade (2.3), the T <-> v_ind coupling (2.3 step 5, solved by a
chord / Newton iteration that contains the spec's damped fixed point as a special case), the
Omega < 2 rad/s guard (2.3 step 6) and the Cheeseman-Bennett ground effect with clamp (2.5).
``quad_plant.core.kernel`` holds the compiled twin of these functions; the tests compare them.

Sign conventions: V_c > 0 when the hub moves up through the air (climb), V_h >= 0 the in-plane
speed, v_ind > 0 down through the disk.
"""
from dataclasses import dataclass
import math

from . import layout as L
from .params import VehicleParams

__all__ = ['RotorLoads', 'rotor_loads', 'ground_effect_factor', 'glauert_induced_velocity',
           'glauert_branch', 'descent_ratio', 'bet_loads', 'solve_inflow', 'inflow_cap',
           'axial_inflow']

OMEGA_GUARD_RAD_S = 2.0     # below this rotor speed the loads are zero [PROP MODEL_SPEC 2.3]
V_MIN_M_S = 1e-4            # floor of the induced velocity in the iterations [PROP 2.3]
NEWTON_TOL_M_S = 1e-12      # Glauert Newton stop on the step (absolute, m/s)
NEWTON_REL_TOL = 1e-14      # ... or on the residual, relative to v_h0^2
NEWTON_MAX_ITER = 40


@dataclass(frozen=True)
class RotorLoads:
    """Loads of one rotor before the thrust scale k_i and ground effect (SI, rotor axes).

    Attributes:
        thrust_n: T along +z_B (N).
        hub_force_n: H, opposing the in-plane relative velocity (N).
        drag_torque_nm: Q, aerodynamic torque on the rotor (N m, motor load).
        rolling_moment_nm: R_m (N m), applied as -s R_m h_hat.
        v_ind_m_s: induced velocity (m/s).
        inflow_ratio: lambda = (V_c + v_ind) / (Omega R).
        advance_ratio: mu = V_h / (Omega R).
    """

    thrust_n: float
    hub_force_n: float
    drag_torque_nm: float
    rolling_moment_nm: float
    v_ind_m_s: float
    inflow_ratio: float
    advance_ratio: float


def bet_loads(pf, omega, v_c, v_h, v):
    """Blade-element loads for a given induced velocity (MODEL_SPEC 2.2).

    Args:
        pf: packed parameters (layout.N_PF,).
        omega: rotor speed, rad/s (> 0).
        v_c: axial velocity, m/s. v_h: in-plane speed, m/s. v: induced velocity, m/s.

    Returns:
        (T [N], H [N], Q [N m], R_m [N m], lambda, mu).
    """
    r = pf[L.RADIUS]
    sa = pf[L.SIGMA_A]
    th0 = pf[L.THETA0]
    thtw = pf[L.THETA_TW]
    a = pf[L.LIFT_SLOPE]
    cd = pf[L.CD_PROFILE]
    vt = omega * r
    p = pf[L.RHO] * pf[L.DISK_AREA] * vt * vt
    mu = v_h / vt
    lam = (v_c + v) / vt
    mu2 = mu * mu
    ct = sa * ((1.0 / 6.0 + 0.25 * mu2) * th0 - (1.0 + mu2) * thtw / 8.0 - 0.25 * lam)
    ch = sa * (mu * cd / (4.0 * a) + 0.25 * lam * mu * (th0 - 0.5 * thtw))
    cq = sa * ((1.0 + mu2) * cd / (8.0 * a) + lam * (th0 / 6.0 - thtw / 8.0 - 0.25 * lam))
    cr = sa * mu * (th0 / 6.0 - thtw / 8.0 - lam / 8.0)
    return ct * p, ch * p, cq * p * r, cr * p * r, lam, mu


def glauert_induced_velocity(v_h0, v_c, v_h, v_start=-1.0):
    """Normal-working-state root of v sqrt(V_h^2 + (V_c + v)^2) = v_h0^2 (MODEL_SPEC 2.3 step 1).

    Newton iteration safeguarded by bisection on the bracket [0, v_up], where
    v_up = -V_c/2 + sqrt(V_c^2/4 + v_h0^2) is the axial closed form (the exact root for V_h = 0,
    an upper bound of the largest root otherwise). It starts from ``v_start`` (the previous
    value, clipped into the bracket) or, if v_start < 0, from v_up. Starting from v_up picks the
    largest (normal-working-state) root in descent, where the equation can also have
    windmill-type roots; the callers do that whenever V_c < 0 and 8 V_h^2 < V_c^2 (outside that
    region the left side is monotonic in v and the root is unique).

    Returns:
        v (m/s), >= V_MIN_M_S.
    """
    c = v_h0 * v_h0
    hi = -0.5 * v_c + math.sqrt(0.25 * v_c * v_c + c)
    lo = 0.0
    v = hi if v_start < 0.0 else min(max(v_start, V_MIN_M_S), hi)
    g_tol = NEWTON_REL_TOL * c
    for _ in range(NEWTON_MAX_ITER):
        w = v_c + v
        s = math.sqrt(v_h * v_h + w * w)
        g = v * s - c
        if abs(g) <= g_tol:
            break
        if g > 0.0:
            hi = v
        else:
            lo = v
        dg = s + v * w / s if s > 1e-12 else 1.0
        v_new = v - g / dg if dg > 0.0 else 0.5 * (lo + hi)
        if not lo <= v_new <= hi:
            v_new = 0.5 * (lo + hi)
        dv = abs(v_new - v)
        v = v_new
        if dv < NEWTON_TOL_M_S:
            break
    return max(v, V_MIN_M_S)


def glauert_branch(v_h0, v_c, v_h, v_start):
    """Glauert induced velocity on one continuous branch (normal working state).

    g(v) = v sqrt(V_h^2 + (V_c+v)^2) - v_h0^2 has dg/dv >= (V_h^2 - V_c^2/8)/sqrt(...), so its
    root is unique unless V_c < 0 and 8 V_h^2 < V_c^2. There the root can fold (several roots
    appear and vanish), which made v_ind(T(v)) discontinuous in tests (low-thrust rotors in
    descent). [PROP] In the descent wedge 2 V_h^2 < V_c^2, interpolate linearly in V_h^2
    between the axial normal-state root (V_h = 0, closed form) and the root on the wedge
    boundary V_h = |V_c|/sqrt(2), where g is steeply monotonic (dg/dv >= 3/8 V_c^2 / sqrt(...);
    a boundary at |V_c|/sqrt(8) has a horizontal tangent and an ill-conditioned root).
    Exact at V_h = 0 (all axial anchors) and at the boundary, continuous everywhere; the
    empirical VRS/WBS ratio is applied on top by the caller.

    Returns:
        v (m/s) >= V_MIN_M_S.
    """
    if v_c < 0.0 and 2.0 * v_h * v_h < v_c * v_c:
        a0 = max(-0.5 * v_c + math.sqrt(0.25 * v_c * v_c + v_h0 * v_h0), V_MIN_M_S)
        a1 = glauert_induced_velocity(v_h0, v_c, -v_c / math.sqrt(2.0), -1.0)
        s = 2.0 * v_h * v_h / (v_c * v_c)
        return (1.0 - s) * a0 + s * a1
    return glauert_induced_velocity(v_h0, v_c, v_h, v_start)


def descent_ratio(x, mu_star):
    """Johnson VRS / WBS correction factor of MODEL_SPEC 2.3 steps 2-3.

    Args:
        x: V_c / v_h0 (axial velocity ratio, < 0 in descent).
        mu_star: V_h / v_h0.

    Returns:
        factor multiplying the Glauert induced velocity: 1 + (1 - min(mu*, 1)) (r(x) - 1).
    """
    if x >= -1.0:
        return 1.0
    f_n = -0.5 * x + math.sqrt(0.25 * x * x + 1.0)
    if x > -2.0:
        f = x * (0.373 * x * x - 1.991)
    else:
        f = -0.5 * x - math.sqrt(0.25 * x * x - 1.0)
    r = f / f_n
    return 1.0 + (1.0 - min(mu_star, 1.0)) * (r - 1.0)


def _inflow_target(pf, omega, v_c, v_h, v, descent):
    """v_ind(T(v)): momentum-theory induced velocity for the thrust produced with inflow v."""
    t = bet_loads(pf, omega, v_c, v_h, v)[0]
    v_h0 = math.sqrt(abs(t) / (2.0 * pf[L.RHO] * pf[L.DISK_AREA]))
    v_g = glauert_branch(v_h0, v_c, v_h, v)
    if descent and v_h0 > 1e-9:
        v_g *= descent_ratio(v_c / v_h0, v_h / v_h0)
    return v_g


SLOPE_GIVEN = 0      # use the slope handed in (chord method)
SLOPE_ONCE = 1       # estimate dF/dv at the first iteration, then keep it
SLOPE_EVERY = 2      # re-estimate at every iteration (Newton; converged solves)
DEN_MIN = 0.5        # bounds of 1 - dF/dv; 2 is the plain 0.5/0.5 damped iteration
DEN_MAX = 20.0


def inflow_cap(pf, omega, v_c, v_h):
    """Largest induced velocity with T >= 0: v_cap = lambda_T0 Omega R - V_c (>= V_MIN).

    Because v_h0 uses |T|, v = v_ind(T(v)) also has spurious solutions with T < 0 produced by
    the induced velocity itself (found at low Omega); the iterates are kept below v_cap. A
    negative thrust can still come from the flight condition (fast climb: then v_cap = V_MIN).
    """
    vt = omega * pf[L.RADIUS]
    mu = v_h / vt
    mu2 = mu * mu
    lam0 = 4.0 * ((1.0 / 6.0 + 0.25 * mu2) * pf[L.THETA0] - (1.0 + mu2) * pf[L.THETA_TW] / 8.0)
    return max(lam0 * vt - v_c, V_MIN_M_S)


def inflow_slope(pf, omega, v_c, v_h, v, f_v, descent, v_cap=math.inf):
    """One-sided difference estimate of dF/dv, F(v) = v_ind(T(v)) (dimensionless).

    Forward, or backward when v + d would pass v_cap (T < 0 side).
    """
    d = 1e-7 * (1.0 + v)
    if v + d > v_cap:
        d = -d
    return (_inflow_target(pf, omega, v_c, v_h, v + d, descent) - f_v) / d


def axial_inflow(pf, omega, v_c, descent):
    """Closed-form root of v = F(v) in axial flight (V_h = 0), or -1 where there is none.

    With mu = 0 the blade-element thrust is linear in v, T / (2 rho A) = k1 - k2 (V_c + v) with
    k1 = sigma a (Omega R)^2 (theta_0 / 6 - theta_tw / 8) / 2 and k2 = sigma a Omega R / 8, and
    momentum theory in the normal state is v (V_c + v) = T / (2 rho A): a quadratic,
    v^2 + (V_c + k2) v + (k2 V_c - k1) = 0, whose root with v + V_c / 2 >= 0 is the fixed
    point (written in the cancellation-free form). Returns -1 (not applicable: the iteration
    decides) when the root has T < 0, lies below V_MIN, or falls where the VRS / WBS correction
    acts (descent and V_c / v_h0 < -1): those branches stay with the iteration, unchanged.
    """
    vt = omega * pf[L.RADIUS]
    sa = pf[L.SIGMA_A]
    c0 = pf[L.THETA0] / 6.0 - pf[L.THETA_TW] / 8.0
    k1 = 0.5 * sa * vt * vt * c0
    k2 = sa * vt / 8.0
    disc = (v_c - k2) * (v_c - k2) + 4.0 * k1
    if disc < 0.0:
        return -1.0
    sq = math.sqrt(disc)
    b = v_c + k2
    v = 2.0 * (k1 - k2 * v_c) / (b + sq) if b > 0.0 else 0.5 * (sq - b)
    c = k1 - k2 * (v_c + v)                 # T / (2 rho A) at the root
    if v < V_MIN_M_S or c < 0.0 or v + 0.5 * v_c < 0.0:
        return -1.0
    if descent and c > 1e-18 and v_c < -math.sqrt(c):
        return -1.0
    return v


def solve_inflow(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope=-1.0,
                 slope_mode=SLOPE_EVERY, axial_start=True):
    """Coupled inflow solve v = F(v) = v_ind(T(v)) (MODEL_SPEC 2.3 step 5, accelerated).

    The spec's damped fixed point v <- 0.5 v + 0.5 F(v) is the chord iteration
    v <- v + (F(v) - v) / den with den = 2. Here den = 1 - dF/dv (clipped to [0.5, 20]) with
    dF/dv estimated by a forward difference (``slope_mode``), so the iteration is a Newton /
    chord method, and the iterates are kept in [V_MIN, inflow_cap]. It converges where the
    damped one does not: in the windmill-brake state at low
    rotor speed dF/dv reaches -3 and below, and 0.5 (1 + dF/dv) <= -1 makes the damped iteration
    oscillate (found while testing the descent sweep).

    Args:
        n_iter: maximum iterations; tol: stop when |dv| < tol (tol = 0: exactly n_iter).
        slope: dF/dv to use with SLOPE_GIVEN. slope_mode: SLOPE_GIVEN / SLOPE_ONCE / SLOPE_EVERY.
        axial_start: a converged solve (tol > 0) in axial flight (v_h = 0) starts from
            :func:`axial_inflow` instead of v_warm: the same stop rule, so the same answer
            within tol, in 2-3 iterations instead of 5 (False: the warm start, as before).
            Fixed-budget solves (tol = 0, the RK4 step) always start from v_warm.

    Returns:
        (v_ind m/s, slope used last); (0, -1) when omega < 2 rad/s.
    """
    if omega < OMEGA_GUARD_RAD_S:
        return 0.0, -1.0
    v_cap = inflow_cap(pf, omega, v_c, v_h)
    if axial_start and tol > 0.0 and v_h == 0.0:
        v_ax = axial_inflow(pf, omega, v_c, descent)
        if v_ax > 0.0:
            v_warm = v_ax
    v = min(max(v_warm, V_MIN_M_S), v_cap)
    for it in range(n_iter):
        f = _inflow_target(pf, omega, v_c, v_h, v, descent)
        if slope_mode == SLOPE_EVERY or (slope_mode == SLOPE_ONCE and it == 0):
            slope = inflow_slope(pf, omega, v_c, v_h, v, f, descent, v_cap)
        den = min(max(1.0 - slope, DEN_MIN), DEN_MAX)
        v_new = min(max(v + (f - v) / den, V_MIN_M_S), v_cap)
        dv = abs(v_new - v)
        v = v_new
        if dv < tol:
            break
    return v, slope


def rotor_loads_pf(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope=-1.0,
                   slope_mode=SLOPE_EVERY):
    """Loads of one rotor from packed parameters: (T, H, Q, R_m, v_ind, lambda, mu, slope)."""
    if omega < OMEGA_GUARD_RAD_S:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    v, slope = solve_inflow(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope, slope_mode)
    t, h, q, rm, lam, mu = bet_loads(pf, omega, v_c, v_h, v)
    return t, h, q, rm, v, lam, mu, slope


def rotor_loads(params: VehicleParams, omega_rad_s: float, v_c_m_s: float = 0.0,
                v_h_m_s: float = 0.0, v_ind_warm_m_s: float | None = None,
                descent_effects: bool = True, n_iter: int = 500,
                tol_m_s: float = 1e-13) -> RotorLoads:
    """Converged loads of one isolated rotor (no k_i, no ground effect), MODEL_SPEC 2.2-2.3.

    Args:
        params: vehicle parameters.
        omega_rad_s: rotor speed, rad/s.
        v_c_m_s: axial relative air velocity of the hub (+ = climb), m/s.
        v_h_m_s: in-plane relative air speed (>= 0), m/s.
        v_ind_warm_m_s: warm start; default is the hover value of the weight share.
        descent_effects: apply the VRS / WBS correction.
        n_iter: maximum fixed-point iterations; tol_m_s: their stop tolerance.

    Returns:
        RotorLoads.
    """
    pf = L.pack_parameters(params)
    if v_ind_warm_m_s is None:
        v_ind_warm_m_s = math.sqrt(params.weight_n / 4.0 /
                                   (2.0 * params.air_density_kg_m3 * params.disk_area_m2))
    t, h, q, rm, v, lam, mu, _ = rotor_loads_pf(pf, float(omega_rad_s), float(v_c_m_s),
                                                abs(float(v_h_m_s)), float(v_ind_warm_m_s),
                                                bool(descent_effects), int(n_iter),
                                                float(tol_m_s))
    return RotorLoads(float(t), float(h), float(q), float(rm), float(v), float(lam), float(mu))


def ground_effect_factor(height_m, rotor_radius_m, v_h_m_s, v_ind_m_s):
    """Cheeseman-Bennett thrust ratio T_IGE / T_OGE with the MODEL_SPEC 2.5 clamp.

    k_GE = 1 / (1 - (R / 4z)^2 / (1 + (V_h / v_ind)^2)), z clamped to >= 0.5 R (k_GE <= 4/3),
    k_GE = 1 for z > 3 R.

    Args:
        height_m: height of the rotor plane above the ground, m.
        rotor_radius_m: R, m. v_h_m_s: in-plane speed, m/s. v_ind_m_s: induced velocity, m/s.
    """
    r = rotor_radius_m
    if height_m > 3.0 * r:
        return 1.0
    z = max(height_m, 0.5 * r)
    e = r / (4.0 * z)
    den = v_ind_m_s * v_ind_m_s + v_h_m_s * v_h_m_s
    share = v_ind_m_s * v_ind_m_s / den if den > 0.0 else 1.0
    return 1.0 / (1.0 - e * e * share)
