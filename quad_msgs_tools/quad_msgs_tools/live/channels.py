"""What the live_view node serves, by name (no ROS, no Foxglove import): the one place the
node, the shipped layout and their tests take channel names from.

Two kinds of channel:

- **forwarded ROS topics**: the graph's own topics under their own names (``/quad/odom``,
  ``/diagnostics``, ...), the CDR bytes unchanged, with the ``ros2msg`` schema a bag carries.
  A Foxglove panel on ``/quad/odom.pose.pose.position.x`` therefore reads the same field live
  and from a recorded bag.
- **live-only channels** (``<ns>/live/...``), built by the node: the 3D scene
  (``foxglove.SceneUpdate``) and the world -> base_link transform (``foxglove.FrameTransforms``).
  A bag does not have them; the layout's 3D panel also shows the bag's own odom, planned_path
  and waypoints, so it shows the flight either way.
"""
from quad_msgs_tools import topics as T

SCENE = 'live/scene'
TF = 'live/tf'
LIVE_ONLY = (SCENE, TF)

# Topics that other work may add: forwarded and drawn when they appear.
# trajectory_ref (issue 14) and ground_truth/odom (issue 11) are in the recorder's default set
# (topics.QUAD_TOPICS).
GROUND_TRUTH_ODOM = T.GROUND_TRUTH_ODOM
TRAJECTORY_REF = T.TRAJECTORY_REF
WIND = 'wind'
OPTIONAL_TOPICS = (WIND,)

# Forwarded by default: the recorder's default set without the 500 Hz imu streams (DESIGN.md:
# an outer-loop reader must not take a 500 Hz stream), plus the optional topics above.
FORWARD_TOPICS = tuple(t for t in T.QUAD_TOPICS if t not in (T.IMU, T.SENSOR_IMU)) + (
    T.DIAGNOSTICS, T.JOY) + OPTIONAL_TOPICS
# Forwarded as their latest value once per view tick instead of every message: motor_cmd runs
# at the imu rate (500 Hz); a person reads voltages at the view rate just as well.
SAMPLED_TOPICS = (T.MOTOR_CMD,)


def absolute(name: str, namespace: str = T.NAMESPACE) -> str:
    """``name`` under ``namespace`` unless it is absolute already (``/diagnostics``)."""
    if name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


def live_channel_names(namespace: str = T.NAMESPACE) -> tuple[str, ...]:
    """The live-only channels of a live_view under ``namespace``."""
    return tuple(absolute(n, namespace) for n in LIVE_ONLY)


def forwarded_names(namespace: str = T.NAMESPACE,
                    topics: tuple[str, ...] = FORWARD_TOPICS) -> tuple[str, ...]:
    """The ROS topics a live_view forwards (when they have a publisher), absolute."""
    return tuple(absolute(n, namespace) for n in topics)
