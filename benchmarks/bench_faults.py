"""Fault detection and recovery figures (issue 10), on the whole graph hovering at 3 m.

For each case, ``--kills`` times: the node is killed (SIGKILL) while the vehicle hovers, and
the figures are taken from what an operator sees (the probe of quad_msgs_tools.fault_graph):

- position_controller: detection latency (sim: the executive's report stamp minus the probe's
  sim time at the kill; wall: the report's arrival minus the kill), the largest altitude
  deviation until the node is back (restarted at once), the deviation after it rejoined;
- height_controller: detection latency; the descent to LANDED, the touch-down speed; restarted,
  the vehicle takes off and climbs back to 3 m for the next kill;
- angle_controller with the standby running: the standby's takeover gap (sim, wall, from its
  report), the altitude lost, ESC time-outs (must be none); the primary is restarted;
- executive: the largest deviation from the pose at the kill until 2 s after its restart.

    python benchmarks/bench_faults.py [--kills 20] [--cases position,height,angle,executive]
                                      [--json benchmarks/out/faults.json]

Targets: detection within 100 ms of sim time (200 ms wall), standby takeover within 30 ms of
the primary's last command, altitude loss < 0.1 m with the standby, the executive restarted
within 0.3 m.
"""
import argparse
import json
import math
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(60 + os.getpid() % 30))

from quad_msgs_tools import qos, topics  # noqa: E402
from quad_msgs_tools.fault_graph import FaultGraph  # noqa: E402


def _pct(v, q):
    return float(np.percentile(v, q)) if len(v) else math.nan


def _summary(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    return {'n': len(v), 'p50': _pct(v, 50), 'p99': _pct(v, 99),
            'max': max(v) if v else math.nan}


def _loss(g, node, t_sim, t_wall, timeout_s=30.0):
    if not g.spin_until(lambda: g.losses(node, t_wall), timeout_s):
        return None, None
    d = g.losses(node, t_wall)[0]
    return float(d.values['t_s']) - t_sim, d.wall_s - t_wall


def _wait_mode(g, prefix, after_wall, timeout_s=120.0):
    ok = g.spin_until(lambda: any(w >= after_wall and m.startswith(prefix)
                                  for w, _, m in g.modes), timeout_s)
    return ok


def _back_to_hover(g, z=3.0):
    from geometry_msgs.msg import PoseStamped
    from quad_msgs_tools.convert import ns_to_stamp, pose_msg
    pub = g.publisher(PoseStamped, topics.GOAL_POSE, qos.COMMAND)
    t = time.monotonic()
    pub.publish(pose_msg(ns_to_stamp(int(g.sim_s * 1e9)), topics.WORLD_FRAME, 0.0, 0.0, z, 0.0))
    _wait_mode(g, 'POSITION:DONE', t)
    g.wait_sim(1.0)
    g.drop_publisher(pub)


def case_position(g, out):
    t_sim, t_wall = g.kill('position_controller')
    lat = _loss(g, 'position', t_sim, t_wall)
    t0 = time.monotonic()
    g.restart('position_controller')
    _wait_mode(g, 'POSITION:HOLD', t0, 60.0)
    t_back = g.sim_s
    g.wait_sim(2.0)
    z = [r[3] for r in g.window(t_sim, t_back)]
    after = [r[3] for r in g.window(t_back)]
    out.setdefault('position', []).append({
        'detect_sim_s': lat[0], 'detect_wall_s': lat[1],
        'dz_while_lost_m': max(abs(v - 3.0) for v in z) if z else None,
        'climb_after_rejoin_m': (max(after) - after[0]) if after else None})


def case_height(g, out):
    z_kill = g.z
    t_sim, t_wall = g.kill('height_controller')
    lat = _loss(g, 'height', t_sim, t_wall)
    landed = _wait_mode(g, 'LANDED', t_wall) and g.z < 0.3    # before the restart
    rows = g.window(t_sim)
    touch = min((r[4] for r in rows if r[3] < 0.05), default=math.nan)
    t0 = time.monotonic()
    g.restart('height_controller')
    g.spin_until(lambda: g.find_diag(lambda d: d.values.get('node') == 'height' and
                                     'is back' in d.message, t0), 60.0)
    ok, why = g.call(topics.SRV_TAKEOFF)
    if ok:
        _wait_mode(g, 'POSITION:HOLD', time.monotonic())
        _back_to_hover(g)
    else:
        print(f'  take-off after the height layer came back refused: {why}', flush=True)
    out.setdefault('height', []).append({
        'detect_sim_s': lat[0], 'detect_wall_s': lat[1], 'touchdown_vz_m_s': touch,
        'landed': bool(landed),
        'airborne_at_kill': z_kill > 1.0, 'takeoff_after': 'ok' if ok else str(why)})


def case_angle(g, out):
    z0 = g.z
    t_sim, t_wall = g.kill('angle_controller')
    g.wait_sim(1.0)
    took = g.find_diag(lambda d: d.name.endswith('angle_controller_standby: standby') and
                       'takes command' in d.message, t_wall)
    timeouts = g.find_diag(lambda d: 'motor_cmd timeout' in d.message, t_wall)
    lo = min(r[3] for r in g.window(t_sim))
    g.restart('angle_controller')
    g.wait_sim(1.0)
    out.setdefault('angle', []).append({
        'takeover_gap_sim_s': float(took[0].values['gap_sim_s']) if took else None,
        'takeover_gap_wall_s': float(took[0].values['gap_wall_s']) if took else None,
        'altitude_lost_m': z0 - lo, 'esc_timeouts': len(timeouts)})


def case_executive(g, out):
    p0 = g.track[-1][1:4]
    t_sim, t_wall = g.kill('executive')
    g.wait_sim(1.0)
    g.restart('executive')
    _wait_mode(g, 'POSITION', t_wall, 60.0)
    g.wait_sim(2.0)
    dev = max(math.dist(r[1:4], p0) for r in g.window(t_sim))
    out.setdefault('executive', []).append({'max_deviation_m': dev})


CASES = {'position': case_position, 'height': case_height, 'angle': case_angle,
         'executive': case_executive}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--kills', type=int, default=20)
    ap.add_argument('--cases', default='position,height,angle,executive')
    ap.add_argument('--json', default=None)
    args = ap.parse_args()
    out: dict = {}
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='bench_faults_') as d:
        g = FaultGraph(Path(d))
        try:
            g.start()
            for name in args.cases.split(','):
                for k in range(args.kills):
                    CASES[name](g, out)
                    print(f'{name} {k + 1}/{args.kills}: {out[name][-1]}', flush=True)
        finally:
            g.close()
    summary = {'wall_s': time.monotonic() - t0, 'load_1min': os.getloadavg()[0]}
    for name, rows in out.items():
        # a kill on the ground (the take-off after the previous one was refused) is not a
        # flight case: left out of the figures, and counted
        flying = [r for r in rows if r.get('airborne_at_kill', True)]
        if len(flying) < len(rows):
            print(f'{name}: {len(rows) - len(flying)} of {len(rows)} kills on the ground, '
                  f'left out of the summary', flush=True)
        rows = flying or rows
        keys = rows[0].keys()
        summary[name] = {k: _summary([r[k] for r in rows]) for k in keys
                         if all(isinstance(r[k], (int, float, type(None))) and
                                not isinstance(r[k], bool) for r in rows)}
    print(json.dumps(summary, indent=2))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({'summary': summary, 'runs': out}, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
