"""navigation: layer 4 -- the LQT mission tracker and the fly-by-wire velocity loop.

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
    planned_path       nav_msgs/Path (transient local) the reference every 0.1 s, at the mission z
    navigation/state   std_msgs/String (transient local)  IDLE, PLANNED, TRACKING, DONE, REFUSED
    /diagnostics       refused missions (reason), plan summary, stale velocity_ref, saturation
Parameters (ros2_ws/config/navigation.yaml)
    variant (lqt | lqt_star), v_nom_m_s, v_max_m_s, a_max_m_s2, refine_eps_m (0 = off),
    line_speed_m_s, max_points, envelope.xy_max_m, envelope.z_min_m, envelope.z_max_m,
    prepend_tolerance_m, k_v_rad_per_m_s, tilt_limit_deg, velocity_ref_timeout_s,
    state_timeout_s

The mission is planar: it is flown at the height the height layer holds; the waypoints' z is
validated against the envelope and otherwise ignored. When the first waypoint is farther than
``prepend_tolerance_m`` from the vehicle, the current position is prepended (the LQT reference
must start where the vehicle is).
"""
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, QuaternionStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from std_msgs.msg import Bool, String

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import parse_pose, pose_msg
from quad_msgs_tools.lifecycle import ManagedNode
from quad_msgs_tools.node_utils import Param, run_node
from quad_navigation.core.fly_by_wire import (FlyByWireConfig, velocity_controller,
                                              world_to_yaw_frame)
from quad_navigation.core.mission import MissionTracker, MissionVariant, prepare_mission
from quad_navigation.node_common import attitude_cmd_msg, Freshness, OdomSample, parse_odom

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
    Param('envelope.xy_max_m', 10.0, 'Largest |x|, |y| of a waypoint [m]', min=0.1, max=1e4),
    Param('envelope.z_min_m', 0.3, 'Lowest z of a waypoint [m]', min=0.0, max=100.0),
    Param('envelope.z_max_m', 10.0, 'Highest z of a waypoint [m]', min=0.1, max=1e4),
    Param('prepend_tolerance_m', 0.05, 'Prepend the current position when the first waypoint '
          'is farther than this [m]', min=0.0, max=100.0),
    Param('k_v_rad_per_m_s', 0.15, 'Fly-by-wire velocity P gain K_v [rad/(m/s)]', min=0.01,
          max=1.0),
    Param('tilt_limit_deg', 8.0, 'Roll/pitch reference clamp [deg] (Table 2)', min=1.0,
          max=30.0),
    Param('velocity_ref_timeout_s', 0.5, 'Older velocity_ref -> v_ref = 0 (brake) [s]',
          min=0.02, max=10.0),
    Param('state_timeout_s', 0.1, 'No odom for this long (sim) is reported [s]', min=0.005,
          max=10.0),
]


