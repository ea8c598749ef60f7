"""Compiled (numba) per-step physics: the whole RK4 step, inflow solve included.

Scalar re-implementation of ``rotor.py`` + ``dynamics_numpy.py`` (MODEL_SPEC sections 2-4) in
``@njit(cache=True)`` functions taking flat float64 arrays only (state (25,), voltages (4,),
packed parameters (layout.N_PF,)). No fastmath, no parallelism: the result is deterministic and
matches the numpy reference to rounding (tests/unit/quad_plant/test_plant_backends.py).
The first call compiles and writes the on-disk cache (NUMBA_CACHE_DIR if set).
"""
import math

import numba as nb
import numpy as np

from .layout import (AUX_CONTACT_N, AUX_CURRENT, AUX_DRAG_TORQUE, AUX_FORCE_B, AUX_HUB, AUX_KGE,
                     AUX_OMEGA_DOT, AUX_POWER, AUX_ROLLING, AUX_SPEC_FORCE_B, AUX_THRUST,
                     AUX_TORQUE_B, AUX_VC, AUX_VH, AUX_VIND, BODY_CDA, CD_PROFILE, DISK_AREA, ETA,
                     FLAG_BODY_DRAG, FLAG_DESCENT, FLAG_GROUND, FLAG_GYRO, FLAG_HUB, FLAG_ROLLING,
                     GEAR, GRAVITY, IXX, IYY, IZZ, J_ROTOR, K_SCALE, KM, LIFT_SLOPE, MASS, N_AUX,
                     N_INFLOW_ITER, R_ARM, RADIUS, RHO, ROTOR_POS, SIGMA_A, SPIN, THETA0, THETA_TW,
                     U_MAX, WIND)
from .rotor import (DEN_MAX, DEN_MIN, NEWTON_MAX_ITER, NEWTON_REL_TOL,
                    NEWTON_TOL_M_S, OMEGA_GUARD_RAD_S, SLOPE_EVERY, SLOPE_GIVEN, SLOPE_ONCE,
                    V_MIN_M_S)

__all__ = ['rk4_step', 'rk4_steps_hold', 'evaluate', 'rotor_loads_nb', 'axial_inflow_nb']

_JIT = dict(cache=True, nogil=True, error_model='numpy')
_N_WORK = 141 + N_AUX


@nb.njit(**_JIT)
def _thrust(pf, omega, v_c, v_h, v):
    vt = omega * pf[RADIUS]
    mu = v_h / vt
    lam = (v_c + v) / vt
    mu2 = mu * mu
    ct = pf[SIGMA_A] * ((1.0 / 6.0 + 0.25 * mu2) * pf[THETA0] - (1.0 + mu2) * pf[THETA_TW] / 8.0
                        - 0.25 * lam)
    return ct * (pf[RHO] * pf[DISK_AREA] * vt * vt)


@nb.njit(**_JIT)
def _glauert(v_h0, v_c, v_h, v_start):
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
        if not (lo <= v_new <= hi):
            v_new = 0.5 * (lo + hi)
        dv = abs(v_new - v)
        v = v_new
        if dv < NEWTON_TOL_M_S:
            break
    return max(v, V_MIN_M_S)


@nb.njit(**_JIT)
def _descent_ratio(x, mu_star):
    if x >= -1.0:
        return 1.0
    f_n = -0.5 * x + math.sqrt(0.25 * x * x + 1.0)
    if x > -2.0:
        f = x * (0.373 * x * x - 1.991)
    else:
        f = -0.5 * x - math.sqrt(0.25 * x * x - 1.0)
    return 1.0 + (1.0 - min(mu_star, 1.0)) * (f / f_n - 1.0)


