"""Plumbing shared by the executive, navigation and looping nodes (not a node itself).

- ``OdomSample``: the odom message as numpy (world position, world velocity, yaw, quaternion);
- ``attitude_cmd_msg``: an attitude reference as geometry_msgs/QuaternionStamped;
- ``Freshness`` (from quad_msgs_tools.streams): an input's age on the node's (sim) clock;
- ``apply_core_events`` (``report_core_diag``, ``publish_state``): a core's state, 'diag' and
  'log' events as the nodes put them out (the latched ``<layer>/state`` topic, /diagnostics,
  the log).

Quaternions are [w, x, y, z] (body FLU -> world ENU); the reorder from geometry_msgs happens in
quad_msgs_tools.convert, as everywhere else.
"""
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import QuaternionStamped
from nav_msgs.msg import Odometry
import numpy as np
from std_msgs.msg import String

from quad_msgs_tools import topics
from quad_msgs_tools.convert import (euler_from_quat, quat_from_euler, quat_from_msg,
                                     quat_to_msg, stamp_to_ns)
from quad_msgs_tools.streams import Freshness  # noqa: F401 - re-exported
from quad_plant.core.envelope import check_stamp, check_state
from quad_plant.core.rotation import rotation_matrix


@dataclass(frozen=True)
class OdomSample:
    """One odom message in core units.

    Attributes:
        t_s: header stamp [s] (sim time).
        position_m: (3,) world ENU [m].
        velocity_m_s: (3,) world ENU [m/s] (the body twist rotated to the world).
        q_wxyz: (4,) attitude, body -> world.
        yaw_rad: ZYX yaw [rad].
    """

    t_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    q_wxyz: np.ndarray
    yaw_rad: float


def parse_odom(msg: Odometry, now_s: float | None = None) -> OdomSample:
    """Validate an odom message and convert it (with ``now_s``, the receiver's sim time, its
    stamp is checked too).

    Raises:
        ValueError: NaN/Inf, a state beyond the plausibility bounds
            (quad_plant.core.envelope), an invalid quaternion, a stamp far from now_s.
    """
    q = quat_from_msg(msg.pose.pose.orientation)
    p = msg.pose.pose.position
    v = msg.twist.twist.linear
    pos = np.array([p.x, p.y, p.z], dtype=float)
    v_b = np.array([v.x, v.y, v.z], dtype=float)
    check_state(pos, v_b)        # NaN, Inf, 1e308, 1e3 m/s: refused like a NaN
    t_s = stamp_to_ns(msg.header.stamp) * 1e-9
    if now_s is not None:
        check_stamp(t_s, now_s)
    return OdomSample(t_s=t_s, position_m=pos,
                      velocity_m_s=rotation_matrix(q) @ v_b, q_wxyz=q,
                      yaw_rad=euler_from_quat(q)[2])


def attitude_cmd_msg(stamp, roll_rad: float, pitch_rad: float,
                     yaw_rad: float) -> QuaternionStamped:
    """An attitude reference (ZYX Euler angles [rad]) on ``attitude_cmd``, frame ``world``."""
    msg = QuaternionStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = topics.WORLD_FRAME
    msg.quaternion = quat_to_msg(quat_from_euler(roll_rad, pitch_rad, yaw_rad))
    return msg


#: the cores' level names -> diagnostic_msgs levels
LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR}


def report_core_diag(node, value) -> None:
    """A core's ('diag', (level, name, message, values)) event on the node's /diagnostics;
    refusals are throttled per name and message (inputs may come at any rate)."""
    level, name, message, values = value
    if 'refused' in message:
        node.diag.report_throttled(LEVELS[level], message, name=name, key=f'{name}:{message}',
                                   **values)
    else:
        node.diag.report(LEVELS[level], message, name=name, **values)


def publish_state(node, layer: str, state: str) -> None:
    """A layer's state on its latched ``<layer>/state`` publisher (``node.pub_state``) and the
    log."""
    node.pub_state.publish(String(data=state))
    node.get_logger().info(f'{layer} state {state}')


def apply_core_events(node, events, layer: str, state_kind: str) -> None:
    """A layer core's drained events: its state (``state_kind``) published, 'diag' on
    /diagnostics, 'log' (level, text) as a warning (at most one a second)."""
    for e in events:
        if e.kind == state_kind:
            publish_state(node, layer, e.value)
        elif e.kind == 'diag':
            report_core_diag(node, e.value)
        elif e.kind == 'log':
            node.get_logger().warning(e.value[1], throttle_duration_sec=1.0)
