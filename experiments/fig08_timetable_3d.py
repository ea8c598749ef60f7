"""Paper Fig. 8: the Table 1 flight in 3D with the vehicle's attitude along the path, the start,
the four goals, the end, and the flip at 130 s with its x disturbance and the return to
(0, 0, 5) (right panel).

Run:  .venv/bin/python -m experiments fig08_timetable_3d
"""
from __future__ import annotations

import sys
from pathlib import Path


if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import window  # noqa: E402
from experiments.plots import (equal_3d, glyph_legend_handles, glyphs_along,  # noqa: E402
                               label_3d, save_main, shade_states)

NAME = 'fig08_timetable_3d'
FIGURE = 'Fig. 8'
GLYPH_EVERY_S = 2.5
LOOP_COLORS = {'LIFT_OFF': 'C1', 'SPIN': 'C3', 'SPINNING': 'C4', 'COUNTER_SPIN': 'C5',
               'CONTROL_ACTIVATION': 'C2'}


def figures(res=None):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from experiments import e1_timetable as e1
    m = e1.flight()
    b = m.runner.log()
    n = m.log()
    t = b.t_s
    p = b.position_m
    fig = plt.figure(figsize=(18, 8.5))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    pre = t < e1.T_FLIP_S
    post = t >= e1.T_FLIP_S
    ax.plot(*p[pre].T, color='C0', lw=1.0, label='timetable legs (0-130 s)')
    ax.plot(*p[post].T, color='C4', lw=1.2, label='flip and recovery (130-150 s)')
    glyphs_along(ax, b, 0.0, e1.T_FLIP_S - 1.0, GLYPH_EVERY_S, size_m=0.35)
    glyphs_along(ax, b, e1.T_FLIP_S, e1.T_FLIP_S + 1.5, 0.1, size_m=0.35, color='C4')
    ax.scatter(*p[0], marker='o', s=60, color='C2', label='start (0, 0, 1)')
    goals = {}
    for t0, (x, y, z, yaw) in e1.LEGS:
        goals.setdefault((x, y, z), []).append(f'{t0:.0f} s')
    for k, ((x, y, z), when) in enumerate(goals.items()):
        ax.scatter(x, y, z, marker='*', s=130, color='C1',
                   label='goals of Table 1 (sent at)' if k == 0 else None)
        ax.text(x + 0.15, y + 0.15, z + 0.25, ', '.join(when), fontsize=8)
    ax.scatter(*p[-1], marker='X', s=70, color='k', label='end (150 s)')
    equal_3d(ax, p, pad_m=0.5)
    ax.view_init(elev=22.0, azim=-55.0)
    label_3d(ax)
    h, lab = ax.get_legend_handles_labels()
    gh = glyph_legend_handles()
    ax.legend(h + gh, lab + [g.get_label() for g in gh], loc='upper left', fontsize=8,
              bbox_to_anchor=(0.0, 0.02), ncol=3)
    ax.set_title(f'the whole flight, attitude every {GLYPH_EVERY_S:g} s (every 0.1 s in the '
                 'flip; arms drawn 0.35 m)', fontsize=9)
    ax2 = fig.add_subplot(1, 2, 2)
    j = window(t, e1.T_FLIP_S - 2.0, e1.T_END_S)
    jn = window(n.t_s, e1.T_FLIP_S - 2.0, e1.T_END_S)
    shade_states(ax2, n.t_s[jn], n.loop_state[jn], LOOP_COLORS, alpha=0.3)
    ax2.plot(t[j], p[j, 0], 'C0', label='x [m]')
    ax2.plot(t[j], p[j, 1], 'C1', label='y [m]')
    ax2.plot(t[j], p[j, 2], 'C2', label='z [m]')
    ax2.axhline(0.2, color='0.5', lw=0.6, ls=':', label='+-0.2 m recovery band (x, y)')
    ax2.axhline(-0.2, color='0.5', lw=0.6, ls=':')
    from matplotlib.patches import Patch
    shade = [Patch(color=c, alpha=0.3, label=f'looping state {s}')
             for s, c in LOOP_COLORS.items()]
    h2, l2 = ax2.get_legend_handles_labels()
    ax2.legend(h2 + shade, l2 + [s.get_label() for s in shade], loc='upper left',
               bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax2.set_xlabel('t [s]')
    ax2.set_ylabel('position [m]')
    ax2.grid(True)
    ax2.set_title('the flip at 130 s: x disturbance and return to (0, 0, 5)', fontsize=9)
    fig.suptitle('Fig. 8: the Table 1 timetable flight in 3D with the attitude along the path '
                 '(E1)', fontsize=11)
    fig.subplots_adjust(left=0.02, right=0.82, wspace=0.12, top=0.92, bottom=0.16)
    return {NAME: fig}


def main() -> int:
    return save_main('e1_timetable', figures())


if __name__ == '__main__':
    sys.exit(main())
