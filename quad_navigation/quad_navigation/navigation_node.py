"""navigation: layer 4 -- the LQT mission tracker and the fly-by-wire velocity loop.

A thin wrapper around quad_navigation.core.navigation_controller (NavigationController: mission
validation, the prepend rule, planning, LQT tracking, the velocity loop, the IDLE / PLANNED /
TRACKING / DONE / REFUSED state), the same object the batch twin drives.
Lifecycle: managed (quad_msgs_tools.lifecycle); configure warms the planner and the LQT up.

Computes on every ``odom`` message (100 Hz) while enabled by the executive; publishes nothing on
``attitude_cmd`` while disabled. Plans a mission as soon as waypoints arrive (Ho-Cook + LQT
precomputation, quad_navigation.core.mission.prepare_mission) and shows it on ``planned_path``
before any flight.

Subscribes
    odom               nav_msgs/Odometry               the x/y state of the LQT, body velocity
    waypoints          nav_msgs/Path                   a mission: validated (finite, envelope,
                                                   <= max_points, frame ``world``), then planned
    mode               std_msgs/String (transient local)  TRAJECTORY: LQT, FLY_BY_WIRE: velocity
    navigation/enable  std_msgs/Bool (transient local)  the executive's switch
    velocity_ref       geometry_msgs/TwistStamped      fly-by-wire v_ref (yaw-aligned body frame)
    position_ref       geometry_msgs/PoseStamped       yaw to hold (and z drawn on planned_path)
Publishes
    attitude_cmd       geometry_msgs/QuaternionStamped roll/pitch (+-8 deg), yaw held; stamp = odom
    trajectory_ref     nav_msgs/Odometry               the instantaneous reference tracked, 100 Hz
                                                   while enabled in TRAJECTORY (the timed Ho-Cook
                                                   point for lqt, the straight-line ideal for
                                                   lqt_star) and FLY_BY_WIRE (the integrated
                                                   velocity reference): frame and child frame
                                                   ``world`` (the twist is the world velocity),
                                                   orientation = the yaw held; stamp = odom
    trajectory_ref/accel geometry_msgs/AccelStamped    its acceleration (world; 0 in FLY_BY_WIRE)
    planned_path       nav_msgs/Path (transient local) the reference every 0.1 s, with its
                                                   planned z (mission_z plan) or the held z
    navigation/state   std_msgs/String (transient local)  IDLE, PLANNED, TRACKING, DONE, REFUSED
    /diagnostics       refused missions (reason), plan summary, stale velocity_ref, saturation
Parameters (ros2_ws/config/navigation.yaml)
    variant (lqt | lqt_star), v_nom_m_s, v_max_m_s, a_max_m_s2, refine_eps_m (0 = off),
    line_speed_m_s, max_points, envelope.{x,y,z}_{min,max}_m (the graph's one envelope),
    prepend_tolerance_m, k_v_rad_per_m_s, tilt_limit_deg, velocity_ref_timeout_s,
    state_timeout_s, mission_z (plan | hold)

mission_z plan (default): the waypoints' z is planned with x and y (one Ho-Cook spline, the
same timing and time scaling), the LQT tracks x and y and the height layer follows the planned
z on ``trajectory_ref``. mission_z hold: the paper's planar mission at the held height; a
waypoint z that differs from it is ignored and named in a /diagnostics WARN. When the first
waypoint is farther than ``prepend_tolerance_m`` from the vehicle, the current position (at the
held height) is prepended (the reference must start where the vehicle is).
"""
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import AccelStamped, PoseStamped, QuaternionStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from std_msgs.msg import Bool, String

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import parse_pose, pose_msg, quat_from_euler, quat_to_msg
from quad_msgs_tools.lifecycle import ManagedNode
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_msgs_tools.params import envelope_from_params, ENVELOPE_PARAMS, Param
from quad_msgs_tools.process import node_main
from quad_navigation.core.executive_controller import VehicleSample
from quad_navigation.core.fly_by_wire import FlyByWireConfig
from quad_navigation.core.mission import MissionVariant, prepare_mission
from quad_navigation.core.navigation_controller import (MISSION_Z_CHOICES, NavigationConfig,
                                                        NavigationController)
from quad_navigation.node_common import (attitude_cmd_msg, Freshness, parse_odom,
                                         apply_core_events, publish_state)

