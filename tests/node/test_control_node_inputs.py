"""Bad and missing inputs into the angle and height nodes, each alone as a process; the probe owns
/clock and the state (level, at rest), so every command the node computes is a known constant.

- angle_controller: with no thrust_cmd it holds the trim (hover thrust: all four motors at the
  plant's hover voltage u_H, from quad_plant's trim, an independent computation); NaN and
  over-limit attitude_cmd / thrust_cmd are refused on /diagnostics and the last valid ones are
  held (the motor command does not change by a microvolt); when the references go stale
  (reference_timeout_s of sim time) it says so and keeps holding the last valid ones.
- height_controller: NaN and out-of-envelope position_ref are refused and the last valid
  reference is held (thrust and automaton state unchanged).
"""
import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, QuaternionStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from node_common import probe_beside

from quad_msgs_tools import qos
from quad_msgs_tools.convert import ns_to_stamp, pose_msg, quat_to_msg
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_plant.core.params import os4_params
from quad_plant.core.state import quat_from_euler
from quad_plant.core.trim import hover_trim

U_HOVER = hover_trim(os4_params()).voltage_v
HOVER_N = os4_params().mass_kg * os4_params().gravity_m_s2
U_MAX = os4_params().u_max_v


def _node(module, name, node_logs, ros_env, **params):
    argv = node_argv(module, params_files=[CONFIG_DIR / 'control.yaml'],
                     params={'enabled_at_start': True, **params})
    return NodeProcess(argv, node_logs / f'{name}.log', env=ros_env).start()


def _diag(diags, word):
    return [s.message for a in diags for s in a.status if word in s.message]


class _Lockstep:
    """The probe as the node's clock and state source, in lockstep: ``frames(seconds)`` sends one
    frame a state period (/clock advanced by the period, then the state ``make_state(stamp)``
    stamped with it) and waits up to 10 s for the node's answer on ``answers`` before the next."""

    def __init__(self, probe, proc, state_type, state_topic, period_s, make_state, answers):
        self.probe, self.proc, self.make_state, self.answers = probe, proc, make_state, answers
        self.clock = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
        self.state = probe.node.create_publisher(state_type, state_topic, qos.SENSOR)
        self.period_s = period_s
        self.period_ns = int(round(period_s * 1e9))
        self.ns = 1_000_000_000

    def wait_for_subscribers(self, *refs) -> None:
        """The node subscribes to the state, to each reference publisher and to /clock (90 s
        each: its start on a loaded machine)."""
        for pub in (self.state, *refs, self.clock):
            assert self.probe.wait_for_subscribers(pub, 90.0), self.proc.output()

    def stamp(self):
        return ns_to_stamp(self.ns)

    def __call__(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.period_s))):
            self.ns += self.period_ns
            self.clock.publish(Clock(clock=self.stamp()))
            m = self.make_state(self.stamp())
            k = len(self.answers)
            self.state.publish(m)
            assert self.probe.spin_until(lambda: len(self.answers) > k, 10.0), \
                self.proc.output()


