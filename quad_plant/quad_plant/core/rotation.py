"""Rotations and attitude, the one place: quaternions, ZYX Euler angles, angle wrapping.

Conventions (MODEL_SPEC 1, 3.1; DESIGN conventions): quaternions are [w, x, y, z] and rotate
body FLU -> world ENU; R = Rz(yaw) Ry(pitch) Rx(roll) (ZYX); angles in rad. Euler angles are
outputs only (the plant integrates the quaternion): phi = atan2(R32, R33), theta = -asin(R31),
psi = atan2(R21, R11). Angles are wrapped to (-pi, pi] (MODEL_SPEC 6.2: the yaw error).

Scalar functions serve the per-tick paths (500 Hz angle layer, 100 Hz outer layers);
:func:`euler_zyx_many` and :func:`quat_from_euler_many` are the vectorised forms (scipy's
``Rotation``) for analysis of whole logs. geometry_msgs orders quaternions (x, y, z, w): that
reorder happens only in quad_msgs_tools/convert.py.

Pure numpy/scipy; never imports ROS.
"""
import math
from typing import Sequence

import numpy as np

__all__ = ['rotation_matrix', 'euler_zyx', 'euler_zyx_wxyz', 'quat_from_euler', 'quat_yaw',
           'quat_multiply', 'quat_conjugate', 'quat_normalize', 'quat_rotate', 'quat_exp', 'skew',
           'euler_rate_jacobian', 'wrap_angle', 'wrap_angles', 'tilt_angle', 'tilt_error_body',
           'yaw_frame_to_world', 'world_to_yaw_frame', 'euler_zyx_many', 'quat_from_euler_many',
           'quat_rotate_many']


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion.

    Args:
        q: (4,) quaternion [w, x, y, z] body -> world (normalised here).

    Returns:
        (3, 3) matrix R with v_world = R @ v_body.
    """
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


def euler_zyx(q: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles of a quaternion (MODEL_SPEC 3.1).

    Args:
        q: (4,) quaternion [w, x, y, z] body -> world.

    Returns:
        (roll_rad, pitch_rad, yaw_rad): phi = atan2(R32, R33), theta = -asin(R31),
        psi = atan2(R21, R11). Pitch is in [-pi/2, pi/2].
    """
    r = rotation_matrix(q)
    roll = math.atan2(r[2, 1], r[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    yaw = math.atan2(r[1, 0], r[0, 0])
    return roll, pitch, yaw


def quat_yaw(q: Sequence[float]) -> float:
    """ZYX yaw psi = atan2(R21, R11) of a quaternion [w, x, y, z] [rad] (any norm)."""
    w, x, y, z = (float(v) for v in q)
    n2 = w * w + x * x + y * y + z * z
    return math.atan2(2.0 * (x * y + w * z) / n2, 1.0 - 2.0 * (y * y + z * z) / n2)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Quaternion of ZYX Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll).

    Returns:
        (4,) unit quaternion [w, x, y, z] body -> world.
    """
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p (x) q of two (4,) quaternions [w, x, y, z]."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ])


def quat_exp(theta: Sequence[float]) -> np.ndarray:
    """Exp of a rotation vector theta [rad]: the unit quaternion [w, x, y, z] of a rotation by
    |theta| about theta / |theta| (first-order form, renormalised, below 1e-12 rad)."""
    th = np.asarray(theta, dtype=float)
    a = math.sqrt(float(th @ th))
    if a < 1e-12:
        return np.array([1.0, 0.5 * th[0], 0.5 * th[1], 0.5 * th[2]]) / \
            math.sqrt(1.0 + 0.25 * a * a)
    s = math.sin(0.5 * a) / a
    return np.array([math.cos(0.5 * a), s * th[0], s * th[1], s * th[2]])


def skew(v: Sequence[float]) -> np.ndarray:
    """The cross-product matrix [v]x, (3, 3), with [v]x u = v x u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion), (4,) [w, x, y, z]."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Return q / |q| for a (4,) quaternion (the sign is kept, so trajectories stay continuous)."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)


def quat_rotate(q: np.ndarray, v_b: np.ndarray) -> np.ndarray:
    """Rotate a body vector to the world frame: (3,) -> (3,)."""
    return rotation_matrix(q) @ np.asarray(v_b, dtype=float)


def euler_rate_jacobian(roll_rad: float, pitch_rad: float) -> np.ndarray:
    """J(phi, theta) of MODEL_SPEC 3.3: [phi_dot, theta_dot, psi_dot] = J @ omega_b, (3, 3).

    Singular at pitch = +-pi/2 (use the quaternion for integration).
    """
    sr, cr = math.sin(roll_rad), math.cos(roll_rad)
    tp, cp = math.tan(pitch_rad), math.cos(pitch_rad)
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])


