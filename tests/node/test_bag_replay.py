"""replayer as a real process: original timing (x rate), bytes unchanged, /clock from the bag
timeline, the re-drive preset (no command topics), exit 0 at the end.

Tolerance (stated in docs/bags.md), on the subscriber's receive times: interval error (vs bag
interval / rate) <= 3 ms at the median and <= 20 ms at the 90th percentile; the mean of the
5 ms and of the 15 ms intervals each within 1.5 ms; total span within 5 % + 20 ms. (A loaded
2-vCPU machine showed medians of 0.1-2.6 ms, p90 up to 13 ms.)
"""
import signal
import time

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from quad_msgs_tools import qos
from quad_msgs_tools.bag.synth import SyntheticBag
from quad_msgs_tools.testing import NodeProcess, node_argv, RosProbe

RATE = 2.0
N = 150


@pytest.fixture
def probe():
    with RosProbe('bag_replay_probe') as p:
        yield p


def _bag(path):
    """odom + motor_cmd at alternating 10 ms / 30 ms intervals (3 s), mode latched."""
    times = []
    with SyntheticBag(path) as b:
        b.string('mode', 0, 'POSITION')
        t = 1_000_000_000
        for k in range(N):
            b.odom(t, (float(k), 0.0, 5.0))
            b.joints('motor_cmd', t, [6.0] * 4)
            times.append(t)
            t += 10_000_000 if k % 2 == 0 else 30_000_000
        return times, b.raw['/quad/odom']


def test_replay_timing_clock_and_redrive(probe, node_logs, ros_env, tmp_path):
    times, odom_raw = _bag(tmp_path / 'bag')
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    got: list[tuple[float, bytes]] = []
    clocks: list[int] = []
    cmds: list = []
    probe.node.create_subscription(Odometry, '/quad/odom',
                                   lambda d: got.append((time.monotonic(), d)), deep, raw=True)
    probe.node.create_subscription(
        Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        qos.CLOCK)
    probe.collect(JointState, '/quad/motor_cmd', qos.COMMAND, cmds)
    argv = node_argv('quad_msgs_tools.bag.replayer_node', use_sim_time=False, params={
        'bag': str(tmp_path / 'bag'), 'rate': RATE, 'redrive': True,
        'wait_for_subscribers_s': 20.0, 'wait_topics': ['odom', '/clock']})
    rep = NodeProcess(argv, node_logs / 'replayer.log', env=ros_env).start()
    try:
        assert probe.spin_until(lambda: len(got) == N, 40.0), (len(got), rep.output())
        assert probe.spin_until(lambda: not rep.alive(), 10.0), rep.output()
        probe.spin_for(0.2)
    finally:
        code = rep.stop(signal.SIGINT)
    assert code == 0, rep.output()
    # bytes unchanged, in order
    assert [d for _, d in got] == [d for _, d in odom_raw]
    assert [deserialize_message(d, Odometry).pose.pose.position.x for _, d in got[:3]] == [
        0.0, 1.0, 2.0]
    # timing: bag intervals / rate
    want = np.diff(np.array(times) * 1e-9) / RATE
    have = np.diff([t for t, _ in got])
    err = np.abs(have - want)
    print(f'replay interval error: median {np.median(err) * 1e3:.2f} ms, '
          f'p90 {np.percentile(err, 90) * 1e3:.2f} ms, max {err.max() * 1e3:.2f} ms')
    assert np.median(err) <= 0.003, np.median(err)
    assert np.percentile(err, 90) <= 0.020, np.percentile(err, 90)
    # the pattern itself: the mean of the short and of the long intervals (jitter averages out,
    # the schedule is absolute so errors do not accumulate)
    short = want < 0.01
    assert np.mean(have[short]) == pytest.approx(0.005, abs=0.0015)
    assert np.mean(have[~short]) == pytest.approx(0.015, abs=0.0015)
    span_want = (times[-1] - times[0]) * 1e-9 / RATE
    span_have = got[-1][0] - got[0][0]
    assert abs(span_have - span_want) <= 0.05 * span_want + 0.02, (span_have, span_want)
    # /clock runs on the bag timeline: monotone, from the bag start to its last message
    assert clocks == sorted(clocks)
    assert clocks[0] >= 0 and clocks[-1] == times[-1]
    assert len(clocks) >= 0.5 * span_want * 100  # 100 Hz wall clock rate (at least half)
    # re-drive: the recorded motor commands are not replayed
    assert cmds == []
    assert 'lateness p50' in rep.output()
