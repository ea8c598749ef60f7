"""Paper Fig. 7: 3D views of the third leg of the Table 1 timetable (70 s: goal (5, 0, 5.5,
pi/3)), with the vehicle's attitude drawn along the path. The leg is sequenced z -> xy -> yaw
(MODEL_SPEC 6.8): the climb of 0.5 m, then the 5.4 m flight to (5, 0), then the yaw turn.

Run:  .venv/bin/python -m experiments fig07_third_leg_3d
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import figure3d, window  # noqa: E402
from experiments.plots import (glyph_legend_handles, glyphs_along, label_3d,  # noqa: E402
                               save_main)

NAME = 'fig07_third_leg_3d'
FIGURE = 'Fig. 7'
T0_S, T1_S = 70.0, 86.0
GLYPH_EVERY_S = 1.0
VIEWS = (('perspective', 25.0, -60.0), ('top (xy plane)', 90.0, -90.0),
         ('side (xz plane)', 0.0, -90.0))


def figures(res=None):
    from experiments import e1_timetable as e1
    m = e1.flight()
    b = m.runner.log()
    j = window(b.t_s, T0_S, T1_S)
    p = b.position_m[j]
    start, goal = p[0], np.array(e1.LEGS[2][1][:3])
    fig, axs = figure3d(3, figsize=(18, 7))
    for ax, (what, elev, azim) in zip(axs, VIEWS):
        sc = ax.scatter(p[::25, 0], p[::25, 1], p[::25, 2], c=b.t_s[j][::25], cmap='viridis',
                        s=4)
        ax.plot(*p.T, color='C0', lw=0.8, alpha=0.6)
        glyphs_along(ax, b, T0_S, T1_S, GLYPH_EVERY_S, size_m=0.3)
        ax.scatter(*start, marker='o', s=50, color='C2', label='leg start (0, 5, 5) at 70 s')
        ax.scatter(*goal, marker='*', s=120, color='C3',
                   label=f'goal (5, 0, 5.5), yaw {math.degrees(e1.LEGS[2][1][3]):.0f} deg')
        ax.set_xlim(-0.6, 6.2)
        ax.set_ylim(-1.2, 5.6)
        ax.set_zlim(4.8, 6.0)
        ax.set_box_aspect((1.0, 1.0, 0.45))
        ax.view_init(elev=elev, azim=azim)
        label_3d(ax)
        if elev == 90.0:          # looking down z: no z axis
            ax.set_zticks([])
            ax.set_zlabel('')
        if elev == 0.0:           # looking along y: no y axis
            ax.set_yticks([])
            ax.set_ylabel('')
        ax.set_title(f'{what}', fontsize=9)
    cax = fig.add_axes([0.93, 0.25, 0.012, 0.5])
    fig.colorbar(sc, cax=cax, label='t [s]')
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles + glyph_legend_handles(), labels + [h.get_label() for h in
                                                           glyph_legend_handles()],
               loc='lower center', ncol=5, fontsize=8)
    fig.suptitle(f'Fig. 7: the third timetable leg in 3D, {T0_S:.0f}-{T1_S:.0f} s: '
                 f'climb to 5.5 m, fly to (5, 0), yaw to 60 deg (attitude every '
                 f'{GLYPH_EVERY_S:g} s, arms drawn 0.3 m; z scale exaggerated)', fontsize=11)
    fig.subplots_adjust(left=0.0, right=0.9, bottom=0.12, top=0.92, wspace=0.05)
    return {NAME: fig}


def main() -> int:
    return save_main('e1_timetable', figures())


if __name__ == '__main__':
    sys.exit(main())
