"""Replayer timing jitter: the wall-clock figures the node test no longer asserts.

Usage (the README's environment)::

    source ros2_ws/scripts/env.sh
    python benchmarks/bench_replay.py [--rate 2.0] [--repeats 3]

Writes a synthetic bag (odom at alternating 10 ms / 30 ms intervals, 150 messages, as
tests/node/test_bag_replay.py), replays it with the replayer process at ``--rate`` into a raw,
deep subscription in this process, and reports the interval error (receive interval vs bag
interval / rate: median, p90, max) and the span error, best run of ``--repeats`` (the machine is
shared). Give ``uptime`` with the figures: they depend on the load.
"""
import argparse
import os
from pathlib import Path
import signal
import sys
import tempfile
import time

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _bag(path: Path, n: int) -> list[int]:
    from quad_msgs_tools.bag.synth import SyntheticBag
    times = []
    with SyntheticBag(path) as b:
        t = 1_000_000_000
        for k in range(n):
            b.odom(t, (float(k), 0.0, 5.0))
            times.append(t)
            t += 10_000_000 if k % 2 == 0 else 30_000_000
    return times


def once(rate: float, n: int, work: Path, k: int) -> dict:
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from quad_msgs_tools.node_process import node_argv, NodeProcess
    from quad_msgs_tools.probe import RosProbe
    bag = work / f'bag{k}'
    times = _bag(bag, n)
    got: list[float] = []
    with RosProbe(f'bench_replay_{k}') as probe:
        probe.node.create_subscription(
            Odometry, '/quad/odom', lambda d: got.append(time.monotonic()),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        argv = node_argv('quad_msgs_tools.bag.replayer_node', use_sim_time=False, params={
            'bag': str(bag), 'rate': rate, 'wait_for_subscribers_s': 20.0,
            'wait_topics': ['odom']})
        rep = NodeProcess(argv, work / f'replayer{k}.log', env=dict(os.environ)).start()
        try:
            probe.spin_until(lambda: len(got) == n, 60.0)
        finally:
            rep.stop(signal.SIGINT)
    want = np.diff(np.array(times) * 1e-9) / rate
    have = np.diff(got)
    err = np.abs(have - want) * 1e3
    span_want = (times[-1] - times[0]) * 1e-9 / rate
    return {'received': len(got), 'median_ms': float(np.median(err)),
            'p90_ms': float(np.percentile(err, 90)), 'max_ms': float(err.max()),
            'span_error_ms': (got[-1] - got[0] - span_want) * 1e3}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rate', type=float, default=2.0)
    ap.add_argument('--messages', type=int, default=150)
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='bench_replay_') as tmp:
        runs = [once(args.rate, args.messages, Path(tmp), k) for k in range(args.repeats)]
    best = min(runs, key=lambda r: r['p90_ms'])
    print(f'replay of {args.messages} odom messages at rate {args.rate:g}, best of '
          f'{args.repeats} (by p90): interval error median {best["median_ms"]:.2f} ms, '
          f'p90 {best["p90_ms"]:.2f} ms, max {best["max_ms"]:.2f} ms; span error '
          f'{best["span_error_ms"]:+.1f} ms; load {os.getloadavg()[0]:.2f}')
    for r in runs:
        print(f'  run: {r}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
