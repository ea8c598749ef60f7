"""PNG figures of a flight, like the paper's (matplotlib, Agg backend; no rclpy).

- ``path3d.png``: 3D path (odom), references, waypoints and the planned path.
- ``states.png``: x, y, z, yaw over time with their references; mode changes marked.
- ``controls.png``: motor voltages, attitude commands (roll/pitch) against the measured angles,
  collective thrust command.
- ``xy_compare.png`` (``plot_xy_compare``): the XY paths of several bags overlaid.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quad_msgs_tools.bag.analyze import Flight, MODE, segments  # noqa: E402

DPI = 120


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _mark_modes(ax, flight: Flight) -> None:
    segs = segments(flight, MODE)
    if len(segs) <= 1 and segs and segs[0][0] in ('(all)',):
        return
    for mode, a, _b in segs:
        ax.axvline(a, color='0.7', lw=0.8, ls=':')
    ax.set_xlim(0.0, max(flight.duration_s, 1e-3))


def _label_modes(ax, flight: Flight) -> None:
    ymax = ax.get_ylim()[1]
    for mode, a, _b in segments(flight, MODE):
        if mode not in ('(all)', '(none)'):
            ax.text(a, ymax, f' {mode}', fontsize=7, va='top', rotation=90, color='0.4')


def _step_ref(ax, t: np.ndarray, y: np.ndarray, t_end: float, **kw) -> None:
    if len(t) == 0:
        return
    ax.step(np.append(t, t_end), np.append(y, y[-1]), where='post', **kw)


def plot_path3d(flight: Flight, out: Path) -> Path:
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    o = flight.odom
    if len(o):
        ax.plot(*o['pos'].T, lw=1.2, label='odom')
        ax.scatter(*o['pos'][0], marker='o', color='g', label='start')
        ax.scatter(*o['pos'][-1], marker='s', color='k', label='end')
    r = flight.position_ref
    if len(r):
        ax.plot(*r['pos'].T, ls='--', lw=0.9, color='tab:red', label='position_ref')
    for k, (_t, pos, _yaw) in enumerate(flight.planned_path[-1:]):
        if len(pos):
            ax.plot(*pos.T, lw=0.9, color='tab:orange', label='planned_path')
    for k, (_t, pos, _yaw) in enumerate(flight.waypoints[-1:]):
        if len(pos):
            ax.scatter(*pos.T, marker='x', s=40, color='tab:purple', label='waypoints')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.set_title(f'3D path: {flight.path.name}')
    _legend(ax, fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_states(flight: Flight, out: Path) -> Path:
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    o, r = flight.odom, flight.position_ref
    end = flight.duration_s
    names = ('x [m]', 'y [m]', 'z [m]', 'yaw [deg]')
    for i, ax in enumerate(axes):
        if i < 3:
            if len(o):
                ax.plot(o.t, o['pos'][:, i], lw=1.1, label='odom')
            if len(r):
                _step_ref(ax, r.t, r['pos'][:, i], end, ls='--', lw=0.9, color='tab:red',
                          label='reference')
        else:
            if len(o):
                ax.plot(o.t, np.degrees(np.unwrap(o['rpy'][:, 2])), lw=1.1, label='odom')
            if len(r):
                _step_ref(ax, r.t, np.degrees(r['yaw']), end, ls='--', lw=0.9,
                          color='tab:red', label='reference')
        ax.set_ylabel(names[i])
        ax.grid(alpha=0.3)
        _mark_modes(ax, flight)
    _label_modes(axes[0], flight)
    _legend(axes[0], fontsize=8, loc='best')
    axes[-1].set_xlabel('t [s]')
    axes[0].set_title(f'position and yaw: {flight.path.name}')
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_controls(flight: Flight, out: Path) -> Path:
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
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
    for ax in axes:
        ax.grid(alpha=0.3)
        _mark_modes(ax, flight)
    axes[0].set_title(f'control signals: {flight.path.name}')
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def plot_flight(flight: Flight, out_dir: Path | str) -> list[Path]:
    """The three per-flight figures into ``out_dir``. Returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [plot_path3d(flight, out_dir / 'path3d.png'),
            plot_states(flight, out_dir / 'states.png'),
            plot_controls(flight, out_dir / 'controls.png')]


def plot_xy_compare(flights: Sequence[Flight], out: Path | str,
                    labels: Sequence[str] | None = None) -> Path:
    """The XY paths of several flights overlaid (with the first flight's waypoints)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 6))
    labels = list(labels) if labels else [f.path.name for f in flights]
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
