"""Topic, service and frame names of the topic contract (DESIGN.md), in one place.

Names under the vehicle namespace are relative (``odom``, not ``/quad/odom``): nodes are started
with ``--ros-args -r __ns:=/quad``, so the same code runs several vehicles in one graph.
"""
from quad_msgs_tools.core.layers import LAYERS

NAMESPACE = '/quad'

CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
JOY = '/joy'

ODOM = 'odom'
IMU = 'imu'
ROTOR_STATE = 'rotor_state'
MOTOR_CMD = 'motor_cmd'
THRUST_CMD = 'thrust_cmd'
ATTITUDE_CMD = 'attitude_cmd'
POSITION_REF = 'position_ref'
VELOCITY_REF = 'velocity_ref'
MODE = 'mode'
GOAL_POSE = 'goal_pose'
WAYPOINTS = 'waypoints'
PLANNED_PATH = 'planned_path'
#: the instantaneous reference layer 4 tracks (nav_msgs/Odometry, world; issue 14) and its
#: acceleration (geometry_msgs/AccelStamped, world), published at 100 Hz by navigation in
#: TRAJECTORY (the timed plan point) and FLY_BY_WIRE (the integrated velocity reference)
TRAJECTORY_REF = 'trajectory_ref'
TRAJECTORY_REF_ACCEL = 'trajectory_ref/accel'
#: the plant's vehicle description (std_msgs/String, latched): every node checks its own
VEHICLE = 'vehicle'
#: the plant's exact state (nav_msgs/Odometry, 100 Hz) for analysis, the recorder and the
#: metrics; no controller subscribes to it (issue 11)
GROUND_TRUTH_ODOM = 'ground_truth/odom'
#: the sensor models of plant_sim (when its sensors are on): the raw IMU (sensor_msgs/Imu, no
#: orientation), the position sensor (geometry_msgs/PoseWithCovarianceStamped, stamped at the
#: measurement time, published after its latency) and the barometer (sensor_msgs/FluidPressure)
#: or the range finder (sensor_msgs/Range)
SENSOR_IMU = 'sensors/imu'
SENSOR_POSITION = 'sensors/position'
SENSOR_HEIGHT = 'sensors/height'
#: the state estimator's health (std_msgs/String, latched): INITIALIZING, OK, STALE, DIVERGED
ESTIMATOR_STATE = 'estimator/state'

# Layers switched by the executive: '<layer>/enable' (std_msgs/Bool) and '<layer>/state'.
# (LAYERS: quad_msgs_tools.core.layers, the one definition)


def enable_topic(layer: str) -> str:
    """The enable topic of a control layer, e.g. ``height/enable``."""
    return f'{layer}/enable'


def state_topic(layer: str) -> str:
    """The automaton-state topic of a layer, e.g. ``height/state``."""
    return f'{layer}/state'


# Services (std_srvs/Trigger) of the executive.
SRV_TAKEOFF = 'takeoff'
SRV_LAND = 'land'
SRV_FLIP = 'flip'
SRV_EXECUTE_MISSION = 'execute_mission'
SRV_SET_MODE_POSITION = 'set_mode_position'
SRV_SET_MODE_FLY_BY_WIRE = 'set_mode_fly_by_wire'
SRV_FAILSAFE = 'failsafe'

# Rotor joint names, the paper's numbering (1 front-left, 2 front-right, 3 rear-right, 4 rear-left).
ROTOR_NAMES = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')

WORLD_FRAME = 'world'
BODY_FRAME = 'base_link'

# Every topic a flight produces under the namespace, for the recorder's default list.
QUAD_TOPICS = (
    ODOM, IMU, ROTOR_STATE, MOTOR_CMD, THRUST_CMD, ATTITUDE_CMD, POSITION_REF, VELOCITY_REF,
    MODE, GOAL_POSE, WAYPOINTS, PLANNED_PATH, TRAJECTORY_REF, TRAJECTORY_REF_ACCEL, VEHICLE,
    GROUND_TRUTH_ODOM, SENSOR_IMU, SENSOR_POSITION, SENSOR_HEIGHT, ESTIMATOR_STATE,
    *(enable_topic(x) for x in LAYERS), *(state_topic(x) for x in LAYERS),
)
