"""Benchmark the node graph over DDS: plant_sim speed and the state->motor loop latency.

Run: ros2_ws/scripts/env.sh sourced, then ``python benchmarks/bench_graph.py [--seconds 20]``.

1. plant_sim alone (on the ground, motors off) asked for real_time_factor 200: the achieved
   factor is what one core gives the plant node with its publishers (imu 500 Hz, odom and
   rotor_state 100 Hz, /clock 500 Hz of sim time).
2. plant_sim + angle_controller in lockstep at real_time_factor 5 and 10: the closed 500 Hz loop
   over DDS, accelerated.
3. plant_sim + the three control layers, real time, no lockstep, hovering: the state->motor loop
   latency p50/p99 that plant_sim reports on /diagnostics (imu published -> motor_cmd computed
   from it received).
Figures are printed as a table; docs/benchmarks.md records them.
"""
import argparse
import os
from pathlib import Path
import sys
import tempfile

from diagnostic_msgs.msg import DiagnosticArray

from _common import node_processes, own_ros_domain, start_plant_and_layers

from quad_msgs_tools import qos
from quad_msgs_tools.probe import RosProbe


def _plant_status(diags) -> dict | None:
    for arr in reversed(diags):
        for s in arr.status:
            vals = {kv.key: kv.value for kv in s.values}
            if 'achieved_rtf' in vals:
                return vals
    return None


def run_case(name, log_dir, seconds, plant_params, layers=(), layer_params=None):
    with node_processes() as procs:
        start_plant_and_layers(procs, name, log_dir, plant_params, layers, layer_params)
        with RosProbe(f'bench_{name}') as probe:
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            if not probe.spin_until(lambda: _plant_status(diags) is not None, 180.0):
                raise RuntimeError(f'{name}: no plant diagnostics')
            probe.spin_for(3.0)  # warm-up
            diags.clear()
            probe.spin_for(seconds)
            vals = _plant_status(diags)
        return vals


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=15.0)
    args = ap.parse_args()
    with own_ros_domain():
        return _bench(args)


def _bench(args) -> int:
    log_dir = Path(tempfile.mkdtemp(prefix='bench_graph_'))
    airborne = {'initial.position_m': [0.0, 0.0, 2.0], 'initial.rotors_at_hover': True,
                'wait_for_first_command': True, 'diagnostics_period_s': 1.0}
    rows = []
    v = run_case('plant_alone', log_dir, args.seconds, {'real_time_factor': 200.0})
    rows.append(('plant_sim alone, asked 200x', v['achieved_rtf'], '-', '-'))
    print(rows[-1], flush=True)
    for rtf in (5.0, 10.0):
        v = run_case(f'lockstep_{rtf:g}', log_dir, args.seconds,
                     {**airborne, 'real_time_factor': rtf, 'lockstep': True}, layers=('angle',))
        rows.append((f'plant + angle, lockstep, asked {rtf:g}x', v['achieved_rtf'],
                     v['latency_p50_ms'], v['latency_p99_ms']))
        print(rows[-1], flush=True)
    v = run_case('latency_rt', log_dir, args.seconds, {**airborne, 'real_time_factor': 1.0},
                 layers=('angle', 'height', 'position'))
    rows.append(('plant + 3 layers, real time', v['achieved_rtf'], v['latency_p50_ms'],
                 v['latency_p99_ms']))
    print(f'{"case":40s} {"achieved rtf":>12s} {"p50 [ms]":>9s} {"p99 [ms]":>9s}')
    for name, rtf, p50, p99 in rows:
        print(f'{name:40s} {float(rtf):12.2f} {p50:>9s} {p99:>9s}')
    print(f'logs: {log_dir}  (load average {os.getloadavg()[0]:.2f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
