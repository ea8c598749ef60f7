"""Paper Fig. 9: the 70 s leg of the Table 1 timetable (goal (5, 0, 5.5, pi/3)) zoomed: z and
its reference, the height automaton's state, the four motor voltages, the xy control signals
(commanded pitch and roll) and the yaw reference; the sequence CHANGE -> SETTLE -> HOVER, then
xy, then yaw.

Companion (fig09b): the CHANGE state as the paper describes it -- a pure high-gain saturating
P, the motors at the limit (bang-bang) -- against the project's CHANGE law with vertical-speed
feedback (MODEL_SPEC 6.4-6.5), on the 4 m climb at 0 s and the 0.5 m climb at 70 s, with the
overshoot and the electrical energy of both. The table is generated into docs/experiments.md.

Run:  .venv/bin/python -m experiments fig09_altitude_leg
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402
from experiments.common import (Check, ExperimentResult, electrical_energy_j,  # noqa: E402
                                experiment_main, figure, finish, window)
from experiments.plots import plot_rotors, shade_states  # noqa: E402

NAME = 'fig09_altitude_leg'
FIGURE = 'Fig. 9'
LAWS = ('speed_feedback', 'pure_p')
LAW_LABELS = {'speed_feedback': 'CHANGE with vertical-speed feedback (ours, MODEL_SPEC 6.5)',
              'pure_p': "CHANGE as the paper's pure saturating P"}
CLIMBS = ((0.0, 5.0, '4 m climb at 0 s (1 -> 5 m)'),
          (70.0, 5.5, '0.5 m climb at 70 s (5 -> 5.5 m)'))
ENERGY_WINDOW_S = 10.0   # electrical energy counted over the first 10 s of each climb
AT_LIMIT_V = 11.9        # "at the limit": the highest motor voltage >= 11.9 V (U_max 12 V)
T_END_S = 105.0          # the comparison flights need the first three legs only
ZOOM = (69.0, 86.0)
HEIGHT_COLORS = {'1': 'C3', '2': 'C1', '3': 'C2'}


def _flights():
    from experiments import e1_timetable as e1
    return {'speed_feedback': e1.flight(), 'pure_p': e1.flight('pure_p', T_END_S)}


def climb_metrics(m, t0: float, z_ref: float) -> Dict[str, float]:
    """Overshoot, CHANGE duration, share of CHANGE at the voltage limit, peak voltage,
    electrical energy over ENERGY_WINDOW_S, time to HOVER, for the climb starting at t0."""
    b = m.runner.log()
    t = b.t_s
    j = window(t, t0, t0 + 25.0 - 1e-3)
    ch = j & (b.height_state == 1)
    vmax = np.max(b.voltages_v, axis=1)
    e = electrical_energy_j(b)
    je = window(t, t0, t0 + ENERGY_WINDOW_S)
    hover = np.where(j & (b.height_state == 3) & (t > t0 + 0.05))[0]
    dt = float(t[1] - t[0])
    return {'overshoot_m': float(np.max(b.position_m[j, 2]) - z_ref),
            'change_s': float(np.sum(ch) * dt),
            'at_limit_pct': 100.0 * float(np.mean(vmax[ch] >= AT_LIMIT_V)) if ch.any()
            else math.nan,
            'peak_v': float(np.max(b.voltages_v[j])),
            'peak_climb_m_s': float(np.max(b.velocity_m_s[j, 2])),
            'energy_j': float(e[je][-1] - e[je][0]),
            'hover_after_s': float(t[hover[0]] - t0) if hover.size else math.nan}


def run() -> ExperimentResult:
    fl = _flights()
    mets = {(law, c[0]): climb_metrics(fl[law], c[0], c[1]) for law in LAWS for c in CLIMBS}
    cols = ['climb', 'CHANGE law', 'overshoot [m]', 'CHANGE lasts [s]',
            f'CHANGE at >= {AT_LIMIT_V} V [%]', 'peak motor voltage [V]',
            'peak climb rate [m/s]', f'electrical energy, first {ENERGY_WINDOW_S:g} s [J]',
            'HOVER after [s]']
    rows: List[List[object]] = []
    for t0, _, label in CLIMBS:
        for law in LAWS:
            c = mets[(law, t0)]
            rows.append([label, LAW_LABELS[law], c['overshoot_m'], c['change_s'],
                         c['at_limit_pct'], c['peak_v'], c['peak_climb_m_s'], c['energy_j'],
                         c['hover_after_s']])
    checks = []
    for t0, _, label in CLIMBS:
        s, p = mets[('speed_feedback', t0)], mets[('pure_p', t0)]
        checks.append(Check(f'{t0:.0f} s: ours rate-limited',
                            'with vertical-speed feedback the motors leave the limit at once: '
                            '< 20 % of CHANGE at the limit',
                            f'{s["at_limit_pct"]:.1f} %', s['at_limit_pct'] < 20.0))
        checks.append(Check(f'{t0:.0f} s: pure P bang-bang',
                            "the paper's pure P keeps the motors at the limit: >= 80 % of "
                            'CHANGE at the limit', f'{p["at_limit_pct"]:.1f} %',
                            p['at_limit_pct'] >= 80.0))
        checks.append(Check(f'{t0:.0f} s: pure P overshoots more',
                            'overshoot(pure P) > overshoot(ours)',
                            f'{p["overshoot_m"]:.3f} vs {s["overshoot_m"]:.3f} m',
                            p['overshoot_m'] > s['overshoot_m']))
    s0, p0 = mets[('speed_feedback', 0.0)], mets[('pure_p', 0.0)]
    notes = [f'"At the limit": the highest of the four motor voltages >= {AT_LIMIT_V} V '
             '(U_max = 12 V). Energy: the plant\'s electrical energy counter (four motors) over '
             f'the first {ENERGY_WINDOW_S:g} s of the climb, hover power included.',
             f'On the 4 m climb the pure P overshoots by {p0["overshoot_m"]:.2f} m, over the '
             'E1 criterion (z overshoot <= 0.3 m; ours '
             f'{s0["overshoot_m"]:.2f} m), and draws {p0["energy_j"] - s0["energy_j"]:+.0f} J: '
             'the SETTLE PI has to brake the climb the saturated P built up. This is why the '
             'project keeps the -K_dc zdot term in CHANGE (MODEL_SPEC 6.4).']
    return ExperimentResult(NAME, cols, rows, checks, data={'metrics': mets}, notes=notes)


def figures(res=None):
    from experiments import e1_timetable as e1
    fl = _flights()
    figs = {}
    m = fl['speed_feedback']
    b = m.runner.log()
    t = b.t_s
    j = window(t, *ZOOM)
    tj = t[j]
    fig, axs = figure(5, 1, figsize=(11, 13), sharex=True)
    hs = b.height_state[j].astype(str)
    for ax in axs:
        shade_states(ax, tj, hs, HEIGHT_COLORS)
    x, y, z, yaw = e1.LEGS[2][1]
    axs[0].plot(tj, b.position_m[j, 2], 'C0', label='z')
    axs[0].plot(tj, b.position_ref[j, 2], 'k--', lw=0.8, label='z reference (sequenced)')
    axs[0].set_ylabel('z [m]')
    axs[1].plot(tj, b.position_m[j, 0], 'C0', label='x')
    axs[1].plot(tj, b.position_m[j, 1], 'C1', label='y')
    axs[1].plot(tj, b.position_ref[j, 0], 'C0--', lw=0.8, label='x reference')
    axs[1].plot(tj, b.position_ref[j, 1], 'C1--', lw=0.8, label='y reference')
    axs[1].set_ylabel('x, y [m]')
    plot_rotors(axs[2], tj, b.voltages_v[j])
    axs[2].axhline(12.0, color='k', lw=0.6, ls=':', label='U_max 12 V')
    axs[2].set_ylabel('motor voltage [V]')
    att = np.degrees(b.attitude_ref_rad[j])
    axs[3].plot(tj, att[:, 1], 'C0', label='pitch reference, body frame (xy control)')
    axs[3].plot(tj, att[:, 0], 'C1', label='roll reference, body frame (xy control)')
    axs[3].axhline(TILT_LIMIT_DEG, color='k', lw=0.6, ls=':',
                   label=f'+-{TILT_LIMIT_DEG:g} deg clamp')
    axs[3].axhline(-8.0, color='k', lw=0.6, ls=':')
    axs[3].set_ylabel('tilt reference [deg]')
    axs[4].plot(tj, np.degrees(b.euler_rad[j, 2]), 'C0', label='yaw')
    axs[4].plot(tj, np.degrees(b.position_ref[j, 3]), 'k--', lw=0.8, label='yaw reference')
    axs[4].set_ylabel('yaw [deg]')
    axs[4].set_xlabel('t [s]')
    from matplotlib.patches import Patch
    states = [Patch(color=c, alpha=0.3, label=f'height {n}') for n, c in
              (('CHANGE', 'C3'), ('SETTLE', 'C1'), ('HOVER', 'C2'))]
    for ax in axs:
        ax.grid(True)
        h, lab = ax.get_legend_handles_labels()
        ax.legend(h + states, lab + [s.get_label() for s in states], loc='upper left',
                  bbox_to_anchor=(1.01, 1.0), fontsize=8)
    finish(fig, f'Fig. 9: the 70 s leg to ({x:g}, {y:g}, {z:g}, {math.degrees(yaw):.0f} deg) '
           'zoomed: height automaton, then xy, then yaw (E1)')
    figs[NAME] = fig
    # companion: the two CHANGE laws
    mets = res.data['metrics'] if res is not None else run().data['metrics']
    fig, axs = figure(3, 2, figsize=(15, 10), sharex='col')
    for col, (t0, zr, label) in enumerate(CLIMBS):
        for law, style in zip(LAWS, ('C0-', 'C3-')):
            bl = fl[law].runner.log()
            jl = window(bl.t_s, t0 - 0.5, t0 + 12.0)
            c = mets[(law, t0)]
            tag = 'ours' if law == 'speed_feedback' else 'pure P'
            axs[0, col].plot(bl.t_s[jl], bl.position_m[jl, 2], style,
                             label=f'{LAW_LABELS[law]}: overshoot {c["overshoot_m"]:.2f} m')
            axs[1, col].plot(bl.t_s[jl], np.max(bl.voltages_v[jl], axis=1), style, lw=0.9,
                             label=f'{tag}: highest of the 4 motors; {c["at_limit_pct"]:.0f} % '
                             f'of CHANGE at >= {AT_LIMIT_V} V')
            e = electrical_energy_j(bl)[jl]
            axs[2, col].plot(bl.t_s[jl], e - e[0], style,
                             label=f'{tag}: {c["energy_j"]:.0f} J in {ENERGY_WINDOW_S:g} s')
        axs[0, col].axhline(zr, color='k', lw=0.7, ls='--', label='z reference')
        axs[1, col].axhline(12.0, color='k', lw=0.6, ls=':', label='U_max 12 V')
        axs[0, col].set_title(label, fontsize=9, loc='left')
        axs[0, col].set_ylabel('z [m]')
        axs[1, col].set_ylabel('motor voltage [V]')
        axs[2, col].set_ylabel('electrical energy [J]')
        axs[2, col].set_xlabel('t [s]')
        for ax in axs[:, col]:
            ax.grid(True)
            ax.legend(fontsize=7, loc='lower right')
    finish(fig, "Fig. 9 companion: the CHANGE state, the paper's pure saturating P against "
           'the vertical-speed-feedback law used here')
    figs['fig09b_change_laws'] = fig
    return figs


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
