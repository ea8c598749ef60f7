"""Converged inflow solves in axial flight with and without the closed-form start (issue 12).

``rotor.solve_inflow`` (numpy reference) over a grid of rotor speeds and climb / descent speeds
(V_h = 0, the converged settings of the trim: 200 iterations, tol 1e-14), with the closed-form
start (:func:`quad_plant.core.rotor.axial_inflow`) and without (``axial_start=False``, the
solver as before): microseconds per solve, evaluations of F per solve, the largest difference;
then the mixer's 481-point static characteristic built both ways (the trim's brentq calls the
same solves). The RK4 step (a fixed inflow budget) is not affected and not timed here: see
bench_plant.py.

    python benchmarks/bench_inflow.py
"""
import os
import sys
import time

import numpy as np


def main() -> int:
    from quad_plant.core import layout as L, rotor as R
    from quad_plant.core.params import os4_params
    from quad_plant.core.trim import static_characteristic
    p = os4_params()
    pf = L.pack_parameters(p)
    grid = [(om, vc) for om in np.linspace(100.0, 1200.0, 12)
            for vc in np.linspace(-2.0, 6.0, 17)]
    print(f'load before {os.getloadavg()[0]:.1f}; {len(grid)} axial conditions')
    res = {}
    real = R._inflow_target
    for start in (False, True):
        calls = [0]

        def counted(*a):
            calls[0] += 1
            return real(*a)
        R._inflow_target = counted
        vs = [R.solve_inflow(pf, om, vc, 0.0, 0.08 * om * pf[L.RADIUS], True, 200, 1e-14,
                             axial_start=start)[0] for om, vc in grid]
        R._inflow_target = real
        t0 = time.perf_counter()
        for _ in range(5):
            for om, vc in grid:
                R.solve_inflow(pf, om, vc, 0.0, 0.08 * om * pf[L.RADIUS], True, 200, 1e-14,
                               axial_start=start)
        us = (time.perf_counter() - t0) / (5 * len(grid)) * 1e6
        res[start] = (np.array(vs), us, calls[0] / len(grid))
    diff = float(np.max(np.abs(res[True][0] - res[False][0])))
    for start, name in ((False, 'warm start (before)'), (True, 'closed-form start')):
        print(f'{name}: {res[start][1]:.1f} us per solve, {res[start][2]:.1f} evaluations of F')
    print(f'largest difference {diff:.1e} m/s; {res[False][1] / res[True][1]:.2f}x faster')
    u = np.linspace(0.0, p.u_max_v, 481)
    orig = R.solve_inflow
    times = {}
    for start in (False, True):
        R.solve_inflow = (lambda *a, _s=start, **k: orig(*a, axial_start=_s, **k))
        t0 = time.perf_counter()
        _, thrust = static_characteristic(p, u)
        times[start] = (time.perf_counter() - t0, thrust)
    R.solve_inflow = orig
    print(f'481-point static characteristic: {times[False][0]:.2f} s before, '
          f'{times[True][0]:.2f} s with the closed-form start (largest thrust difference '
          f'{np.max(np.abs(times[True][1] - times[False][1])):.1e} N)')
    print(f'load after {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
