"""Plain numpy reference of the plant equations (backend='numpy'), MODEL_SPEC sections 2-4.

Written with vectors and matrices (np.cross, R @ v) and the per-rotor functions of ``rotor.py``;
``kernel.py`` is the scalar compiled twin. Slow (about 1 ms per step) but easy to read; the tests
check that both backends give the same trajectories.
"""
import numpy as np

from . import layout as L
from .rotation import rotation_matrix
from .rotor import (ground_effect_factor, rotor_loads_pf, SLOPE_EVERY, SLOPE_GIVEN,  # noqa: I100
                    SLOPE_ONCE)

__all__ = ['derivative', 'rk4_step', 'clamp_voltages']

E_Z = np.array([0.0, 0.0, 1.0])


def clamp_voltages(u_v, u_max_v) -> np.ndarray:
    """Clamp (4,) voltages to [0, U_max]; NaN -> 0 V (motor off)."""
    u = np.asarray(u_v, dtype=float).reshape(4)
    u = np.where(u > 0.0, u, 0.0)
    return np.minimum(u, u_max_v)


def derivative(x, u, pf, v_warm, n_iter, tol, slopes=None, slope_mode=SLOPE_EVERY):
    """State derivative (MODEL_SPEC 3.2, 4.1).

    Args:
        x: (25,) state (layout in state.py). u: (4,) clamped voltages, V. pf: (N_PF,) packed
        parameters. v_warm: (4,) inflow warm start, m/s. n_iter, tol: inflow iteration control.
        slopes: (4,) inflow chord slopes (used with SLOPE_GIVEN). slope_mode: see rotor.py.

    Returns:
        dx (25,), v_ind (4,) m/s, aux (N_AUX,) outputs (indices in layout.AUX_*),
        slopes (4,) used.
    """
    p, v, q, w, om = x[0:3], x[3:6], x[6:10], x[10:13], x[13:17]
    rot = rotation_matrix(q)
    pos = pf[L.ROTOR_POS:L.ROTOR_POS + 12].reshape(4, 3)
    spin = pf[L.SPIN:L.SPIN + 4]
    kscale = pf[L.K_SCALE:L.K_SCALE + 4]
    wind = pf[L.WIND:L.WIND + 3]
    descent = pf[L.FLAG_DESCENT] > 0.5
    v_b = rot.T @ (v - wind)                                  # air-relative, body
    hub_v = v_b[None, :] + np.cross(w[None, :], pos)          # (4, 3) hub velocities, body
    v_c = hub_v[:, 2]
    v_h = np.hypot(hub_v[:, 0], hub_v[:, 1])
    h_hat = np.zeros((4, 3))
    moving = v_h > 1e-6
    h_hat[moving, 0] = hub_v[moving, 0] / v_h[moving]
    h_hat[moving, 1] = hub_v[moving, 1] / v_h[moving]

    if slopes is None:
        slopes = -np.ones(4)
    loads = np.array([rotor_loads_pf(pf, om[i], v_c[i], v_h[i], v_warm[i], descent, n_iter, tol,
                                     slopes[i], slope_mode)
                      for i in range(4)], dtype=float)
    t, hf, qd, rm, vind = loads[:, 0], loads[:, 1], loads[:, 2], loads[:, 3], loads[:, 4]
    if pf[L.FLAG_GROUND] > 0.5:
        heights = p[2] + pos @ rot[2, :]
        kge = np.array([ground_effect_factor(heights[i], pf[L.RADIUS], v_h[i], vind[i])
                        for i in range(4)])
    else:
        kge = np.ones(4)
    thrust = kscale * kge * t
    hub_used = hf if pf[L.FLAG_HUB] > 0.5 else np.zeros(4)
    f_rot = thrust[:, None] * E_Z[None, :] - hub_used[:, None] * h_hat      # (4, 3) F_i
    torque = np.sum(np.cross(pos, f_rot), axis=0) - np.sum(spin * qd) * E_Z
    if pf[L.FLAG_ROLLING] > 0.5:
        torque = torque - np.sum((spin * rm)[:, None] * h_hat, axis=0)

    kemf = pf[L.KM] * pf[L.GEAR]
    current = (u - kemf * om) / pf[L.R_ARM]
    om_dot = (pf[L.ETA] * pf[L.GEAR] * pf[L.KM] * current - qd) / pf[L.J_ROTOR]
    om_dot = np.where((om <= 0.0) & (om_dot < 0.0), 0.0, om_dot)
    power = np.maximum(u * current, 0.0)

    force = f_rot.sum(axis=0)
    if pf[L.FLAG_BODY_DRAG] > 0.5:
        force = force - 0.5 * pf[L.RHO] * pf[L.BODY_CDA] * v_b * np.abs(v_b)
    if pf[L.FLAG_GYRO] > 0.5:
        h_r = pf[L.J_ROTOR] * np.sum(spin * om)
        torque = torque - np.cross(w, h_r * E_Z) - pf[L.J_ROTOR] * np.sum(spin * om_dot) * E_Z
    inertia = np.array([pf[L.IXX], pf[L.IYY], pf[L.IZZ]])
    w_dot = (torque - np.cross(w, inertia * w)) / inertia

    m = pf[L.MASS]
    acc = rot @ force / m - pf[L.GRAVITY] * E_Z
    normal = 0.0
    if p[2] <= 0.0 and v[2] <= 0.0 and acc[2] < 0.0:
        normal = -m * acc[2]
        acc[2] = 0.0
    q_dot = 0.5 * np.array([-q[1:] @ w,
                            q[0] * w[0] + q[2] * w[2] - q[3] * w[1],
                            q[0] * w[1] - q[1] * w[2] + q[3] * w[0],
                            q[0] * w[2] + q[1] * w[1] - q[2] * w[0]])
    dx = np.concatenate([v, acc, q_dot, w_dot, om_dot, power, np.zeros(4)])
    aux = np.zeros(L.N_AUX)
    aux[L.AUX_THRUST:L.AUX_THRUST + 4] = thrust
    aux[L.AUX_HUB:L.AUX_HUB + 4] = hf
    aux[L.AUX_DRAG_TORQUE:L.AUX_DRAG_TORQUE + 4] = qd
    aux[L.AUX_ROLLING:L.AUX_ROLLING + 4] = rm
    aux[L.AUX_CURRENT:L.AUX_CURRENT + 4] = current
    aux[L.AUX_POWER:L.AUX_POWER + 4] = power
    aux[L.AUX_KGE:L.AUX_KGE + 4] = kge
    aux[L.AUX_VIND:L.AUX_VIND + 4] = vind
    aux[L.AUX_OMEGA_DOT:L.AUX_OMEGA_DOT + 4] = om_dot
    aux[L.AUX_VC:L.AUX_VC + 4] = v_c
    aux[L.AUX_VH:L.AUX_VH + 4] = v_h
    aux[L.AUX_FORCE_B:L.AUX_FORCE_B + 3] = force
    aux[L.AUX_TORQUE_B:L.AUX_TORQUE_B + 3] = torque
    aux[L.AUX_SPEC_FORCE_B:L.AUX_SPEC_FORCE_B + 3] = force / m + rot.T @ (normal / m * E_Z)
    aux[L.AUX_CONTACT_N] = normal
    return dx, vind, aux, loads[:, 7].copy()