def euler_zyx_wxyz(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """:func:`euler_zyx` on four scalars (no array allocation: the 500 Hz path)."""
    r32 = 2.0 * (qy * qz + qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r31 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r31 = 1.0 if r31 > 1.0 else (-1.0 if r31 < -1.0 else r31)
    return math.atan2(r32, r33), -math.asin(r31), math.atan2(r21, r11)


def wrap_angle(a_rad: float) -> float:
    """An angle wrapped to (-pi, pi] [rad]."""
    w = math.fmod(a_rad + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def wrap_angles(a_rad) -> np.ndarray:
    """:func:`wrap_angle` of an array (same convention, (-pi, pi])."""
    a = np.asarray(a_rad, dtype=float)
    w = np.fmod(a + np.pi, 2.0 * np.pi)
    w = np.where(w <= 0.0, w + 2.0 * np.pi, w)
    return w - np.pi


def tilt_angle(q_wxyz: Sequence[float]) -> float:
    """Angle between body z and world z [rad], in [0, pi] (any yaw)."""
    w, x, y, z = (float(v) for v in q_wxyz)
    n2 = w * w + x * x + y * y + z * z
    s = math.sqrt((x * x + y * y) / n2) if n2 > 0.0 else 0.0
    return 2.0 * math.asin(min(s, 1.0))


def tilt_error_body(q_wxyz: Sequence[float]) -> np.ndarray:
    """Quaternion tilt error: the body-frame rotation vector [rad] that takes body z onto
    world z (roll/pitch only; yaw free). Valid through 90 deg of pitch, unlike Euler errors;
    for small angles it equals (-roll, -pitch, 0).

    Returns:
        (3,) rotation vector in body FLU; its norm is :func:`tilt_angle`; its z is 0.
    """
    w, x, y, z = (float(v) for v in q_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    # world z expressed in body: third row of R, i.e. R^T e_z
    zb = np.array([2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)])
    axis = np.cross(np.array([0.0, 0.0, 1.0]), zb)
    s = float(np.linalg.norm(axis))
    angle = math.atan2(s, float(zb[2]))
    if s < 1e-12:
        if zb[2] > 0.0:
            return np.zeros(3)
        return np.array([0.0, angle, 0.0])   # upside down: any horizontal axis; use pitch
    return axis / s * angle


def world_to_yaw_frame(v_world_xy, yaw_rad: float) -> np.ndarray:
    """A world (ENU) horizontal vector in the yaw-aligned body frame (FLU), (2,)."""
    v = np.asarray(v_world_xy, dtype=float)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def yaw_frame_to_world(v_yaw_xy, yaw_rad: float) -> np.ndarray:
    """The inverse of :func:`world_to_yaw_frame`, (2,)."""
    v = np.asarray(v_yaw_xy, dtype=float)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _scipy_rotations(q_wxyz):
    """scipy Rotations of (N, 4) quaternions [w, x, y, z] and the mask of usable rows (finite,
    nonzero norm); unusable rows stand in as the identity and are set to NaN by the callers."""
    from scipy.spatial.transform import Rotation  # noqa: PLC0415
    q = np.atleast_2d(np.asarray(q_wxyz, dtype=float))
    ok = np.all(np.isfinite(q), axis=1)
    with np.errstate(over='ignore', invalid='ignore'):
        n = np.linalg.norm(np.where(ok[:, None], q, 0.0), axis=1)
    ok &= np.isfinite(n) & (n > 1e-12)
    xyzw = np.where(ok[:, None], q[:, [1, 2, 3, 0]], [0.0, 0.0, 0.0, 1.0])
    return Rotation.from_quat(xyzw), ok


def euler_zyx_many(q_wxyz) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw) of (N, 4) quaternions [w, x, y, z], (N, 3) [rad]
    (NaN for a row that is not a rotation: a zero or non-finite quaternion)."""
    if np.size(q_wxyz) == 0:
        return np.zeros((0, 3))
    rot, ok = _scipy_rotations(q_wxyz)
    rpy = rot.as_euler('ZYX')[:, ::-1].copy()
    rpy[~ok] = np.nan
    return rpy


def quat_from_euler_many(rpy_rad) -> np.ndarray:
    """Quaternions [w, x, y, z] (N, 4) of (N, 3) ZYX Euler angles (roll, pitch, yaw) [rad]."""
    from scipy.spatial.transform import Rotation  # noqa: PLC0415
    e = np.atleast_2d(np.asarray(rpy_rad, dtype=float))
    if e.shape[0] == 0:
        return np.zeros((0, 4))
    xyzw = Rotation.from_euler('ZYX', e[:, ::-1]).as_quat()
    return xyzw[:, [3, 0, 1, 2]].copy()


def quat_rotate_many(q_wxyz, v_body) -> np.ndarray:
    """(N, 3) body vectors rotated to the world frame by (N, 4) quaternions [w, x, y, z] (NaN
    for a row whose quaternion is not a rotation)."""
    v = np.asarray(v_body, dtype=float).reshape(-1, 3)
    if np.size(q_wxyz) == 0:
        return np.zeros((0, 3))
    rot, ok = _scipy_rotations(q_wxyz)
    out = rot.apply(v)
    out[~ok] = np.nan
    return out
