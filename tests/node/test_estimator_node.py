"""The graph on the state estimator (issue 11): plant_sim with its sensor models, state_estimator,
the three control layers and the executive as separate processes; no controller reads the truth.

Stated tolerances:
- the plant publishes sensors/imu, sensors/position, sensors/height and ground_truth/odom, and
  no odom or imu of its own: every odom and imu sample comes from the estimator;
- take-off on the estimate: POSITION:HOLD at 1 m, the true height within 0.1 m;
- hover: the estimate (odom) against the truth (ground_truth/odom) at the same stamps: position
  error RMS < 5 mm and max < 2 cm (motion capture, 1 mm), a real covariance on odom;
- the position sensor's stream lost (plant_sim sensors.position_stream false): estimator/state
  STALE 0.45-0.7 s after the last fix's stamp (its 0.5 s timeout), the executive answers
  POSITION:DEGRADED at once and LANDING:DEGRADED 10 s (+-0.1) after the loss (its own t_s),
  LANDED with the true z < 0.05 m; the true height held within 0.15 m while degraded, the
  true xy within 1 m, the touch-down slower than 1 m/s; /diagnostics names the estimator;
- a NaN fix from a second publisher: refused on /diagnostics, the estimate unaffected;
- the stream back: estimator/state OK again, take-off accepted again (and landed at once).
"""
import math
import os
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from node_common import start_node

from quad_msgs_tools import qos
from quad_msgs_tools.convert import ns_to_stamp, stamp_to_ns
from quad_msgs_tools.probe import RosProbe

RTF = 2.0
STATES = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope='module')
def estimator_graph(tmp_path_factory):
    logs = tmp_path_factory.mktemp('estimator_graph_logs')
    env = dict(os.environ)
    procs = [start_node('plant', 'quad_plant.plant_node', logs, env, ['plant.yaml'],
                        **{'initial.position_m': [0.0, 0.0, 0.0], 'lockstep': True,
                           'real_time_factor': RTF, 'lockstep_timeout_s': 1.0,
                           'sensors.enabled': True, 'sensors.seed': 3})]
    try:
        procs.append(start_node('state_estimator', 'quad_navigation.state_estimator_node', logs,
                                env, ['navigation.yaml']))
        for layer in ('angle', 'height', 'position'):
            procs.append(start_node(layer, f'quad_control.{layer}_node', logs, env,
                                    ['control.yaml']))
        procs.append(start_node('executive', 'quad_navigation.executive_node', logs, env,
                                ['navigation.yaml']))
        yield procs
    finally:
        codes = [p.stop(signal.SIGINT) for p in procs]
    assert all(c == 0 for c in codes), [(p.argv[2], c, p.output()[-2000:])
                                        for p, c in zip(procs, codes)]


