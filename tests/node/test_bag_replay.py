"""replayer as a real process: original timing (x rate), bytes unchanged, /clock from the bag
timeline, the re-drive preset (no command topics), loop, exit 0 at the end.

Timing is checked with what a loaded machine cannot break (the wall-clock jitter figures are
the benchmark's: benchmarks/bench_replay.py, docs/benchmarks.md). The replayer's schedule is
absolute (message k is due at start + (t_k - t_0) / rate), so o_k = receive_k - (t_k - t_0) /
rate is the start plus message k's delay (>= 0). Load delays some messages (even the first few:
seen 50-250 ms late at the start), but the best-delivered message of the first third and of the
last third of the bag are on time, so their o agree: |min o (last third) - min o (first third)|
<= 50 ms. A rate 5 % off would move the last third by 50 ms (rate 2, 1.5 s of replay) the other
way; a stalled replayer catches up (bursts), so some message of each third is on time again.
"""
import signal
import time

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from quad_msgs_tools import qos
from quad_msgs_tools.bag.synth import SyntheticBag
from quad_msgs_tools.node_process import node_argv, NodeProcess

RATE = 2.0
N = 150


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


def _check_schedule(times_ns, received_s, rate: float) -> None:
    """The load-proof timing check of the module docstring."""
    sched = (np.array(times_ns) - times_ns[0]) * 1e-9 / rate
    o = np.asarray(received_s) - sched
    third = len(o) // 3
    first, last = o[:third].min(), o[-third:].min()
    print(f'replay at rate {rate:g}: on-time envelope moved {(last - first) * 1e3:+.1f} ms from '
          f'the first to the last third; worst delay {(o.max() - min(first, last)) * 1e3:.1f} ms')
    assert abs(last - first) <= 0.05, (first, last)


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
    _check_schedule(times, [t for t, _ in got], RATE)
    span_want = (times[-1] - times[0]) * 1e-9 / RATE
    # /clock runs on the bag timeline: monotone, from the bag start to its last message
    assert clocks == sorted(clocks)
    assert clocks[0] >= 0 and clocks[-1] == times[-1]
    assert len(clocks) >= 0.5 * span_want * 100  # 100 Hz wall clock rate (at least half)
    # re-drive: the recorded motor commands are not replayed
    assert cmds == []
    assert 'lateness p50' in rep.output()


def test_loop_at_rate_5(probe, node_logs, ros_env, tmp_path):
    """loop: the bag plays again and again (bytes unchanged each pass), /clock keeps increasing
    across passes (each shifted by the bag duration), the schedule holds at rate 5 within each
    pass, and SIGINT ends it with exit 0."""
    times, odom_raw = _bag(tmp_path / 'bag')
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    got: list[tuple[float, bytes]] = []
    clocks: list[int] = []
    probe.node.create_subscription(Odometry, '/quad/odom',
                                   lambda d: got.append((time.monotonic(), d)), deep, raw=True)
    probe.node.create_subscription(
        Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        qos.CLOCK)
    argv = node_argv('quad_msgs_tools.bag.replayer_node', use_sim_time=False, params={
        'bag': str(tmp_path / 'bag'), 'rate': 5.0, 'loop': True, 'topics': ['odom'],
        'wait_for_subscribers_s': 20.0})
    rep = NodeProcess(argv, node_logs / 'replayer_loop.log', env=ros_env).start()
    try:
        assert probe.spin_until(lambda: len(got) >= 2 * N + 5, 60.0), (len(got), rep.output())
        assert rep.alive(), rep.output()
    finally:
        code = rep.stop(signal.SIGINT)
    assert code == 0, rep.output()
    raw = [bytes(d) for _, d in odom_raw]
    assert [d for _, d in got[:N]] == raw and [d for _, d in got[N:2 * N]] == raw
    _check_schedule(times, [t for t, _ in got[:N]], 5.0)
    _check_schedule(times, [t for t, _ in got[N:2 * N]], 5.0)
    # the second pass starts after the first (never two passes at once) ...
    assert got[N][0] >= got[N - 1][0]
    # ... and the clock keeps increasing, past the bag's end by the second pass
    assert clocks == sorted(clocks) and clocks[-1] > times[-1]
