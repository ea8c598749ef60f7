"""The full graph as separate processes: plant, three control layers, executive, navigation,
looping, driven only by operator messages (goal_pose, waypoints) and service calls.

The plant starts on the ground at (0, 0, 0) (not airborne), lockstep, sim time from the plant.
One graph serves the module (booting it costs a minute on 2 loaded cores): the goal/mission test
flies first and lands, the fly-by-wire/flip test takes off again from where it landed.
Stated tolerances (docs/executive.md):
- take-off: POSITION at 1 m within 0.1 m;
- goal (1, 1, 3, 90 deg): the sub-states HEIGHT -> XY -> YAW -> DONE appear in that order; xy does
  not move (< 0.15 m) while HEIGHT is sequenced; yaw does not change (< 3 deg) during XY; the goal
  is held within 0.1 m and 3 deg;
- mission (4 waypoints within 2 m at 3 m): planned_path is received before execute_mission; every
  waypoint is passed within 0.25 m; navigation/state DONE and POSITION afterwards;
- fly-by-wire (set_mode_fly_by_wire + /joy): half pitch stick flies the yaw-aligned forward
  speed within 10 % of 2 m/s x (0.5 - 0.05) / 0.95 (MODEL_SPEC 9 / 6.7; the drag feed-forward of
  docs/navigation.md), throttle is ignored while the sticks move, a release brakes and ends in
  POSITION:HOLD, held within 0.15 m;
- flip at 4.2 m (MODEL_SPEC 9.2, the 130 s row): SPIN, SPINNING, COUNTER_SPIN and DONE reported;
  one loop, the pitch rotation integrated from odom's body rate over the flip = 360 +- 20 deg;
  min z >= 2.5 m; back within 0.2 m of the pre-flip position within 15 s of sim time of the
  request; |x| excursion <= 3 m, |y| <= 0.5 m;
- land and failsafe: LANDED with z < 0.05 m;
- a goal sent during TAKE_OFF is queued and flown once the take-off completes;
- refusals (flip at 1 m, execute_mission with no plan, invalid goals, requests on the ground)
  answer success=false with a reason and leave the mode unchanged.
"""
from contextlib import contextmanager
import math
import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, QuaternionStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Joy
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from node_common import probe_beside, start_node

from quad_msgs_tools import qos
from quad_msgs_tools.convert import euler_from_quat, ns_to_stamp, pose_msg, quat_from_msg, \
    quat_to_msg, stamp_to_ns
from quad_msgs_tools.probe import RosProbe

RTF = 2.0
NAV_NODES = ('executive', 'navigation', 'looping')


@pytest.fixture(scope='module')
def full_graph(tmp_path_factory):
    """start() boots the graph once per module; every process is stopped by PID at the end."""
    node_logs = tmp_path_factory.mktemp('nav_graph_logs')
    ros_env = dict(os.environ)
    procs = []

    def start():
        if procs:
            return procs
        procs.append(start_node('plant', 'quad_plant.plant_node', node_logs, ros_env,
                                ['plant.yaml'], **{'initial.position_m': [0.0, 0.0, 0.0],
                                                   'lockstep': True, 'real_time_factor': RTF,
                                                   # a readiness signal, not a 20 ms wall deadline
                                                   'lockstep_timeout_s': 1.0}))
        for layer in ('angle', 'height', 'position'):
            procs.append(start_node(layer, f'quad_control.{layer}_node', node_logs, ros_env,
                                    ['control.yaml']))
        for name in NAV_NODES:
            procs.append(start_node(name, f'quad_navigation.{name}_node', node_logs, ros_env,
                                    ['navigation.yaml']))
        return procs
    yield start
    codes = [p.stop(signal.SIGINT) for p in procs]
    assert all(c == 0 for c in codes), [(p.argv[2], c, p.output()[-2000:])
                                        for p, c in zip(procs, codes)]


@pytest.fixture(scope='module')
def nav_op(full_graph):
    """The operator on the module's graph (booted on first use)."""
    with RosProbe('nav_probe') as probe:
        yield _boot(full_graph, probe)


