"""executive: the hybrid Moore automaton that switches the layers and sequences maneuvers.

A thin wrapper: every decision is made by quad_navigation.core.executive_controller
(ExecutiveController: the transition table, the position sequencer, the fly-by-wire stick logic,
the landing detector, the loop watchdog, the Moore outputs), the same object the batch twin
(quad_navigation.core.batch_mission) drives. This node turns messages into its calls on a 50 Hz
sim-time timer and its effects into messages. docs/executive.md has the mode walk-through.

Lifecycle: managed (quad_msgs_tools.lifecycle); on activation it publishes the mode and every
enable; ``takeoff`` is refused until the ``takeoff_nodes`` are active (their lifecycle state,
from transition events and a 1 Hz wall-clock get_state poll), naming the missing one.

Publishes
    mode               std_msgs/String (transient local)  MODE or MODE:SUB, e.g. LANDED, TAKE_OFF,
                                                   POSITION:HEIGHT|XY|YAW|DONE|HOLD, TRAJECTORY,
                                                   FLY_BY_WIRE:ACTIVE|BRAKING|HOLD,
                                                   LOOPING:ARMING|LIFT_OFF|...|CONTROL_ACTIVATION,
                                                   LANDING, FAILSAFE:DESCENT|LAST_RESORT
    <layer>/enable     std_msgs/Bool (transient local)  angle, height, position, navigation,
                                                   looping = layer_enables(mode)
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
    planned_path       nav_msgs/Path (transient local)  plan start (guard) and end (hold after it)
    goal_pose          geometry_msgs/PoseStamped       a position request (GOAL event)
    /joy               sensor_msgs/Joy                 sticks (fly-by-wire) and buttons
    <node>/transition_event  lifecycle_msgs/TransitionEvent  of each of ``takeoff_nodes``
Calls
    <node>/get_state   lifecycle_msgs/GetState         each of ``takeoff_nodes``, 1 Hz wall clock
Services (std_srvs/Trigger; success=false + the reason when refused, mode unchanged)
    takeoff, land, flip, execute_mission, set_mode_position, set_mode_fly_by_wire, failsafe
Parameters (ros2_ws/config/navigation.yaml)
    vehicle_file, takeoff_nodes, rate_hz, odom_timeout_s, takeoff_height_m, takeoff_tolerance_m,
    safe_altitude_m, land_rate_m_s, landed_height_m, landed_speed_m_s, landed_hold_s,
    envelope.xy_max_m, envelope.z_min_m, envelope.z_max_m, ref_republish_period_s,
    mission_start_tolerance_m, loop_arm_timeout_s, loop_timeout_s, failsafe_thrust_fraction,
    joy.enabled, joy.timeout_s, joy.axis_roll|pitch|yaw|throttle,
    joy.scale_roll|pitch|yaw|throttle, joy.deadband, joy.button_takeoff|land|flip|mode,
    fbw.v_max_m_s, fbw.k_v_rad_per_m_s, fbw.throttle_rate_m_s, fbw.yaw_rate_rad_s
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, QuaternionStamped, TwistStamped, WrenchStamped
from lifecycle_msgs.msg import TransitionEvent
from lifecycle_msgs.srv import GetState
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import Joy
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import parse_pose, pose_msg
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE, STATE_LABELS
from quad_msgs_tools.node_utils import check_envelope, Param, run_node
from quad_navigation.core.executive import Event, LAYERS, PositionRequest
from quad_navigation.core.executive_controller import (ExecutiveConfig, ExecutiveController,
                                                       VehicleSample)
from quad_navigation.core.fly_by_wire import apply_deadband, FlyByWireConfig, StickInput
from quad_navigation.node_common import attitude_cmd_msg, Freshness, parse_odom

_LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
           'ERROR': DiagnosticStatus.ERROR}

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
    Param('envelope.xy_max_m', 10.0, 'Goal envelope: largest |x|, |y| [m]', min=0.1, max=1e4),
    Param('envelope.z_min_m', 0.3, 'Goal envelope: lowest z [m]', min=0.0, max=100.0),
    Param('envelope.z_max_m', 10.0, 'Goal envelope: highest z [m]', min=0.1, max=1e4),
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
]


class ExecutiveNode(ManagedNode):
    """Thin wrapper: messages -> ExecutiveController calls; its effects -> messages."""

    NODE_NAME = 'executive'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        vehicle = self.load_vehicle()
        fbw_cfg = FlyByWireConfig(
            k_v_rad_per_m_s=c['fbw.k_v_rad_per_m_s'], v_max_m_s=c['fbw.v_max_m_s'],
            deadband=c['joy.deadband'], scale_x=c['joy.scale_pitch'],
            scale_y=c['joy.scale_roll'], scale_throttle=c['joy.scale_throttle'],
            throttle_rate_m_s=c['fbw.throttle_rate_m_s'])
        self.ctl = ExecutiveController(ExecutiveConfig(
            weight_n=vehicle.mass_kg * vehicle.gravity_m_s2,
            takeoff_height_m=c['takeoff_height_m'], takeoff_tolerance_m=c['takeoff_tolerance_m'],
            safe_altitude_m=c['safe_altitude_m'], land_rate_m_s=c['land_rate_m_s'],
            landed_height_m=c['landed_height_m'], landed_speed_m_s=c['landed_speed_m_s'],
            landed_hold_s=c['landed_hold_s'],
            mission_start_tolerance_m=c['mission_start_tolerance_m'],
            loop_arm_timeout_s=c['loop_arm_timeout_s'], loop_timeout_s=c['loop_timeout_s'],
            failsafe_thrust_fraction=c['failsafe_thrust_fraction'],
            yaw_rate_rad_s=c['fbw.yaw_rate_rad_s'], deadband=c['joy.deadband'], fbw=fbw_cfg))
        self.odom_fresh = Freshness('odom', c['odom_timeout_s'])
        self.ref_pub_s = -1e9
        self.joy_axes: list[float] = []
        self.joy_buttons: list[int] = []
        self.joy_s = -1e9
        self.label = ''
        self.enables: dict[str, bool | None] = {name: None for name in LAYERS}

        self.pub_mode = self.pub(String, topics.MODE, qos.LATCHED)
        self.pub_enable = {name: self.pub(Bool, topics.enable_topic(name), qos.LATCHED)
                           for name in LAYERS}
        self.pub_ref = self.pub(PoseStamped, topics.POSITION_REF, qos.COMMAND)
        self.pub_vel = self.pub(TwistStamped, topics.VELOCITY_REF, qos.COMMAND)
        self.pub_att = self.pub(QuaternionStamped, topics.ATTITUDE_CMD, qos.COMMAND)
        self.pub_thrust = self.pub(WrenchStamped, topics.THRUST_CMD, qos.COMMAND)

        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(String, topics.state_topic('height'), self._on_height, qos.LATCHED)
        self.sub(String, topics.state_topic('navigation'), self._on_nav, qos.LATCHED)
        self.sub(String, topics.state_topic('looping'), self._on_loop, qos.LATCHED)
        self.sub(Path, topics.PLANNED_PATH, self._on_plan, qos.LATCHED)
        self.sub(PoseStamped, topics.GOAL_POSE, self._on_goal, qos.COMMAND)
        if c['joy.enabled']:
            self.sub(Joy, topics.JOY, self._on_joy, qos.COMMAND)
        ctl = self.ctl
        services = {
            topics.SRV_TAKEOFF: lambda: ctl.takeoff(self.now_s(), self._missing_layers()),
            topics.SRV_LAND: lambda: ctl.request(Event.LAND, self.now_s()),
            topics.SRV_FLIP: lambda: ctl.flip(self.now_s()),
            topics.SRV_EXECUTE_MISSION: lambda: ctl.execute_mission(self.now_s()),
            topics.SRV_SET_MODE_POSITION: lambda: ctl.request(Event.SET_POSITION, self.now_s()),
            topics.SRV_SET_MODE_FLY_BY_WIRE: lambda: ctl.request(Event.SET_FLY_BY_WIRE,
                                                                 self.now_s()),
            topics.SRV_FAILSAFE: lambda: ctl.request(Event.FAILSAFE, self.now_s()),
        }
        for name, fn in services.items():
            self.service(Trigger, name, self._trigger(name, fn), inactive=self._inactive)
        self.timer(1.0 / c['rate_hz'], self._tick)
        # lifecycle states of the layers take-off needs: transition events + a 1 Hz wall-clock
        # poll of get_state (sim time may be held at 0 while the graph comes up)
        self.node_states: dict[str, str] = {n: 'unknown' for n in c['takeoff_nodes']}
        self._state_pending: set[str] = set()
        self._state_clients = {n: self.client(GetState, f'{n}/get_state')
                               for n in c['takeoff_nodes']}
        for n in c['takeoff_nodes']:
            self.sub(TransitionEvent, f'{n}/transition_event',
                     lambda m, n=n: self._on_transition_event(n, m), 10)
        self.timer(1.0, self._poll_node_states, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def activate(self) -> None:
        self.enables = {name: None for name in LAYERS}   # publish every enable again
        self.label = ''
        self._apply_outputs()
        self._poll_node_states()
        self.get_logger().info(f'executive active in {self.label}')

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
                self.pub_att.publish(attitude_cmd_msg(stamp, *e.value))
            elif e.kind == 'thrust_cmd':
                w = WrenchStamped()
                w.header.stamp = stamp
                w.header.frame_id = topics.BODY_FRAME
                w.wrench.force.z = float(e.value)
                self.pub_thrust.publish(w)
            elif e.kind == 'diag':
                level, name, message, values = e.value
                self.diag.report(_LEVELS[level], message, name=name, **values)
            elif e.kind == 'log':   # one call site per severity (rclpy requires it)
                level, text = e.value
                if level == 'info':
                    self.get_logger().info(text)
                elif level == 'warning':
                    self.get_logger().warning(text)
                else:
                    self.get_logger().error(text)
        for name, on in self.ctl.enables().items():
            if self.enables[name] != on:
                self.enables[name] = on
                self.pub_enable[name].publish(Bool(data=on))
        label = self.ctl.label()
        if label != self.label:
            self.label = label
            self.pub_mode.publish(String(data=label))
            self.get_logger().info(f'mode {label}')

    def _publish_ref(self, ref) -> None:
        self.pub_ref.publish(pose_msg(self.get_clock().now().to_msg(), topics.WORLD_FRAME, *ref))
        self.ref_pub_s = self.now_s()

    def _missing_layers(self) -> list[str]:
        return [f'{n} ({self.node_states.get(n, "unknown")})' for n in self.cfg['takeoff_nodes']
                if self.node_states.get(n) != 'active']

    # --- lifecycle states of the nodes the executive needs ---------------------------------
    def _on_transition_event(self, node: str, msg: TransitionEvent) -> None:
        self.node_states[node] = STATE_LABELS.get(msg.goal_state.id, msg.goal_state.label)

    def _poll_node_states(self) -> None:
        """Ask every needed node for its lifecycle state (answers update node_states)."""
        for n, cli in self._state_clients.items():
            if not cli.service_is_ready():
                self.node_states[n] = 'unknown'
                continue
            if n in self._state_pending:
                continue
            fut = cli.call_async(GetState.Request())
            self._state_pending.add(n)

            def done(f, n=n):
                self._state_pending.discard(n)
                if f.exception() is None and f.result() is not None:
                    self.node_states[n] = f.result().current_state.label
            fut.add_done_callback(done)

    # --- inputs ----------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        try:
            o = parse_odom(msg)
        except ValueError as exc:
            self.diag.report(DiagnosticStatus.ERROR, f'odom refused: {exc}', name='odom')
            return
        self.ctl.set_state(VehicleSample(o.t_s, o.position_m, o.velocity_m_s, o.yaw_rad))
        if self.odom_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'odom fresh again', name='odom')

    def _on_height(self, msg: String) -> None:
        self.ctl.set_height_state(msg.data)

    def _on_plan(self, msg: Path) -> None:
        if msg.poses:
            a, b = msg.poses[0].pose.position, msg.poses[-1].pose.position
            self.ctl.set_plan((a.x, a.y), (b.x, b.y))
        else:
            self.ctl.set_plan(None, None)

    def _on_nav(self, msg: String) -> None:
        if self.active:
            self.ctl.set_nav_state(msg.data, self.now_s())
            self._apply_outputs()
        else:
            self.ctl.nav_state = msg.data

    def _on_loop(self, msg: String) -> None:
        if self.active:
            self.ctl.set_loop_state(msg.data, self.now_s())
            self._apply_outputs()
        else:
            self.ctl.loop_state = msg.data

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            if msg.header.frame_id not in ('', topics.WORLD_FRAME):
                raise ValueError(f"frame_id '{msg.header.frame_id}' is not "
                                 f"'{topics.WORLD_FRAME}'")
            x, y, z, yaw = parse_pose(msg)
            c = self.cfg
            check_envelope(x, y, z, c['envelope.xy_max_m'], c['envelope.z_min_m'],
                           c['envelope.z_max_m'])
        except ValueError as exc:
            self.ctl.refuse('goal_pose', str(exc))
            self._apply_outputs()
            return
        self._refresh()
        self.ctl.goal(PositionRequest(x, y, z, yaw), self.now_s())
        self._apply_outputs()

    def _on_joy(self, msg: Joy) -> None:
        self.joy_axes = [float(a) if math.isfinite(a) else 0.0 for a in msg.axes]
        new_buttons = [int(b) for b in msg.buttons]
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
        now = self.now_s()
        went_stale = self.odom_fresh.check(now)
        fresh = self.ctl.state is not None and self.odom_fresh.fresh(now)
        sticks, yaw_stick = self._sticks()
        self.ctl.tick(now, sticks, yaw_stick, state_fresh=fresh, went_stale=went_stale)
        self._apply_outputs()
        if now - self.ref_pub_s >= self.cfg['ref_republish_period_s'] and \
                self.ctl.ref is not None and self.ctl.mode.value != 'LANDED':
            self._publish_ref(self.ctl.ref)


NODE_CLASS = ExecutiveNode


def main(args=None) -> int:
    return run_node(NODE_CLASS, args)


if __name__ == '__main__':
    raise SystemExit(main())