def rk4_step(x, u_v, dt_s, pf):
    """One RK4 step, same scheme as kernel.rk4_step (inflow warm start chained through stages).

    Args:
        x: (25,) state. u_v: (4,) voltages (clamped here). dt_s: step, s. pf: packed parameters.

    Returns:
        new state (25,).
    """
    x = np.asarray(x, dtype=float)
    u = clamp_voltages(u_v, pf[L.U_MAX])
    n_iter = int(pf[L.N_INFLOW_ITER])
    k1, v1, _, sl = derivative(x, u, pf, x[21:25], n_iter, 0.0, None, SLOPE_ONCE)
    k2, v2, _, _ = derivative(x + 0.5 * dt_s * k1, u, pf, v1, n_iter, 0.0, sl, SLOPE_GIVEN)
    k3, v3, _, _ = derivative(x + 0.5 * dt_s * k2, u, pf, v2, n_iter, 0.0, sl, SLOPE_GIVEN)
    k4, v4, _, _ = derivative(x + dt_s * k3, u, pf, v3, n_iter, 0.0, sl, SLOPE_GIVEN)
    xo = x + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    xo[21:25] = v4
    xo[13:17] = np.maximum(xo[13:17], 0.0)
    xo[6:10] /= np.linalg.norm(xo[6:10])
    if xo[2] < 0.0:
        xo[2] = 0.0
        xo[5] = max(xo[5], 0.0)
        xo[3:5] *= 0.5
    return xo
