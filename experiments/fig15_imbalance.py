"""Paper Fig. 15: LQT + plan with imbalanced rotors (E3): a common change of rotors 1 and 2
moves the vehicle in x, not y; the control case (rotors 2 and 3) moves it in y.

Top: the xy paths. Bottom: the offset from the final waypoint over time, with the handover to
position hold and the plateau (the LQT's steady offset) marked.

Run:  .venv/bin/python -m experiments fig15_imbalance
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import SQUARE, figure, finish, legend_outside  # noqa: E402
from experiments.plots import save_main  # noqa: E402

NAME = 'fig15_imbalance'
FIGURE = 'Fig. 15'
FRONT = ('nominal', 'k1=k2=1.05', 'k1=k2=0.95', 'k1=k2=1.10')
RIGHT = ('nominal', 'k2=k3=1.05', 'k2=k3=0.95')


def figures(res=None):
    from experiments import e3_imbalance as e3
    fl = e3.flights()
    mets = {n: e3.case_metrics(*fl[n]) for n in e3.CASES}
    fig, axs = figure(2, 2, figsize=(19, 11), gridspec_kw={'height_ratios': (1.0, 1.1)})
    plan = fl['nominal'][0].missions[0][1]
    for col, (cases, axis, what) in enumerate(((FRONT, 0, 'rotors 1 & 2 scaled: x disturbed'),
                                               (RIGHT, 1, 'rotors 2 & 3 scaled: y disturbed'))):
        ax = axs[0, col]
        for i, n in enumerate(cases):
            m, t0, _ = fl[n]
            b = m.runner.log()
            j = b.t_s >= t0
            ax.plot(b.position_m[j, 0], b.position_m[j, 1], f'C{i}', lw=1.3, label=n)
        ref = plan.reference_xy
        ax.plot(ref[:, 0], ref[:, 1], 'k:', lw=1.0, label='plan (reference)')
        ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'ko', label='waypoints')
        if axis == 0:
            ax.set_xlim(-6.5, 8.5)
            ax.set_ylim(-1.0, 6.0)
        else:
            ax.set_xlim(-1.0, 8.0)
            ax.set_ylim(-2.0, 7.0)
        ax.set_aspect('equal')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        ax.set_title(f'xy path, {what}', fontsize=9, loc='left')
        ax.grid(True)
        legend_outside(ax)
        ax = axs[1, col]
        name = 'xy'[axis]
        final = SQUARE[-1, axis]
        for i, n in enumerate(cases):
            m, t0, _ = fl[n]
            b = m.runner.log()
            j = b.t_s >= t0
            c = mets[n]
            plateau = c[f'{name}_plateau'] + (final if axis == 0 else 0.0)
            end = c[f'{name}_end'] + (final if axis == 0 else 0.0)
            ax.plot(b.t_s[j] - t0, b.position_m[j, axis], f'C{i}', lw=1.3,
                    label=f'{n}: plateau {plateau - final:+.2f} m, end {end - final:+.2f} m '
                    'from the waypoint')
            ax.hlines(plateau, c['t_handover'] - e3.PLATEAU_S, c['t_handover'], colors=f'C{i}',
                      lw=4.0, alpha=0.5)
        ref = plan.lqt.reference
        ax.plot(np.arange(ref.shape[0]) * plan.lqt.ts_s, ref[:, axis], 'k:', lw=1.0,
                label='LQT reference (plan, then the hold)')
        ax.axvline(mets['nominal']['t_handover'], color='0.3', lw=0.8, ls='-.',
                   label='LQT hands over to position hold')
        ax.axvline(plan.duration_s, color='0.3', lw=0.8, ls=':',
                   label='end of the LQT horizon (reference + 8 s hold)')
        ax.axvline(plan.reference_duration_s, color='0.6', lw=0.8, ls='--',
                   label='end of the planned reference')
        ax.set_xlabel('t - t_start [s]')
        ax.set_ylabel(f'{name} [m]')
        ax.set_title(f'{name}(t); thick bars: the plateau before the handover', fontsize=9,
                     loc='left')
        ax.grid(True)
        legend_outside(ax)
    finish(fig, 'Fig. 15: LQT + plan with imbalanced rotors, T_i = k_i T(u_i) (E3, paper '
           'section 5.3)')
    return {NAME: fig}


def main() -> int:
    return save_main('e3_imbalance', figures())


if __name__ == '__main__':
    sys.exit(main())
