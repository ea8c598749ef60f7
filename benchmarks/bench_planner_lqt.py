"""Benchmark: Ho-Cook planning + LQT preparation time for 5, 20 and 100 waypoints.

Mission = a lawn-mower search pattern with 5 m legs at constant altitude (the paper's square
pattern extended), planned with the defaults (v_nom 1, v_max 2, a_max 0.5 m/s^2, no
refinement), sampled at T_s = 0.01 s, then the per-axis LQT (Table 3 weights, 8 s hold) is
precomputed. Target (issue 4): a 20-waypoint mission ready in under 100 ms.

Usage:
    .venv/bin/python benchmarks/bench_planner_lqt.py [--repeats 7] [--refine-eps 0.5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np

from quad_navigation.core.hocook import plan_hocook
from quad_navigation.core.lqt import TS_S, plan_lqt


def lawnmower(n_waypoints: int, leg_m: float = 5.0) -> np.ndarray:
    """(n, 2) search pattern: x out, y step, x back, y step, ..."""
    pts = [(0.0, 0.0)]
    x, y, k = 0.0, 0.0, 0
    while len(pts) < n_waypoints:
        if k % 2 == 0:
            x = leg_m if x == 0.0 else 0.0
        else:
            y += leg_m
        pts.append((x, y))
        k += 1
    return np.array(pts)


def run_once(waypoints: np.ndarray, refine_eps_m):
    t0 = time.perf_counter()
    traj = plan_hocook(waypoints, refine_eps_m=refine_eps_m)
    _, pos, _, _ = traj.sample(TS_S)
    t1 = time.perf_counter()
    plan = plan_lqt(pos)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, traj, plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--refine-eps', type=float, default=None)
    args = ap.parse_args(argv)
    print(f'python {platform.python_version()}, numpy {np.__version__}, '
          f'{platform.machine()}, refine_eps_m={args.refine_eps}')
    print(f'{"waypoints":>9} {"knots":>5} {"T_mission s":>11} {"LQT steps":>9} '
          f'{"plan ms":>8} {"lqt ms":>8} {"total ms":>9} {"(min ms)":>9}')
    ok = True
    for n in (5, 20, 100):
        wp = lawnmower(n)
        run_once(wp, args.refine_eps)            # warm-up
        plans, lqts, totals = [], [], []
        for _ in range(args.repeats):
            tp, tl, traj, plan = run_once(wp, args.refine_eps)
            plans.append(tp)
            lqts.append(tl)
            totals.append(tp + tl)
        med = statistics.median(totals)
        print(f'{n:9d} {traj.waypoints.shape[0]:5d} {traj.duration_s:11.1f} '
              f'{plan.horizon:9d} {1e3 * statistics.median(plans):8.1f} '
              f'{1e3 * statistics.median(lqts):8.1f} {1e3 * med:9.1f} {1e3 * min(totals):9.1f}')
        if n == 20 and med >= 0.1:
            ok = False
    print('20-waypoint target (< 100 ms):', 'met' if ok else 'MISSED')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