def test_angle_node_trim_refusals_and_stale_references(node_logs, ros_env):
    angle = _node('quad_control.angle_node', 'angle', node_logs, ros_env,
                  reference_timeout_s=0.5)
    with probe_beside(angle, 'angle_inputs') as probe:
        motor = probe.collect(JointState, '/quad/motor_cmd', qos.COMMAND)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        n = probe.node
        att = n.create_publisher(QuaternionStamped, '/quad/attitude_cmd', qos.COMMAND)
        thrust = n.create_publisher(WrenchStamped, '/quad/thrust_cmd', qos.COMMAND)

        def level_imu(stamp):
            m = Imu()
            m.header.stamp = stamp
            m.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
            return m
        # level, at rest: imu at 500 Hz with /clock; answered one by one
        frames = _Lockstep(probe, angle, Imu, '/quad/imu', 0.002, level_imu, motor)
        frames.wait_for_subscribers(att, thrust)

        def u():
            return np.array(motor[-1].effort)

        def attitude(roll, pitch=0.0):
            m = QuaternionStamped()
            m.header.stamp = frames.stamp()
            m.quaternion = quat_to_msg(quat_from_euler(roll, pitch, 0.0))
            return m

        def force(fz):
            m = WrenchStamped()
            m.header.stamp = frames.stamp()
            m.wrench.force.z = fz
            return m

        # trim without a thrust command (and level with no attitude reference)
        frames(0.1)
        np.testing.assert_allclose(u(), [U_HOVER] * 4, atol=0.01)
        # a valid reference: roll 5 deg right-side down, 6 N
        att.publish(attitude(math.radians(5.0)))
        thrust.publish(force(6.0))
        probe.spin_for(0.2)
        frames(0.1)
        good = u()
        assert good[0] > good[1] and good[3] > good[2]        # rotors 1, 4 (+u_phi) up
        assert good.mean() > U_HOVER + 0.1                    # more than the trim
        # bad ones: refused with a reason, the last valid held exactly
        n_ref = len(_diag(diags, 'refused'))
        bad_att = attitude(0.0)
        bad_att.quaternion.x = math.nan
        for m in (bad_att, attitude(math.radians(60.0)), attitude(0.0, math.radians(-45.0))):
            att.publish(m)
        for fz in (math.nan, -1.0, math.inf):
            thrust.publish(force(fz))
        assert probe.spin_until(lambda: len(_diag(diags, 'refused')) >= n_ref + 6, 20.0), \
            _diag(diags, 'refused')
        msgs = _diag(diags, 'refused')[n_ref:]
        assert sum('attitude_cmd refused' in m for m in msgs) == 3, msgs
        assert sum('thrust_cmd refused' in m for m in msgs) == 3, msgs
        frames(0.1)
        np.testing.assert_allclose(u(), good, atol=1e-6)
        # more than the four rotors can give (400 N, ~80x hover): clamped to 4 T(U_max),
        # not refused: the motors go to (and stay within) the supply limit
        thrust.publish(force(400.0))
        probe.spin_for(0.2)
        frames(0.1)
        high = u()
        assert high.max() <= U_MAX + 1e-6 and high.mean() > good.mean() + 1.0, high
        assert not [m for m in _diag(diags, 'refused')[n_ref:] if '400' in m]
        thrust.publish(force(6.0))         # the valid command again, held when stale
        probe.spin_for(0.2)
        frames(0.1)
        np.testing.assert_allclose(u(), good, atol=1e-6)
        # stale: no reference for > reference_timeout_s of sim time -> WARN, still held
        frames(0.7)
        stale = _diag(diags, 'stale')
        assert any('attitude_cmd stale' in m and 'holding the last valid' in m
                   for m in stale), stale
        assert any('thrust_cmd stale' in m for m in stale), stale
        np.testing.assert_allclose(u(), good, atol=1e-6)


def test_height_node_refuses_bad_references_and_holds_the_last_valid(node_logs, ros_env):
    height = _node('quad_control.height_node', 'height', node_logs, ros_env)
    with probe_beside(height, 'height_inputs') as probe:
        thrust = probe.collect(WrenchStamped, '/quad/thrust_cmd', qos.COMMAND)
        states = probe.collect(String, '/quad/height/state', qos.LATCHED)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        ref = probe.node.create_publisher(PoseStamped, '/quad/position_ref', qos.COMMAND)

        def at_rest_at_2m(stamp):
            m = Odometry()
            m.header.stamp = stamp
            m.pose.pose.position.z = 2.0
            m.pose.pose.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
            return m
        # at rest at 2 m: odom at 100 Hz with /clock, each answered
        run = _Lockstep(probe, height, Odometry, '/quad/odom', 0.01, at_rest_at_2m, thrust)
        run.wait_for_subscribers(ref)

        run(0.1)
        ref.publish(pose_msg(run.stamp(), 'world', 0.0, 0.0, 2.0, 0.0))
        probe.spin_for(0.2)
        run(1.0)                      # e = 0, at rest: SETTLE -> HOVER after 0.5 s
        assert states and states[-1].data == 'HOVER', [s.data for s in states]
        held = thrust[-1].wrench.force.z
        assert abs(held - HOVER_N) < 0.05 * HOVER_N, held
        n_ref = len(_diag(diags, 'position_ref refused'))
        stamp = run.stamp()
        for m in (pose_msg(stamp, 'world', 0.0, 0.0, math.nan, 0.0),
                  pose_msg(stamp, 'world', 0.0, 0.0, 50.0, 0.0),
                  pose_msg(stamp, 'world', 0.0, 0.0, -3.0, 0.0),
                  pose_msg(stamp, 'world', math.inf, 0.0, 2.0, 0.0)):
            ref.publish(m)
        assert probe.spin_until(
            lambda: len(_diag(diags, 'position_ref refused')) >= n_ref + 4, 20.0), \
            _diag(diags, 'position_ref refused')
        run(0.5)
        # the last valid reference (2 m) still rules: same thrust, still HOVER, no CHANGE
        assert abs(thrust[-1].wrench.force.z - held) < 1e-9, (thrust[-1].wrench.force.z, held)
        assert states[-1].data == 'HOVER' and 'CHANGE' not in [s.data for s in states]
