"""Benchmark the state_estimator node's cost: its CPU per second at a 500 Hz IMU (issue 11).

Run: ros2_ws/scripts/env.sh sourced, then ``python benchmarks/bench_estimator.py [--seconds 20]``.

plant_sim with its sensor models on (IMU 500 Hz, motion capture 100 Hz, barometer 50 Hz; no
odom or imu of its own) with the vehicle on the ground, motors off, and the state_estimator
node (navigation.yaml) fusing every sample into odom and imu; the filter's work per sample
does not depend on the motion (the flying graph is tests/node/test_estimator_node.py). Per
case:

1. real time (real_time_factor 1, no lockstep): the node's cost at its design rate;
2. real_time_factor 3 (fly.sh's rate): 1500 IMU samples per second of wall time.

CPU is user + system time of the state_estimator process over the window (/proc/<pid>/stat):
in % of one core (wall) and in ms per simulated second (the sim time the window covered, from
ground_truth/odom stamps), with the imu samples it published per simulated second, plant_sim's
CPU for scale and the machine's load average (a loaded machine inflates both). Figures are printed as a table; docs/benchmarks.md records them.
"""
import argparse
import os
from pathlib import Path
import tempfile
import time

from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu

from _common import node_processes, own_ros_domain, start_plant_and_layers

from quad_msgs_tools import qos
from quad_msgs_tools.convert import stamp_to_ns
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_case(name: str, log_dir: Path, seconds: float, plant: dict) -> dict:
    with node_processes() as procs:
        start_plant_and_layers(procs, name, log_dir, {
            'initial.position_m': [0.0, 0.0, 0.0], 'sensors.enabled': True, **plant},
            layers=())
        argv = node_argv('quad_navigation.state_estimator_node',
                         params_files=[CONFIG_DIR / 'navigation.yaml'])
        est = NodeProcess(argv, log_dir / f'{name}_state_estimator.log').start()
        procs.append(est)
        plant = procs[0]
        with RosProbe(f'bench_estimator_{name}') as probe:
            truth = []
            probe.node.create_subscription(
                Odometry, '/quad/ground_truth/odom',
                lambda m: truth.append(stamp_to_ns(m.header.stamp) * 1e-9), qos.OBSERVER)
            imu = []
            probe.node.create_subscription(Imu, '/quad/imu', lambda m: imu.append(1),
                                           qos.OBSERVER)
            if not probe.spin_until(lambda: len(imu) > 500 and len(truth) > 100, 180.0):
                raise RuntimeError(f'{name}: the estimator publishes no imu: {est.output()}')
            probe.spin_for(3.0)      # warm-up: discovery, the filter converged
            c0, p0, w0 = _cpu_s(est.pid), _cpu_s(plant.pid), time.monotonic()
            t0, n0 = truth[-1], len(imu)
            probe.spin_for(seconds)
            c1, p1, w1 = _cpu_s(est.pid), _cpu_s(plant.pid), time.monotonic()
            t1, n1 = truth[-1], len(imu)
        sim_s = t1 - t0
        return {'cpu_pct': 100 * (c1 - c0) / (w1 - w0), 'ms_per_sim_s': 1e3 * (c1 - c0) / sim_s,
                'plant_ms_per_sim_s': 1e3 * (p1 - p0) / sim_s, 'rtf': sim_s / (w1 - w0),
                'imu_per_sim_s': (n1 - n0) / sim_s, 'load': os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=20.0)
    args = ap.parse_args()
    with own_ros_domain():
        log_dir = Path(tempfile.mkdtemp(prefix='bench_estimator_'))
        cases = [('real time', {'real_time_factor': 1.0}),
                 ('3x real time', {'real_time_factor': 3.0})]
        print('| case | achieved rtf | state_estimator CPU [% of a core] | [ms per sim s] | '
              'imu out [per sim s] | plant_sim [ms per sim s] | load avg (1 min) |')
        print('|---|---|---|---|---|---|---|')
        for k, (name, plant) in enumerate(cases):
            r = run_case(f'case{k}', log_dir, args.seconds, plant)
            print(f'| {name} | {r["rtf"]:.2f} | {r["cpu_pct"]:.1f} | {r["ms_per_sim_s"]:.0f} | '
                  f'{r["imu_per_sim_s"]:.0f} | {r["plant_ms_per_sim_s"]:.0f} | {r["load"]:.1f} |',
                  flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
