"""PNG figures of a flight, like the paper's (matplotlib, Agg backend; no rclpy).

- ``path3d.png``: 3D path (odom, or the truth when recorded), references (the goal
  ``position_ref``, the tracked ``trajectory_ref``), waypoints and the planned path.
- ``states.png``: x, y, z, yaw over time with the reference each segment tracks: the goal
  (``position_ref``) as a step, dashed, where it is tracked (every mode but TRAJECTORY and
  FLY_BY_WIRE), and ``trajectory_ref`` (the timed plan point, the integrated fly-by-wire
  velocity reference) where the bag has it; a band on top names the mode and its sub-states
  (names only where they fit, so they never overlap).
- ``controls.png``: motor voltages, attitude commands (roll/pitch) against the measured angles,
  collective thrust command; the same mode band.

- ``estimation.png`` (a flight on the state estimator, with ``ground_truth/odom``): the
  estimate's error against the truth over time: position x, y, z [mm], world velocity [m/s],
  attitude [deg]; ``states.png`` then draws the truth and the estimate.

Titles name the run (``run_name``: the run folder for a graph run's ``<run>/bag``).
- ``xy_compare.png`` (``plot_xy_compare``): the XY paths of several bags overlaid.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quad_msgs_tools.bag.load import Flight  # noqa: E402
from quad_msgs_tools.bag.metrics import SAME_STAMP_S, segment_reference, segments  # noqa: E402
from quad_msgs_tools.topics import MODE, POSITION_REF  # noqa: E402

DPI = 120


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def run_name(bag: Path) -> str:
    """The name a person knows a flight by: the bag folder's, or the run folder's when the bag
    is the graph runner's generic ``<run>/bag`` (``ros2_ws/bags/default_mission_<time>/bag``)."""
    p = Path(bag).absolute()
    return p.parent.name if p.name == 'bag' and p.parent.name else p.name


# top-level executive modes (quad_navigation.core.executive.Mode) get fixed colours
MODE_COLORS = {'LANDED': '#bdbdbd', 'TAKE_OFF': '#9ecae1', 'POSITION': '#a1d99b',
               'FLY_BY_WIRE': '#fdd0a2', 'TRAJECTORY': '#c6dbef', 'LOOPING': '#dadaeb',
               'LANDING': '#fdae6b', 'FAILSAFE': '#fc9272', '(none)': '#f0f0f0'}
_SPARE_COLORS = ('#e5f5e0', '#fee6ce', '#efedf5', '#deebf7')
SUBSTATE_SEP = ':'


def _has_modes(flight: Flight) -> bool:
    segs = segments(flight, MODE)
    return not (len(segs) == 1 and segs[0][0] == '(all)')


def _mark_modes(ax, flight: Flight) -> None:
    """Dotted lines at the mode changes (top-level mode or sub-state)."""
    if not _has_modes(flight):
        return
    for _mode, a, _b in segments(flight, MODE)[1:]:
        ax.axvline(a, color='0.7', lw=0.8, ls=':')
    ax.set_xlim(0.0, max(flight.duration_s, 1e-3))


def _fit_text(ax, renderer, x0: float, x1: float, y: float, options: Sequence[str],
              **kw) -> None:
    """Put the first of ``options`` that fits between x0 and x1 (data) centred there."""
    if x1 <= x0:
        return
    span_px = abs(ax.transData.transform((x1, 0))[0] - ax.transData.transform((x0, 0))[0])
    for text in options:
        t = ax.text((x0 + x1) / 2, y, text, ha='center', va='center', clip_on=True, **kw)
        if t.get_window_extent(renderer).width <= span_px - 4:
            return
        t.remove()


