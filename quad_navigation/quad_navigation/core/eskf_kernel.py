"""Compiled (numba) twin of ``eskf.predict`` / ``eskf.update``, in place on flat float64 arrays.

Same equations and layouts as ``eskf.py`` (see its docstring); scalar 3-vector code plus dense
16 x 16 products. No fastmath: deterministic, equal to the numpy reference to rounding
(tests/unit/quad_navigation/test_estimator.py). ``cache=True`` writes the compiled code to
NUMBA_CACHE_DIR on first use (a few seconds), later processes load it.
"""
import math

import numba as nb
import numpy as np

__all__ = ['predict_inplace', 'predict_store', 'update_inplace']

_JIT = dict(cache=True, nogil=True, error_model='numpy')
FLUSH_BELOW = 1e-150        # covariance entries smaller than this are set to 0


@nb.njit(**_JIT)
def _rot(qw, qx, qy, qz, r):
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw /= n
    qx /= n
    qy /= n
    qz /= n
    r[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    r[0, 1] = 2.0 * (qx * qy - qw * qz)
    r[0, 2] = 2.0 * (qx * qz + qw * qy)
    r[1, 0] = 2.0 * (qx * qy + qw * qz)
    r[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    r[1, 2] = 2.0 * (qy * qz - qw * qx)
    r[2, 0] = 2.0 * (qx * qz - qw * qy)
    r[2, 1] = 2.0 * (qy * qz + qw * qx)
    r[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)


@nb.njit(**_JIT)
def _add_block_product(out, src, blocks, rows, cols, right):
    """out += E src (``right`` false) or out += src E^T (true), E the block-sparse 16 x 16
    matrix of the 3 x 3 ``blocks`` at (rows[b], cols[b]); zero entries are skipped."""
    for b in range(blocks.shape[0]):
        r0 = rows[b]
        c0 = cols[b]
        for i in range(3):
            for k in range(3):
                e = blocks[b, i, k]
                if e != 0.0:
                    if right:
                        for j in range(16):
                            out[j, r0 + i] += src[j, c0 + k] * e
                    else:
                        for j in range(16):
                            out[r0 + i, j] += e * src[c0 + k, j]


@nb.njit(**_JIT)
def _exp(tx, ty, tz):
    a = math.sqrt(tx * tx + ty * ty + tz * tz)
    if a < 1e-12:
        n = math.sqrt(1.0 + 0.25 * a * a)
        return 1.0 / n, 0.5 * tx / n, 0.5 * ty / n, 0.5 * tz / n
    s = math.sin(0.5 * a) / a
    return math.cos(0.5 * a), s * tx, s * ty, s * tz


@nb.njit(**_JIT)
def _mul(pw, px, py, pz, qw, qx, qy, qz):
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


@nb.njit(**_JIT)
def _store_flushed(src, dst):
    """dst = src with entries below FLUSH_BELOW in magnitude set to 0 (no subnormal numbers:
    they made the products 5x slower once cross-covariances decayed towards 1e-308)."""
    for i in range(16):
        for j in range(16):
            v = src[i, j]
            dst[i, j] = v if abs(v) >= FLUSH_BELOW else 0.0


@nb.njit(**_JIT)
def predict_inplace(xn, p_cov, gyro_prev, gyro, accel, dt, noise_psd, g):
    """eskf.predict in place: xn (17,), p_cov (16, 16) are overwritten."""
    wx = 0.5 * (gyro_prev[0] + gyro[0]) - xn[10]
    wy = 0.5 * (gyro_prev[1] + gyro[1]) - xn[11]
    wz = 0.5 * (gyro_prev[2] + gyro[2]) - xn[12]
    ax = accel[0] - xn[13]
    ay = accel[1] - xn[14]
    az = accel[2] - xn[15]
    qw, qx, qy, qz = xn[6], xn[7], xn[8], xn[9]
    hw, hx, hy, hz = _exp(0.5 * dt * wx, 0.5 * dt * wy, 0.5 * dt * wz)
    mw, mx, my, mz = _mul(qw, qx, qy, qz, hw, hx, hy, hz)
    r = np.empty((3, 3))
    _rot(mw, mx, my, mz, r)
    accx = r[0, 0] * ax + r[0, 1] * ay + r[0, 2] * az
    accy = r[1, 0] * ax + r[1, 1] * ay + r[1, 2] * az
    accz = r[2, 0] * ax + r[2, 1] * ay + r[2, 2] * az - g
    h2 = 0.5 * dt * dt
    vx, vy, vz = xn[3], xn[4], xn[5]
    xn[0] += vx * dt + accx * h2
    xn[1] += vy * dt + accy * h2
    xn[2] += vz * dt + accz * h2
    xn[3] = vx + accx * dt
    xn[4] = vy + accy * dt
    xn[5] = vz + accz * dt
    dw, dx_, dy, dz = _exp(dt * wx, dt * wy, dt * wz)
    nw, nx, ny, nz = _mul(qw, qx, qy, qz, dw, dx_, dy, dz)
    nn = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    xn[6] = nw / nn
    xn[7] = nx / nn
    xn[8] = ny / nn
    xn[9] = nz / nn
    # F = I + E with E block-sparse (7 blocks of 3 x 3, eskf.py): P' = F P F^T + Q computed as
    # A = P + E P, P' = A + A E^T (2 x 1008 multiply-adds instead of 2 x 4096 dense)
    rd = np.empty((3, 3))
    _rot(dw, dx_, dy, dz, rd)
    blocks = np.zeros((7, 3, 3))
    rows = (0, 0, 0, 3, 3, 6, 6)
    cols = (3, 6, 12, 6, 12, 6, 9)
    for i in range(3):
        blocks[0, i, i] = dt
        blocks[6, i, i] = -dt
        for j in range(3):
            rai = 0.0
            if j == 0:
                rai = r[i, 1] * az - r[i, 2] * ay
            elif j == 1:
                rai = r[i, 2] * ax - r[i, 0] * az
            else:
                rai = r[i, 0] * ay - r[i, 1] * ax
            blocks[1, i, j] = -rai * h2
            blocks[2, i, j] = -r[i, j] * h2
            blocks[3, i, j] = -rai * dt
            blocks[4, i, j] = -r[i, j] * dt
            blocks[5, i, j] = rd[j, i] - (1.0 if i == j else 0.0)
    a = p_cov.copy()
    _add_block_product(a, p_cov, blocks, rows, cols, False)     # A = P + E P
    pn = a.copy()
    _add_block_product(pn, a, blocks, rows, cols, True)         # P' = A + A E^T
    for i in range(16):
        if i < 3 or i > 5:
            pn[i, i] += noise_psd[i] * dt
    # velocity noise in the world frame: R diag(N_a^2) R^T dt
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += r[i, k] * noise_psd[3 + k] * r[j, k]
            pn[3 + i, 3 + j] += s * dt
    _store_flushed(pn, p_cov)


@nb.njit(**_JIT)
def predict_store(xn, p_cov, gyro_prev, gyro, accel, dt, noise_psd, g, hist_x, hist_i):
    """predict_inplace, then hist_x[hist_i, :] = xn[0:10] (the estimator's delay history)."""
    predict_inplace(xn, p_cov, gyro_prev, gyro, accel, dt, noise_psd, g)
    for j in range(10):
        hist_x[hist_i, j] = xn[j]


@nb.njit(**_JIT)
def update_inplace(xn, p_cov, y, h, r_meas, gate):
    """eskf.update in place; returns (nis, accepted). Unchanged state when rejected.

    For m <= 4 rows: S is inverted by Gauss-Jordan in place, and the Joseph form
    (I - K H) P (I - K H)^T + K R K^T is evaluated as P - K (H P) - (H P)^T K^T + K S K^T (the
    same expression expanded, for any K), 3 x 16 x 16 x m multiply-adds.
    """
    m = y.shape[0]
    ph = np.zeros((16, m))                 # P H^T
    for i in range(16):
        for j in range(m):
            acc = 0.0
            for k in range(16):
                hv = h[j, k]
                if hv != 0.0:
                    acc += p_cov[i, k] * hv
            ph[i, j] = acc
    s = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            acc = r_meas[i, j]
            for k in range(16):
                hv = h[i, k]
                if hv != 0.0:
                    acc += hv * ph[k, j]
            s[i, j] = acc
    # Gauss-Jordan inverse of S (symmetric positive definite: no pivoting needed)
    a = s.copy()
    s_inv = np.eye(m)
    for c in range(m):
        piv = a[c, c]
        if not piv > 0.0:
            return math.inf, False
        for j in range(m):
            a[c, j] /= piv
            s_inv[c, j] /= piv
        for i in range(m):
            if i != c:
                f = a[i, c]
                if f != 0.0:
                    for j in range(m):
                        a[i, j] -= f * a[c, j]
                        s_inv[i, j] -= f * s_inv[c, j]
    nis = 0.0
    for i in range(m):
        for j in range(m):
            nis += y[i] * s_inv[i, j] * y[j]
    if not nis <= gate:
        return nis, False
    k = ph @ s_inv                         # (16, m)
    dx = k @ y
    ks = k @ s                             # (16, m)
    pn = np.empty((16, 16))
    for i in range(16):
        for j in range(i, 16):
            acc = p_cov[i, j]
            for c in range(m):
                acc += -k[i, c] * ph[j, c] - ph[i, c] * k[j, c] + ks[i, c] * k[j, c]
            pn[i, j] = acc
            pn[j, i] = acc
    for i in range(6):
        xn[i] += dx[i]
    dw, dx_, dy, dz = _exp(dx[6], dx[7], dx[8])
    nw, nx, ny, nz = _mul(xn[6], xn[7], xn[8], xn[9], dw, dx_, dy, dz)
    nn = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    xn[6] = nw / nn
    xn[7] = nx / nn
    xn[8] = ny / nn
    xn[9] = nz / nn
    for i in range(7):
        xn[10 + i] += dx[9 + i]
    # reset P <- G P G^T, G = I except the attitude block I - [dtheta/2]x
    hx, hy, hz = 0.5 * dx[6], 0.5 * dx[7], 0.5 * dx[8]
    g = np.array([[1.0, hz, -hy], [-hz, 1.0, hx], [hy, -hx, 1.0]])
    t = pn.copy()                          # rows 6:9 <- G33 rows
    for i in range(3):
        for j in range(16):
            t[6 + i, j] = g[i, 0] * pn[6, j] + g[i, 1] * pn[7, j] + g[i, 2] * pn[8, j]
    out = t.copy()                         # columns 6:9 <- ... G33^T
    for i in range(16):
        for j in range(3):
            out[i, 6 + j] = t[i, 6] * g[j, 0] + t[i, 7] * g[j, 1] + t[i, 8] * g[j, 2]
    for i in range(16):
        for j in range(i + 1, 16):
            v = 0.5 * (out[i, j] + out[j, i])
            out[i, j] = v
            out[j, i] = v
    _store_flushed(out, p_cov)
    return nis, True