@nb.njit(**_JIT)
def _inflow_target(pf, omega, v_c, v_h, v, descent):
    t = _thrust(pf, omega, v_c, v_h, v)
    v_h0 = math.sqrt(abs(t) / (2.0 * pf[RHO] * pf[DISK_AREA]))
    if v_c < 0.0 and 2.0 * v_h * v_h < v_c * v_c:      # descent wedge (rotor.glauert_branch)
        a0 = max(-0.5 * v_c + math.sqrt(0.25 * v_c * v_c + v_h0 * v_h0), V_MIN_M_S)
        a1 = _glauert(v_h0, v_c, -v_c / math.sqrt(2.0), -1.0)
        s = 2.0 * v_h * v_h / (v_c * v_c)
        v_g = (1.0 - s) * a0 + s * a1
    else:
        v_g = _glauert(v_h0, v_c, v_h, v)
    if descent and v_h0 > 1e-9:
        v_g *= _descent_ratio(v_c / v_h0, v_h / v_h0)
    return v_g


@nb.njit(**_JIT)
def axial_inflow_nb(pf, omega, v_c, descent):
    """Compiled twin of rotor.axial_inflow: the closed-form axial root, or -1."""
    vt = omega * pf[RADIUS]
    sa = pf[SIGMA_A]
    c0 = pf[THETA0] / 6.0 - pf[THETA_TW] / 8.0
    k1 = 0.5 * sa * vt * vt * c0
    k2 = sa * vt / 8.0
    disc = (v_c - k2) * (v_c - k2) + 4.0 * k1
    if disc < 0.0:
        return -1.0
    sq = math.sqrt(disc)
    b = v_c + k2
    v = 2.0 * (k1 - k2 * v_c) / (b + sq) if b > 0.0 else 0.5 * (sq - b)
    c = k1 - k2 * (v_c + v)
    if v < V_MIN_M_S or c < 0.0 or v + 0.5 * v_c < 0.0:
        return -1.0
    if descent and c > 1e-18 and v_c < -math.sqrt(c):
        return -1.0
    return v


@nb.njit(**_JIT)
def _solve_inflow(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope, slope_mode):
    if omega < OMEGA_GUARD_RAD_S:
        return 0.0, -1.0
    if tol > 0.0 and v_h == 0.0:               # converged solve in axial flight: closed form
        v_ax = axial_inflow_nb(pf, omega, v_c, descent)    # as the start (rotor.solve_inflow)
        if v_ax > 0.0:
            v_warm = v_ax
    vt = omega * pf[RADIUS]
    mu = v_h / vt
    mu2 = mu * mu
    lam0 = 4.0 * ((1.0 / 6.0 + 0.25 * mu2) * pf[THETA0] - (1.0 + mu2) * pf[THETA_TW] / 8.0)
    v_cap = max(lam0 * vt - v_c, V_MIN_M_S)     # T(v) >= 0 below v_cap (rotor.inflow_cap)
    v = min(max(v_warm, V_MIN_M_S), v_cap)
    for it in range(n_iter):
        f = _inflow_target(pf, omega, v_c, v_h, v, descent)
        if slope_mode == SLOPE_EVERY or (slope_mode == SLOPE_ONCE and it == 0):
            d = 1e-7 * (1.0 + v)
            if v + d > v_cap:
                d = -d
            slope = (_inflow_target(pf, omega, v_c, v_h, v + d, descent) - f) / d
        den = min(max(1.0 - slope, DEN_MIN), DEN_MAX)
        v_new = min(max(v + (f - v) / den, V_MIN_M_S), v_cap)
        dv = abs(v_new - v)
        v = v_new
        if dv < tol:
            break
    return v, slope


@nb.njit(**_JIT)
def rotor_loads_nb(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope, slope_mode):
    """Compiled twin of rotor.rotor_loads_pf: returns (T, H, Q, R_m, v_ind, slope)."""
    if omega < OMEGA_GUARD_RAD_S:
        return 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    v, slope = _solve_inflow(pf, omega, v_c, v_h, v_warm, descent, n_iter, tol, slope,
                             slope_mode)
    r = pf[RADIUS]
    sa = pf[SIGMA_A]
    th0 = pf[THETA0]
    thtw = pf[THETA_TW]
    a = pf[LIFT_SLOPE]
    cd = pf[CD_PROFILE]
    vt = omega * r
    p = pf[RHO] * pf[DISK_AREA] * vt * vt
    mu = v_h / vt
    lam = (v_c + v) / vt
    mu2 = mu * mu
    ct = sa * ((1.0 / 6.0 + 0.25 * mu2) * th0 - (1.0 + mu2) * thtw / 8.0 - 0.25 * lam)
    ch = sa * (mu * cd / (4.0 * a) + 0.25 * lam * mu * (th0 - 0.5 * thtw))
    cq = sa * ((1.0 + mu2) * cd / (8.0 * a) + lam * (th0 / 6.0 - thtw / 8.0 - 0.25 * lam))
    cr = sa * mu * (th0 / 6.0 - thtw / 8.0 - lam / 8.0)
    return ct * p, ch * p, cq * p * r, cr * p * r, v, slope


