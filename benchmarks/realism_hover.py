"""Issue-11 closed-loop figures on the batch twin: hover in Dryden turbulence and in a side wind.

Not a speed benchmark: it measures the figures docs/estimation.md reports (the issue's bounds:
30 s hover in moderate turbulence with ground-truth drift < 0.3 m; a 3 m/s side wind held within
0.2 m after 10 s), for the paper's PDT1 and with the [PROP] outer integral, on the estimator
(default sensors: BMI088 IMU, motion capture, barometer) and on the truth.

Usage::

    NUMBA_CACHE_DIR=.venv/numba_cache .venv/bin/python benchmarks/realism_hover.py \\
        [--seeds 6] [--k-i 0.05] [--turbulence light moderate]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys

import numpy as np

os.environ.setdefault('NUMBA_CACHE_DIR', os.path.join(os.path.dirname(__file__), '..', '.venv',
                                                      'numba_cache'))

from quad_control.core.batch import BatchRunner  # noqa: E402
from quad_control.core.design import cached_design  # noqa: E402
from quad_navigation.core.estimator import EstimatorConfig, StateEstimator  # noqa: E402
from quad_plant.core.params import os4_params  # noqa: E402
from quad_plant.core.sensors import SensorSuiteConfig  # noqa: E402
from quad_plant.core.wind import WindConfig  # noqa: E402


def hover(params, design, wind: WindConfig, seed: int, estimator: bool, t_end_s: float):
    """Hover at (0, 0, 1) in the given wind; returns the BatchLog."""
    sensors = SensorSuiteConfig(seed=seed) if estimator else None
    est = StateEstimator(EstimatorConfig.from_sensors(sensors)) if estimator else None
    r = BatchRunner(params, design=design, wind=wind, sensors=sensors, estimator=est)
    r.run(t_end_s)
    return r.log()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seeds', type=int, default=6)
    ap.add_argument('--k-i', type=float, default=0.05, help='[PROP] outer integral, rad/(m s)')
    ap.add_argument('--turbulence', nargs='+', default=['light', 'moderate'])
    args = ap.parse_args(argv)
    params = os4_params()
    paper = cached_design(params)
    integral = dataclasses.replace(paper, position=dataclasses.replace(
        paper.position, k_i_rad_per_m_s=args.k_i))
    designs = (('paper PDT1', paper), (f'+ integral K_I {args.k_i:g}', integral))
    print('hover at (0, 0, 1) m; max 3-D distance from it over 0-30 s and over 10-40 s '
          '(after a 10 s warm-up); per seed')
    for turb in args.turbulence:
        cfg = WindConfig(turbulence=turb)
        print(f'{turb} turbulence (W20 {cfg.w20_m_s:.1f} m/s; at h <= 3 m: sigma_w '
              f'{0.1 * cfg.w20_m_s:.2f} m/s, sigma_u {0.1 * cfg.w20_m_s / 0.1852 ** 0.4:.2f} m/s)')
        for est in (True, False):
            for name, design in designs:
                d0, d1, z1 = [], [], []
                for seed in range(args.seeds):
                    log = hover(params, design, WindConfig(turbulence=turb, seed=seed), seed, est,
                                40.0)
                    dev = np.linalg.norm(log.position_m - [0.0, 0.0, 1.0], axis=1)
                    d0.append(dev[log.t_s <= 30.0].max())
                    d1.append(dev[log.t_s >= 10.0].max())
                    z1.append(np.abs(log.position_m[log.t_s >= 10.0, 2] - 1.0).max())
                src = 'estimator' if est else 'truth    '
                print(f'  {src} {name:22s} 0-30 s: {np.round(d0, 2)}  10-40 s: {np.round(d1, 2)}'
                      f'  (|z| part 10-40 s: {np.round(z1, 2)})')
    print('3 m/s steady side wind from t = 0 (from the north, vehicle facing east)')
    for est in (True, False):
        for name, design in designs:
            log = hover(params, design, WindConfig(speed_m_s=3.0, direction_deg=0.0), 2, est,
                        25.0)
            dev = np.linalg.norm(log.position_m - [0.0, 0.0, 1.0], axis=1)
            src = 'estimator' if est else 'truth    '
            print(f'  {src} {name:22s} max {dev.max():.3f} m, max after 10 s '
                  f'{dev[log.t_s >= 10.0].max():.3f} m, final {np.round(log.position_m[-1], 3)}'
                  f', peak tilt {math.degrees(np.abs(log.euler_rad[:, 0:2]).max()):.1f} deg')
    return 0


if __name__ == '__main__':
    sys.exit(main())
