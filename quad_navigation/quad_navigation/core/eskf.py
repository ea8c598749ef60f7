"""Error-state Kalman filter equations, plain numpy reference (docs/estimation.md).

Nominal state ``xn`` (17,), error state (16,), the only definition of both layouts:

======  =======  ======  =========================================================
xn      error    name    content
======  =======  ======  =========================================================
0:3     0:3      p       position, world ENU, m
3:6     3:6      v       velocity, world ENU, m/s
6:10    6:9      q       attitude [w, x, y, z], IMU frame -> world; error dtheta in the
                         IMU frame: q_true = q (x) Exp(dtheta) (local, multiplicative)
10:13   9:12     b_g     gyro bias, rad/s
13:16   12:15    b_a     accelerometer bias, m/s^2
16      15       b_h     barometer bias, m
======  =======  ======  =========================================================

Prediction from one IMU sample to the next (dt, gyro omega_m at the sample time, accel a_m the
mean specific force over the interval; Sola, *Quaternion kinematics for the error-state Kalman
filter*, 2017, sec. 5-7)::

    w = (omega_m,k-1 + omega_m,k) / 2 - b_g          a = a_m - b_a
    R = R(q (x) Exp(w dt / 2))                        (midpoint attitude)
    acc = R a - g e_z
    p <- p + v dt + acc dt^2 / 2,   v <- v + acc dt,   q <- q (x) Exp(w dt)
    F = I + [dp/dv = I dt, dp/dtheta = -R[a]x dt^2/2, dp/db_a = -R dt^2/2,
             dv/dtheta = -R[a]x dt, dv/db_a = -R dt,
             dtheta/dtheta = Exp(w dt)^T - I, dtheta/db_g = -I dt]
    P <- F P F^T + Q,  Q = diag(0, R N_a^2 R^T dt, N_g^2 dt, K_g^2 dt, K_a^2 dt, K_h^2 dt)

Update with a residual y (m,), Jacobian H (m, 16) and noise R_m: S = H P H^T + R_m,
NIS = y^T S^-1 y, rejected when NIS exceeds the gate; otherwise K = P H^T S^-1, dx = K y,
Joseph form P <- (I - K H) P (I - K H)^T + K R_m K^T, injection into the nominal state and the
reset P <- G P G^T with G = blockdiag(I, I, I - [dtheta/2]x, I, I, 1).
``eskf_kernel.py`` is the compiled twin; the tests compare them.
"""
from __future__ import annotations

import numpy as np

from quad_plant.core.rotation import (quat_exp, quat_multiply as quat_mul, quat_yaw as yaw_of,
                                     rotation_matrix as quat_rot, skew)

__all__ = ['N_NOMINAL', 'N_ERROR', 'quat_exp', 'quat_mul', 'quat_rot', 'skew', 'predict',
           'update', 'yaw_jacobian', 'range_jacobian', 'yaw_of']

N_NOMINAL = 17
N_ERROR = 16
E_Z = np.array([0.0, 0.0, 1.0])


FLUSH_BELOW = 1e-150       # covariance entries below this magnitude are set to 0 (no subnormals)


def _flush(p: np.ndarray) -> np.ndarray:
    p[np.abs(p) < FLUSH_BELOW] = 0.0
    return p