def _mode_band(ax, flight: Flight) -> None:
    """A band over the time axis: the top-level mode in colour and name (upper row), the
    sub-states (POSITION:HEIGHT|XY|YAW ...) in the lower row.

    A name is written only inside its own span and only if it fits there (else a shorter form,
    else nothing), so names never overlap however fast the modes change; the colours still
    show every segment.
    """
    segs = segments(flight, MODE)
    end = max(flight.duration_s, 1e-3)
    merged: list[list] = []
    for value, a, b in segs:
        top = value.split(SUBSTATE_SEP)[0]
        if merged and merged[-1][0] == top:
            merged[-1][2] = b
        else:
            merged.append([top, a, b])
    spare = iter(_SPARE_COLORS * 10)
    colors: dict[str, str] = {}
    for top, a, b in merged:
        if top not in colors:
            colors[top] = MODE_COLORS.get(top) or next(spare)
        ax.axvspan(a, b, ymin=0.0, ymax=1.0, color=colors[top], lw=0)
    for value, a, _b in segs[1:]:
        ax.axvline(a, ymin=0.0, ymax=0.5, color='white', lw=0.8)
    for top, a, _b in merged[1:]:
        ax.axvline(a, color='0.35', lw=0.8)
    ax.set_xlim(0.0, end)
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.set_ylabel('mode', rotation=0, ha='right', va='center', fontsize=8)
    renderer = ax.figure.canvas.get_renderer()
    for top, a, b in merged:
        short = top.replace('_', ' ').split()[0][:4]
        _fit_text(ax, renderer, a, b, 0.75, (top.replace('(none)', 'no mode'), short),
                  fontsize=7, color='0.15')
    for value, a, b in segs:
        if SUBSTATE_SEP in value:
            sub = value.split(SUBSTATE_SEP, 1)[1]
            _fit_text(ax, renderer, a, b, 0.25, (sub, sub[:3]), fontsize=6, color='0.3')


def _axes_with_mode_band(flight: Flight, n: int, figsize) -> tuple:
    """A figure of ``n`` stacked time axes, with the mode band on top when the bag has modes.

    Returns:
        (fig, band axis or None, list of the n data axes).
    """
    if not _has_modes(flight):
        fig, axes = plt.subplots(n, 1, figsize=figsize, sharex=True)
        return fig, None, list(axes)
    fig, axes = plt.subplots(n + 1, 1, figsize=(figsize[0], figsize[1] + 0.6), sharex=True,
                             gridspec_kw={'height_ratios': [0.32] + [1.0] * n})
    return fig, axes[0], list(axes[1:])


