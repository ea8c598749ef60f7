"""Drawing helpers the figure scripts share: quadrotor attitude glyphs in 3D, the E2 per-axis
panels, automaton-state shading. Pure matplotlib on the batch logs; no computation of metrics.
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import numpy as np

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402
from experiments.common import (SQUARE, figure, finish, legend_outside, tilt_cmd_deg,
                                window)

#: Rotor arm directions in the body frame (FLU), 'x' layout: 1 front-left, 2 front-right,
#: 3 rear-right, 4 rear-left (MODEL_SPEC 1).
ARMS_B = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, -1.0, 0.0], [-1.0, 1.0, 0.0]]) \
    / np.sqrt(2.0)


def rotation_matrix(q_wxyz) -> np.ndarray:
    """(3, 3) body -> world rotation of a unit quaternion [w, x, y, z]."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quad_glyph(ax, position_m, q_wxyz, size_m: float = 0.35, color: str = 'k',
               nose_color: str = 'C3', lw: float = 1.0) -> None:
    """Draw the vehicle's attitude at a point of a 3D path: the two rotor arms (an 'x') and
    the nose (body +x) in nose_color, and a short body +z stalk (thrust direction).

    Args:
        ax: a 3D axes.
        position_m: (3,) world position [m].
        q_wxyz: (4,) attitude quaternion, body -> world.
        size_m: arm length drawn [m] (exaggerated for visibility).
    """
    p = np.asarray(position_m, dtype=float)
    rot = rotation_matrix(q_wxyz)
    tips = p[None, :] + size_m * (ARMS_B @ rot.T)
    for a, b in ((0, 2), (1, 3)):
        ax.plot(*np.stack([tips[a], tips[b]]).T, color=color, lw=lw)
    nose = p + 1.2 * size_m * rot[:, 0]
    ax.plot(*np.stack([p, nose]).T, color=nose_color, lw=lw + 0.6)
    up = p + 0.6 * size_m * rot[:, 2]
    ax.plot(*np.stack([p, up]).T, color='0.4', lw=lw * 0.8)


def glyphs_along(ax, blog, t0: float, t1: float, every_s: float, **kw) -> None:
    """Attitude glyphs every `every_s` seconds of a BatchLog between t0 and t1."""
    t = blog.t_s
    for tk in np.arange(t0, t1 + 1e-9, every_s):
        i = int(np.argmin(np.abs(t - tk)))
        quad_glyph(ax, blog.position_m[i], blog.state[i, 6:10], **kw)


def equal_3d(ax, points: np.ndarray, pad_m: float = 0.5) -> None:
    """Equal scale on the three axes of a 3D plot around `points` (N, 3)."""
    lo = points.min(axis=0) - pad_m
    hi = points.max(axis=0) + pad_m
    c = 0.5 * (lo + hi)
    r = 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(max(c[2] - r, 0.0), max(c[2] - r, 0.0) + 2 * r)
    ax.set_box_aspect((1, 1, 1))


def label_3d(ax) -> None:
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')


def glyph_legend_handles():
    """Legend proxies for the glyph parts."""
    from matplotlib.lines import Line2D
    return [Line2D([], [], color='k', lw=1, label='rotor arms (attitude)'),
            Line2D([], [], color='C3', lw=1.6, label='nose (body +x)'),
            Line2D([], [], color='0.4', lw=0.8, label='thrust axis (body +z)')]


def rotation_since_spin_deg(blog, nlog) -> np.ndarray:
    """(N,) integral of omega_y over the BatchLog rows from the start of SPIN [deg] (0 before);
    it goes on through the recovery, unlike the automaton's own integral."""
    spin = nlog.event_times('SPIN_STARTED')
    rot = np.zeros_like(blog.t_s)
    if spin:
        k = blog.t_s >= spin[0]
        t = blog.t_s[k]
        wy = blog.state[k, 11]
        rot[k] = np.degrees(np.concatenate(([0.0], np.cumsum(0.5 * (wy[1:] + wy[:-1])
                                                             * np.diff(t)))))
    return rot


ROTOR_STYLES = (dict(color='C0', ls='-', lw=2.4, alpha=0.8), dict(color='C1', ls='--', lw=1.4),
                dict(color='C2', ls='-', lw=2.4, alpha=0.6), dict(color='C3', ls=':', lw=1.6))


def plot_rotors(ax, t: np.ndarray, voltages_v: np.ndarray, suffix: str = '') -> None:
    """The four motor voltages with styles that stay distinguishable when pairs coincide
    (rotors 1 & 2 and 3 & 4 carry the same voltage in the flip's open-loop states)."""
    for i in range(4):
        ax.plot(t, voltages_v[:, i], label=f'rotor {i + 1}{suffix}', **ROTOR_STYLES[i])


def shade_states(ax, t: np.ndarray, states: np.ndarray, colors: Dict[str, str],
                 alpha: float = 0.15) -> None:
    """Shade the time spans of automaton states (values of `states` found in `colors`)."""
    if t.size == 0:
        return
    start = 0
    for i in range(1, t.size + 1):
        if i == t.size or states[i] != states[start]:
            c = colors.get(str(states[start]))
            if c is not None:
                ax.axvspan(t[start], t[min(i, t.size - 1)], color=c, alpha=alpha, lw=0)
            start = i


# ------------------------------------------------------------------ E2 (paper Figs. 10-14)
def _e2():
    from experiments import e2_search_pattern as e2
    return e2, e2.flights()