_PARAMS = [
    Param('variant', 'lqt', 'lqt: track the Ho-Cook plan; lqt_star: the straight legs',
          choices=('lqt', 'lqt_star')),
    Param('v_nom_m_s', 1.0, 'Planner nominal speed (chord-length timing) [m/s]', min=0.05,
          max=5.0),
    Param('v_max_m_s', 2.0, 'Planner speed limit [m/s] (Table 2)', min=0.1, max=5.0),
    Param('a_max_m_s2', 0.5, 'Planner acceleration limit [m/s^2]', min=0.05, max=5.0),
    Param('refine_eps_m', 0.0, 'Midpoint insertion tolerance [m] (0 = off)', min=0.0,
          max=10.0),
    Param('line_speed_m_s', 2.0, 'LQT* speed along the legs [m/s]', min=0.1, max=5.0),
    Param('max_points', 50, 'Most waypoints accepted in one mission', min=1, max=1000),
    *ENVELOPE_PARAMS,                   # waypoints (quad_msgs_tools.core.flight_envelope)
    Param('prepend_tolerance_m', 0.05, 'Prepend the current position when the first waypoint '
          'is farther than this [m]', min=0.0, max=100.0),
    Param('k_v_rad_per_m_s', 0.15, 'Fly-by-wire velocity P gain K_v [rad/(m/s)]', min=0.01,
          max=1.0),
    Param('tilt_limit_deg', TILT_LIMIT_DEG, 'Roll/pitch reference clamp [deg] (Table 2)', min=1.0,
          max=30.0),
    Param('velocity_ref_timeout_s', 0.5, 'Older velocity_ref -> v_ref = 0 (brake) [s]',
          min=0.02, max=10.0),
    Param('state_timeout_s', 0.1, 'No odom for this long (sim) is reported [s]', min=0.005,
          max=10.0),
    Param('mission_z', 'plan', "plan: a mission's z is planned with x, y; hold: flown at the "
          'held height (the z named in a WARN)', choices=MISSION_Z_CHOICES),
]


