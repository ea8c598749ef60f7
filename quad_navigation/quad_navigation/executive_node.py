"""executive: the hybrid Moore automaton that switches the layers and sequences maneuvers.

Runs a 50 Hz timer on sim time around quad_navigation.core.executive (Executive, the transition
table, PositionSequencer, layer_enables) and the fly-by-wire stick logic of
quad_navigation.core.fly_by_wire. docs/executive.md has the mode walk-through.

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
Services (std_srvs/Trigger; success=false + the reason when refused, mode unchanged)
    takeoff, land, flip, execute_mission, set_mode_position, set_mode_fly_by_wire, failsafe
Parameters (ros2_ws/config/navigation.yaml)
    vehicle.preset, rate_hz, odom_timeout_s, takeoff_height_m, takeoff_tolerance_m,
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
from quad_msgs_tools.lifecycle import ManagedNode, STATE_LABELS
from quad_msgs_tools.node_utils import check_envelope, Param, run_node
from quad_navigation.core.executive import (Event, Executive, LAYERS, layer_enables, Mode,
                                            PositionRequest, PositionSequencer)
from quad_navigation.core.fly_by_wire import (apply_deadband, FlyByWire, FlyByWireConfig,
                                              StickInput, velocity_controller,
                                              world_to_yaw_frame)
from quad_navigation.node_common import (attitude_cmd_msg, Freshness, OdomSample, parse_odom,
                                         wrap_angle)

#: Separator between the mode and its sub-state on ``mode`` (e.g. POSITION:XY).
SUBSTATE_SEP = ':'

#: looping/state values that mean the open-loop flip has taken the motors.
LOOP_OPEN_LOOP = ('LIFT_OFF', 'SPIN', 'SPINNING', 'COUNTER_SPIN')
#: looping/state values that mean the closed loop (angle + height) must come back on.
LOOP_CLOSED_LOOP = ('CONTROL_ACTIVATION', 'ABORTED')

_PARAMS = [
    Param('vehicle.preset', 'os4', 'Vehicle set (mass for the last-resort thrust)',
          read_only=True, choices=('os4', 'hummingbird')),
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
    """Thin wrapper: operator inputs -> Events; modes -> layer enables and references."""

    NODE_NAME = 'executive'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        from quad_plant.core import params as vehicle_sets
        vehicle = getattr(vehicle_sets, f'{c["vehicle.preset"]}_params')()
        self.weight_n = vehicle.mass_kg * vehicle.gravity_m_s2
        self.fbw_cfg = FlyByWireConfig(
            k_v_rad_per_m_s=c['fbw.k_v_rad_per_m_s'], v_max_m_s=c['fbw.v_max_m_s'],
            deadband=c['joy.deadband'], scale_x=c['joy.scale_pitch'],
            scale_y=c['joy.scale_roll'], scale_throttle=c['joy.scale_throttle'],
            throttle_rate_m_s=c['fbw.throttle_rate_m_s'])
        self.exe = Executive(Mode.LANDED)
        self.fbw = FlyByWire(self.fbw_cfg)
        self.seq = PositionSequencer(PositionRequest(0.0, 0.0, 0.0, 0.0))
        self.pos_hold = True           # POSITION holds a point (no request being sequenced)
        self._pending_goal = PositionRequest(0.0, 0.0, 1.0, 0.0)
        self._queued_goal: PositionRequest | None = None   # a goal sent during TAKE_OFF
        self.ref: tuple[float, float, float, float] | None = None   # x, y, z, yaw applied
        self.ref_pub_s = -1e9
        self.odom: OdomSample | None = None
        self.odom_fresh = Freshness('odom', c['odom_timeout_s'])
        self.height_state = ''
        self.nav_state = ''
        self.loop_state = ''
        self.plan_start: tuple[float, float] | None = None
        self.plan_end: tuple[float, float] | None = None
        self.joy_axes: list[float] = []
        self.joy_buttons: list[int] = []
        self.joy_s = -1e9
        self.joy_was_active = False
        self.t_mode_s = 0.0
        self.t_last_tick: float | None = None
        self.landed_since: float | None = None
        self.preflip: tuple[float, float, float, float] | None = None
        self.failsafe_yaw = 0.0
        self.last_resort_diag_s = -1e9
        self.fs_was_stale = False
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
        services = {
            topics.SRV_TAKEOFF: self._srv_takeoff,
            topics.SRV_LAND: lambda: self._request(Event.LAND),
            topics.SRV_FLIP: self._srv_flip,
            topics.SRV_EXECUTE_MISSION: self._srv_execute,
            topics.SRV_SET_MODE_POSITION: lambda: self._request(Event.SET_POSITION),
            topics.SRV_SET_MODE_FLY_BY_WIRE: lambda: self._request(Event.SET_FLY_BY_WIRE),
            topics.SRV_FAILSAFE: lambda: self._request(Event.FAILSAFE),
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

    def _inactive(self, request, response):
        response.success = False
        response.message = 'the executive is not active (lifecycle)'
        return response

    # --- helpers ---------------------------------------------------------------------------
    def _trigger(self, name, fn):
        def cb(request, response):
            ok, message = fn()
            response.success = bool(ok)
            response.message = message
            return response
        cb.__name__ = f'srv_{name}'
        return cb

    def _refuse(self, what: str, reason: str) -> tuple[bool, str]:
        self.get_logger().warning(f'{what} refused: {reason}')
        self.diag.report(DiagnosticStatus.WARN, f'{what} refused: {reason}', name='request',
                         mode=self.label)
        return False, reason

    def _request(self, event: Event, **ctx) -> tuple[bool, str]:
        """Process one event; on success perform its action and publish. (ok, message)."""
        res = self.exe.process(event, **ctx)
        if not res.accepted:
            return self._refuse(event.value, res.reason)
        self._on_transition(res)
        return True, f'{res.source.value} -> {res.target.value} ({res.row})'

    def _fresh(self) -> bool:
        return self.odom is not None and self.odom_fresh.fresh(self.now_s())

    def _hovering(self) -> bool:
        return self.height_state == 'HOVER'

    def _current_pose(self) -> tuple[float, float, float, float]:
        if self.odom is None:
            return (0.0, 0.0, 0.0, 0.0)
        p = self.odom.position_m
        return (float(p[0]), float(p[1]), float(p[2]), self.odom.yaw_rad)

    def _ref_or_pose(self) -> tuple[float, float, float, float]:
        return self.ref if self.ref is not None else self._current_pose()

    def _set_ref(self, x: float, y: float, z: float, yaw: float, force: bool = False) -> None:
        new = (float(x), float(y), float(z), wrap_angle(float(yaw)))
        if force or self.ref is None or any(abs(a - b) > 1e-6 for a, b in zip(new, self.ref)):
            self.ref = new
            self._publish_ref()

    def _publish_ref(self) -> None:
        if self.ref is None:
            return
        self.pub_ref.publish(pose_msg(self.get_clock().now().to_msg(), topics.WORLD_FRAME,
                                      *self.ref))
        self.ref_pub_s = self.now_s()

    def _hold(self, x: float, y: float, z: float, yaw: float) -> None:
        """POSITION holds a point: the sequencer is reset to it (no sequencing)."""
        self.seq.reset(PositionRequest(x, y, z, wrap_angle(yaw)))
        self.pos_hold = True
        self._set_ref(x, y, z, yaw)

    # --- transitions -----------------------------------------------------------------------
    def _on_transition(self, res) -> None:
        now = self.now_s()
        if res.source is Mode.TAKE_OFF and res.target is not Mode.POSITION:
            self._queued_goal = None   # take-off did not complete: forget the queued goal
        self.t_mode_s = now
        self.landed_since = None
        x, y, z, yaw = self._current_pose()
        rx, ry, rz, ryaw = self._ref_or_pose()
        act = res.action
        if act == 'hold_xy_climb_to_takeoff_height':
            self._set_ref(x, y, self.cfg['takeoff_height_m'], yaw)
        elif act == 'hold_current_position':
            if res.source is Mode.TAKE_OFF:
                self._hold(rx, ry, rz, ryaw)
            elif res.source is Mode.FLY_BY_WIRE:
                self._hold(x, y, self.fbw.z_ref_m, ryaw)
            else:
                self._hold(x, y, rz, ryaw)
        elif act == 'cancel_mission_hold_current_position':
            self._hold(x, y, rz, ryaw)
        elif act in ('sequence_goal', 'cancel_mission_sequence_goal'):
            goal = self._pending_goal
            if res.source is not Mode.POSITION:
                self.seq.reset(PositionRequest(x, y, rz, ryaw))
            self.seq.set_request(goal)
            self.pos_hold = False
            self._sequence()
        elif act in ('start_fly_by_wire', 'cancel_mission_start_fly_by_wire'):
            self.fbw.reset(rz)
            self._set_ref(x, y, rz, ryaw)
        elif act == 'start_mission':
            self._set_ref(rx, ry, rz, ryaw)
        elif act == 'hold_final_waypoint':
            ex, ey = self.plan_end if self.plan_end is not None else (x, y)
            self._hold(ex, ey, rz, ryaw)
        elif act == 'start_flip_store_position':
            self.preflip = (rx, ry, rz, ryaw)
        elif act == 'return_to_preflip_position':
            px, py, pz, pyaw = self.preflip if self.preflip is not None else (x, y, rz, ryaw)
            self.seq.reset(PositionRequest(px, py, pz, pyaw))
            self.seq.set_request(PositionRequest(px, py, pz, pyaw))
            self.pos_hold = False
            self._sequence()
        elif act == 'descend_at_current_xy':
            self._set_ref(x, y, min(rz, z + 0.1), ryaw)
        elif act == 'level_descent':
            self.failsafe_yaw = ryaw if self.ref is not None else yaw
            self._set_ref(x, y, min(rz, z + 0.1) if self._fresh() else rz, ryaw)
        elif act == 'motors_off':
            self.fbw.reset(0.0)
        msg = f'{res.source.value} -> {res.target.value} on {res.event.value} ({res.row})'
        self.get_logger().info(f'transition {msg}')
        self.diag.report(DiagnosticStatus.OK, f'transition {msg}', name='transition',
                         action=act, t_s=now)
        self._apply_outputs()

    def _substate(self) -> str:
        mode = self.exe.mode
        if mode is Mode.POSITION:
            return 'HOLD' if self.pos_hold else self.seq.substate.value
        if mode is Mode.FLY_BY_WIRE:
            return self.fbw.phase.value
        if mode is Mode.LOOPING:
            return self.loop_state if self.loop_state in LOOP_OPEN_LOOP + LOOP_CLOSED_LOOP \
                else 'ARMING'
        if mode is Mode.FAILSAFE:
            return 'DESCENT' if self._fresh() else 'LAST_RESORT'
        return ''

    def _layer_enables(self) -> dict[str, bool]:
        mode = self.exe.mode
        if mode is Mode.LOOPING:
            if self.loop_state in LOOP_OPEN_LOOP:
                return layer_enables(mode)
            if self.loop_state in LOOP_CLOSED_LOOP:
                return layer_enables(mode, 'CONTROL_ACTIVATION')
            # ARMING: the looping node is subscribing to imu; POSITION keeps flying meanwhile
            out = layer_enables(Mode.POSITION)
            out['looping'] = True
            return out
        return layer_enables(mode)

    def _apply_outputs(self) -> None:
        """Publish the layer enables that changed and the mode label if it changed."""
        for name, on in self._layer_enables().items():
            if self.enables[name] != on:
                self.enables[name] = on
                self.pub_enable[name].publish(Bool(data=on))
        sub = self._substate()
        label = self.exe.mode.value + (f'{SUBSTATE_SEP}{sub}' if sub else '')
        if label != self.label:
            self.label = label
            self.pub_mode.publish(String(data=label))
            self.get_logger().info(f'mode {label}')

    # --- inputs ----------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        try:
            self.odom = parse_odom(msg)
        except ValueError as exc:
            self.diag.report(DiagnosticStatus.ERROR, f'odom refused: {exc}', name='odom')
            return
        if self.odom_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'odom fresh again', name='odom')

    def _on_height(self, msg: String) -> None:
        self.height_state = msg.data

    def _on_plan(self, msg: Path) -> None:
        if msg.poses:
            a, b = msg.poses[0].pose.position, msg.poses[-1].pose.position
            self.plan_start, self.plan_end = (a.x, a.y), (b.x, b.y)
        else:
            self.plan_start = self.plan_end = None

    def _on_nav(self, msg: String) -> None:
        self.nav_state = msg.data
        if self.active and self.exe.mode is Mode.TRAJECTORY and msg.data == 'DONE':
            self._request(Event.MISSION_DONE)

    def _on_loop(self, msg: String) -> None:
        self.loop_state = msg.data
        if not self.active or self.exe.mode is not Mode.LOOPING:
            return
        if msg.data == 'DONE':
            self._request(Event.LOOP_DONE)
        elif msg.data == 'RECOVERED':
            self._request(Event.LOOP_ABORTED)
        elif msg.data.startswith('REFUSED'):
            self.diag.report(DiagnosticStatus.WARN, f'looping node refused the flip: '
                             f'{msg.data}', name='request')
            self._request(Event.LOOP_ABORTED)
        else:
            if msg.data in LOOP_CLOSED_LOOP and self.preflip is not None:
                self._set_ref(*self.preflip, force=True)   # before the height layer is on
            self._apply_outputs()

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
            self._refuse('goal_pose', str(exc))
            return
        self._pending_goal = PositionRequest(x, y, z, yaw)
        if self.exe.mode is Mode.TAKE_OFF:
            # an operator who sends a goal while the vehicle is still climbing to the take-off
            # height means "go there next": keep it and sequence it once take-off is done
            self._queued_goal = self._pending_goal
            self.diag.report(DiagnosticStatus.OK, f'goal ({x:g}, {y:g}, {z:g}) queued until '
                             'take-off completes', name='request', mode=self.label)
            self.get_logger().info('goal queued until take-off completes')
            return
        self._request(Event.GOAL)   # in POSITION a new goal restarts the sequence

    def _on_joy(self, msg: Joy) -> None:
        self.joy_axes = [float(a) if math.isfinite(a) else 0.0 for a in msg.axes]
        new_buttons = [int(b) for b in msg.buttons]
        pressed = [i for i, b in enumerate(new_buttons)
                   if b and (i >= len(self.joy_buttons) or not self.joy_buttons[i])]
        self.joy_buttons = new_buttons
        self.joy_s = self.now_s()
        c = self.cfg
        for i in pressed:
            if i == c['joy.button_takeoff']:
                self._srv_takeoff()
            elif i == c['joy.button_land']:
                self._request(Event.LAND)
            elif i == c['joy.button_flip']:
                self._srv_flip()
            elif i == c['joy.button_mode']:
                self._request(Event.SET_POSITION if self.exe.mode is Mode.FLY_BY_WIRE
                              else Event.SET_FLY_BY_WIRE)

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

    # --- services --------------------------------------------------------------------------
    def _srv_takeoff(self) -> tuple[bool, str]:
        if self.exe.mode is Mode.LANDED:
            missing = [f'{n} ({self.node_states.get(n, "unknown")})'
                       for n in self.cfg['takeoff_nodes']
                       if self.node_states.get(n) != 'active']
            if not missing and not self.height_state:
                missing = ['height_controller (no height/state yet)']
            if missing:
                return self._refuse(Event.TAKEOFF.value,
                                    f'control layers not active: {", ".join(missing)}')
        return self._request(Event.TAKEOFF, state_fresh=self._fresh())

    # --- lifecycle states of the nodes the executive needs ---------------------------------
    def _on_transition_event(self, node: str, msg: TransitionEvent) -> None:
        self.node_states[node] = STATE_LABELS.get(msg.goal_state.id, msg.goal_state.label)

    def _poll_node_states(self) -> None:
        """Ask every needed node for its lifecycle state (answers update node_states)."""
        for n, cli in self._state_clients.items():
            if n in self._state_pending or not cli.service_is_ready():
                if not cli.service_is_ready():
                    self.node_states[n] = 'unknown'
                continue
            fut = cli.call_async(GetState.Request())
            self._state_pending.add(n)

            def done(f, n=n):
                self._state_pending.discard(n)
                if f.exception() is None and f.result() is not None:
                    self.node_states[n] = f.result().current_state.label
            fut.add_done_callback(done)

    def _srv_flip(self) -> tuple[bool, str]:
        z = self._current_pose()[2] if self.odom is not None else 0.0
        return self._request(Event.FLIP, hovering=self._hovering(), altitude_m=z,
                             safe_altitude_m=self.cfg['safe_altitude_m'])

    def _srv_execute(self) -> tuple[bool, str]:
        plan_ready = self.nav_state == 'PLANNED'
        if plan_ready and self.exe.mode is Mode.POSITION and self.plan_start is not None \
                and self.odom is not None:
            d = math.hypot(self.plan_start[0] - self.odom.position_m[0],
                           self.plan_start[1] - self.odom.position_m[1])
            if d > self.cfg['mission_start_tolerance_m']:
                return self._refuse(
                    Event.MISSION_EXECUTE.value,
                    f'vehicle {d:.2f} m from the planned start (tolerance '
                    f'{self.cfg["mission_start_tolerance_m"]:g} m): send the waypoints again')
        return self._request(Event.MISSION_EXECUTE, plan_ready=plan_ready,
                             hovering=self._hovering())

    # --- the 50 Hz tick --------------------------------------------------------------------
    def _tick(self) -> None:
        now = self.now_s()
        dt = 0.0 if self.t_last_tick is None else max(0.0, now - self.t_last_tick)
        self.t_last_tick = now
        mode = self.exe.mode
        if self.odom_fresh.check(now):
            self.diag.report(DiagnosticStatus.ERROR, f'odom stale for '
                             f'{self.odom_fresh.timeout_s:g} s', name='odom', mode=self.label)
            if mode is not Mode.LANDED and mode is not Mode.FAILSAFE:
                self._request(Event.STALE_STATE)
                mode = self.exe.mode
        sticks, yaw_stick = self._sticks()
        active = (abs(apply_deadband(sticks.x, self.cfg['joy.deadband'])) > 0.0
                  or abs(apply_deadband(sticks.y, self.cfg['joy.deadband'])) > 0.0
                  or abs(apply_deadband(sticks.throttle, self.cfg['joy.deadband'])) > 0.0
                  or yaw_stick != 0.0)
        if active and not self.joy_was_active and mode is not Mode.FLY_BY_WIRE:
            self._request(Event.JOY_ACTIVE)   # refused (with a reason) where not allowed
            mode = self.exe.mode
        self.joy_was_active = active
        o = self.odom
        if o is not None:
            if mode is Mode.TAKE_OFF:
                if self._hovering() and self.ref is not None and \
                        abs(o.position_m[2] - self.ref[2]) < self.cfg['takeoff_tolerance_m']:
                    self._request(Event.TAKEOFF_DONE)
                    if self._queued_goal is not None and self.exe.mode is Mode.POSITION:
                        self._pending_goal, self._queued_goal = self._queued_goal, None
                        self._request(Event.GOAL)
            elif mode is Mode.POSITION and not self.pos_hold:
                self._sequence()
            elif mode is Mode.FLY_BY_WIRE:
                self._fly_by_wire(now, dt, sticks, yaw_stick)
            elif mode in (Mode.LANDING, Mode.FAILSAFE):
                self._descend(now, dt, mode)
            elif mode is Mode.LOOPING:
                self._looping_watch(now)
        if self.exe.mode is Mode.FAILSAFE:
            self._failsafe_outputs()
        if now - self.ref_pub_s >= self.cfg['ref_republish_period_s'] and \
                self.exe.mode is not Mode.LANDED:
            self._publish_ref()
        self._apply_outputs()

    def _sequence(self) -> None:
        o = self.odom
        if o is None:
            return
        out = self.seq.update(None, o.position_m, o.velocity_m_s, o.yaw_rad, self.height_state)
        self._set_ref(*out.position_ref_m, out.yaw_ref_rad)

    def _fly_by_wire(self, now: float, dt: float, sticks: StickInput, yaw_stick: float) -> None:
        o = self.odom
        cmd = self.fbw.update(now, sticks, o.position_m, o.velocity_m_s, o.yaw_rad)
        _, _, _, ryaw = self._ref_or_pose()
        yaw_rate = self.cfg['fbw.yaw_rate_rad_s'] * yaw_stick
        ryaw = wrap_angle(ryaw + yaw_rate * dt)
        tw = TwistStamped()
        tw.header.stamp = self.get_clock().now().to_msg()
        tw.header.frame_id = topics.BODY_FRAME
        tw.twist.linear.x, tw.twist.linear.y = cmd.v_ref_body_m_s
        tw.twist.angular.z = yaw_rate
        self.pub_vel.publish(tw)
        x, y = float(o.position_m[0]), float(o.position_m[1])
        if self.ref is None or abs(cmd.z_ref_m - self.ref[2]) > 1e-6 or \
                abs(wrap_angle(ryaw - self.ref[3])) > 1e-6:
            self._set_ref(x, y, cmd.z_ref_m, ryaw)
        else:
            self.ref = (x, y, self.ref[2], self.ref[3])
        if cmd.hold_request is not None:
            self._request(Event.SET_POSITION)

    def _descend(self, now: float, dt: float, mode: Mode) -> None:
        o = self.odom
        if mode is Mode.FAILSAFE and not self._fresh():
            self.fs_was_stale = True
            return
        x, y, rz, ryaw = self._ref_or_pose()
        if self.fs_was_stale:   # odom is back: descend from where the vehicle is now
            self.fs_was_stale = False
            rz = min(rz, float(o.position_m[2]))
        rz = max(0.0, rz - self.cfg['land_rate_m_s'] * dt)
        if mode is Mode.LANDING:
            self._set_ref(x, y, rz, ryaw)
        else:
            self._set_ref(float(o.position_m[0]), float(o.position_m[1]), rz, ryaw)
        on_ground = (o.position_m[2] < self.cfg['landed_height_m']
                     and float(abs(o.velocity_m_s).max()) < self.cfg['landed_speed_m_s'])
        if not on_ground:
            self.landed_since = None
        elif self.landed_since is None:
            self.landed_since = now
        elif now - self.landed_since >= self.cfg['landed_hold_s']:
            self._request(Event.LANDED)

    def _looping_watch(self, now: float) -> None:
        age = now - self.t_mode_s
        if self.loop_state not in LOOP_OPEN_LOOP + LOOP_CLOSED_LOOP and \
                age > self.cfg['loop_arm_timeout_s']:
            self.diag.report(DiagnosticStatus.ERROR, f'the looping node did not start the flip '
                             f'within {self.cfg["loop_arm_timeout_s"]:g} s', name='request')
            self._request(Event.LOOP_ABORTED)
        elif age > self.cfg['loop_timeout_s']:
            self.diag.report(DiagnosticStatus.ERROR, f'flip not finished within '
                             f'{self.cfg["loop_timeout_s"]:g} s', name='request')
            self._request(Event.FAILSAFE)

    def _failsafe_outputs(self) -> None:
        """FAILSAFE: the executive drives the attitude (position/navigation layers are off)."""
        stamp = self.get_clock().now().to_msg()
        o = self.odom
        if self._fresh():
            v_body = world_to_yaw_frame(o.velocity_m_s[:2], o.yaw_rad)
            roll, pitch, _ = velocity_controller((0.0, 0.0), v_body, self.fbw_cfg)
            self.pub_att.publish(attitude_cmd_msg(stamp, roll, pitch, self.failsafe_yaw))
            return
        # stale odom: publisher of last resort -- level attitude and a reduced collective
        self.pub_att.publish(attitude_cmd_msg(stamp, 0.0, 0.0, self.failsafe_yaw))
        w = WrenchStamped()
        w.header.stamp = stamp
        w.header.frame_id = topics.BODY_FRAME
        w.wrench.force.z = self.cfg['failsafe_thrust_fraction'] * self.weight_n
        self.pub_thrust.publish(w)
        now = self.now_s()
        if now - self.last_resort_diag_s >= 1.0:
            self.last_resort_diag_s = now
            self.diag.report(DiagnosticStatus.ERROR,
                             'odom stale: the executive publishes a level attitude_cmd and a '
                             f'{self.cfg["failsafe_thrust_fraction"]:.0%} m g thrust_cmd '
                             '(publisher of last resort)', name='failsafe',
                             thrust_n=w.wrench.force.z)


NODE_CLASS = ExecutiveNode


def main(args=None) -> int:
    return run_node(NODE_CLASS, args)


if __name__ == '__main__':
    raise SystemExit(main())
