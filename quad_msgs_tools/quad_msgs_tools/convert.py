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

from quad_msgs_tools.topics import BODY_FRAME, ROTOR_NAMES, WORLD_FRAME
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


# --- sensor messages (issue 11): plant_sim's sensor models <-> the state estimator -----------

#: an orientation/axis variance this large means "not measured" (REP 145 uses -1 in element 0
#: of orientation_covariance for "no orientation"; PoseWithCovariance has no such flag)
UNMEASURED_VARIANCE = 1e9


def raw_imu_msg(stamp: Time, gyro_rad_s: Sequence[float], accel_m_s2: Sequence[float],
                gyro_var_rad2_s2: Sequence[float], accel_var_m2_s4: Sequence[float]):
    """sensor_msgs/Imu of a raw IMU sample (body FLU): no orientation (REP 145:
    orientation_covariance[0] = -1), the white-noise variances on the diagonals."""
    from sensor_msgs.msg import Imu
    msg = Imu(header=_header(stamp, BODY_FRAME))
    msg.orientation_covariance[0] = -1.0
    w, a = msg.angular_velocity, msg.linear_acceleration
    w.x, w.y, w.z = (float(v) for v in gyro_rad_s)
    a.x, a.y, a.z = (float(v) for v in accel_m_s2)
    for i in range(3):
        msg.angular_velocity_covariance[4 * i] = float(gyro_var_rad2_s2[i])
        msg.linear_acceleration_covariance[4 * i] = float(accel_var_m2_s4[i])
    return msg


def parse_raw_imu(msg) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp [ns], gyro (3,) rad/s, accel (3,) m/s^2) of a raw sensor_msgs/Imu.

    Raises:
        ValueError: NaN/Inf in the rates or the specific force.
    """
    w, a = msg.angular_velocity, msg.linear_acceleration
    gyro = np.array([w.x, w.y, w.z], dtype=float)
    accel = np.array([a.x, a.y, a.z], dtype=float)
    if not (np.all(np.isfinite(gyro)) and np.all(np.isfinite(accel))):
        raise ValueError('imu sample has a NaN or Inf rate or specific force')
    return stamp_to_ns(msg.header.stamp), gyro, accel


def position_fix_msg(fix):
    """geometry_msgs/PoseWithCovarianceStamped of a quad_plant.core.sensors.PositionFix:
    stamped at its measurement time, frame ``world``; the heading as a yaw-only orientation with
    its variance at (5, 5), roll and pitch (and a missing heading) UNMEASURED_VARIANCE."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    msg = PoseWithCovarianceStamped(header=_header(_stamp_s(fix.t_s), WORLD_FRAME))
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(v) for v in fix.position_m)
    cov = np.zeros((6, 6))
    cov[0:3, 0:3] = fix.covariance_m2
    cov[3, 3] = cov[4, 4] = UNMEASURED_VARIANCE
    if fix.yaw_rad is None:
        msg.pose.pose.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
        cov[5, 5] = UNMEASURED_VARIANCE
    else:
        msg.pose.pose.orientation = quat_to_msg(quat_from_euler(0.0, 0.0, fix.yaw_rad))
        cov[5, 5] = float(fix.yaw_variance_rad2)
    msg.pose.covariance = [float(v) for v in cov.reshape(-1)]
    return msg


def parse_position_fix(msg, received_s: float, future_tolerance_s: float = 0.0):
    """quad_plant.core.sensors.PositionFix of a PoseWithCovarianceStamped (frame ``world``).

    Args:
        msg: the message.
        received_s: when it arrived (sim time) -- the fix's ``available_s``.
        future_tolerance_s: a stamp up to this much after received_s is taken (the receiver's
            clock lags the sensor's by up to a clock period).

    Raises:
        ValueError: another frame, NaN/Inf, a stamp in the future, a covariance that is not a
            finite symmetric positive-definite 3x3 block.
    """
    from quad_plant.core.sensors import PositionFix
    if msg.header.frame_id != WORLD_FRAME:
        raise ValueError(f'position fix frame_id {msg.header.frame_id!r}, expected '
                         f'{WORLD_FRAME!r}')
    t_s = stamp_to_ns(msg.header.stamp) * 1e-9
    p = msg.pose.pose.position
    pos = np.array([p.x, p.y, p.z], dtype=float)
    cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(cov))):
        raise ValueError('position fix has a NaN or Inf position or covariance')
    if t_s > received_s + future_tolerance_s + 1e-6:
        raise ValueError(f'position fix stamped {t_s:.3f} s, after its arrival at '
                         f'{received_s:.3f} s')
    c3 = cov[0:3, 0:3]
    if not np.allclose(c3, c3.T) or np.any(np.linalg.eigvalsh(0.5 * (c3 + c3.T)) <= 0.0):
        raise ValueError('position fix covariance is not symmetric positive definite')
    yaw = yaw_var = None
    if cov[5, 5] < UNMEASURED_VARIANCE * 0.5:
        if not cov[5, 5] > 0.0:
            raise ValueError('position fix heading variance must be > 0')
        yaw = euler_from_quat(quat_from_msg(msg.pose.pose.orientation))[2]
        yaw_var = float(cov[5, 5])
    return PositionFix(t_s, float(received_s), pos, c3.copy(), yaw, yaw_var)


def height_msg(sample):
    """sensor_msgs/FluidPressure of a barometer HeightSample: static pressure [Pa] and its
    variance [Pa^2]. (The range finder has no variance field in sensor_msgs/Range: not on the
    wire yet, refused.)"""
    if sample.kind == 'baro':
        from sensor_msgs.msg import FluidPressure
        return FluidPressure(header=_header(_stamp_s(sample.t_s), BODY_FRAME),
                             fluid_pressure=float(sample.pressure_pa),
                             variance=float(sample.pressure_variance_pa2))
    raise ValueError(f'height sample kind {sample.kind!r}: only the barometer is on the wire')


def parse_height(msg):
    """quad_plant.core.sensors.HeightSample of a sensor_msgs/FluidPressure (pressure altitude
    of the ISA, variance through dp/dh at the ground).

    Raises:
        ValueError: NaN/Inf, a pressure outside (50, 120) kPa or a variance <= 0.
    """
    from quad_plant.core.sensors import HeightSample, altitude_from_pressure, \
        pressure_from_altitude
    p, var = float(msg.fluid_pressure), float(msg.variance)
    if not (math.isfinite(p) and math.isfinite(var)):
        raise ValueError('pressure sample has a NaN or Inf value or variance')
    if not 50e3 < p < 120e3:
        raise ValueError(f'pressure {p:.0f} Pa outside (50, 120) kPa')
    if not var > 0.0:
        raise ValueError(f'pressure variance {var:g} Pa^2 must be > 0')
    dp_dh = float(pressure_from_altitude(0.0) - pressure_from_altitude(1.0))
    return HeightSample(stamp_to_ns(msg.header.stamp) * 1e-9, 'baro',
                        float(altitude_from_pressure(p)), var / dp_dh ** 2, p, var)


def _stamp_s(t_s: float) -> Time:
    return ns_to_stamp(round(float(t_s) * 1e9))
