"""Compiled (numba) IMU sample from two plant states: the batch runner's fast path.

Same numbers as ``sensors.mean_specific_force`` followed by ``ImuModel.sample_arrays`` (the
plain-Python reference; tests/unit/quad_plant/test_plant_sensors.py compares them), in one call
on flat arrays: the gyro reads the body rate of the current state, the accelerometer the mean
specific force since the previous state, both through the misalignment M, plus the bias and
white noise of the sample, clipped to the ranges.
"""
import numba as nb
import numpy as np

__all__ = ['imu_sample_from_states']


@nb.njit(cache=True, nogil=True, error_model='numpy')
def imu_sample_from_states(x_prev, x_now, dt, g, m, add, lim_g, lim_a):
    """(gyro (3,), accel (3,)) from plant states x_prev, x_now (25,) dt apart.

    Args:
        m: (9,) misalignment M row-major (v_sensor = M v_body). add: (6,) bias + white noise of
        this sample (gyro 0:3, accel 3:6). lim_g, lim_a: clipping ranges.
    """
    pw, px, py, pz = x_prev[6], x_prev[7], x_prev[8], x_prev[9]
    cw, cx, cy, cz = x_now[6], x_now[7], x_now[8], x_now[9]
    if pw * cw + px * cx + py * cy + pz * cz < 0.0:
        cw, cx, cy, cz = -cw, -cx, -cy, -cz
    w, x, y, z = pw + cw, px + cx, py + cy, pz + cz
    s2 = 2.0 / (w * w + x * x + y * y + z * z)
    inv = 1.0 / dt
    ax = (x_now[3] - x_prev[3]) * inv
    ay = (x_now[4] - x_prev[4]) * inv
    az = (x_now[5] - x_prev[5]) * inv + g
    fx = ((1.0 - s2 * (y * y + z * z)) * ax + s2 * (x * y + w * z) * ay
          + s2 * (x * z - w * y) * az)
    fy = (s2 * (x * y - w * z) * ax + (1.0 - s2 * (x * x + z * z)) * ay
          + s2 * (y * z + w * x) * az)
    fz = (s2 * (x * z + w * y) * ax + s2 * (y * z - w * x) * ay
          + (1.0 - s2 * (x * x + y * y)) * az)
    wx, wy, wz = x_now[10], x_now[11], x_now[12]
    gyro = np.empty(3)
    acc = np.empty(3)
    for i in range(3):
        gi = m[3 * i] * wx + m[3 * i + 1] * wy + m[3 * i + 2] * wz + add[i]
        ai = m[3 * i] * fx + m[3 * i + 1] * fy + m[3 * i + 2] * fz + add[3 + i]
        gyro[i] = min(max(gi, -lim_g), lim_g)
        acc[i] = min(max(ai, -lim_a), lim_a)
    return gyro, acc