def plot_path3d(flight: Flight, out: Path) -> Path:
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    o = flight.vehicle
    if len(o):
        ax.plot(*o['pos'].T, lw=1.2, label='truth' if len(flight.ground_truth) else 'odom')
        ax.scatter(*o['pos'][0], marker='o', color='g', label='start')
        ax.scatter(*o['pos'][-1], marker='s', color='k', label='end')
    r = flight.position_ref
    if len(r):
        ax.plot(*r['pos'].T, ls='--', lw=0.9, color='tab:red', label='position_ref (goal)')
    for k, (_t, pos, _yaw) in enumerate(flight.planned_path[-1:]):
        if len(pos):
            ax.plot(*pos.T, lw=0.9, ls=':', color='tab:orange', label='planned_path')
    tr = flight.trajectory_ref     # over planned_path (the same curve, timed): drawn after it
    for k, (a, b) in enumerate(_runs(tr.t)):
        ax.plot(*tr['pos'][a:b].T, lw=1.0, color='tab:green',
                label='trajectory_ref' if k == 0 else None)
    for k, (_t, pos, _yaw) in enumerate(flight.waypoints[-1:]):
        if len(pos):
            ax.scatter(*pos.T, marker='x', s=40, color='tab:purple', label='waypoints')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.set_title(f'3D path: {run_name(flight.path)}')
    _legend(ax, fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def _runs(t: np.ndarray, gap_s: float = 0.1) -> list[tuple[int, int]]:
    """Index ranges [a, b) of a sampled stream without gaps longer than ``gap_s`` (a
    trajectory_ref is published only while a moving reference is tracked)."""
    if len(t) == 0:
        return []
    cuts = np.flatnonzero(np.diff(t) > gap_s) + 1
    edges = [0, *cuts.tolist(), len(t)]
    return list(zip(edges[:-1], edges[1:]))


def _goal_mask(flight: Flight, t: np.ndarray) -> np.ndarray:
    """Where the goal (position_ref) is the tracked reference, at the instants ``t``."""
    mask = np.ones(len(t), dtype=bool)
    if flight.trajectory_ref.t.size == 0:
        return mask        # an older bag: the goal is the only reference it has
    for mode, a, b in segments(flight, MODE):
        if segment_reference(mode) != POSITION_REF:
            mask &= ~((t >= a) & (t < b))
    return mask


def _step_tracked(ax, flight: Flight, t: np.ndarray, y: np.ndarray, end: float, **kw) -> None:
    """The goal as a step where it is tracked (NaN elsewhere: no line through a segment
    that tracks trajectory_ref)."""
    if len(t) == 0:
        return
    tt = np.append(t, end)
    yy = np.append(y, y[-1]).astype(float)
    # sample the step on a fine grid so the masked parts can be left out
    grid = np.union1d(tt, np.linspace(0.0, end, 2000)) if end > 0 else tt
    idx = np.clip(np.searchsorted(tt, grid, side='right') - 1, 0, len(yy) - 1)
    vals = yy[idx]
    vals[(grid < tt[0]) | ~_goal_mask(flight, grid)] = np.nan
    ax.step(grid, vals, where='post', **kw)


def _finish(fig, band, axes, flight: Flight, title: str, out: Path) -> Path:
    """Grid and mode lines on every axis, the title with the run, the band, the file."""
    for ax in axes:
        ax.grid(alpha=0.3)
        _mark_modes(ax, flight)
    (band or axes[0]).set_title(f'{title}: {run_name(flight.path)}')
    fig.tight_layout()
    if band is not None:
        _mode_band(band, flight)   # after the layout: the names are fitted to the final axes
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_states(flight: Flight, out: Path) -> Path:
    fig, band, axes = _axes_with_mode_band(flight, 4, (9, 9))
    o, r, tr = flight.odom, flight.position_ref, flight.trajectory_ref
    end = flight.duration_s
    names = ('x [m]', 'y [m]', 'z [m]', 'yaw [deg]')
    g = flight.ground_truth
    est = 'estimate (odom)' if len(g) else 'odom'
    for i, ax in enumerate(axes):
        if len(g):
            ax.plot(g.t, g['pos'][:, i] if i < 3 else np.degrees(np.unwrap(g['rpy'][:, 2])),
                    lw=1.1, color='k', label='truth (ground_truth/odom)')
        if i < 3:
            if len(o):
                ax.plot(o.t, o['pos'][:, i], lw=1.1, label=est)
            if len(r):
                _step_tracked(ax, flight, r.t, r['pos'][:, i], end, ls='--', lw=0.9,
                              color='tab:red', label='goal (position_ref)')
            for k, (a, b) in enumerate(_runs(tr.t)):
                ax.plot(tr.t[a:b], tr['pos'][a:b, i], lw=0.9, color='tab:green',
                        label='trajectory_ref' if k == 0 else None)
        else:
            if len(o):
                ax.plot(o.t, np.degrees(np.unwrap(o['rpy'][:, 2])), lw=1.1, label=est)
            if len(r):
                _step_tracked(ax, flight, r.t, np.degrees(r['yaw']), end, ls='--', lw=0.9,
                              color='tab:red', label='goal (position_ref)')
            for k, (a, b) in enumerate(_runs(tr.t)):
                ax.plot(tr.t[a:b], np.degrees(tr['yaw'][a:b]), lw=0.9, color='tab:green',
                        label='trajectory_ref' if k == 0 else None)
        ax.set_ylabel(names[i])
    _legend(axes[0], fontsize=8, loc='best')
    axes[-1].set_xlabel('t [s]')
    return _finish(fig, band, axes, flight, 'position and yaw', out)


def plot_controls(flight: Flight, out: Path) -> Path:
    fig, band, axes = _axes_with_mode_band(flight, 4, (9, 9))
    m, a, o, th = flight.motor_cmd, flight.attitude_cmd, flight.odom, flight.thrust_cmd
    if len(m):
        for i in range(4):
            axes[0].plot(m.t, m['v'][:, i], lw=0.8, label=f'rotor {i + 1}')
        _legend(axes[0], fontsize=7, ncol=4, loc='best')
    axes[0].set_ylabel('motor [V]')
    for k, (ax, name) in enumerate(zip(axes[1:3], ('roll', 'pitch'))):
        if len(a):
            ax.step(a.t, np.degrees(a['rpy'][:, k]), where='post', lw=0.9, color='tab:red',
                    label=f'{name} command')
        if len(o):
            ax.plot(o.t, np.degrees(o['rpy'][:, k]), lw=0.9, label=f'{name} (odom)')
        ax.set_ylabel(f'{name} [deg]')
        _legend(ax, fontsize=7, loc='best')
    if len(th):
        axes[3].plot(th.t, th['f'], lw=0.9)
    axes[3].set_ylabel('thrust cmd [N]')
    axes[3].set_xlabel('t [s]')
    return _finish(fig, band, axes, flight, 'control signals', out)


def plot_estimation(flight: Flight, out: Path) -> Path:
    """The estimate (odom) against the truth (ground_truth/odom) at the same stamps."""
    g, o = flight.ground_truth, flight.odom
    fig, band, axes = _axes_with_mode_band(flight, 3, (9, 7))
    if len(g) and len(o):
        k = np.clip(np.searchsorted(o.t, g.t), 0, len(o) - 1)
        same = np.abs(o.t[k] - g.t) <= SAME_STAMP_S
        t, k = g.t[same], k[same]
        d = (o['pos'][k] - g['pos'][same]) * 1e3
        for i, name in enumerate('xyz'):
            axes[0].plot(t, d[:, i], lw=0.8, label=name)
        axes[1].plot(t, np.linalg.norm(o['vel_w'][k] - g['vel_w'][same], axis=1), lw=0.8)
        dot = np.clip(np.abs(np.sum(o['quat'][k] * g['quat'][same], axis=1)), 0.0, 1.0)
        axes[2].plot(t, np.degrees(2.0 * np.arccos(dot)), lw=0.8)
        _legend(axes[0], fontsize=8, ncol=3, loc='best')
    axes[0].set_ylabel('position error [mm]')
    axes[1].set_ylabel('|velocity error| [m/s]')
    axes[2].set_ylabel('attitude error [deg]')
    axes[2].set_xlabel('t [s]')
    return _finish(fig, band, axes, flight, 'estimate - truth', out)


def plot_flight(flight: Flight, out_dir: Path | str) -> list[Path]:
    """The per-flight figures into ``out_dir`` (estimation.png only for a flight with
    ground_truth/odom). Returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = [plot_path3d(flight, out_dir / 'path3d.png'),
           plot_states(flight, out_dir / 'states.png'),
           plot_controls(flight, out_dir / 'controls.png')]
    if len(flight.ground_truth):
        out.append(plot_estimation(flight, out_dir / 'estimation.png'))
    return out


def plot_xy_compare(flights: Sequence[Flight], out: Path | str,
                    labels: Sequence[str] | None = None) -> Path:
    """The XY paths of several flights overlaid (with the first flight's waypoints)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 6))
    labels = list(labels) if labels else [run_name(f.path) for f in flights]
    for f, lab in zip(flights, labels):
        if len(f.odom):
            ax.plot(f.odom['pos'][:, 0], f.odom['pos'][:, 1], lw=1.2, label=lab)
    for f in flights[:1]:
        for _t, pos, _yaw in f.waypoints[-1:]:
            if len(pos):
                ax.plot(pos[:, 0], pos[:, 1], ls=':', color='0.4', marker='x', ms=8,
                        label='waypoints')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(alpha=0.3)
    _legend(ax, fontsize=8, loc='best')
    ax.set_title('XY comparison')
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out