class Operator:
    """The test's operator: publishes goals and missions, calls services, watches the graph."""

    def __init__(self, probe: RosProbe, procs) -> None:
        self.probe = probe
        self.procs = procs
        n = probe.node
        self.odom = None
        self.track = []     # (t_s, x, y, z, yaw, mode label)
        self.omega_y = []   # (t_s, body pitch rate [rad/s]) from odom's twist
        self.modes = []     # (t_s, label)
        self.loop_states = []
        self.nav_states = []
        self.plans = []
        self.traj = []      # trajectory_ref: (stamp [s], x, y, z, vx, vy, vz, mode label)
        self.angle_enable = probe.collect(Bool, '/quad/angle/enable', qos.LATCHED)
        self.diags = probe.collect(DiagnosticArray, '/diagnostics', qos.OBSERVER)
        # the probe watches odom and trajectory_ref (OBSERVER, depth 1000): a clean-clone CI run
        # once saw a 0.14 s hole in trajectory_ref's stamps that a depth-10 reader in a
        # descheduled pytest process makes without the navigator skipping a tick
        n.create_subscription(Odometry, '/quad/odom', self._on_odom, qos.OBSERVER)
        # the probe keeps every state of these latched topics, not only the last: beside two
        # CPU burners it once took looping/state's DONE only after DORMANT (3 ms later) had
        # replaced it in a reader history of 1 (the publishers' depth 1 is what a late joiner
        # gets; a reader's depth is its own)
        states = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
        n.create_subscription(String, '/quad/mode', self._on_mode, states)
        n.create_subscription(String, '/quad/looping/state',
                              lambda m: self.loop_states.append(m.data), states)
        n.create_subscription(String, '/quad/navigation/state',
                              lambda m: self.nav_states.append(m.data), states)
        n.create_subscription(Path, '/quad/planned_path', self.plans.append, qos.LATCHED)
        n.create_subscription(Odometry, '/quad/trajectory_ref', self._on_traj, qos.OBSERVER)
        self.pub_goal = n.create_publisher(PoseStamped, '/quad/goal_pose', qos.COMMAND)
        self.pub_wp = n.create_publisher(Path, '/quad/waypoints', qos.COMMAND)
        self.pub_joy = n.create_publisher(Joy, '/joy', qos.COMMAND)
        self.clients = {}

    def logs(self) -> str:
        return '\n'.join(f'--- {p.log_path.name}\n{p.output()[-1500:]}' for p in self.procs)

    def _on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        yaw = euler_from_quat(quat_from_msg(msg.pose.pose.orientation))[2]
        self.odom = msg
        t = stamp_to_ns(msg.header.stamp) * 1e-9
        self.track.append((t, p.x, p.y, p.z, yaw, self.mode))
        self.omega_y.append((t, msg.twist.twist.angular.y))

    def _on_mode(self, msg: String) -> None:
        self.modes.append((self.t, msg.data))

    def _on_traj(self, msg: Odometry) -> None:
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        self.traj.append((stamp_to_ns(msg.header.stamp) * 1e-9, p.x, p.y, p.z, v.x, v.y, v.z,
                          self.mode))

    @property
    def t(self) -> float:
        return self.track[-1][0] if self.track else 0.0

    @property
    def mode(self) -> str:
        return self.modes[-1][1] if self.modes else ''

    @property
    def pos(self):
        return self.track[-1][1:5]

    def wait(self, pred, timeout_sec: float, what: str) -> None:
        assert self.probe.spin_until(pred, timeout_sec), \
            f'timed out waiting for {what}; mode {self.mode}, ' \
            f'pos {self.pos if self.track else None}' \
            f'\nmodes {[m for _, m in self.modes]}\n{self.logs()}'

    def wait_mode(self, label: str, timeout_sec: float) -> None:
        self.wait(lambda: self.mode == label, timeout_sec, f'mode {label}')

    def wait_sim(self, duration_s: float, timeout_sec: float) -> None:
        t_end = self.t + duration_s
        self.wait(lambda: self.t >= t_end, timeout_sec, f'{duration_s} s of sim time')

    def call(self, service: str, timeout_sec: float = 30.0):
        if service not in self.clients:
            self.clients[service] = self.probe.node.create_client(Trigger, f'/quad/{service}')
        cli = self.clients[service]
        self.wait(cli.service_is_ready, timeout_sec, f'service {service}')
        fut = cli.call_async(Trigger.Request())
        self.wait(fut.done, timeout_sec, f'answer of {service}')
        return fut.result()

    def refused(self, service: str, *words: str) -> str:
        before = self.mode
        res = self.call(service)
        assert not res.success, (service, res.message)
        for w in words:
            assert w in res.message, (service, res.message)
        self.probe.spin_for(0.3)
        assert self.mode == before, (service, before, self.mode)
        return res.message

    def goal(self, x, y, z, yaw, frame='world') -> None:
        self.pub_goal.publish(pose_msg(self.odom.header.stamp, frame, x, y, z, yaw))

    def mission(self, points, z) -> None:
        path = Path()
        path.header.frame_id = 'world'
        path.header.stamp = self.odom.header.stamp
        path.poses = [pose_msg(path.header.stamp, 'world', x, y, z, 0.0) for x, y in points]
        self.pub_wp.publish(path)

    def joy(self, axes, duration_s: float, timeout_sec: float = 60.0) -> None:
        """Publish the sticks every 0.02 s of sim time for duration_s."""
        t_end = self.t + duration_s
        last = -1.0
        deadline = time.monotonic() + timeout_sec
        while self.t < t_end:
            assert time.monotonic() < deadline, f'joy: sim time stuck at {self.t}'
            if self.t - last >= 0.02:
                last = self.t
                self.pub_joy.publish(Joy(header=self.odom.header, axes=list(axes),
                                         buttons=[0, 0, 0, 0]))
            self.probe.executor.spin_once(timeout_sec=0.005)

    def diag_messages(self, word: str) -> list[str]:
        return [s.message for a in self.diags for s in a.status if word in s.message]