def predict(xn, p_cov, gyro_prev, gyro, accel, dt_s, noise_psd, gravity_m_s2):
    """One prediction step (module docstring).

    Args:
        xn: (17,) nominal state. p_cov: (16, 16) error covariance.
        gyro_prev, gyro: (3,) gyro samples at the start and end of the interval, rad/s.
        accel: (3,) mean specific force over the interval, m/s^2.
        dt_s: interval, s.
        noise_psd: (16,) continuous noise densities squared per error state:
            [0 x 3, N_a^2 (3, IMU axes), N_g^2 (3), K_g^2 (3), K_a^2 (3), K_h^2].
        gravity_m_s2: g.

    Returns:
        (xn (17,), P (16, 16)) new arrays.
    """
    xn = np.asarray(xn, dtype=float)
    p, v, q = xn[0:3], xn[3:6], xn[6:10]
    w = 0.5 * (np.asarray(gyro_prev) + np.asarray(gyro)) - xn[10:13]
    a = np.asarray(accel) - xn[13:16]
    dq = quat_exp(w * dt_s)
    r = quat_rot(quat_mul(q, quat_exp(0.5 * dt_s * w)))
    acc = r @ a - gravity_m_s2 * E_Z
    out = xn.copy()
    out[0:3] = p + v * dt_s + 0.5 * acc * dt_s * dt_s
    out[3:6] = v + acc * dt_s
    qn = quat_mul(q, dq)
    out[6:10] = qn / np.linalg.norm(qn)
    f = np.eye(16)
    ra = r @ skew(a)
    f[0:3, 3:6] = np.eye(3) * dt_s
    f[0:3, 6:9] = -0.5 * ra * dt_s * dt_s
    f[0:3, 12:15] = -0.5 * r * dt_s * dt_s
    f[3:6, 6:9] = -ra * dt_s
    f[3:6, 12:15] = -r * dt_s
    f[6:9, 6:9] = quat_rot(dq).T
    f[6:9, 9:12] = -np.eye(3) * dt_s
    qd = np.diag(np.asarray(noise_psd, dtype=float) * dt_s)
    qd[3:6, 3:6] = r @ qd[3:6, 3:6] @ r.T
    return out, _flush(f @ p_cov @ f.T + qd)


def update(xn, p_cov, y, h, r_meas, gate):
    """Gated measurement update (module docstring).

    Args:
        xn: (17,) nominal state. p_cov: (16, 16). y: (m,) residual z - h(x). h: (m, 16).
        r_meas: (m, m) measurement covariance. gate: NIS threshold.

    Returns:
        (xn, P, nis, accepted): the state and covariance unchanged when rejected.
    """
    y = np.asarray(y, dtype=float)
    h = np.asarray(h, dtype=float)
    s = h @ p_cov @ h.T + r_meas
    nis = float(y @ np.linalg.solve(s, y))
    if not nis <= gate:
        return np.asarray(xn, dtype=float).copy(), p_cov.copy(), nis, False
    k = p_cov @ h.T @ np.linalg.inv(s)
    dx = k @ y
    ikh = np.eye(16) - k @ h
    pn = ikh @ p_cov @ ikh.T + k @ r_meas @ k.T
    out = np.asarray(xn, dtype=float).copy()
    out[0:6] += dx[0:6]
    qn = quat_mul(out[6:10], quat_exp(dx[6:9]))
    out[6:10] = qn / np.linalg.norm(qn)
    out[10:17] += dx[9:16]
    g = np.eye(16)
    g[6:9, 6:9] = np.eye(3) - skew(0.5 * dx[6:9])
    pn = g @ pn @ g.T
    return out, _flush(0.5 * (pn + pn.T)), nis, True


def yaw_jacobian(q) -> np.ndarray:
    """d yaw / d dtheta (3,) for the local attitude error (q_true = q (x) Exp(dtheta)).

    With R' = R (I + [dtheta]x): d yaw = [dz (R00 R11 - R10 R01) + dy (R10 R02 - R00 R12)]
    / (R00^2 + R10^2); for a level attitude it is (0, 0, 1).
    """
    r = quat_rot(q)
    den = r[0, 0] ** 2 + r[1, 0] ** 2
    return np.array([0.0, (r[1, 0] * r[0, 2] - r[0, 0] * r[1, 2]) / den,
                     (r[0, 0] * r[1, 1] - r[1, 0] * r[0, 1]) / den])


def range_jacobian(xn) -> tuple:
    """Range finder along -z_B over flat ground: h(x) = p_z / R22 and its Jacobian (16,).

    dR22/d dtheta = (-R21, R20, 0), so dh/d dtheta = (p_z / R22^2) (R21, -R20, 0) and
    dh/dp_z = 1 / R22.
    """
    r = quat_rot(xn[6:10])
    r22 = r[2, 2]
    pz = xn[2]
    jac = np.zeros(16)
    jac[2] = 1.0 / r22
    jac[6] = pz / (r22 * r22) * r[2, 1]
    jac[7] = -pz / (r22 * r22) * r[2, 0]
    return pz / r22, jac