@nb.njit(**_JIT)
def _ground_factor(height, r, v_h, v):
    if height > 3.0 * r:
        return 1.0
    z = max(height, 0.5 * r)
    e = r / (4.0 * z)
    den = v * v + v_h * v_h
    share = v * v / den if den > 0.0 else 1.0
    return 1.0 / (1.0 - e * e * share)


@nb.njit(**_JIT)
def _deriv(x, u, pf, v_warm, n_iter, tol, slopes, slope_mode, dx, v_out, aux):
    """State derivative dx (25,) of MODEL_SPEC 3.2 / 4.1; v_out (4,) solved inflow; aux (N_AUX,).

    slopes (4,): inflow chord slopes dF/dv, read (SLOPE_GIVEN) or written (other modes).
    """
    # attitude
    qn = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    qw = x[6] / qn
    qx = x[7] / qn
    qy = x[8] / qn
    qz = x[9] / qn
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qw * qz)
    r02 = 2.0 * (qx * qz + qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    wx = x[10]
    wy = x[11]
    wz = x[12]
    # air-relative velocity in body axes: R^T (v - wind)
    ax = x[3] - pf[WIND]
    ay = x[4] - pf[WIND + 1]
    az = x[5] - pf[WIND + 2]
    vbx = r00 * ax + r10 * ay + r20 * az
    vby = r01 * ax + r11 * ay + r21 * az
    vbz = r02 * ax + r12 * ay + r22 * az

    descent = pf[FLAG_DESCENT] > 0.5
    ground = pf[FLAG_GROUND] > 0.5
    hub = pf[FLAG_HUB] > 0.5
    rolling = pf[FLAG_ROLLING] > 0.5
    gyro = pf[FLAG_GYRO] > 0.5
    rad = pf[RADIUS]
    kemf = pf[KM] * pf[GEAR]
    ktq = pf[ETA] * pf[GEAR] * pf[KM]
    jr = pf[J_ROTOR]

    fx = 0.0
    fy = 0.0
    fz = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    h_r = 0.0
    react = 0.0
    for i in range(4):
        px = pf[ROTOR_POS + 3 * i]
        py = pf[ROTOR_POS + 3 * i + 1]
        pz = pf[ROTOR_POS + 3 * i + 2]
        s = pf[SPIN + i]
        om = x[13 + i]
        # hub velocity v_b + omega x r_i
        hvx = vbx + (wy * pz - wz * py)
        hvy = vby + (wz * px - wx * pz)
        v_c = vbz + (wx * py - wy * px)
        v_h = math.sqrt(hvx * hvx + hvy * hvy)
        if v_h > 1e-6:
            hhx = hvx / v_h
            hhy = hvy / v_h
        else:
            hhx = 0.0
            hhy = 0.0
        t, hf, q, rm, v, sl = rotor_loads_nb(pf, om, v_c, v_h, v_warm[i], descent, n_iter, tol,
                                             slopes[i], slope_mode)
        slopes[i] = sl
        v_out[i] = v
        kge = 1.0
        if ground:
            height = x[2] + r20 * px + r21 * py + r22 * pz
            kge = _ground_factor(height, rad, v_h, v)
        tz = pf[K_SCALE + i] * kge * t
        if not hub:
            hf_eff = 0.0
        else:
            hf_eff = hf
        fix = -hf_eff * hhx
        fiy = -hf_eff * hhy
        fx += fix
        fy += fiy
        fz += tz
        # lever moment r_i x F_i, drag torque, rolling moment
        mx += py * tz - pz * fiy
        my += pz * fix - px * tz
        mz += px * fiy - py * fix - s * q
        if rolling:
            mx -= s * rm * hhx
            my -= s * rm * hhy
        # DC motor
        cur = (u[i] - kemf * om) / pf[R_ARM]
        omd = (ktq * cur - q) / jr
        if om <= 0.0 and omd < 0.0:
            omd = 0.0
        pw = u[i] * cur
        if pw < 0.0:
            pw = 0.0
        dx[13 + i] = omd
        dx[17 + i] = pw
        dx[21 + i] = 0.0
        h_r += s * om
        react += s * omd
        aux[AUX_THRUST + i] = tz
        aux[AUX_HUB + i] = hf
        aux[AUX_DRAG_TORQUE + i] = q
        aux[AUX_ROLLING + i] = rm
        aux[AUX_CURRENT + i] = cur
        aux[AUX_POWER + i] = pw
        aux[AUX_KGE + i] = kge
        aux[AUX_VIND + i] = v
        aux[AUX_OMEGA_DOT + i] = omd
        aux[AUX_VC + i] = v_c
        aux[AUX_VH + i] = v_h
    # body drag
    if pf[FLAG_BODY_DRAG] > 0.5:
        kd = -0.5 * pf[RHO] * pf[BODY_CDA]
        fx += kd * vbx * abs(vbx)
        fy += kd * vby * abs(vby)
        fz += kd * vbz * abs(vbz)
    # rotor gyroscopic moment -omega x (h_r e_z) and reaction -J_r sum(s dOmega) e_z
    if gyro:
        h_r *= jr
        mx -= wy * h_r
        my += wx * h_r
        mz -= jr * react
    ixx = pf[IXX]
    iyy = pf[IYY]
    izz = pf[IZZ]
    dx[10] = (mx - (wy * izz * wz - wz * iyy * wy)) / ixx
    dx[11] = (my - (wz * ixx * wx - wx * izz * wz)) / iyy
    dx[12] = (mz - (wx * iyy * wy - wy * ixx * wx)) / izz
    # translation, world frame
    m = pf[MASS]
    g = pf[GRAVITY]
    awx = (r00 * fx + r01 * fy + r02 * fz) / m
    awy = (r10 * fx + r11 * fy + r12 * fz) / m
    awz = (r20 * fx + r21 * fy + r22 * fz) / m - g
    normal = 0.0
    if x[2] <= 0.0 and x[5] <= 0.0 and awz < 0.0:
        normal = -m * awz      # ground reaction while resting (MODEL_SPEC 3.4, [PROP])
        awz = 0.0
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = awx
    dx[4] = awy
    dx[5] = awz
    # quaternion kinematics q_dot = 0.5 q (x) (0, omega), on the unnormalised stage quaternion
    w0 = x[6]
    x0 = x[7]
    y0 = x[8]
    z0 = x[9]
    dx[6] = 0.5 * (-x0 * wx - y0 * wy - z0 * wz)
    dx[7] = 0.5 * (w0 * wx + y0 * wz - z0 * wy)
    dx[8] = 0.5 * (w0 * wy - x0 * wz + z0 * wx)
    dx[9] = 0.5 * (w0 * wz + x0 * wy - y0 * wx)
    aux[AUX_FORCE_B] = fx
    aux[AUX_FORCE_B + 1] = fy
    aux[AUX_FORCE_B + 2] = fz
    aux[AUX_TORQUE_B] = mx
    aux[AUX_TORQUE_B + 1] = my
    aux[AUX_TORQUE_B + 2] = mz
    nbz = normal / m
    aux[AUX_SPEC_FORCE_B] = fx / m + r20 * nbz
    aux[AUX_SPEC_FORCE_B + 1] = fy / m + r21 * nbz
    aux[AUX_SPEC_FORCE_B + 2] = fz / m + r22 * nbz
    aux[AUX_CONTACT_N] = normal


@nb.njit(**_JIT)
def _clamp_voltages(u_in, u_max, u):
    for i in range(4):
        ui = u_in[i]
        if not (ui > 0.0):      # also maps NaN to 0 V (motor off)
            ui = 0.0
        elif ui > u_max:
            ui = u_max
        u[i] = ui


@nb.njit(**_JIT)
def _rk4_inplace(x, u, dt, pf, xo, k1, k2, k3, k4, xt, va, vb, aux, sl):
    n_iter = int(pf[N_INFLOW_ITER])
    for i in range(4):
        va[i] = x[21 + i]
    # inflow chord slope estimated once per step (stage 1), reused in stages 2-4
    _deriv(x, u, pf, va, n_iter, 0.0, sl, SLOPE_ONCE, k1, vb, aux)
    h = 0.5 * dt
    for j in range(25):
        xt[j] = x[j] + h * k1[j]
    _deriv(xt, u, pf, vb, n_iter, 0.0, sl, SLOPE_GIVEN, k2, va, aux)
    for j in range(25):
        xt[j] = x[j] + h * k2[j]
    _deriv(xt, u, pf, va, n_iter, 0.0, sl, SLOPE_GIVEN, k3, vb, aux)
    for j in range(25):
        xt[j] = x[j] + dt * k3[j]
    _deriv(xt, u, pf, vb, n_iter, 0.0, sl, SLOPE_GIVEN, k4, va, aux)
    c = dt / 6.0
    for j in range(25):
        xo[j] = x[j] + c * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    for i in range(4):
        xo[21 + i] = va[i]                      # inflow of the last stage = warm start
        if xo[13 + i] < 0.0:
            xo[13 + i] = 0.0
    qn = math.sqrt(xo[6] * xo[6] + xo[7] * xo[7] + xo[8] * xo[8] + xo[9] * xo[9])
    for j in range(6, 10):
        xo[j] /= qn
    if xo[2] < 0.0:                             # ground contact projection (MODEL_SPEC 3.4)
        xo[2] = 0.0
        if xo[5] < 0.0:
            xo[5] = 0.0
        xo[3] *= 0.5
        xo[4] *= 0.5


@nb.njit(**_JIT)
def rk4_step(x, u_in, dt, pf):
    """One RK4 step. x (25,), u_in (4,) volts (clamped to [0, U_max], NaN -> 0), dt s, pf (N_PF,).

    Returns:
        new state (25,).
    """
    xo = np.empty(25)
    w = np.empty(_N_WORK)          # one scratch allocation: u, k1..k4, x_tmp, v_a, v_b, aux
    u = w[0:4]
    _clamp_voltages(u_in, pf[U_MAX], u)
    _rk4_inplace(x, u, dt, pf, xo, w[4:29], w[29:54], w[54:79], w[79:104], w[104:129],
                 w[129:133], w[133:137], w[137:137 + N_AUX], w[137 + N_AUX:141 + N_AUX])
    return xo


@nb.njit(**_JIT)
def rk4_steps_hold(x, u_in, dt, pf, n_steps):
    """n_steps RK4 steps with the voltages held; returns the final state (25,)."""
    w = np.empty(_N_WORK)
    u = w[0:4]
    _clamp_voltages(u_in, pf[U_MAX], u)
    xa = x.copy()
    xb = np.empty(25)
    for _ in range(n_steps):
        _rk4_inplace(xa, u, dt, pf, xb, w[4:29], w[29:54], w[54:79], w[79:104], w[104:129],
                     w[129:133], w[133:137], w[137:137 + N_AUX], w[137 + N_AUX:141 + N_AUX])
        xa, xb = xb, xa
    return xa


@nb.njit(**_JIT)
def evaluate(x, u_in, pf, n_iter, tol):
    """Derivative and outputs at a state: returns (dx (25,), v_ind (4,), aux (N_AUX,))."""
    u = np.empty(4)
    _clamp_voltages(u_in, pf[U_MAX], u)
    dx = np.empty(25)
    v_out = np.empty(4)
    aux = np.empty(N_AUX)
    slopes = np.full(4, -1.0)
    _deriv(x, u, pf, x[21:25].copy(), n_iter, tol, slopes, SLOPE_EVERY, dx, v_out, aux)
    return dx, v_out, aux