class NavigationNode(ManagedNode):
    """Thin wrapper: messages -> NavigationController calls; its effects -> messages."""
    INPUT_WATCHDOG_S = 2.0    # fed by odom or imu (process.spin_until_stopped)

    NODE_NAME = 'navigation'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        self.nav = NavigationController(NavigationConfig(
            variant=MissionVariant.LQT if c['variant'] == 'lqt' else MissionVariant.LQT_STAR,
            v_nom_m_s=c['v_nom_m_s'], v_max_m_s=c['v_max_m_s'], a_max_m_s2=c['a_max_m_s2'],
            refine_eps_m=c['refine_eps_m'], line_speed_m_s=c['line_speed_m_s'],
            max_points=c['max_points'], envelope=envelope_from_params(c),
            prepend_tolerance_m=c['prepend_tolerance_m'],
            velocity_ref_timeout_s=c['velocity_ref_timeout_s'], mission_z=c['mission_z'],
            fbw=FlyByWireConfig(k_v_rad_per_m_s=c['k_v_rad_per_m_s'],
                                tilt_limit_rad=math.radians(c['tilt_limit_deg']))))
        self.enabled = False
        self.mode = ''
        self.odom = None
        self.v_ref_fresh = Freshness('velocity_ref', c['velocity_ref_timeout_s'])
        self.odom_fresh = Freshness('odom', c['state_timeout_s'])
        self.pub_att = self.pub(QuaternionStamped, topics.ATTITUDE_CMD, qos.SENSOR_PUB)
        self.pub_path = self.pub(Path, topics.PLANNED_PATH, qos.LATCHED)
        self.pub_traj = self.pub(Odometry, topics.TRAJECTORY_REF, qos.SENSOR_PUB)
        self.pub_traj_acc = self.pub(AccelStamped, topics.TRAJECTORY_REF_ACCEL, qos.SENSOR_PUB)
        self.pub_state = self.pub(String, topics.state_topic('navigation'), qos.LATCHED)
        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(Path, topics.WAYPOINTS, self._on_waypoints, qos.COMMAND)
        self.sub(String, topics.MODE, self._on_mode, qos.LATCHED)
        self.sub(Bool, topics.enable_topic('navigation'), self._on_enable, qos.LATCHED)
        self.sub(TwistStamped, topics.VELOCITY_REF, self._on_vel, qos.COMMAND)
        self.sub(PoseStamped, topics.POSITION_REF, self._on_ref, qos.COMMAND)
        self.timer(0.05, self._watchdog)
        self.timer(1.0, self._health)
        self.progress('planner and LQT warm-up')
        prepare_mission(np.array([[0.0, 0.0], [1.0, 0.0]]), variant=MissionVariant.LQT)
        self.nav.drain()
        self.get_logger().info(f'navigation configured (variant {c["variant"]})')

    def activate(self) -> None:
        publish_state(self, 'navigation', self.nav.state)

    def _apply(self) -> None:
        apply_core_events(self, self.nav.drain(), 'navigation', 'nav_state')

    # --- inputs ----------------------------------------------------------------------------
    def _on_enable(self, msg: Bool) -> None:
        if bool(msg.data) != self.enabled:
            self.enabled = bool(msg.data)
            self.get_logger().info(f'navigation {"enabled" if self.enabled else "disabled"}')
            if not self.enabled:
                self.nav.disabled()
                self._apply()

    def _on_mode(self, msg: String) -> None:
        self.mode = msg.data
        if not self.mode.startswith('TRAJECTORY'):
            self.nav.stop_tracking(f'mode {self.mode}')
            self._apply()

    def _on_vel(self, msg: TwistStamped) -> None:
        vx, vy = float(msg.twist.linear.x), float(msg.twist.linear.y)
        if self.nav.set_velocity_ref(vx, vy, self.now_s()):
            if self.v_ref_fresh.touch(self.now_s()):
                self.diag.report(DiagnosticStatus.OK, 'velocity_ref fresh again',
                                 name='velocity_ref')
        self._apply()

    def _on_ref(self, msg: PoseStamped) -> None:
        try:
            _, _, z, yaw = parse_pose(msg)
        except ValueError as exc:
            self.nav.refuse('position_ref', str(exc))
            self._apply()
            return
        self.nav.set_reference(z, yaw)

    def _refuse_mission(self, reason: str) -> None:
        self.nav.refuse('waypoints', reason)
        if self.nav.state != 'TRACKING':
            self.nav.set_state('REFUSED')
        self._apply()

    def _on_waypoints(self, msg: Path) -> None:
        t0 = time.monotonic()
        if msg.header.frame_id not in ('', topics.WORLD_FRAME):
            self._refuse_mission(f"frame_id '{msg.header.frame_id}' is not "
                                 f"'{topics.WORLD_FRAME}'")
            return
        if len(msg.poses) > self.cfg['max_points']:     # refused before any work on it
            self._refuse_mission(f'{len(msg.poses)} waypoints, more than '
                                 f'max_points={self.cfg["max_points"]}')
            return
        points = [(ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)
                  for ps in msg.poses]
        here = self.odom.position_m if self.odom is not None else None
        plan = self.nav.plan_mission(points, here)
        if plan is None:
            self._apply()
            return
        ms = (time.monotonic() - t0) * 1e3
        z_held = self.nav.planned_path_z(float(here[2]) if here is not None else None)
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        path.header.frame_id = topics.WORLD_FRAME
        for px, py, pz in plan.planned_path_3d():
            pz = pz if math.isfinite(pz) else z_held
            path.poses.append(pose_msg(path.header.stamp, topics.WORLD_FRAME, px, py, pz, 0.0))
        self.pub_path.publish(path)
        self._apply()
        hold_s = plan.duration_s - plan.reference_duration_s
        msg_txt = (f'mission planned ({plan.variant.value}): {plan.waypoints.shape[0]} '
                   f'waypoints, {plan.reference_duration_s:.1f} s + {hold_s:.0f} s hold, '
                   f'prepared in {ms:.0f} ms')
        self.get_logger().info(msg_txt)
        self.diag.report(DiagnosticStatus.OK, msg_txt, name='mission',
                         duration_s=plan.reference_duration_s, prepare_ms=ms)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            o = parse_odom(msg, self.stamp_now_s())
        except ValueError as exc:
            self.nav.refuse('odom', str(exc))
            self._apply()
            return
        self.odom = o
        if self.odom_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'odom fresh again', name='odom')
        if not self.enabled:
            return
        cmd = self.nav.update(self.mode, VehicleSample(o.t_s, o.position_m, o.velocity_m_s,
                                                       o.yaw_rad))
        if cmd is not None:
            self.pub_att.publish(attitude_cmd_msg(msg.header.stamp, cmd.roll_rad,
                                                  cmd.pitch_rad, cmd.yaw_rad))
            if cmd.reference is not None:
                self._publish_reference(msg.header.stamp, cmd.reference)
        self._apply()

    def _publish_reference(self, stamp, ref) -> None:
        """trajectory_ref (Odometry, world/world) and trajectory_ref/accel."""
        m = Odometry()
        m.header.stamp = stamp
        m.header.frame_id = topics.WORLD_FRAME
        m.child_frame_id = topics.WORLD_FRAME
        p = m.pose.pose.position
        p.x, p.y, p.z = ref.position_m
        m.pose.pose.orientation = quat_to_msg(quat_from_euler(0.0, 0.0, ref.yaw_rad))
        v = m.twist.twist.linear
        v.x, v.y, v.z = ref.velocity_m_s
        self.pub_traj.publish(m)
        a = AccelStamped()
        a.header = m.header
        a.accel.linear.x, a.accel.linear.y, a.accel.linear.z = ref.accel_m_s2
        self.pub_traj_acc.publish(a)

    def _watchdog(self) -> None:
        now = self.now_s()
        if self.odom_fresh.check(now) and self.enabled:
            self.diag.report(DiagnosticStatus.ERROR, f'odom stale for '
                             f'{self.odom_fresh.timeout_s:g} s: no attitude_cmd', name='odom')
        if self.v_ref_fresh.check(now) and self.enabled and self.mode.startswith('FLY_BY_WIRE'):
            self.diag.report(DiagnosticStatus.WARN, 'velocity_ref stale: braking (v_ref = 0)',
                             name='velocity_ref')

    def _health(self) -> None:
        nav = self.nav
        if nav.ticks:
            self.diag.layer_health('navigation', 'navigation layer', nav.ticks,
                                   nav.saturated_ticks, mode=self.mode, state=nav.state)
            nav.ticks = nav.saturated_ticks = 0


NODE_CLASS = NavigationNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