class NavigationNode(ManagedNode):
    """Thin wrapper around prepare_mission / MissionTracker / velocity_controller."""

    NODE_NAME = 'navigation'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        self.fbw_cfg = FlyByWireConfig(k_v_rad_per_m_s=c['k_v_rad_per_m_s'],
                                       tilt_limit_rad=math.radians(c['tilt_limit_deg']))
        self.enabled = False
        self.mode = ''
        self.odom: OdomSample | None = None
        self.plan = None
        self.tracker: MissionTracker | None = None
        self.state = ''
        self.ref_yaw: float | None = None
        self.ref_z: float | None = None
        self.hold_yaw: float | None = None
        self.v_ref = (0.0, 0.0)
        self.v_ref_fresh = Freshness('velocity_ref', c['velocity_ref_timeout_s'])
        self.odom_fresh = Freshness('odom', c['state_timeout_s'])
        self.ticks = 0
        self.saturated_ticks = 0
        self.pub_att = self.pub(QuaternionStamped, topics.ATTITUDE_CMD, qos.COMMAND)
        self.pub_path = self.pub(Path, topics.PLANNED_PATH, qos.LATCHED)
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
        self.get_logger().info(f'navigation configured (variant {c["variant"]})')

    def activate(self) -> None:
        self.state = ''
        self._set_state('IDLE')

    def _set_state(self, state: str) -> None:
        if state != self.state:
            self.state = state
            self.pub_state.publish(String(data=state))
            self.get_logger().info(f'navigation state {state}')

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().warning(f'{what} refused: {reason}')
        self.diag.report(DiagnosticStatus.ERROR, f'{what} refused: {reason}', name=what)

    # --- inputs ----------------------------------------------------------------------------
    def _on_enable(self, msg: Bool) -> None:
        if bool(msg.data) != self.enabled:
            self.enabled = bool(msg.data)
            self.get_logger().info(f'navigation {"enabled" if self.enabled else "disabled"}')
            if not self.enabled:
                self._stop_tracking('disabled')

    def _on_mode(self, msg: String) -> None:
        self.mode = msg.data
        if not self.mode.startswith('TRAJECTORY'):
            self._stop_tracking(f'mode {self.mode}')

    def _stop_tracking(self, why: str) -> None:
        if self.tracker is not None:
            self.tracker = None
            if self.state == 'TRACKING':
                self.diag.report(DiagnosticStatus.WARN, f'mission cancelled ({why})',
                                 name='mission')
                self.plan = None
                self._set_state('IDLE')

    def _on_vel(self, msg: TwistStamped) -> None:
        vx, vy = float(msg.twist.linear.x), float(msg.twist.linear.y)
        if not (math.isfinite(vx) and math.isfinite(vy)):
            self._refuse('velocity_ref', 'not finite')
            return
        self.v_ref = (vx, vy)
        if self.v_ref_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'velocity_ref fresh again',
                             name='velocity_ref')

    def _on_ref(self, msg: PoseStamped) -> None:
        try:
            _, _, z, yaw = parse_pose(msg)
        except ValueError:
            return
        self.ref_yaw, self.ref_z = yaw, z

    def _on_waypoints(self, msg: Path) -> None:
        t0 = time.monotonic()
        try:
            xy = self._validate(msg)
            if self.odom is not None:
                here = self.odom.position_m[:2]
                if float(np.hypot(*(xy[0] - here))) > self.cfg['prepend_tolerance_m']:
                    xy = np.vstack([here, xy])
            if xy.shape[0] < 2:
                raise ValueError('the mission needs a waypoint away from the current position')
            variant = MissionVariant.LQT if self.cfg['variant'] == 'lqt' \
                else MissionVariant.LQT_STAR
            eps = self.cfg['refine_eps_m']
            plan = prepare_mission(xy, variant=variant, v_nom=self.cfg['v_nom_m_s'],
                                   v_max=self.cfg['v_max_m_s'], a_max=self.cfg['a_max_m_s2'],
                                   refine_eps_m=eps if eps > 0.0 else None,
                                   line_speed_m_s=self.cfg['line_speed_m_s'])
        except ValueError as exc:   # PlannerError is a ValueError
            self._refuse('waypoints', str(exc))
            if self.state != 'TRACKING':
                self._set_state('REFUSED')
            return
        self.plan = plan
        ms = (time.monotonic() - t0) * 1e3
        z = self.ref_z if self.ref_z is not None else (
            float(self.odom.position_m[2]) if self.odom is not None else 0.0)
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        path.header.frame_id = topics.WORLD_FRAME
        for px, py in plan.planned_path():
            path.poses.append(pose_msg(path.header.stamp, topics.WORLD_FRAME, px, py, z, 0.0))
        self.pub_path.publish(path)
        self._set_state('PLANNED')
        hold_s = plan.duration_s - plan.reference_duration_s
        msg_txt = (f'mission planned ({plan.variant.value}): {xy.shape[0]} waypoints, '
                   f'{plan.reference_duration_s:.1f} s + {hold_s:.0f} s hold, prepared in '
                   f'{ms:.0f} ms')
        self.get_logger().info(msg_txt)
        self.diag.report(DiagnosticStatus.OK, msg_txt, name='mission',
                         duration_s=plan.reference_duration_s, prepare_ms=ms)

    def _validate(self, msg: Path) -> np.ndarray:
        if self.state == 'TRACKING':
            raise ValueError('a mission is being flown (cancel it first)')
        if msg.header.frame_id not in ('', topics.WORLD_FRAME):
            raise ValueError(f"frame_id '{msg.header.frame_id}' is not '{topics.WORLD_FRAME}'")
        n = len(msg.poses)
        if n == 0:
            raise ValueError('no waypoints')
        if n > self.cfg['max_points']:
            raise ValueError(f'{n} waypoints, more than max_points={self.cfg["max_points"]}')
        c = self.cfg
        pts = []
        for i, ps in enumerate(msg.poses):
            p = ps.pose.position
            x, y, z = float(p.x), float(p.y), float(p.z)
            if not all(math.isfinite(v) for v in (x, y, z)):
                raise ValueError(f'waypoint {i} has a NaN or Inf coordinate')
            lim = c['envelope.xy_max_m']
            if abs(x) > lim or abs(y) > lim:
                raise ValueError(f'waypoint {i} ({x:g}, {y:g}) outside |x|,|y| <= {lim:g} m')
            if not c['envelope.z_min_m'] <= z <= c['envelope.z_max_m']:
                raise ValueError(f'waypoint {i} z={z:g} outside [{c["envelope.z_min_m"]:g}, '
                                 f'{c["envelope.z_max_m"]:g}] m')
            pts.append((x, y))
        return np.array(pts, dtype=float)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            o = parse_odom(msg)
        except ValueError as exc:
            self._refuse('odom', str(exc))
            return
        self.odom = o
        if self.odom_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'odom fresh again', name='odom')
        if not self.enabled:
            return
        if self.mode.startswith('TRAJECTORY'):
            self._track(msg, o)
        elif self.mode.startswith('FLY_BY_WIRE'):
            self._velocity_loop(msg, o)

    def _yaw(self, o: OdomSample) -> float:
        return self.ref_yaw if self.ref_yaw is not None else o.yaw_rad

    def _track(self, msg: Odometry, o: OdomSample) -> None:
        if self.tracker is None:
            if self.plan is None or self.state != 'PLANNED':
                return
            self.tracker = MissionTracker(self.plan, o.t_s)
            self.hold_yaw = self._yaw(o)
            self._set_state('TRACKING')
            self.diag.report(DiagnosticStatus.OK, 'mission started', name='mission',
                             t_s=o.t_s)
        cmd = self.tracker.update(o.t_s, o.position_m[:2], o.velocity_m_s[:2], self.hold_yaw)
        self.ticks += 1
        self.saturated_ticks += int(cmd.saturated)
        self.pub_att.publish(attitude_cmd_msg(msg.header.stamp, cmd.roll_ref_rad,
                                              cmd.pitch_ref_rad, self.hold_yaw))
        if cmd.done and self.state == 'TRACKING':
            self._set_state('DONE')
            ref = cmd.reference_xy
            err = float(np.hypot(ref[0] - o.position_m[0], ref[1] - o.position_m[1]))
            self.diag.report(DiagnosticStatus.OK, f'mission done, final error {err:.3f} m',
                             name='mission', saturated_steps=self.tracker.saturated_steps,
                             steps=self.tracker.steps)

    def _velocity_loop(self, msg: Odometry, o: OdomSample) -> None:
        v_ref = self.v_ref if self.v_ref_fresh.fresh(self.now_s()) else (0.0, 0.0)
        v_body = world_to_yaw_frame(o.velocity_m_s[:2], o.yaw_rad)
        roll, pitch, sat = velocity_controller(v_ref, v_body, self.fbw_cfg)
        self.ticks += 1
        self.saturated_ticks += int(sat)
        self.pub_att.publish(attitude_cmd_msg(msg.header.stamp, roll, pitch, self._yaw(o)))

    def _watchdog(self) -> None:
        now = self.now_s()
        if self.odom_fresh.check(now) and self.enabled:
            self.diag.report(DiagnosticStatus.ERROR, f'odom stale for '
                             f'{self.odom_fresh.timeout_s:g} s: no attitude_cmd', name='odom')
        if self.v_ref_fresh.check(now) and self.enabled and self.mode.startswith('FLY_BY_WIRE'):
            self.diag.report(DiagnosticStatus.WARN, 'velocity_ref stale: braking (v_ref = 0)',
                             name='velocity_ref')

    def _health(self) -> None:
        if self.ticks:
            self.diag.set_status('navigation', DiagnosticStatus.OK, 'navigation layer',
                                 ticks=self.ticks, mode=self.mode, state=self.state,
                                 saturated_fraction=self.saturated_ticks / self.ticks)
            self.diag.publish_periodic()
            self.ticks = self.saturated_ticks = 0


NODE_CLASS = NavigationNode


def main(args=None) -> int:
    return run_node(NODE_CLASS, args)


if __name__ == '__main__':
    raise SystemExit(main())
