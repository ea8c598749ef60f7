"""executive: the hybrid Moore automaton that switches the layers and sequences maneuvers.

A thin wrapper: every decision is made by quad_navigation.core.executive_controller
(ExecutiveController: the transition table, the position sequencer, the fly-by-wire stick logic,
the landing detector, the loop watchdog, the Moore outputs), the same object the batch twin
(quad_navigation.core.batch_mission) drives. This node turns messages into its calls on a 50 Hz
sim-time timer and its effects into messages. docs/executive.md has the mode walk-through.

Lifecycle: managed (quad_msgs_tools.lifecycle). On activation it publishes nothing until the
first odom sample: on the ground it starts LANDED, with the vehicle airborne (a restarted
executive) POSITION:HOLD at the current pose (ExecutiveController.resume), then the mode and
every enable. ``takeoff`` is refused until the ``takeoff_nodes`` are active (their lifecycle
state, from transition events and a 1 Hz wall-clock get_state poll), naming the missing one.

Supervision (quad_navigation.supervisor, the ROS side; quad_navigation.core.supervision, the law;
docs/executive.md "Faults"): the output streams
of the flight nodes (odom, motor_cmd by its sender, thrust_cmd, attitude_cmd by the layer the
mode enables; the executive's own commands are not counted) are watched while the mode expects
them, on sim and wall time (StreamMonitor, checked every tick and every 20 ms of wall time);
a lost node gets the fault table's response; it is back when its stream resumes or its
lifecycle answers 'active' again (transition event, or a get_state answer asked after the
loss). The streams' QoS deadline-missed and liveliness-changed events are reported too. A node
other than the expected angle instance commanding the motors is reported (a standby took over).

Publishes
    mode               std_msgs/String (transient local)  MODE or MODE:SUB, e.g. LANDED, TAKE_OFF,
                                                   POSITION:HEIGHT|XY|YAW|DONE|HOLD, TRAJECTORY,
                                                   FLY_BY_WIRE:ACTIVE|BRAKING|HOLD,
                                                   LOOPING:ARMING|LIFT_OFF|...|CONTROL_ACTIVATION,
                                                   LANDING, FAILSAFE:DESCENT|LAST_RESORT
    <layer>/enable     std_msgs/Bool (transient local)  angle, height, position, navigation,
                                                   looping = layer_enables(mode); on change
                                                   and every 0.2 s (sim)
                                                   (LOOPING:ARMING keeps angle/height/
                                                   position on, see docs/executive.md)
    position_ref       geometry_msgs/PoseStamped       on every change and again every
                                                   ``ref_republish_period_s``
    velocity_ref       geometry_msgs/TwistStamped      FLY_BY_WIRE only: linear.x/y = v_ref in the
                                                   yaw-aligned body frame (FLU) [m/s], angular.z =
                                                   yaw-rate command [rad/s]; frame ``base_link``
    attitude_cmd       geometry_msgs/QuaternionStamped FAILSAFE only: a braking (fresh odom) or
                                                   level (stale odom) attitude, yaw held
    thrust_cmd         geometry_msgs/WrenchStamped     FAILSAFE with stale odom only: the publisher
                                                   of last resort, failsafe_thrust_fraction x m g
    /diagnostics       every transition, every refused request (with its reason), stale odom
Subscribes
    odom               nav_msgs/Odometry               guards, references, landing detection
    height/state       std_msgs/String (transient local)  HOVER gates take-off, sequencer, flips
    navigation/state   std_msgs/String (transient local)  PLANNED gates execute_mission, DONE
                                                   ends it
    looping/state      std_msgs/String (transient local)  drives the LOOPING sub-states
    estimator/state    std_msgs/String (transient local)  the state estimator's health (with
                                                   ``estimator: ekf``): STALE or DIVERGED is a
                                                   lost ESTIMATOR (the fault table), OK its return
    planned_path       nav_msgs/Path (transient local)  plan start (guard) and end (hold after it,
                                                       at its z when the plan's z moves)
    goal_pose          geometry_msgs/PoseStamped       a position request (GOAL event)
    /joy               sensor_msgs/Joy                 sticks (fly-by-wire) and buttons
    motor_cmd, thrust_cmd, attitude_cmd  (QoS SUPERVISION) supervision of the layers' streams
    <node>/transition_event  lifecycle_msgs/TransitionEvent  of the takeoff and supervised nodes
Calls
    <node>/get_state   lifecycle_msgs/GetState         the takeoff and supervised nodes, 1 Hz
                                                       wall clock
Services (std_srvs/Trigger; success=false + the reason when refused, mode unchanged)
    takeoff, land, flip, execute_mission, set_mode_position, set_mode_fly_by_wire, failsafe
Parameters (ros2_ws/config/navigation.yaml)
    vehicle_file, takeoff_nodes, rate_hz, odom_timeout_s, takeoff_height_m, takeoff_tolerance_m,
    safe_altitude_m, land_rate_m_s, landed_height_m, landed_speed_m_s, landed_hold_s,
    envelope.{x,y,z}_{min,max}_m (the graph's one envelope), ref_republish_period_s,
    mission_start_tolerance_m, loop_arm_timeout_s, loop_timeout_s, failsafe_thrust_fraction,
    joy.enabled, joy.timeout_s, joy.axis_roll|pitch|yaw|throttle,
    joy.scale_roll|pitch|yaw|throttle, joy.deadband, joy.button_takeoff|land|flip|mode,
    fbw.v_max_m_s, fbw.k_v_rad_per_m_s, fbw.throttle_rate_m_s, fbw.yaw_rate_rad_s,
    supervision.enabled, supervision.<plant|angle|height|position|navigation|looping> (the
    graph's node names; '' = not supervised), supervision.plant_wall_timeout_s
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, QuaternionStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import ns_to_stamp, parse_pose, pose_msg
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE
from quad_msgs_tools.params import envelope_from_params, ENVELOPE_PARAMS, Param
from quad_msgs_tools.process import node_main
from quad_navigation.core.executive import Event, LAYERS, PositionRequest
from quad_navigation.core.executive_controller import (ExecutiveConfig, ExecutiveController,
                                                       VehicleSample)
from quad_navigation.core.fly_by_wire import apply_deadband, FlyByWireConfig, StickInput
from quad_navigation.core.estimator import Health
from quad_navigation.core.supervision import Supervised
from quad_navigation.node_common import (attitude_cmd_msg, Freshness, parse_odom,
                                         report_core_diag)
from quad_navigation.supervisor import NodeSupervisor

_PARAMS = [
    VEHICLE_FILE,
    Param('takeoff_nodes', ['angle_controller', 'height_controller', 'position_controller'],
          'Managed nodes that must be active (lifecycle) before a take-off', read_only=True),
    Param('rate_hz', 50.0, 'Executive tick rate, sim time [Hz]', min=5.0, max=200.0,
          read_only=True),
    Param('odom_timeout_s', 0.2, 'No odom for this long (sim) -> stale -> FAILSAFE [s]',
          min=0.02, max=10.0),
    Param('takeoff_height_m', 1.0, 'Height the take-off climbs to [m]', min=0.3, max=10.0),
    Param('takeoff_tolerance_m', 0.1, 'TAKE_OFF done: |z - takeoff_height| below this and the '
          'height layer in HOVER [m]', min=0.01, max=1.0),
    Param('safe_altitude_m', 3.0, 'Flips are refused below this height [m]', min=0.5,
          max=50.0),
    Param('land_rate_m_s', 0.5, 'Descent rate of the height reference (LANDING, FAILSAFE) '
          '[m/s]', min=0.05, max=3.0),
    Param('landed_height_m', 0.05, 'On the ground: z below this ... [m]', min=0.0, max=1.0),
    Param('landed_speed_m_s', 0.15, '... and |v| below this ... [m/s]', min=0.01, max=2.0),
    Param('landed_hold_s', 0.5, '... for this long [s]', min=0.0, max=10.0),
    *ENVELOPE_PARAMS,                   # goals (quad_msgs_tools.core.flight_envelope)
    Param('ref_republish_period_s', 1.0, 'position_ref re-published this often (late '
          'joiners) [s]', min=0.05, max=60.0),
    Param('mission_start_tolerance_m', 0.5, 'execute_mission refused when the vehicle is '
          'farther than this from the planned start [m]', min=0.01, max=100.0),
    Param('loop_arm_timeout_s', 5.0, 'LOOPING: the looping node must start the flip within '
          'this (sim) or the flip is abandoned [s]', min=0.1, max=60.0),
    Param('loop_timeout_s', 15.0, 'LOOPING longer than this (sim) -> FAILSAFE [s]', min=1.0,
          max=120.0),
    Param('failsafe_thrust_fraction', 0.9, 'Last-resort collective (x m g), stale odom',
          min=0.3, max=1.2),
    Param('joy.enabled', True, 'Take sticks and buttons from /joy', read_only=True),
    Param('joy.timeout_s', 0.5, 'A /joy older than this counts as neutral sticks [s]',
          min=0.05, max=10.0),
    Param('joy.axis_roll', 0, 'axes[] index: roll stick (+ = left -> fly left)', min=0,
          max=31),
    Param('joy.axis_pitch', 1, 'axes[] index: pitch stick (+ = forward)', min=0, max=31),
    Param('joy.axis_yaw', 2, 'axes[] index: yaw stick (+ = turn left, CCW)', min=0, max=31),
    Param('joy.axis_throttle', 3, 'axes[] index: throttle (+ = climb)', min=0, max=31),
    Param('joy.scale_roll', 1.0, 'Sign/scale of the roll stick', min=-1.0, max=1.0),
    Param('joy.scale_pitch', 1.0, 'Sign/scale of the pitch stick', min=-1.0, max=1.0),
    Param('joy.scale_yaw', 1.0, 'Sign/scale of the yaw stick', min=-1.0, max=1.0),
    Param('joy.scale_throttle', 1.0, 'Sign/scale of the throttle', min=-1.0, max=1.0),
    Param('joy.deadband', 0.05, 'Stick deadband (fraction of travel)', min=0.0, max=0.5),
    Param('joy.button_takeoff', 0, 'buttons[] index: take-off (-1 = none)', min=-1, max=31),
    Param('joy.button_land', 1, 'buttons[] index: land (-1 = none)', min=-1, max=31),
    Param('joy.button_flip', 2, 'buttons[] index: flip (-1 = none)', min=-1, max=31),
    Param('joy.button_mode', 3, 'buttons[] index: toggle fly-by-wire / position (-1 = none)',
          min=-1, max=31),
    Param('fbw.v_max_m_s', 2.0, 'Velocity at full stick [m/s] (Table 2)', min=0.1, max=5.0),
    Param('fbw.k_v_rad_per_m_s', 0.15, 'Velocity P gain (used by navigation; checked here)',
          min=0.01, max=1.0),
    Param('fbw.throttle_rate_m_s', 0.5, 'Height-reference rate at full throttle [m/s]',
          min=0.0, max=3.0),
    Param('fbw.yaw_rate_rad_s', 0.8, 'Yaw-reference rate at full yaw stick [rad/s]', min=0.0,
          max=3.0),
    Param('supervision.enabled', True, 'Watch the flight nodes\' streams and apply the fault '
          'table', read_only=True),
    Param('supervision.plant', 'plant_sim', 'Node producing odom (lifecycle name; "" = not '
          'supervised)', read_only=True),
    Param('supervision.angle', 'angle_controller', 'The angle layer (motor_cmd)',
          read_only=True),
    Param('supervision.height', 'height_controller', 'The height layer (thrust_cmd)',
          read_only=True),
    Param('supervision.position', 'position_controller', 'The position layer (attitude_cmd)',
          read_only=True),
    Param('supervision.navigation', 'navigation', 'The navigation layer (attitude_cmd)',
          read_only=True),
    Param('supervision.looping', 'looping', 'The looping node (motor_cmd during a flip)',
          read_only=True),
    Param('supervision.plant_wall_timeout_s', 3.0, 'No odom and no sim-time advance for this '
          'long (wall): the simulator (or the estimator) is reported lost [s]', min=0.1,
          max=60.0),
]

#: every enable is published again this often (sim) [s]: a layer that missed one, or was told
#: otherwise by a stray publisher, gets the executive's word again (issue 10)
ENABLE_REASSERT_S = 0.2


class ExecutiveNode(ManagedNode):
    """Thin wrapper: messages -> ExecutiveController calls; its effects -> messages."""
    INPUT_WATCHDOG_S = 2.0    # fed by odom or imu (process.spin_until_stopped)

    NODE_NAME = 'executive'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        vehicle = self.load_vehicle()
        self.envelope = envelope_from_params(c)
        fbw_cfg = FlyByWireConfig(
            k_v_rad_per_m_s=c['fbw.k_v_rad_per_m_s'], v_max_m_s=c['fbw.v_max_m_s'],
            deadband=c['joy.deadband'], scale_x=c['joy.scale_pitch'],
            scale_y=c['joy.scale_roll'], scale_throttle=c['joy.scale_throttle'],
            throttle_rate_m_s=c['fbw.throttle_rate_m_s'])
        self.exe_cfg = ExecutiveConfig(
            weight_n=vehicle.mass_kg * vehicle.gravity_m_s2,
            takeoff_height_m=c['takeoff_height_m'], takeoff_tolerance_m=c['takeoff_tolerance_m'],
            safe_altitude_m=c['safe_altitude_m'], land_rate_m_s=c['land_rate_m_s'],
            landed_height_m=c['landed_height_m'], landed_speed_m_s=c['landed_speed_m_s'],
            landed_hold_s=c['landed_hold_s'],
            mission_start_tolerance_m=c['mission_start_tolerance_m'],
            loop_arm_timeout_s=c['loop_arm_timeout_s'], loop_timeout_s=c['loop_timeout_s'],
            failsafe_thrust_fraction=c['failsafe_thrust_fraction'],
            yaw_rate_rad_s=c['fbw.yaw_rate_rad_s'], deadband=c['joy.deadband'], fbw=fbw_cfg)
        # a placeholder until the first odom sample decides where it starts (resume)
        self.ctl = ExecutiveController(self.exe_cfg)
        self.started = False
        self.odom_fresh = Freshness('odom', c['odom_timeout_s'])
        self.ref_pub_s = -1e9
        self.joy_axes: list[float] = []
        self.joy_buttons: list[int] = []
        self.joy_s = -1e9
        self.label = ''
        self.enables: dict[str, bool | None] = {name: None for name in LAYERS}
        self.enables_pub_s = -1e9

        self.pub_mode = self.pub(String, topics.MODE, qos.LATCHED)
        self.pub_enable = {name: self.pub(Bool, topics.enable_topic(name), qos.LATCHED)
                           for name in LAYERS}
        self.pub_ref = self.pub(PoseStamped, topics.POSITION_REF, qos.COMMAND)
        self.pub_vel = self.pub(TwistStamped, topics.VELOCITY_REF, qos.COMMAND)
        self.pub_att = self.pub(QuaternionStamped, topics.ATTITUDE_CMD, qos.SENSOR_PUB)
        self.pub_thrust = self.pub(WrenchStamped, topics.THRUST_CMD, qos.SENSOR_PUB)

        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(String, topics.state_topic('height'), self._on_height, qos.LATCHED)
        self.sub(String, topics.state_topic('navigation'), self._on_nav, qos.LATCHED)
        self.sub(String, topics.state_topic('looping'), self._on_loop, qos.LATCHED)
        self.sub(Path, topics.PLANNED_PATH, self._on_plan, qos.LATCHED)
        self.estimator_health = ''      # no estimator in the graph: nothing is published
        self.sub(String, topics.ESTIMATOR_STATE, self._on_estimator, qos.LATCHED)
        self.sub(PoseStamped, topics.GOAL_POSE, self._on_goal, qos.COMMAND)
        if c['joy.enabled']:
            self.sub(Joy, topics.JOY, self._on_joy, qos.COMMAND)
        services = {   # self.ctl is replaced when the executive starts (resume)
            topics.SRV_TAKEOFF: lambda: self.ctl.takeoff(self.now_s(), self._missing_layers()),
            topics.SRV_LAND: lambda: self.ctl.request(Event.LAND, self.now_s()),
            topics.SRV_FLIP: lambda: self.ctl.flip(self.now_s()),
            topics.SRV_EXECUTE_MISSION: lambda: self.ctl.execute_mission(self.now_s()),
            topics.SRV_SET_MODE_POSITION: lambda: self.ctl.request(Event.SET_POSITION,
                                                                   self.now_s()),
            topics.SRV_SET_MODE_FLY_BY_WIRE: lambda: self.ctl.request(Event.SET_FLY_BY_WIRE,
                                                                      self.now_s()),
            topics.SRV_FAILSAFE: lambda: self.ctl.request(Event.FAILSAFE, self.now_s()),
        }
        for name, fn in services.items():
            self.service(Trigger, name, self._trigger(name, fn), inactive=self._inactive)
        self.timer(1.0 / c['rate_hz'], self._tick)
        # lifecycle states of the layers take-off needs and of the supervised nodes, and the
        # supervised streams (quad_navigation.supervisor)
        # (the estimator is supervised by its health, estimator/state, not by a stream: its
        # odom is the PLANT's stream)
        supervised = {node: c[f'supervision.{node.value}'] for node in Supervised
                      if node is not Supervised.ESTIMATOR} if c['supervision.enabled'] else {}
        supervised = {k: v for k, v in supervised.items() if v}
        self.supervisor = NodeSupervisor(
            self, supervised, list(c['takeoff_nodes']) + list(supervised.values()),
            c['supervision.plant_wall_timeout_s'], self._node_lost, self._node_back,
            lambda n: n in self.ctl.lost, lambda: self.active and self.started)

    def activate(self) -> None:
        self.enables = {name: None for name in LAYERS}   # publish every enable again
        self.label = ''
        self.started = False
        self.supervisor.poll()
        self.diag.report(DiagnosticStatus.OK, 'active: waiting for the first odom sample to '
                         'start (LANDED on the ground, else POSITION:HOLD)', name='start')
        self.get_logger().info('executive active: waiting for odom to start')

    def _start(self, sample: VehicleSample) -> None:
        """The first odom sample after activation: start on the ground or holding the air."""
        old = self.ctl
        self.ctl = ExecutiveController.resume(self.exe_cfg, sample, self.now_s())
        for attr in ('height_state', 'nav_state', 'loop_state', 'plan_start', 'plan_end'):
            setattr(self.ctl, attr, getattr(old, attr))
        self.ctl.lost = dict(old.lost)
        self.started = True
        self._apply_outputs()
        self.get_logger().info(f'executive started in {self.label}')

    # --- helpers ---------------------------------------------------------------------------
    def _inactive(self, request, response):
        response.success = False
        response.message = 'the executive is not active (lifecycle)'
        return response

    def _refresh(self) -> None:
        """The state's freshness now (requests between two ticks see the current value)."""
        self.ctl.fresh = self.ctl.state is not None and self.odom_fresh.fresh(self.now_s())

    def _trigger(self, name, fn):
        def cb(request, response):
            if not self.started:
                response.success = False
                response.message = 'the executive is starting: no vehicle state (odom) yet'
                return response
            self._refresh()
            ok, message = fn()
            self._apply_outputs()
            response.success = bool(ok)
            response.message = message
            return response
        cb.__name__ = f'srv_{name}'
        return cb

    def _apply_outputs(self) -> None:
        """Carry out the controller's effects, then publish the enables and the mode label that
        changed."""
        stamp = self.get_clock().now().to_msg()
        for e in self.ctl.drain():
            if e.kind == 'position_ref':
                self._publish_ref(e.value)
            elif e.kind == 'velocity_ref':
                tw = TwistStamped()
                tw.header.stamp = stamp
                tw.header.frame_id = topics.BODY_FRAME
                tw.twist.linear.x, tw.twist.linear.y, tw.twist.angular.z = e.value
                self.pub_vel.publish(tw)
            elif e.kind == 'attitude_cmd':
                self.supervisor.sent(topics.ATTITUDE_CMD, stamp)
                self.pub_att.publish(attitude_cmd_msg(stamp, *e.value))
            elif e.kind == 'thrust_cmd':
                w = WrenchStamped()
                w.header.stamp = stamp
                w.header.frame_id = topics.BODY_FRAME
                w.wrench.force.z = float(e.value)
                self.supervisor.sent(topics.THRUST_CMD, stamp)
                self.pub_thrust.publish(w)
            elif e.kind == 'diag':
                report_core_diag(self, e.value)
            elif e.kind == 'log':   # one call site per severity (rclpy requires it)
                level, text = e.value
                if level == 'info':
                    self.get_logger().info(text)
                elif level == 'warning' and 'refused' in text:
                    self.get_logger().warning(text, throttle_duration_sec=0.25)
                elif level == 'warning':
                    self.get_logger().warning(text)
                else:
                    self.get_logger().error(text)
        reassert = self.now_s() - self.enables_pub_s >= ENABLE_REASSERT_S
        for name, on in self.ctl.enables().items():
            if self.enables[name] != on or reassert:
                self.enables[name] = on
                self.pub_enable[name].publish(Bool(data=on))
        if reassert:
            self.enables_pub_s = self.now_s()
        label = self.ctl.label()
        if label != self.label:
            self.label = label
            self.pub_mode.publish(String(data=label))
            self.get_logger().info(f'mode {label}')
        self.supervisor.expect(self.ctl.enables(), label)

    def _publish_ref(self, ref) -> None:
        # Stamped with the sim time of the newest state the decision was taken on (as the
        # layers stamp their commands), never earlier than the node clock: the /clock stream
        # can lag the odom stream by a tick or two, and a reference stamped on the lagging clock
        # would sit in the bag before the very sample that triggered it.
        now = self.get_clock().now()
        state = self.ctl.state
        stamp = now.to_msg() if state is None or state.t_s * 1e9 <= now.nanoseconds else \
            ns_to_stamp(round(state.t_s * 1e9))
        self.pub_ref.publish(pose_msg(stamp, topics.WORLD_FRAME, *ref))
        self.ref_pub_s = self.now_s()

    def _missing_layers(self) -> list[str]:
        states = self.supervisor.node_states
        return [f'{n} ({states.get(n, "unknown")})' for n in self.cfg['takeoff_nodes']
                if states.get(n) != 'active']

    # --- supervision (quad_navigation.supervisor) -------------------------------------------
    def _node_lost(self, node: Supervised, why: str) -> None:
        self.ctl.node_lost(node, self.now_s(), why)
        self._apply_outputs()

    def _node_back(self, node: Supervised, why: str) -> None:
        if node not in self.ctl.lost:
            return
        self.ctl.node_back(node, self.now_s())
        self.get_logger().info(f'{node.value} back: {why}')
        self._apply_outputs()

    def _estimator_supervision(self) -> None:
        """The estimator's last health (latched), applied on every tick
        (ExecutiveController.estimator_health; a restarted executive hears it again)."""
        if self.cfg['supervision.enabled'] and \
                self.ctl.estimator_health(self.estimator_health, self.now_s()):
            self._apply_outputs()

    # --- inputs ----------------------------------------------------------------------------
    def _on_estimator(self, msg: String) -> None:
        if msg.data not in {h.value for h in Health}:
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'estimator/state refused: '
                                       f'unknown health {msg.data[:40]!r}', name='estimator')
            return
        self.estimator_health = msg.data

    def _on_odom(self, msg: Odometry) -> None:
        clock = self.get_clock()
        if getattr(clock, 'ros_time_is_active', False) and clock.now().nanoseconds == 0:
            # no /clock yet: a sample dated 0 would be found 100 s old at the next tick and
            # turn a (re)started executive over a flying vehicle to FAILSAFE (a clean-clone run
            # landed the fault graph's vehicle that way); it starts on the first odom after
            return
        try:
            o = parse_odom(msg, self.stamp_now_s())
        except ValueError as exc:
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'odom refused: {exc}',
                                       name='odom')
            return
        sample = VehicleSample(o.t_s, o.position_m, o.velocity_m_s, o.yaw_rad)
        self.ctl.set_state(sample)
        if self.odom_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'odom fresh again', name='odom')
        self.supervisor.odom()
        if self.active and not self.started:
            self._start(sample)

    def _on_height(self, msg: String) -> None:
        self.ctl.set_height_state(msg.data)

    def _on_plan(self, msg: Path) -> None:
        self.ctl.set_plan_path([(ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)
                                for ps in msg.poses])

    def _on_nav(self, msg: String) -> None:
        self._on_layer_state(msg.data, self.ctl.set_nav_state, 'nav_state')

    def _on_loop(self, msg: String) -> None:
        self._on_layer_state(msg.data, self.ctl.set_loop_state, 'loop_state')

    def _on_layer_state(self, state: str, set_state, attribute: str) -> None:
        """A layer's state: an event for the controller once flying, else only remembered."""
        if self.active and self.started:
            set_state(state, self.now_s())
            self._apply_outputs()
        else:
            setattr(self.ctl, attribute, state)

    def _on_goal(self, msg: PoseStamped) -> None:
        if not self.started:
            self.diag.report(DiagnosticStatus.ERROR, 'goal_pose refused: the executive is '
                             'starting (no odom yet)', name='goal_pose')
            return
        try:
            if msg.header.frame_id not in ('', topics.WORLD_FRAME):
                raise ValueError(f"frame_id '{msg.header.frame_id}' is not "
                                 f"'{topics.WORLD_FRAME}'")
            x, y, z, yaw = parse_pose(msg)
            self.envelope.check(x, y, z)
        except ValueError as exc:
            self.ctl.refuse('goal_pose', str(exc))
            self._apply_outputs()
            return
        self._refresh()
        self.ctl.goal(PositionRequest(x, y, z, yaw), self.now_s())
        self._apply_outputs()

    def _on_joy(self, msg: Joy) -> None:
        bad = [a for a in msg.axes if not math.isfinite(a) or abs(a) > 1.05]
        if bad or not self.started:
            # a broken device (or a forged message): the whole sample is refused, the sticks
            # count as neutral once joy.timeout_s passes, no button acts
            why = f'axes outside [-1, 1] or not finite: {bad[:4]}' if bad else \
                'the executive is starting (no odom yet)'
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'/joy refused: {why}',
                                       name='joy')
            return
        self.joy_axes = [float(a) for a in msg.axes]
        new_buttons = [1 if b > 0 else 0 for b in msg.buttons]
        pressed = [i for i, b in enumerate(new_buttons)
                   if b and (i >= len(self.joy_buttons) or not self.joy_buttons[i])]
        self.joy_buttons = new_buttons
        self.joy_s = self.now_s()
        self._refresh()
        c, ctl, t = self.cfg, self.ctl, self.now_s()
        for i in pressed:
            if i == c['joy.button_takeoff']:
                ctl.takeoff(t, self._missing_layers())
            elif i == c['joy.button_land']:
                ctl.request(Event.LAND, t)
            elif i == c['joy.button_flip']:
                ctl.flip(t)
            elif i == c['joy.button_mode']:
                ctl.toggle_mode(t)
        if pressed:
            self._apply_outputs()

    def _axis(self, name: str) -> float:
        i = self.cfg[f'joy.axis_{name}']
        if self.now_s() - self.joy_s > self.cfg['joy.timeout_s'] or i >= len(self.joy_axes):
            return 0.0
        return max(-1.0, min(1.0, self.joy_axes[i]))

    def _sticks(self) -> tuple[StickInput, float]:
        sticks = StickInput(x=self._axis('pitch'), y=self._axis('roll'),
                            throttle=self._axis('throttle'))
        yaw = apply_deadband(self._axis('yaw') * self.cfg['joy.scale_yaw'],
                             self.cfg['joy.deadband'])
        return sticks, yaw

    # --- the 50 Hz tick --------------------------------------------------------------------
    def _tick(self) -> None:
        if not self.started:
            return
        now = self.now_s()
        self.supervisor.check()
        self._estimator_supervision()
        went_stale = self.odom_fresh.check(now)
        fresh = self.ctl.state is not None and self.odom_fresh.fresh(now)
        sticks, yaw_stick = self._sticks()
        self.ctl.tick(now, sticks, yaw_stick, state_fresh=fresh, went_stale=went_stale)
        self._apply_outputs()
        if now - self.ref_pub_s >= self.cfg['ref_republish_period_s'] and \
                self.ctl.ref is not None and self.ctl.mode.value != 'LANDED':
            self._publish_ref(self.ctl.ref)


NODE_CLASS = ExecutiveNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