class Watch:
    """The probe's view: the estimate, the truth, the modes, the estimator's health."""

    def __init__(self, probe: RosProbe, procs) -> None:
        self.probe, self.procs = probe, procs
        n = probe.node
        self.est = {}       # stamp ns -> (x, y, z, pose variance x)
        self.truth = {}     # stamp ns -> (x, y, z, vz)
        self.t = 0.0
        self.modes = []     # (sim t, label)
        self.health = []    # (sim t, state)
        n.create_subscription(Odometry, '/quad/ground_truth/odom', self._on_truth, qos.OBSERVER)
        n.create_subscription(String, '/quad/mode',
                              lambda m: self.modes.append((self.t, m.data)), STATES)
        n.create_subscription(String, '/quad/estimator/state',
                              lambda m: self.health.append((self.t, m.data)), STATES)
        self.diags = probe.collect(DiagnosticArray, '/diagnostics', qos.OBSERVER)
        self.fix_stamps = []    # sensors/position header stamps [s]
        n.create_subscription(PoseWithCovarianceStamped, '/quad/sensors/position',
                              lambda m: self.fix_stamps.append(stamp_to_ns(m.header.stamp)
                                                               * 1e-9), qos.OBSERVER)
        self.set_params = n.create_client(SetParameters, '/quad/plant_sim/set_parameters')
        self.takeoff = n.create_client(Trigger, '/quad/takeoff')

    def _on_truth(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        t_ns = stamp_to_ns(msg.header.stamp)
        self.t = t_ns * 1e-9
        self.truth[t_ns] = (p.x, p.y, p.z, msg.twist.twist.linear.z)

    @property
    def mode(self) -> str:
        return self.modes[-1][1] if self.modes else ''

    def logs(self) -> str:
        return '\n'.join(f'--- {p.log_path.name}\n{p.output()[-1500:]}' for p in self.procs)

    def wait(self, pred, timeout_sec: float, what: str) -> None:
        assert self.probe.spin_until(pred, timeout_sec), \
            f'timed out waiting for {what}; mode {self.mode}, t {self.t:.2f}, health ' \
            f'{self.health[-3:]}\nmodes {[m for _, m in self.modes]}\n{self.logs()}'

    def call(self, cli, request, what: str):
        self.wait(cli.service_is_ready, 60.0, f'service {what}')
        fut = cli.call_async(request)
        self.wait(fut.done, 60.0, f'answer of {what}')
        return fut.result()

    def position_stream(self, on: bool) -> None:
        req = SetParameters.Request(parameters=[ParameterMsg(
            name='sensors.position_stream',
            value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=on))])
        res = self.call(self.set_params, req, 'plant_sim/set_parameters')
        assert all(r.successful for r in res.results), res

    def executive_t_s(self, *words: str) -> float:
        """The executive's own sim time (its t_s value) of the first /diagnostics status whose
        message has all ``words``; NaN when there is none yet."""
        for a in self.diags:
            for st in a.status:
                if all(wd in st.message for wd in words):
                    return float({kv.key: kv.value for kv in st.values}.get('t_s', 'nan'))
        return math.nan

    def estimate_errors(self, t0: float, t1: float) -> list:
        return [math.dist(self.est[k][:3], self.truth[k][:3]) for k in sorted(self.est)
                if k in self.truth and t0 <= k * 1e-9 < t1]