def _boot(full_graph, probe) -> Operator:
    procs = full_graph()
    op = Operator(probe, procs)
    op.wait(lambda: op.track and op.mode == 'LANDED', 90.0, 'the graph (odom and LANDED)')
    assert op.probe.wait_for_subscribers(op.pub_goal, 30.0)
    assert op.probe.wait_for_subscribers(op.pub_wp, 30.0)
    # the control layers derive their gains at start (seconds, more on a cache miss): wait
    # until they are in the graph (height + position + navigation on position_ref, angle on imu)
    n = op.probe.node
    op.wait(lambda: n.count_subscribers('/quad/position_ref') >= 3
            and n.count_subscribers('/quad/imu') >= 1
            and n.count_subscribers('/quad/height/enable') >= 1, 120.0, 'the control layers')
    return op


def _takeoff(op: Operator) -> None:
    x0, y0 = op.pos[:2]
    op.wait(lambda: op.call('takeoff').success or op.probe.spin_until(lambda: False, 1.0), 60.0,
            'take-off accepted')
    op.wait_mode('POSITION:HOLD', 60.0)
    x, y, z, _ = op.pos
    assert abs(z - 1.0) < 0.1 and math.hypot(x - x0, y - y0) < 0.15, (op.pos, x0, y0)


def _segment(op: Operator, label: str, t0: float) -> list:
    return [r for r in op.track if r[0] >= t0 and r[5] == label]


def test_stale_odom_gives_last_resort_failsafe(node_logs, ros_env):
    """The executive alone: the probe owns /clock and odom, then stops odom."""
    exe = start_node('executive', 'quad_navigation.executive_node', node_logs, ros_env,
                     ['navigation.yaml'])
    with probe_beside(exe, 'stale_probe') as probe:
        modes = probe.collect(String, '/quad/mode', qos.LATCHED)
        thrust = probe.collect(WrenchStamped, '/quad/thrust_cmd', qos.COMMAND)
        att = probe.collect(QuaternionStamped, '/quad/attitude_cmd', qos.COMMAND)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        clock = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
        odom = probe.node.create_publisher(Odometry, '/quad/odom', qos.SENSOR)
        cli = probe.node.create_client(Trigger, '/quad/takeoff')
        # stand-ins for the control layers the take-off guard looks for: their lifecycle
        # get_state services answer 'active'
        from lifecycle_msgs.srv import GetState

        def active(_req, res):
            res.current_state.id, res.current_state.label = 3, 'active'
            return res
        for layer in ('angle', 'height', 'position'):
            probe.node.create_service(GetState, f'/quad/{layer}_controller/get_state',
                                      active)
        hs = probe.node.create_publisher(String, '/quad/height/state', qos.LATCHED)
        hs.publish(String(data='IDLE'))
        assert probe.wait_for_subscribers(odom, 60.0), exe.output()
        assert probe.wait_for_subscribers(clock, 10.0)
        t_ns = [1_000_000_000]

        def run(seconds, with_odom):
            for _ in range(int(seconds / 0.01)):
                t_ns[0] += 10_000_000
                clock.publish(Clock(clock=ns_to_stamp(t_ns[0])))
                if with_odom:
                    m = Odometry()
                    m.header.stamp = ns_to_stamp(t_ns[0])
                    m.pose.pose.position.z = 0.0     # on the ground: starts LANDED
                    m.pose.pose.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
                    odom.publish(m)
                probe.spin_for(0.005)
        run(0.5, True)
        assert probe.spin_until(lambda: modes and modes[-1].data == 'LANDED', 10.0)
        assert probe.spin_until(cli.service_is_ready, 20.0)
        deadline = time.monotonic() + 20.0
        while True:   # until the executive has seen the stand-ins' lifecycle states
            fut = cli.call_async(Trigger.Request())
            while not fut.done():
                run(0.05, True)
            if fut.result().success or 'not active' not in fut.result().message or \
                    time.monotonic() > deadline:
                break
        assert fut.result().success, fut.result().message
        run(0.3, True)
        assert modes[-1].data == 'TAKE_OFF', [m.data for m in modes]
        assert not thrust
        run(0.6, False)
        assert probe.spin_until(lambda: modes[-1].data == 'FAILSAFE:LAST_RESORT', 5.0), \
            [m.data for m in modes]
        run(0.3, False)
        assert thrust and att
        assert abs(thrust[-1].wrench.force.z - 0.9 * 0.53 * 9.806) < 1e-3
        r, p, _ = euler_from_quat(quat_from_msg(att[-1].quaternion))
        assert abs(r) < 1e-9 and abs(p) < 1e-9
        assert any('publisher of last resort' in s.message for a in diags
                   for s in a.status)


