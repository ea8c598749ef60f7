"""E3 -- imbalanced rotors (MODEL_SPEC 9.4, paper section 5.3, fig. 15).

LQT + plan on the square of E2 with the plant's rotor thrust scaled, T_i = k_i T(u_i):
k_1 = k_2 = 1 + delta (front pair: a constant pitch torque -> disturbs x, not y) and, as the
control case, k_2 = k_3 = 1 + delta (right pair: roll torque -> disturbs y, not x). The mixer
does not compensate (BatchRunner mixer_rotor_scale=None), as in the paper.

Run:  .venv/bin/python experiments/e3_imbalance.py
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Dict

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (  # noqa: E402
    SQUARE, Check, ExperimentResult, figure, saturated_fraction, tilt_cmd_deg, window,
    write_outputs)
from experiments.e2_search_pattern import fly  # noqa: E402

CASES = {  # name -> (k1, k2, k3, k4)
    'nominal': (1.0, 1.0, 1.0, 1.0),
    'k1=k2=1.05': (1.05, 1.05, 1.0, 1.0),
    'k1=k2=0.95': (0.95, 0.95, 1.0, 1.0),
    'k1=k2=1.10': (1.10, 1.10, 1.0, 1.0),
    'k2=k3=1.05': (1.0, 1.05, 1.05, 1.0),
    'k2=k3=0.95': (1.0, 0.95, 0.95, 1.0),
}
REFERENCE = {  # MODEL_SPEC 9.4: (x RMS, y RMS, final x offset / y final)
    'nominal': (0.147, 0.084, '0.00'),
    'k1=k2=1.05': (0.675, 0.084, '-0.91'),
    'k1=k2=0.95': (0.740, 0.084, '+0.99'),
    'k1=k2=1.10': (1.594, 0.084, '-1.76 (22 % saturated)'),
    'k2=k3=1.05': ('', '', ''),
    'k2=k3=0.95': (0.147, 0.750, 'y_final 4.02'),
}


def case_metrics(m, t0: float, t1: float) -> Dict[str, float]:
    b = m.runner.log()
    j = window(b.t_s, t0, t1)
    plan = m.missions[0][1].lqt
    ref = plan.reference
    k = np.clip(np.round((b.t_s[j] - t0) / plan.ts_s).astype(int), 0, ref.shape[0] - 1)
    r = ref[k]
    p = b.position_m[j, :2]
    e = p - r
    return {'x_rms': float(np.sqrt(np.mean(e[:, 0] ** 2))),
            'y_rms': float(np.sqrt(np.mean(e[:, 1] ** 2))),
            'x_final': float(p[-1, 0] - SQUARE[-1, 0]), 'y_final': float(p[-1, 1]),
            'sat_pct': 100.0 * float(np.mean(saturated_fraction(tilt_cmd_deg(b)[j])))}


@functools.lru_cache(maxsize=None)
def flights():
    return {name: fly('LQT+plan', rotor_scale=k) for name, k in CASES.items()}


def run() -> ExperimentResult:
    fl = flights()
    mets = {n: case_metrics(*fl[n]) for n in CASES}
    cols = ['case', 'x RMS vs plan [m]', 'y RMS vs plan [m]', 'final x offset [m]',
            'final y [m]', 'saturated [%]', 'spec x RMS', 'spec y RMS', 'spec final']
    rows = [[n, mets[n]['x_rms'], mets[n]['y_rms'], mets[n]['x_final'], mets[n]['y_final'],
             mets[n]['sat_pct']] + list(REFERENCE[n]) for n in CASES]
    nom = mets['nominal']

    def rel(a: float, b: float) -> float:
        return abs(a - b) / b

    checks = []
    for n in ('k1=k2=1.05', 'k1=k2=0.95', 'k1=k2=1.10'):
        checks.append(Check(f'{n}: y unaffected', 'y RMS changes by < 5 %',
                            f'{mets[n]["y_rms"]:.3f} vs {nom["y_rms"]:.3f} m '
                            f'({100 * rel(mets[n]["y_rms"], nom["y_rms"]):.1f} %)',
                            rel(mets[n]['y_rms'], nom['y_rms']) < 0.05))
    for n in ('k1=k2=1.05', 'k1=k2=0.95'):
        checks.append(Check(f'{n}: x disturbed', 'x RMS grows >= 3x at |delta| = 5 %',
                            f'{mets[n]["x_rms"] / nom["x_rms"]:.1f}x',
                            mets[n]['x_rms'] >= 3.0 * nom['x_rms']))
    checks.append(Check('x grows with |delta|', 'x RMS(1.10) > x RMS(1.05)',
                        f'{mets["k1=k2=1.10"]["x_rms"]:.3f} > {mets["k1=k2=1.05"]["x_rms"]:.3f}',
                        mets['k1=k2=1.10']['x_rms'] > mets['k1=k2=1.05']['x_rms']))
    for n in ('k2=k3=1.05', 'k2=k3=0.95'):
        checks.append(Check(f'{n}: mirrors (x unaffected)', 'x RMS changes by < 5 %',
                            f'{mets[n]["x_rms"]:.3f} vs {nom["x_rms"]:.3f} m '
                            f'({100 * rel(mets[n]["x_rms"], nom["x_rms"]):.1f} %)',
                            rel(mets[n]['x_rms'], nom['x_rms']) < 0.05))
        checks.append(Check(f'{n}: mirrors (y disturbed)', 'y RMS grows >= 3x',
                            f'{mets[n]["y_rms"] / nom["y_rms"]:.1f}x',
                            mets[n]['y_rms'] >= 3.0 * nom['y_rms']))
    notes = ['RMS over the whole LQT horizon (reference + 8 s hold) against the LQT reference '
             '(the Ho-Cook plan, then the hold at (0, 5)).',
             'Final offset: position at the end of the horizon minus the last waypoint (0, 5).']
    return ExperimentResult('e3_imbalance', cols, rows, checks, data={'metrics': mets},
                            notes=notes)


def figures(res: ExperimentResult):
    fl = flights()
    figs = {}
    fig, axs = figure(1, 2, figsize=(12, 5))
    for n in CASES:
        m, t0, t1 = fl[n]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        ax = axs[0] if n.startswith('k1') or n == 'nominal' else axs[1]
        ax.plot(b.position_m[j, 0], b.position_m[j, 1], label=n)
    for ax in axs:
        ref = fl['nominal'][0].missions[0][1].reference_xy
        ax.plot(ref[:, 0], ref[:, 1], 'k:', label='plan')
        ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'ko')
        ax.set_aspect('equal')
        ax.grid(True)
        ax.legend()
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
    axs[0].set_title('E3: rotors 1&2 scaled (cf. paper fig. 15)')
    axs[1].set_title('E3: rotors 2&3 scaled (control case)')
    figs['fig_e3_xy'] = fig
    fig, axs = figure(2, 1, figsize=(8, 6), sharex=True)
    for n in CASES:
        m, t0, t1 = fl[n]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        axs[0].plot(b.t_s[j] - t0, b.position_m[j, 0], label=n)
        axs[1].plot(b.t_s[j] - t0, b.position_m[j, 1], label=n)
    axs[0].set_ylabel('x [m]')
    axs[1].set_ylabel('y [m]')
    axs[1].set_xlabel('t - t_start [s]')
    axs[0].legend(fontsize=8)
    for ax in axs:
        ax.grid(True)
    figs['fig_e3_xy_t'] = fig
    return figs


def main() -> int:
    res = run()
    return write_outputs(res, figures(res))


if __name__ == '__main__':
    sys.exit(main())
