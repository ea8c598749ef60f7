"""Closed-loop batch-runner benchmark: real-time factor and what bounds it.

Runs :class:`quad_control.core.batch.BatchRunner` (plant 1 kHz RK4 with all effects, angle 500 Hz,
height/position 100 Hz, log 100 Hz) on a manoeuvre (climb + translate + yaw) and reports

- the closed-loop real-time factor (simulated s per CPU s, ``time.process_time``, best of N),
- the plant alone (``Plant.step_n`` holding voltages for 2 steps, the way the runner calls it),
- the per-call cost of each controller stage (mixer, angle cascade, height, position, Euler
  extraction), so the budget per simulated second can be read off,
- optionally a cProfile table (``--profile``),
- with ``--realism``: the same manoeuvre with wind (3 m/s steady + light Dryden turbulence +
  a gust), the sensor models (BMI088 IMU at 500 Hz, motion capture at 100 Hz, barometer at
  50 Hz) and the error-state EKF between them and the layers (issue 11; target >= 50x), and the
  cost of each addition (wind only, sensors only, sensors + estimator).

Usage::

    NUMBA_CACHE_DIR=.venv/numba_cache .venv/bin/python benchmarks/bench_closed_loop.py \
        [--params os4|hummingbird] [--sim-s 20] [--repeat 3] [--profile] [--realism]
"""
from __future__ import annotations

import argparse
import cProfile
import io
import math
import os
import pstats
import sys
import time

import numpy as np

os.environ.setdefault('NUMBA_CACHE_DIR', os.path.join(os.path.dirname(__file__), '..', '.venv',
                                                      'numba_cache'))

from quad_control.core.batch import BatchRunner, euler_from_quat  # noqa: E402
from quad_control.core.design import cached_design  # noqa: E402
from quad_plant.core import params as params_mod  # noqa: E402


def _manoeuvre(r: BatchRunner, sim_s: float) -> None:
    r.set_position_ref(2.0, -1.0, 2.0, math.radians(45.0))
    r.run(sim_s)


def _realism_kwargs(which: str, seed: int = 1) -> dict:
    """BatchRunner keyword arguments of one realism variant."""
    from quad_navigation.core.estimator import EstimatorConfig, StateEstimator  # noqa: PLC0415
    from quad_plant.core.sensors import SensorSuiteConfig  # noqa: PLC0415
    from quad_plant.core.wind import GustConfig, WindConfig  # noqa: PLC0415
    wind = WindConfig(speed_m_s=3.0, direction_deg=0.0, turbulence='light', seed=seed,
                      gusts=(GustConfig(start_s=5.0, rise_s=0.5, speed_m_s=2.0),))
    sensors = SensorSuiteConfig(seed=seed)
    kw = {}
    if which in ('wind', 'all'):
        kw['wind'] = wind
    if which in ('sensors', 'sensors+estimator', 'all'):
        kw['sensors'] = sensors
    if which in ('sensors+estimator', 'all'):
        kw['estimator'] = StateEstimator(EstimatorConfig.from_sensors(sensors))
    return kw


def _best_cpu_s(params, design, sim_s: float, repeat: int, which: str = 'truth') -> float:
    best = math.inf
    for _ in range(repeat):
        r = BatchRunner(params, design=design,
                        **({} if which == 'truth' else _realism_kwargs(which)))
        t0 = time.process_time()
        _manoeuvre(r, sim_s)
        best = min(best, time.process_time() - t0)
    return best


