"""The only message <-> numpy conversions of the project.

Quaternions in the cores are ``[w, x, y, z]`` (body FLU -> world ENU); geometry_msgs orders them
``x, y, z, w``: the reorder happens here and nowhere else. Every parser validates its input and
raises ``ValueError`` with a reason a /diagnostics entry can carry.
"""
import math
from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Quaternion
import numpy as np
from sensor_msgs.msg import JointState

from quad_msgs_tools.topics import ROTOR_NAMES
from quad_plant.core.envelope import STATE_BOUNDS
from quad_plant.core.rotation import euler_zyx_wxyz, quat_from_euler  # noqa: F401 (for nodes)


def stamp_to_ns(stamp: Time) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(t_ns: int) -> Time:
    """Integer nanoseconds as a builtin_interfaces/Time."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def quat_to_msg(q_wxyz: Sequence[float]) -> Quaternion:
    """A core quaternion [w, x, y, z] as geometry_msgs/Quaternion."""
    return Quaternion(w=float(q_wxyz[0]), x=float(q_wxyz[1]), y=float(q_wxyz[2]),
                      z=float(q_wxyz[3]))


def quat_from_msg(msg: Quaternion) -> np.ndarray:
    """geometry_msgs/Quaternion as a unit core quaternion [w, x, y, z].

    Raises:
        ValueError: non-finite components or a norm far from 1.
    """
    q = np.array([msg.w, msg.x, msg.y, msg.z], dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError('quaternion has non-finite components')
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > STATE_BOUNDS.quaternion_norm_tol:
        raise ValueError(f'quaternion norm {n:.4f} is not 1')
    return q / n


def euler_from_quat(q_wxyz: Sequence[float]) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) [rad] of a [w, x, y, z] sequence (rotation.py)."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return euler_zyx_wxyz(w, x, y, z)


def motor_cmd_msg(stamp: Time, voltages_v: Sequence[float], sender: str = '') -> JointState:
    """sensor_msgs/JointState motor command: effort = voltage [V] per rotor_1..rotor_4;
    header.frame_id names the sender (the angle layer instance in command, or 'looping')."""
    return JointState(header=_header(stamp, sender), name=list(ROTOR_NAMES),
                      effort=[float(v) for v in voltages_v])


def parse_motor_cmd(msg: JointState) -> np.ndarray:
    """Validate a motor command and return the four voltages [V] in rotor order 1..4.

    Names may come in any order but must be exactly rotor_1..rotor_4 (or be empty, meaning that
    order). Values are not clamped here; the consumer clamps to [0, U_max] and counts it.

    Raises:
        ValueError: wrong number of entries, unknown or repeated names, NaN/Inf.
    """
    effort = list(msg.effort)
    if len(effort) != 4:
        raise ValueError(f'motor_cmd has {len(effort)} effort entries, expected 4')
    names = list(msg.name)
    if names:
        if len(names) != 4 or sorted(names) != sorted(ROTOR_NAMES):
            unknown = [n for n in names if n not in ROTOR_NAMES]
            raise ValueError(f'motor_cmd names {names} are not rotor_1..rotor_4'
                             + (f' (unknown: {unknown})' if unknown else ''))
        order = [names.index(n) for n in ROTOR_NAMES]
        effort = [effort[i] for i in order]
    u = np.asarray(effort, dtype=float)
    if not np.all(np.isfinite(u)):
        raise ValueError('motor_cmd has a NaN or Inf voltage')
    return u


def pose_msg(stamp: Time, frame_id: str, x: float, y: float, z: float,
             yaw: float) -> PoseStamped:
    """A position reference (x, y, z [m], yaw [rad]) as geometry_msgs/PoseStamped."""
    msg = PoseStamped(header=_header(stamp, frame_id))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation = quat_to_msg(quat_from_euler(0.0, 0.0, yaw))
    return msg


def parse_pose(msg: PoseStamped) -> tuple[float, float, float, float]:
    """(x, y, z [m], yaw [rad]) of a PoseStamped; roll/pitch of its orientation are ignored.

    Raises:
        ValueError: non-finite position or an invalid quaternion.
    """
    p = msg.pose.position
    xyz = (float(p.x), float(p.y), float(p.z))
    if not all(math.isfinite(v) for v in xyz):
        raise ValueError('pose has a NaN or Inf position')
    q = msg.pose.orientation
    if q.w == 0.0 and q.x == 0.0 and q.y == 0.0 and q.z == 0.0:
        yaw = 0.0  # an all-zero quaternion is the default-constructed message: take yaw 0
    else:
        yaw = euler_from_quat(quat_from_msg(q))[2]
    return (*xyz, yaw)


def _header(stamp: Time, frame_id: str):
    from std_msgs.msg import Header
    return Header(stamp=stamp, frame_id=frame_id)