class FakeVehicle:
    """The probe as the plant: /clock, odom (100 Hz) and optionally imu (500 Hz)."""

    def __init__(self, probe: RosProbe) -> None:
        self.probe = probe
        n = probe.node
        self.clock = n.create_publisher(Clock, '/clock', qos.CLOCK)
        self.odom = n.create_publisher(Odometry, '/quad/odom', qos.SENSOR)
        self.imu = n.create_publisher(Imu, '/quad/imu', qos.SENSOR)
        self.t_ns = 1_000_000_000
        self.position = [0.0, 0.0, 2.0]
        self.vz = 0.0
        self.imu_stamps = []

    def wait_for_node(self, proc, pub, states, first: str) -> None:
        """The node under test (``proc``) is up: it subscribes to ``pub`` (60 s: its start on a
        loaded machine) and to this odom (20 s), and its latched state is ``first`` (20 s)."""
        assert self.probe.wait_for_subscribers(pub, 60.0), proc.output()
        assert self.probe.wait_for_subscribers(self.odom, 20.0)
        assert self.probe.spin_until(lambda: states and states[-1].data == first, 20.0)

    def run(self, seconds: float, imu: bool = False) -> None:
        for k in range(int(round(seconds / 0.002))):
            self.t_ns += 2_000_000
            stamp = ns_to_stamp(self.t_ns)
            self.clock.publish(Clock(clock=stamp))
            if imu:
                m = Imu()
                m.header.stamp = stamp
                m.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
                m.linear_acceleration.z = 9.806
                self.imu.publish(m)
                self.imu_stamps.append(self.t_ns)
            if (self.t_ns // 2_000_000) % 5 == 0:
                o = Odometry()
                o.header.stamp = stamp
                o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = \
                    self.position
                o.pose.pose.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
                o.twist.twist.linear.z = self.vz
                self.odom.publish(o)
            self.probe.spin_for(0.001)


@contextmanager
def _alone_with_vehicle(name, node_logs, ros_env):
    """quad_navigation's ``name`` node alone as a process, the probe beside it as its vehicle:
    (process, probe, FakeVehicle); the node is stopped on leaving, exit code 0 (probe_beside)."""
    proc = start_node(name, f'quad_navigation.{name}_node', node_logs, ros_env,
                      ['navigation.yaml'])
    with probe_beside(proc, f'{name}_node_probe') as probe:
        yield proc, probe, FakeVehicle(probe)


def test_navigation_node_plans_refuses_and_is_silent_when_disabled(node_logs, ros_env):
    with _alone_with_vehicle('navigation', node_logs, ros_env) as (nav, probe, veh):
        n = probe.node
        att = probe.collect(QuaternionStamped, '/quad/attitude_cmd', qos.COMMAND)
        plans = probe.collect(Path, '/quad/planned_path', qos.LATCHED)
        states = probe.collect(String, '/quad/navigation/state', qos.LATCHED)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        wp = n.create_publisher(Path, '/quad/waypoints', qos.COMMAND)
        mode = n.create_publisher(String, '/quad/mode', qos.LATCHED)
        enable = n.create_publisher(Bool, '/quad/navigation/enable', qos.LATCHED)
        vel = n.create_publisher(TwistStamped, '/quad/velocity_ref', qos.COMMAND)
        veh.wait_for_node(nav, wp, states, 'IDLE')
        veh.run(0.2)

        def path(points, frame='world'):
            m = Path()
            m.header.frame_id = frame
            m.poses = [pose_msg(m.header.stamp, 'world', x, y, 2.0, 0.0) for x, y in points]
            return m
        refusals = lambda: [s.message for a in diags for s in a.status  # noqa: E731
                            if 'waypoints refused' in s.message]
        wp.publish(path([(1.0, math.nan)]))
        wp.publish(path([(0.1 * i, 0.0) for i in range(1, 61)]))
        wp.publish(path([(1.0, 1.0)], frame='base_link'))
        wp.publish(path([(20.0, 0.0)]))
        assert probe.spin_until(lambda: len(refusals()) >= 4, 20.0), refusals()
        r = refusals()
        assert any('NaN' in m for m in r) and any('max_points' in m for m in r) and \
            any('frame_id' in m for m in r) and \
            any('x=20 is above the envelope maximum 10' in m for m in r), r
        assert states[-1].data == 'REFUSED' and not plans
        wp.publish(path([(2.0, 0.0), (2.0, 2.0)]))
        assert probe.spin_until(lambda: plans and states[-1].data == 'PLANNED', 20.0)
        first, last = plans[-1].poses[0].pose.position, plans[-1].poses[-1].pose.position
        assert math.hypot(first.x, first.y) < 1e-9      # current position prepended
        assert math.hypot(last.x - 2.0, last.y - 2.0) < 1e-9 and abs(last.z - 2.0) < 1e-9
        # a mode alone, or an enable alone, gives no attitude_cmd
        mode.publish(String(data='TRAJECTORY'))
        veh.run(0.3)
        assert not att
        mode.publish(String(data='POSITION:DONE'))
        enable.publish(Bool(data=True))
        veh.run(0.3)
        assert not att
        mode.publish(String(data='TRAJECTORY'))
        veh.run(0.5)
        assert len(att) > 20 and states[-1].data == 'TRACKING', (len(att), states[-1])
        for m in att:
            r_, p_, _ = euler_from_quat(quat_from_msg(m.quaternion))
            assert abs(r_) <= math.radians(8.0) + 1e-9 and abs(p_) <= math.radians(8.0) + 1e-9
        # leaving TRAJECTORY cancels the mission
        mode.publish(String(data='POSITION:HOLD'))
        veh.run(0.2)
        assert states[-1].data == 'IDLE'
        k = len(att)
        veh.run(0.3)
        assert len(att) == k
        # fly-by-wire velocity loop: pitch = K_v (v_ref - v) + feed-forward, within 8 deg
        mode.publish(String(data='FLY_BY_WIRE:ACTIVE'))
        tw = TwistStamped()
        tw.twist.linear.x = 0.5
        veh.run(0.1)
        for _ in range(10):
            tw.header.stamp = ns_to_stamp(veh.t_ns)
            vel.publish(tw)
            veh.run(0.02)
        _, pitch, _ = euler_from_quat(quat_from_msg(att[-1].quaternion))
        # K_v e plus the drag feed-forward atan(d v_ref / g) (docs/navigation.md)
        assert abs(pitch - (0.15 * 0.5 + math.atan(0.1505 * 0.5 / 9.806))) < 1e-6, pitch
        enable.publish(Bool(data=False))
        veh.run(0.2)
        k = len(att)
        veh.run(0.3)
        assert len(att) == k


def test_looping_node_guards_and_imu_subscription(node_logs, ros_env):
    with _alone_with_vehicle('looping', node_logs, ros_env) as (loop, probe, veh):
        n = probe.node
        motor = probe.collect(JointState, '/quad/motor_cmd', qos.COMMAND)
        states = probe.collect(String, '/quad/looping/state', qos.LATCHED)
        enable = n.create_publisher(Bool, '/quad/looping/enable', qos.LATCHED)
        hs = n.create_publisher(String, '/quad/height/state', qos.LATCHED)
        veh.wait_for_node(loop, enable, states, 'DORMANT')
        hs.publish(String(data='HOVER'))
        veh.run(0.1)
        assert n.count_subscribers('/quad/imu') == 0
        # low altitude: refused with the reason, no motor command
        enable.publish(Bool(data=True))
        assert probe.spin_until(lambda: n.count_subscribers('/quad/imu') == 1, 20.0)
        veh.run(0.1, imu=True)
        assert probe.spin_until(lambda: states[-1].data.startswith('REFUSED'), 5.0)
        assert 'safe altitude' in states[-1].data and not motor, states[-1].data
        enable.publish(Bool(data=False))
        assert probe.spin_until(lambda: n.count_subscribers('/quad/imu') == 0, 20.0)
        assert probe.spin_until(lambda: states[-1].data == 'DORMANT', 5.0)
        # at 5 m hovering: LIFT_OFF at U_max, stamped with the imu frame; SPIN at 2.6 m/s
        veh.position = [0.0, 0.0, 5.0]
        veh.run(0.1)
        enable.publish(Bool(data=True))
        assert probe.spin_until(lambda: n.count_subscribers('/quad/imu') == 1, 20.0)
        veh.run(0.1, imu=True)
        assert probe.spin_until(lambda: motor and states[-1].data == 'LIFT_OFF', 5.0), \
            [s.data for s in states]
        assert list(motor[-1].effort) == [12.0] * 4
        assert stamp_to_ns(motor[-1].header.stamp) in veh.imu_stamps
        veh.vz = 3.0
        veh.run(0.03, imu=True)
        assert probe.spin_until(lambda: states[-1].data in ('SPIN', 'SPINNING'), 5.0)
        assert [s.data for s in states].count('SPIN') == 1
        assert any(list(m.effort) == [0.0, 0.0, 12.0, 12.0] for m in motor)
        # disabled mid-flip: silence at once, DORMANT, imu unsubscribed
        enable.publish(Bool(data=False))
        assert probe.spin_until(lambda: states[-1].data == 'DORMANT', 5.0)
        k = len(motor)
        veh.run(0.1, imu=True)
        assert len(motor) == k
        assert probe.spin_until(lambda: n.count_subscribers('/quad/imu') == 0, 20.0)


# -- the full graph: last in the module, so the single-node tests above never share the
# -- domain with it (the module-scoped graph lives until the end of the module)

def test_goal_mission_land_and_refusals(nav_op):
    t_wall = time.monotonic()
    op = nav_op
    # one graph per module: the operator comes from the fixture
    # on the ground: only take-off (and failsafe) make sense
    op.refused('flip', 'not allowed in LANDED')
    op.refused('execute_mission', 'not allowed in LANDED')
    op.refused('land', 'not allowed in LANDED')
    _takeoff(op)

    # refusals in the air leave POSITION:HOLD
    op.refused('flip', 'safe altitude')
    op.refused('execute_mission', 'no planned mission')
    n_refused = len(op.diag_messages('goal_pose refused'))
    op.goal(math.nan, 0.0, 2.0, 0.0)
    op.goal(50.0, 0.0, 2.0, 0.0)
    op.goal(0.0, 0.0, 2.0, 0.0, frame='base_link')
    op.wait(lambda: len(op.diag_messages('goal_pose refused')) >= n_refused + 3, 20.0,
            'three goal refusals')
    msgs = op.diag_messages('goal_pose refused')
    assert any('NaN' in m for m in msgs) and any('envelope' in m for m in msgs) and \
        any('frame_id' in m for m in msgs), msgs
    op.probe.spin_for(0.5)
    assert op.mode == 'POSITION:HOLD'

    # goal: z first, then xy with yaw held, then yaw
    t_goal = op.t
    op.goal(1.0, 1.0, 3.0, math.radians(90.0))
    op.wait_mode('POSITION:DONE', 120.0)
    op.wait_sim(2.0, 30.0)
    x, y, z, yaw = op.pos
    assert math.hypot(x - 1.0, y - 1.0) < 0.1 and abs(z - 3.0) < 0.1, op.pos
    assert abs(math.degrees(yaw) - 90.0) < 3.0, math.degrees(yaw)
    seq = [m for t, m in op.modes if t >= t_goal - 0.1 and m.startswith('POSITION:')]
    order = [s for s in ('POSITION:HEIGHT', 'POSITION:XY', 'POSITION:YAW',
                         'POSITION:DONE')]
    idx = [seq.index(s) for s in order]
    assert idx == sorted(idx), seq
    height = _segment(op, 'POSITION:HEIGHT', t_goal)
    assert height and max(math.hypot(r[1], r[2]) for r in height) < 0.15
    xy = _segment(op, 'POSITION:XY', t_goal)
    assert xy and max(abs(r[4]) for r in xy) < math.radians(3.0)

    # a short mission at 3 m: planned before it is flown
    points = [(3.0, 1.0), (3.0, 3.0), (1.0, 3.0), (1.0, 1.5)]
    n_plans = len(op.plans)
    op.mission(points, 3.0)
    op.wait(lambda: len(op.plans) > n_plans and op.nav_states[-1:] == ['PLANNED'], 20.0,
            'planned_path and PLANNED')
    plan = op.plans[-1]
    assert len(plan.poses) > 10
    end = plan.poses[-1].pose.position
    assert math.hypot(end.x - 1.0, end.y - 1.5) < 1e-6
    t_mission = op.t
    res = op.call('execute_mission')
    assert res.success, res.message
    op.wait(lambda: op.mode == 'TRAJECTORY', 10.0, 'TRAJECTORY')
    op.wait(lambda: 'DONE' in op.nav_states and op.mode.startswith('POSITION'), 150.0,
            'mission DONE')
    flown = [r for r in op.track if r[0] >= t_mission]
    reach = [min(math.hypot(r[1] - px, r[2] - py) for r in flown) for px, py in points]
    print(f'mission: waypoint reach {[round(d, 3) for d in reach]} m, '
          f'{len(plan.poses)} planned poses')
    assert max(reach) < 0.25, reach
    assert max(abs(r[3] - 3.0) for r in flown) < 0.2
    # trajectory_ref (issue 14) on the wire throughout TRAJECTORY: stamped with odom at 100 Hz
    # (a loaded machine may drop a sample or two), continuous (at most v_max = 2 m/s x the stamp
    # step), its twist consistent with its motion (C1), at the mission height, and silent after
    traj_odom = [r for r in flown if r[5].startswith('TRAJECTORY')]
    ref = [r for r in op.traj if r[0] >= t_mission]
    assert traj_odom and ref, (len(traj_odom), len(ref))
    t_a, t_b = traj_odom[0][0], traj_odom[-1][0]
    during = [r for r in ref if t_a <= r[0] <= t_b]
    assert len(during) >= 0.9 * (t_b - t_a) / 0.01, (len(during), t_b - t_a)
    for r0, r1 in zip(during, during[1:]):
        dt = r1[0] - r0[0]
        assert 0.0 < dt <= 0.1 + 1e-6, (r0[0], dt)
        step = math.dist(r0[1:3], r1[1:3])
        assert step <= 2.0 * dt + 1e-6, (r0[0], step, dt)
        mean_v = [(a + b) / 2 for a, b in zip(r0[4:6], r1[4:6])]
        assert math.dist([(b - a) / dt for a, b in zip(r0[1:3], r1[1:3])], mean_v) < 0.02
    assert max(abs(r[3] - 3.0) for r in during) < 0.05     # the held (mission) height
    assert math.hypot(during[-1][1] - 1.0, during[-1][2] - 1.5) < 0.01
    assert not [r for r in ref if r[0] > t_b + 0.1 and r[7].startswith('POSITION')]
    op.refused('execute_mission', 'no planned mission')   # the plan was consumed

    # land
    res = op.call('land')
    assert res.success, res.message
    op.wait_mode('LANDED', 90.0)
    assert op.pos[2] < 0.05, op.pos
    op.wait(lambda: not op.angle_enable[-1].data, 5.0, 'layers off after landing')
    transitions = op.diag_messages('transition ')
    assert any('LANDING -> LANDED' in m for m in transitions), transitions
    print(f'goal/mission/land test: {time.monotonic() - t_wall:.0f} s wall, '
      f'{op.t:.0f} s sim')


def _land_if_airborne(op) -> None:
    op.wait(lambda: op.mode == 'LANDED' or op.mode.startswith('POSITION:'), 180.0,
            'LANDED or a position hold')
    if op.mode != 'LANDED':
        res = op.call('land')
        assert res.success, res.message
    op.wait_mode('LANDED', 120.0)


def test_flip_then_failsafe(nav_op):
    t_wall = time.monotonic()
    op = nav_op
    # one graph per module: it landed after the mission test; take off again (if that test
    # failed in the air, land first, so this test's own checks still run and report)
    _land_if_airborne(op)
    # a goal sent during TAKE_OFF is queued (said so on /diagnostics) and sequenced when the
    # take-off completes, not refused or dropped
    x0, y0, _, yaw0 = op.pos
    op.wait(lambda: op.call('takeoff').success or op.probe.spin_until(lambda: False, 1.0), 60.0,
            'take-off accepted')
    op.wait(lambda: op.mode == 'TAKE_OFF', 10.0, 'TAKE_OFF')
    n_queued = len(op.diag_messages('queued until'))
    op.goal(x0, y0, 2.0, yaw0)
    op.wait(lambda: len(op.diag_messages('queued until')) > n_queued, 20.0, 'the goal queued')
    assert op.mode == 'TAKE_OFF', op.mode
    op.wait_mode('POSITION:DONE', 90.0)
    x, y, z, _ = op.pos
    assert abs(z - 2.0) < 0.1 and math.hypot(x - x0, y - y0) < 0.15, (op.pos, x0, y0)
    assert any(m.startswith('POSITION:HEIGHT') for _, m in op.modes[-6:]), op.modes[-6:]
    assert op.probe.wait_for_subscribers(op.pub_joy, 30.0)

    # fly-by-wire: half pitch stick -> v_x = 2 m/s x (0.5 - db) / (1 - db); throttle is
    # ignored while the sticks move; release -> brake -> hold the position (POSITION:HOLD)
    res = op.call('set_mode_fly_by_wire')
    assert res.success, res.message
    op.wait_mode('FLY_BY_WIRE:HOLD', 10.0)
    op.joy([0.0, 0.5, 0.0, 0.0], 4.0)
    assert op.mode == 'FLY_BY_WIRE:ACTIVE', op.mode
    recent = [r for r in op.track if r[0] >= op.t - 1.0]
    dt = recent[-1][0] - recent[0][0]
    vx_w = (recent[-1][1] - recent[0][1]) / dt
    vy_w = (recent[-1][2] - recent[0][2]) / dt
    yaw = recent[-1][4]          # held during fly-by-wire: the yaw-aligned frame
    vx = math.cos(yaw) * vx_w + math.sin(yaw) * vy_w
    vy = -math.sin(yaw) * vx_w + math.cos(yaw) * vy_w
    v_expected = 2.0 * (0.5 - 0.05) / 0.95
    print(f'fly-by-wire: forward {vx:.3f} m/s (expected {v_expected:.3f}), sideways '
          f'{vy:.3f} m/s (yaw {math.degrees(yaw):.0f} deg)')
    # MODEL_SPEC 9 / issue 15: within 10 % (the drag feed-forward of docs/navigation.md)
    assert abs(vx - v_expected) < 0.10 * v_expected and abs(vy) < 0.1, (vx, vy)
    z_before = op.pos[2]
    op.joy([0.0, 0.5, 0.0, 1.0], 1.0)       # throttle while moving: ignored
    assert abs(op.pos[2] - z_before) < 0.1, (z_before, op.pos)
    op.joy([0.0, 0.0, 0.0, 0.0], 0.5)
    op.wait_mode('POSITION:HOLD', 30.0)
    hold = op.pos
    op.wait_sim(2.0, 30.0)
    assert math.dist(op.pos[:3], hold[:3]) < 0.15, (hold, op.pos)
    assert any(m == 'FLY_BY_WIRE:BRAKING' for _, m in op.modes)

    op.goal(0.0, 0.0, 4.2, 0.0)
    op.wait_mode('POSITION:DONE', 90.0)
    op.wait_sim(2.0, 30.0)
    pre = op.pos
    n_loop = len(op.loop_states)
    t_req = op.t
    res = op.call('flip')
    assert res.success, res.message
    op.wait(lambda: op.mode.startswith('LOOPING'), 10.0, 'LOOPING')
    op.wait(lambda: op.mode.startswith('POSITION'), 60.0, 'back in POSITION')
    # looping/state and mode come from two publishers: DONE may arrive just after the mode
    op.wait(lambda: 'DONE' in op.loop_states[n_loop:], 10.0, 'looping DONE')
    states = op.loop_states[n_loop:]
    for st_ in ('SPIN', 'SPINNING', 'COUNTER_SPIN', 'DONE'):
        assert st_ in states, states
    done = op.diag_messages('flip done')
    assert done, op.diag_messages('flip')
    t_flip = min(t for t, m in op.modes if t >= t_req and m.startswith('LOOPING'))
    op.wait_mode('POSITION:DONE', 60.0)
    t_back = op.t
    op.wait_sim(2.0, 30.0)
    x, y, z, _ = op.pos
    # the oracle is the plant's own state, not the looping node's report: the pitch
    # rotation integrated from odom's body rate (100 Hz, trapezoid) over the whole flip,
    # from the request to POSITION:DONE (the vehicle is level at both ends)
    w = [(t, wy) for t, wy in op.omega_y if t_flip <= t <= t_back]
    loop_deg = math.degrees(sum(0.5 * (a[1] + b[1]) * (b[0] - a[0])
                                for a, b in zip(w, w[1:])))
    flip_track = [r for r in op.track if r[0] >= t_flip and r[0] <= t_back + 2.0]
    z_min = min(r[3] for r in flip_track)
    x_exc = max(abs(r[1] - pre[0]) for r in flip_track)
    y_exc = max(abs(r[2] - pre[1]) for r in flip_track)
    # recovery: from the request until the vehicle stays within 0.2 m of the pre-flip
    # position (MODEL_SPEC 9.2: back within 0.2 m in <= 15 s)
    away = [r[0] for r in op.track if r[0] >= t_flip and math.dist(r[1:4], pre[:3]) > 0.2]
    recovery_s = (max(away) - t_flip) if away else 0.0
    reported = float(done[-1].split('rotation ')[1].split(' deg')[0])
    print(f'flip: loop {loop_deg:.1f} deg from odom (the looping node reports {reported:.0f} '
          f'deg, its own integral); z min {z_min:.2f} m (pre-flip '
          f'{pre[2]:.2f}); |x| {x_exc:.2f} m, |y| {y_exc:.2f} m; back within 0.2 m '
          f'{recovery_s:.1f} s after the request; POSITION:DONE {t_back - t_flip:.1f} s; '
          f'final error {math.dist((x, y, z), pre[:3]):.3f} m')
    assert abs(loop_deg - 360.0) <= 20.0, loop_deg
    assert z_min >= 2.5, z_min
    assert recovery_s <= 15.0, recovery_s
    assert x_exc <= 3.0 and y_exc <= 0.5, (x_exc, y_exc)
    assert math.dist((x, y, z), pre[:3]) < 0.2, (op.pos, pre)

    # failsafe from POSITION: a controlled descent to the ground
    res = op.call('failsafe')
    assert res.success, res.message
    op.wait(lambda: op.mode.startswith('FAILSAFE'), 10.0, 'FAILSAFE')
    assert op.mode == 'FAILSAFE:DESCENT'
    op.wait_mode('LANDED', 120.0)
    assert op.pos[2] < 0.05, op.pos
    fs = [r for r in op.track if r[5].startswith('FAILSAFE')]
    assert max(math.hypot(r[1] - x, r[2] - y) for r in fs) < 0.5
    print(f'flip/failsafe test: {time.monotonic() - t_wall:.0f} s wall, {op.t:.0f} s sim')