def _per_call_us(fn, n: int = 20000) -> float:
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--params', choices=('os4', 'hummingbird'), default='os4')
    ap.add_argument('--sim-s', type=float, default=20.0)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--profile', action='store_true')
    ap.add_argument('--realism', action='store_true',
                    help='also time wind + sensors + estimator (issue 11)')
    args = ap.parse_args(argv)
    params = getattr(params_mod, f'{args.params}_params')()
    design = cached_design(params)

    warm = BatchRunner(params, design=design)  # numba load/compile + first calls
    warm.run(0.5)

    best = math.inf
    for _ in range(args.repeat):
        r = BatchRunner(params, design=design)
        t0 = time.process_time()
        _manoeuvre(r, args.sim_s)
        best = min(best, time.process_time() - t0)
    rtf = args.sim_s / best
    log = r.log()
    print(f'closed loop ({args.params}, all effects, {args.sim_s:g} s sim, best of {args.repeat}):'
          f' {best * 1e3:.0f} ms CPU -> real-time factor {rtf:.1f}x '
          f'({best / args.sim_s * 1e3:.2f} ms CPU per simulated s)')
    print(f'  final position {np.round(log.position_m[-1], 3)}, '
          f'{len(log.t_s)} log rows, height transitions {len(r.height.transitions)}')

    # plant alone, as the runner calls it (2 steps per call with voltages held)
    plant = r.plant
    x = plant.initial_state(position_m=(0, 0, 1), rotors_at_hover=True)
    u = np.full(4, design.height.hover_voltage_v)
    n = int(args.sim_s * 500)
    t0 = time.process_time()
    for _ in range(n):
        x = plant.step_n(x, u, 1e-3, 2)
    plant_s = (time.process_time() - t0) / args.sim_s
    # controller stages
    s = r.state
    mix_us = _per_call_us(lambda: r.mixer.mix(5.2, 0.1, -0.05, 0.02))
    ang_us = _per_call_us(lambda: r.angle.torque_commands(0.01, -0.02, 0.3, (0.1, 0.0, 0.0),
                                                          0.05, 0.0, 0.2))
    eul_us = _per_call_us(lambda: euler_from_quat(s[6], s[7], s[8], s[9]))
    hgt_us = _per_call_us(lambda: r.height.update(100.0, 2.0, 1.99, 0.0))
    pos_us = _per_call_us(lambda: r.position.update(1.0, 0.5, 0.1, 2.0, 0.0, 0.0))
    ctrl_ms = (500 * (mix_us + ang_us + eul_us) + 100 * (hgt_us + pos_us)) * 1e-3
    total_ms = best / args.sim_s * 1e3
    print('  budget per simulated second (CPU ms):')
    print(f'    plant (RK4 1 kHz, numba, 500 step_n(2) calls): {plant_s * 1e3:6.2f}')
    print(f'    angle cascade 500 Hz ({ang_us:.2f} us) + mixer ({mix_us:.2f} us) + Euler '
          f'({eul_us:.2f} us): {500 * (mix_us + ang_us + eul_us) * 1e-3:6.2f}')
    print(f'    height ({hgt_us:.2f} us) + position ({pos_us:.2f} us) at 100 Hz: '
          f'{100 * (hgt_us + pos_us) * 1e-3:6.2f}')
    print(f'    scheduling loop, logging, dispatch (remainder): '
          f'{total_ms - plant_s * 1e3 - ctrl_ms:6.2f}')
    print(f'    total: {total_ms:6.2f}')
    if args.realism:
        _realism_report(params, design, args, best)
    if args.profile:
        kw = _realism_kwargs('all') if args.realism else {}
        r = BatchRunner(params, design=design, **kw)
        pr = cProfile.Profile()
        pr.enable()
        _manoeuvre(r, min(args.sim_s, 5.0))
        pr.disable()
        buf = io.StringIO()
        pstats.Stats(pr, stream=buf).sort_stats('tottime').print_stats(12)
        print(buf.getvalue())
    return 0


def _realism_report(params, design, args, truth_cpu_s: float) -> None:
    warm = BatchRunner(params, design=design, **_realism_kwargs('all'))
    warm.run(0.5)                                    # estimator kernels: load / compile
    print(f'realism (issue 11), same manoeuvre, {args.sim_s:g} s sim, best of {args.repeat}:')
    base_ms = truth_cpu_s / args.sim_s * 1e3
    for which in ('wind', 'sensors', 'sensors+estimator', 'all'):
        cpu = _best_cpu_s(params, design, args.sim_s, args.repeat, which)
        ms = cpu / args.sim_s * 1e3
        label = {'wind': 'wind only (3 m/s + light turbulence + gust)',
                 'sensors': 'sensors only (layers on truth)',
                 'sensors+estimator': 'sensors + estimator (layers on the estimate)',
                 'all': 'wind + sensors + estimator'}[which]
        print(f'  {label:45s}: {ms:6.2f} ms CPU per simulated s (+{ms - base_ms:5.2f}) -> '
              f'real-time factor {args.sim_s / cpu:6.1f}x')
    r = BatchRunner(params, design=design, **_realism_kwargs('all'))
    _manoeuvre(r, args.sim_s)
    log = r.log()
    err = np.linalg.norm(log.nav_state[:, 0:3] - log.position_m, axis=1)
    print(f'  estimate vs truth over the run: position RMS {np.sqrt((err ** 2).mean()) * 1e3:.2f}'
          f' mm, max {err.max() * 1e3:.2f} mm; health {sorted(set(log.estimator_health))}; '
          f'counters {r.estimator.counters}')


if __name__ == '__main__':
    sys.exit(main())
