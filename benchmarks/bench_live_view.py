"""Benchmark the live view's cost: CPU of the live_view process next to a flying graph.

Run: ros2_ws/scripts/env.sh sourced, then ``python benchmarks/bench_live_view.py [--seconds 15]``.

plant_sim + the three control layers hover at (0, 0, 1) (the graph of tests/node/
test_control_nodes.py), with live_view at its defaults (25 Hz view tick) and, per case:

1. no viewer connected, real time;
2. one Foxglove client (quad_msgs_tools.live.client) subscribed to every channel, real time;
3. the same client, the plant in lockstep at real_time_factor 3 (fly.sh's rate).

CPU is user + system time of the live_view process over the window (/proc/<pid>/stat), in %
of one core, with the machine's load average printed next to it (a loaded machine inflates it);
the position_controller's CPU over the same window is printed for scale (an outer control layer
reading the 100 Hz odom and /clock, as live_view does).
Figures are printed as a table; docs/benchmarks.md records them.
"""
import argparse
import os
from pathlib import Path
import re
import tempfile
import time

from nav_msgs.msg import Odometry

from _common import node_processes, own_ros_domain, start_plant_and_layers

from quad_msgs_tools import qos
from quad_msgs_tools.live.client import FoxgloveClient
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess, wait_until
from quad_msgs_tools.probe import RosProbe


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_case(name: str, log_dir: Path, seconds: float, client: bool, plant: dict) -> dict:
    with node_processes() as procs:
        start_plant_and_layers(procs, name, log_dir, {
            'initial.position_m': [0.0, 0.0, 1.0], 'initial.rotors_at_hover': True,
            'wait_for_first_command': True, **plant})
        argv = node_argv('quad_msgs_tools.live_view_node',
                         params_files=[CONFIG_DIR / 'live_view.yaml'], params={'port': 0})
        lv = NodeProcess(argv, log_dir / f'{name}_live_view.log').start()
        procs.append(lv)
        serving = re.compile(r'serving (ws://[\d.]+:\d+)')
        if not wait_until(lambda: serving.search(lv.output()), 120.0):
            raise RuntimeError(f'{name}: live_view did not start: {lv.output()}')
        url = serving.search(lv.output()).group(1)
        with RosProbe(f'bench_live_{name}') as probe:
            odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
            if not probe.spin_until(lambda: len(odom) > 50, 120.0):
                raise RuntimeError(f'{name}: no odom')
            fc = FoxgloveClient(url).connect(20.0) if client else None
            try:
                probe.spin_for(3.0)  # warm-up: discovery, first scenes
                pos_layer = procs[3]   # position_controller: an outer layer on odom, 100 Hz
                c0, w0, n0 = _cpu_s(lv.pid), time.monotonic(), len(odom)
                p0 = _cpu_s(pos_layer.pid)
                s0 = fc.count('/quad/live/scene') if fc else 0
                probe.spin_for(seconds)
                c1, w1, n1 = _cpu_s(lv.pid), time.monotonic(), len(odom)
                p1 = _cpu_s(pos_layer.pid)
                s1 = fc.count('/quad/live/scene') if fc else 0
            finally:
                if fc is not None:
                    fc.close()
        return {'cpu_pct': 100 * (c1 - c0) / (w1 - w0), 'odom_hz': (n1 - n0) / (w1 - w0),
                'pos_pct': 100 * (p1 - p0) / (w1 - w0),
                'scene_hz': (s1 - s0) / (w1 - w0), 'load': os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=15.0)
    args = ap.parse_args()
    with own_ros_domain():
        log_dir = Path(tempfile.mkdtemp(prefix='bench_live_view_'))
        cases = [('no viewer, real time', False, {'real_time_factor': 1.0}),
                 ('1 viewer, real time', True, {'real_time_factor': 1.0}),
                 ('1 viewer, lockstep 3x', True, {'real_time_factor': 3.0, 'lockstep': True})]
        print('| case | live_view CPU [% of a core] | position_controller CPU (for scale) | '
              'odom [Hz wall] | scene [Hz] | load avg (1 min) |')
        print('|---|---|---|---|---|---|')
        for k, (name, client, plant) in enumerate(cases):
            r = run_case(f'case{k}', log_dir, args.seconds, client, plant)
            print(f'| {name} | {r["cpu_pct"]:.1f} | {r["pos_pct"]:.1f} | {r["odom_hz"]:.0f} | '
                  f'{r["scene_hz"]:.1f} | {r["load"]:.1f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