def test_the_graph_flies_on_the_estimate_and_lands_when_the_fixes_stop(estimator_graph):
    with RosProbe('estimator_probe') as probe:
        w = Watch(probe, estimator_graph)

        def on_est(msg):
            p = msg.pose.pose.position
            w.est[stamp_to_ns(msg.header.stamp)] = (p.x, p.y, p.z, msg.pose.covariance[0])
        # the estimate: /quad/odom has the estimator as its only publisher
        probe.node.create_subscription(Odometry, '/quad/odom', on_est, qos.OBSERVER)
        w.wait(lambda: w.mode == 'LANDED' and w.est and w.truth, 120.0,
               'the graph on the estimator (odom, ground_truth/odom, LANDED)')
        n = probe.node
        w.wait(lambda: n.count_subscribers('/quad/position_ref') >= 2
               and n.count_subscribers('/quad/imu') >= 1, 120.0, 'the control layers')
        # no controller reads the truth; the plant publishes no odom/imu of its own
        assert n.count_subscribers('/quad/ground_truth/odom') == 1      # the probe only
        assert n.count_publishers('/quad/odom') == 1 and n.count_publishers('/quad/imu') == 1
        for topic in ('sensors/imu', 'sensors/position', 'sensors/height'):
            assert n.count_publishers(f'/quad/{topic}') == 1, topic
        # estimator/state is latched: a late joiner gets its last value, but on a loaded machine
        # that answer can come after the streams (a CI run found it still empty here)
        w.wait(lambda: w.health and w.health[-1][1] == 'OK', 60.0, 'estimator/state OK')

        def takeoff_ok():
            return w.call(w.takeoff, Trigger.Request(), 'takeoff').success or \
                probe.spin_until(lambda: False, 1.0)
        w.wait(takeoff_ok, 90.0, 'take-off accepted')
        w.wait(lambda: w.mode == 'POSITION:HOLD', 90.0, 'POSITION:HOLD after take-off')
        t_hold = w.t
        w.wait(lambda: w.t >= t_hold + 8.0, 120.0, '8 s of hover')
        z_true = w.truth[max(w.truth)][2]
        assert abs(z_true - 1.0) < 0.1, z_true
        err = w.estimate_errors(t_hold, w.t)
        assert len(err) > 500, len(err)
        rms = math.sqrt(sum(e * e for e in err) / len(err))
        assert rms < 5e-3 and max(err) < 0.02, (rms, max(err))
        var_x = [v[3] for v in w.est.values()]
        assert all(0.0 < v < 1e-4 for v in var_x[-100:]), var_x[-5:]

        # a broken fix from another publisher (NaN) is refused by name; the estimate holds
        bad = n.create_publisher(PoseWithCovarianceStamped, '/quad/sensors/position',
                                 qos.SENSOR_PUB)
        assert probe.wait_for_subscribers(bad, 60.0)
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'world'
        msg.header.stamp = ns_to_stamp(max(w.truth))
        msg.pose.pose.position.x = float('nan')
        msg.pose.pose.orientation.w = 1.0
        bad.publish(msg)
        w.wait(lambda: any('sensors/position refused' in s.message and 'NaN' in s.message
                           for a in w.diags for s in a.status), 60.0, 'the NaN fix refused')
        t_bad = w.t
        w.wait(lambda: w.t >= t_bad + 0.5, 60.0, '0.5 s after the NaN fix')
        assert w.health[-1][1] == 'OK'
        assert max(w.estimate_errors(t_bad, w.t)) < 0.02
        n.destroy_publisher(bad)

        # the position sensor's stream is lost; the timing is judged on sim-time stamps (the
        # last fix's, the executive's t_s), not on when the probe happened to read them
        t_cut = w.t
        p_cut = w.truth[max(w.truth)]
        w.position_stream(False)
        w.wait(lambda: w.health[-1][1] == 'STALE', 60.0, 'estimator/state STALE')
        w.wait(lambda: w.mode == 'POSITION:DEGRADED', 30.0, 'POSITION:DEGRADED')
        assert [m for t, m in w.modes if t >= t_cut][0] == 'POSITION:DEGRADED', w.modes
        w.wait(lambda: math.isfinite(w.executive_t_s('estimator lost', 'STALE')), 30.0,
               "the executive's loss report")
        t_loss, t_last_fix = w.executive_t_s('estimator lost', 'STALE'), max(w.fix_stamps)
        # the estimator's 0.5 s time-out, its poll and the executive's 50 Hz tick
        assert 0.45 <= t_loss - t_last_fix <= 0.7, (t_last_fix, t_loss)
        w.wait(lambda: w.mode == 'LANDING:DEGRADED', 120.0, 'LANDING:DEGRADED')
        w.wait(lambda: math.isfinite(w.executive_t_s('transition POSITION -> LANDING')), 30.0,
               "the executive's landing transition")
        t_land = w.executive_t_s('transition POSITION -> LANDING')
        assert abs(t_land - t_loss - 10.0) < 0.1, (t_loss, t_land)
        held = [v for k, v in w.truth.items() if t_loss <= k * 1e-9 < t_land]
        assert max(abs(v[2] - p_cut[2]) for v in held) < 0.15
        assert max(math.dist(v[:2], p_cut[:2]) for v in held) < 1.0
        w.wait(lambda: w.mode == 'LANDED', 120.0, 'LANDED')
        k_end = max(w.truth)
        assert w.truth[k_end][2] < 0.05, w.truth[k_end]
        low = [v[3] for v in w.truth.values() if v[2] < 0.1]
        assert min(low) > -1.0, min(low)
        words = [s.message for a in w.diags for s in a.status]
        assert any('estimator lost' in m and 'STALE' in m for m in words), words[-20:]

        # the stream back: OK again, and a take-off is accepted again
        w.position_stream(True)
        w.wait(lambda: w.health[-1][1] == 'OK', 60.0, 'estimator/state OK again')
        w.wait(takeoff_ok, 90.0, 'take-off accepted again')
        assert w.call(n.create_client(Trigger, '/quad/land'), Trigger.Request(), 'land').success
        w.wait(lambda: w.mode == 'LANDED', 120.0, 'LANDED again')
