"""The looping of the Table 1 timetable (paper section 4.5; the flip segment of Fig. 8): at
130 s, from hover at (0, 0, 5). The rotation integral of omega_y, omega_y, the position, and
the four motor voltages, with the looping automaton's states shaded.

The rotation passes 360 deg open loop (COUNTER_SPIN starts at 2 pi and, with the motor lag, the
vehicle keeps turning until omega_y <= 0); the level-first CONTROL_ACTIVATION then turns it
back to level. Numbers: the E1 table ("130 s flip").

Run:  .venv/bin/python -m experiments flip_loop
"""
from __future__ import annotations

import sys
from pathlib import Path


if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import figure, finish, window  # noqa: E402
from experiments.plots import (plot_rotors, rotation_since_spin_deg, save_main,  # noqa: E402
                               shade_states)

NAME = 'flip_loop'
FIGURE = 'section 4.5'
ZOOM = (129.5, 140.0)
LOOP_COLORS = {'LIFT_OFF': 'C1', 'SPIN': 'C3', 'SPINNING': 'C4', 'COUNTER_SPIN': 'C5',
               'CONTROL_ACTIVATION': 'C2'}


def figures(res=None):
    from matplotlib.patches import Patch
    from experiments import e1_timetable as e1
    m = e1.flight()
    b = m.runner.log()
    n = m.log()
    j = window(b.t_s, *ZOOM)
    jn = window(n.t_s, *ZOOM)
    t = b.t_s[j]
    rot = rotation_since_spin_deg(b, n)
    wy = b.state[:, 11]
    fig, axs = figure(4, 1, figsize=(11, 11), sharex=True)
    for ax in axs:
        shade_states(ax, n.t_s[jn], n.loop_state[jn], LOOP_COLORS)
    axs[0].plot(t, rot[j], 'C0', label='rotation about body y since SPIN')
    axs[0].axhline(360.0, color='k', lw=0.7, ls='--', label='one loop, 360 deg')
    axs[0].set_ylabel('integral of omega_y [deg]')
    axs[1].plot(t, wy[j], 'C0', label='omega_y (body pitch rate)')
    axs[1].set_ylabel('omega_y [rad/s]')
    axs[2].plot(t, b.position_m[j, 0], 'C0', label='x')
    axs[2].plot(t, b.position_m[j, 1], 'C1', label='y')
    axs[2].plot(t, b.position_m[j, 2], 'C2', label='z')
    axs[2].set_ylabel('position [m]')
    plot_rotors(axs[3], t, b.voltages_v[j])
    axs[3].set_ylabel('motor voltage [V]')
    axs[3].set_xlabel('t [s]')
    shade = [Patch(color=c, alpha=0.3, label=s) for s, c in LOOP_COLORS.items()]
    for ax in axs:
        ax.grid(True)
        h, lab = ax.get_legend_handles_labels()
        ax.legend(h + shade, lab + [s.get_label() for s in shade], loc='upper left',
                  bbox_to_anchor=(1.01, 1.0), fontsize=8)
    finish(fig, 'Looping at 130 s of the Table 1 flight (paper section 4.5, the flip of '
           'Fig. 8): open-loop states shaded')
    return {NAME: fig}


def main() -> int:
    return save_main('e1_timetable', figures())


if __name__ == '__main__':
    sys.exit(main())
