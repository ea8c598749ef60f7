"""Plant step cost and plant-only real-time factor (all effects on, OS4 set, dt = 1 ms).

Usage:
    NUMBA_CACHE_DIR=.venv/numba_cache .venv/bin/python benchmarks/bench_plant.py [--steps N]

Measures, best of ``--repeats`` runs (the machine is shared, so the minimum is the cost):
- numba ``Plant.step`` called from Python once per step (the plant_sim / BatchRunner pattern),
- numba ``Plant.step_n`` (voltages held, loop inside the compiled kernel: the physics alone),
- numpy reference ``Plant.step``.
The scenario is a manoeuvring state (forward + descending flight, body rates, near the ground so
the ground-effect branch runs) with unequal voltages, so every effect is exercised.
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'quad_plant'))

from quad_plant.core.params import Effects, os4_params  # noqa: E402
from quad_plant.core.plant import Plant  # noqa: E402

DT_S = 1e-3


def _scenario(plant):
    x0 = plant.initial_state((0.0, 0.0, 0.4), rotors_at_hover=True, velocity_m_s=(1.5, -0.5, -0.8),
                             roll_rad=0.1, pitch_rad=0.05, omega_b_rad_s=(0.3, -0.2, 0.4))
    u = np.array([5.6, 5.0, 5.4, 5.1])
    return x0, u


def _time_python_loop(plant, n, repeats):
    x0, u = _scenario(plant)
    best = np.inf
    for _ in range(repeats):
        x = x0
        t0 = time.perf_counter()
        for _ in range(n):
            x = plant.step(x, u, DT_S)
        best = min(best, time.perf_counter() - t0)
    return best / n


def _time_hold(plant, n, repeats):
    x0, u = _scenario(plant)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        plant.step_n(x0, u, DT_S, n)
        best = min(best, time.perf_counter() - t0)
    return best / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=20000, help='steps per timed run (numba)')
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--numpy-steps', type=int, default=300)
    args = ap.parse_args(argv)
    params = os4_params()
    t0 = time.perf_counter()
    fast = Plant(params, Effects(), backend='numba')
    x0, u = _scenario(fast)
    fast.step(x0, u, DT_S)
    fast.step_n(x0, u, DT_S, 2)
    t_first = time.perf_counter() - t0
    ref = Plant(params, Effects(), backend='numpy')

    rows = []
    c = _time_python_loop(fast, args.steps, args.repeats)
    rows.append(('numba Plant.step (Python loop)', c))
    c = _time_hold(fast, args.steps, args.repeats)
    rows.append(('numba Plant.step_n (compiled loop)', c))
    c = _time_python_loop(ref, args.numpy_steps, max(1, args.repeats // 2))
    rows.append(('numpy Plant.step (reference)', c))

    print(f'first numba call (compile or cache load): {t_first:.2f} s')
    print(f'dt = {DT_S * 1e3:.0f} ms, all effects on, OS4 set, '
          f'{fast._n_iter} inflow iterations per RK4 stage')
    print(f'{"variant":<38} {"us/step":>10} {"x real time @1 kHz":>20}')
    for name, cost in rows:
        print(f'{name:<38} {cost * 1e6:>10.2f} {DT_S / cost:>20.0f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
