"""Flat plant state vector layout and attitude helpers.

State vector ``x`` (shape ``(25,)``, float64), the single place where the layout is defined:

=========== ======= ==========================================================================
slice       index   content
=========== ======= ==========================================================================
POS         0:3     position of the CoG, world ENU, m
VEL         3:6     velocity of the CoG, world ENU, m/s
QUAT        6:10    unit quaternion [w, x, y, z], rotates body FLU -> world ENU
OMEGA_B     10:13   body angular rate, body FLU, rad/s
ROTOR_SPEED 13:17   rotor speeds Omega_1..4, rad/s (>= 0), rotors numbered as MODEL_SPEC 1
ENERGY      17:21   electrical energy drawn per rotor, integral of max(u i, 0) dt, J
V_IND       21:25   induced velocity per rotor, m/s (down through the disk; warm start of the
                    inflow solve, updated after every step, not integrated)
=========== ======= ==========================================================================
"""
import math

import numpy as np

__all__ = ['N_STATE', 'POS', 'VEL', 'QUAT', 'OMEGA_B', 'ROTOR_SPEED', 'ENERGY', 'V_IND',
           'rotation_matrix', 'euler_zyx', 'quat_from_euler', 'quat_multiply', 'quat_conjugate',
           'quat_normalize', 'quat_rotate', 'euler_rate_jacobian']

N_STATE = 25
POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
OMEGA_B = slice(10, 13)
ROTOR_SPEED = slice(13, 17)
ENERGY = slice(17, 21)
V_IND = slice(21, 25)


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