def e2_axis_figure(axis: int, title: str):
    """x(t) (axis 0) or y(t) (axis 1) of the four E2 runs with their references."""
    from quad_navigation.core.hocook import straight_line_reference
    e2, fl = _e2()
    name = 'xy'[axis]
    fig, ax = figure(figsize=(11, 4.8))
    t_max = 0.0
    for v in e2.ALL_VARIANTS:
        m, t0, t1 = fl[v]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        c = e2.COLORS[v]
        ax.plot(b.t_s[j] - t0, b.position_m[j, axis], c, lw=1.4, label=e2.LABELS[v])
        t_max = max(t_max, t1 - t0)
        if m.missions and v != 'LQT*':
            plan = m.missions[0][1]
            ref = plan.lqt.reference
            ax.plot(np.arange(ref.shape[0]) * plan.lqt.ts_s, ref[:, axis], c, ls=':', lw=1.0,
                    label=f'{e2.LABELS[v]}: reference')
            ax.axvline(plan.handover_s, color=c, lw=0.7, ls='-.',
                       label=f'{e2.LABELS[v]}: handover to position hold')
    ideal = straight_line_reference(SQUARE, 2.0)
    tt = np.linspace(0.0, t_max, 800)
    ax.plot(tt, ideal.evaluate(tt)[0][:, axis], 'k--', lw=1.0,
            label='timed ideal (polyline at 2 m/s) = LQT* reference')
    ax.axhline(e2.WORKSPACE_LIMIT_M, color='C3', lw=1.0, ls=(0, (6, 3)),
               label=f'Table 2 workspace limit {name} = {e2.WORKSPACE_LIMIT_M} m')
    ax.set_xlabel('t - t_start [s]')
    ax.set_ylabel(f'{name} [m]')
    ax.grid(True)
    legend_outside(ax)
    finish(fig, title)
    return fig


def e2_xy_figure(title: str):
    """xy paths of the four E2 runs, the plans, the polyline and the Table 2 limit."""
    e2, fl = _e2()
    fig, ax = figure(figsize=(10, 7))
    ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'k--', lw=1, label='ideal polyline')
    for v in e2.ALL_VARIANTS:
        m, t0, t1 = fl[v]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        c = e2.COLORS[v]
        ax.plot(b.position_m[j, 0], b.position_m[j, 1], c, lw=1.4, label=e2.LABELS[v])
        if m.missions and v != 'LQT*':
            plan = m.missions[0][1]
            ref = plan.reference_xy
            ax.plot(ref[:, 0], ref[:, 1], c, ls=':', lw=1.0, label=f'{e2.LABELS[v]}: reference')
            knots = getattr(plan.trajectory, 'waypoints')
            if knots.shape[0] > SQUARE.shape[0]:
                ax.plot(knots[:, 0], knots[:, 1], 's', color=c, ms=4, mfc='none',
                        label=f'{e2.LABELS[v]}: knots after refinement')
    ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'ko', label='waypoints')
    lim = e2.WORKSPACE_LIMIT_M
    ax.plot([lim, lim, -lim], [-lim, lim, lim], color='C3', lw=1.0, ls=(0, (6, 3)),
            label=f'Table 2 workspace |x|, |y| <= {lim} m')
    ax.set_xlim(-0.8, 7.3)
    ax.set_ylim(-0.8, 6.0)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(True)
    legend_outside(ax)
    finish(fig, title)
    return fig


def e2_control_figure(axis: int, title: str):
    """u_x (axis 0) or u_y (axis 1) commanded tilt of the four E2 runs, with the 8 deg clamp."""
    e2, fl = _e2()
    name = 'xy'[axis]
    fig, axs = figure(len(e2.ALL_VARIANTS), 1, figsize=(11, 9), sharex=True)
    for ax, v in zip(axs, e2.ALL_VARIANTS):
        m, t0, t1 = fl[v]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        u = tilt_cmd_deg(b)[j]
        # yaw 0: u_x = pitch reference, u_y = -roll reference (MODEL_SPEC 6.6)
        sig = u[:, 1] if axis == 0 else -u[:, 0]
        ax.plot(b.t_s[j] - t0, sig, e2.COLORS[v], lw=1.2, label=f'u_{name}')
        ax.axhline(TILT_LIMIT_DEG, color='k', lw=0.7, ls='--',
                   label=f'Table 2 limit +-{TILT_LIMIT_DEG:g} deg')
        ax.axhline(-8.0, color='k', lw=0.7, ls='--')
        if m.missions:
            ax.axvline(m.missions[0][1].handover_s, color='0.4', lw=0.7, ls='-.',
                       label='handover to position hold')
        ax.set_ylim(-9.5, 9.5)
        ax.set_ylabel(f'u_{name} [deg]')
        ax.set_title(e2.LABELS[v], fontsize=9, loc='left')
        ax.grid(True)
        legend_outside(ax)
    axs[-1].set_xlabel('t - t_start [s]')
    finish(fig, title)
    return fig


def save_main(name: str, figs: Dict[str, object], extra: Optional[Sequence[str]] = None) -> int:
    """main() of a figure-only script: save the PNGs and say where."""
    from experiments.common import save_figures
    out = save_figures(name, figs)
    for f in figs:
        print(f'{out / (f + ".png")}')
    for line in extra or ():
        print(line)
    return 0
