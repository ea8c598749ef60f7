"""E5 -- a mission that flies its z (issue 14; not in the paper, whose missions are planar).

Hover at (0, 0, 3); the mission (0,0,3) -> (4,0,5) -> (4,4,4), ``mission_z: plan`` (the
default): z(t) is planned with x and y by one Ho-Cook spline (the same chord timing and time
scaling, so v_max 2 m/s and a_max 0.5 m/s^2 bound the 3-D speed and acceleration), the LQT tracks
x and y, the height layer follows the planned z (its rate as feed-forward of the damping, in
SETTLE: no CHANGE climb). Scored against ``trajectory_ref``, the reference the navigation layer
publishes.

The climb itself, two ways (energy): the same 3 -> 5 m climb as a POSITION goal (a step: the
CHANGE state's rate-limited climb near the motor limit) and as a planned vertical mission (a
ramp). The window is the same 20 s from the request for both.

Run:  .venv/bin/python -m experiments e5_mission_3d
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Dict

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (Check, ExperimentResult, electrical_energy_j,  # noqa
                                experiment_main, figure, finish, os4, run_mission, window)

WAYPOINTS = np.array([[0.0, 0.0, 3.0], [4.0, 0.0, 5.0], [4.0, 4.0, 4.0]])
T_REQUEST_S = 1.0
CLIMB_WINDOW_S = 20.0
REACH_M = 0.25
SAT_MARGIN_V = 0.05       # a voltage within this of 0 or U_max counts as at the limit


@functools.lru_cache(maxsize=None)
def flights():
    """The 3-D mission and the two climbs (cached per process)."""
    from quad_navigation.core import batch_mission as bm
    params, design = os4()
    out = {}
    m = bm.MissionRunner(params, [bm.mission(T_REQUEST_S, WAYPOINTS)], design=design,
                         initial_position_m=(0.0, 0.0, 3.0))
    run_mission(m, 40.0, 'E5 3-D mission')
    out['mission'] = m
    step = bm.MissionRunner(params, [bm.goal(T_REQUEST_S, 0.0, 0.0, 5.0, 0.0)], design=design,
                            initial_position_m=(0.0, 0.0, 3.0))
    run_mission(step, T_REQUEST_S + CLIMB_WINDOW_S, 'E5 climb as a step')
    out['step'] = step
    ramp = bm.MissionRunner(params, [bm.mission(T_REQUEST_S, [[0.0, 0.0, 3.0],
                                                              [0.0, 0.0, 5.0]])],
                            design=design, initial_position_m=(0.0, 0.0, 3.0))
    run_mission(ramp, T_REQUEST_S + CLIMB_WINDOW_S, 'E5 climb as a ramp')
    out['ramp'] = ramp
    return out


def _climb(m) -> Dict[str, float]:
    b = m.runner.log()
    j = window(b.t_s, T_REQUEST_S, T_REQUEST_S + CLIMB_WINDOW_S)
    z = b.state[j, 2]
    e = electrical_energy_j(b)[j]
    t = b.t_s[j]
    within = np.flatnonzero(np.abs(z - 5.0) > 0.05)
    t_in = float(t[within[-1] + 1] - T_REQUEST_S) if within.size and within[-1] + 1 < len(t) \
        else float('nan')
    v = b.voltages_v[j]
    u_max = m.params.u_max_v
    return {'energy_j': float(e[-1] - e[0]), 'v_peak': float(v.max()),
            'limit_s': float(np.sum(np.any(v >= u_max - SAT_MARGIN_V, axis=1)) * 0.01),
            'overshoot': float(max(0.0, z.max() - 5.0)), 't_within_5cm': t_in,
            'vz_peak': float(np.max(b.state[j, 5]))}


def run() -> ExperimentResult:
    fl = flights()
    m = fl['mission']
    b, log = m.runner.log(), m.log()
    (t0, plan), = m.missions
    done = [e[0] for e in m.events if e[2] == 'MISSION_DONE' and e[3]]
    t1 = done[0] if done else b.t_s[-1]
    j = window(b.t_s, t0, t1)
    p = b.state[j, 0:3]
    reach = [float(np.min(np.max(np.abs(p - w), axis=1))) for w in WAYPOINTS]
    n = min(len(b.t_s), len(log.t_s))
    k = np.array([mo.startswith('TRAJECTORY') for mo in log.mode[:n]])
    err = b.state[:n][k, 0:3] - log.trajectory_ref[:n][k, :3]
    e3 = np.linalg.norm(err, axis=1)
    v = b.voltages_v[j]
    u_max = m.params.u_max_v
    hs = set(int(s) for s in b.height_state[j])
    step, ramp = _climb(fl['step']), _climb(fl['ramp'])
    cols = ['metric', 'value']
    rows = [['plan duration [s]', plan.reference_duration_s],
            ['plan peak speed (3-D) [m/s]', plan.trajectory.peak_speed_m_s],
            ['plan peak acceleration (3-D) [m/s^2]', plan.trajectory.peak_accel_m_s2],
            ['plan peak |vz| [m/s]', float(np.max(np.abs(plan.reference_vel[:, 2])))],
            ['worst-axis reach (0,0,3) [m]', reach[0]], ['worst-axis reach (4,0,5) [m]', reach[1]],
            ['worst-axis reach (4,4,4) [m]', reach[2]],
            ['RMS |p - trajectory_ref| (3-D) [m]', float(np.sqrt(np.mean(e3 ** 2)))],
            ['max |p - trajectory_ref| (3-D) [m]', float(e3.max())],
            ['max |z - z_ref| [m]', float(np.max(np.abs(err[:, 2])))],
            ['motor voltage min / max [V]', f'{v.min():.2f} / {v.max():.2f}'],
            ['height states in the mission', ', '.join(
                {1: 'CHANGE', 2: 'SETTLE', 3: 'HOVER'}[s] for s in sorted(hs))]]
    climb_cols = ['3 -> 5 m climb, 20 s window', 'POSITION goal (step, CHANGE)',
                  'planned mission (ramp, SETTLE)']
    climb_rows = [['electrical energy [J]', step['energy_j'], ramp['energy_j']],
                  ['peak motor voltage [V]', step['v_peak'], ramp['v_peak']],
                  ['time with a motor at U_max [s]', step['limit_s'], ramp['limit_s']],
                  ['peak climb rate [m/s]', step['vz_peak'], ramp['vz_peak']],
                  ['overshoot [m]', step['overshoot'], ramp['overshoot']],
                  ['within 5 cm of 5 m after [s]', step['t_within_5cm'], ramp['t_within_5cm']]]
    checks = [
        Check('Z1', f'every waypoint reached within {REACH_M} m in x, y and z',
              f'worst {max(reach):.3f} m', max(reach) <= REACH_M),
        Check('Z2', 'no motor voltage at 0 or U_max during the mission',
              f'{v.min():.2f} .. {v.max():.2f} V',
              v.min() > SAT_MARGIN_V and v.max() < u_max - SAT_MARGIN_V),
        Check('Z3', 'the height layer follows the planned z without a CHANGE climb',
              f'states {sorted(hs)}', 1 not in hs),
        Check('Z4', 'the planned climb never drives a motor to U_max',
              f'{ramp["limit_s"]:.2f} s at U_max', ramp['limit_s'] == 0.0),
    ]
    notes = ['Reach: the smallest over the mission of the largest per-axis distance '
             '(max(|dx|, |dy|, |dz|)) to the waypoint.',
             'Energy: the plant\'s electrical energy counter (four motors) over the window, '
             'hover power included; the ramp takes longer to arrive, so the window holds more '
             'climbing time and less hovering for it.']
    return ExperimentResult('e5_mission_3d', cols, rows, checks,
                            tables=[('The climb as a step and as a ramp', climb_cols,
                                     climb_rows)],
                            data={'step': step, 'ramp': ramp}, notes=notes)


def figures(res: ExperimentResult) -> Dict[str, object]:
    fl = flights()
    fig, axes = figure(2, 1, figsize=(9, 7))
    m = fl['mission']
    b, log = m.runner.log(), m.log()
    n = min(len(b.t_s), len(log.t_s))
    for i, name in enumerate('xyz'):
        axes[0].plot(b.t_s[:n], b.state[:n, i], lw=1.1, label=f'{name}')
        axes[0].plot(log.t_s[:n], log.trajectory_ref[:n, i], lw=0.9, ls='--',
                     label=f'{name} trajectory_ref')
    axes[0].set_ylabel('position [m]')
    axes[0].legend(fontsize=7, ncol=3)
    for key, label in (('step', 'POSITION goal (step)'), ('ramp', 'planned mission (ramp)')):
        bb = fl[key].runner.log()
        axes[1].plot(bb.t_s, bb.state[:, 2], lw=1.1, label=label)
    axes[1].set_ylabel('z [m]')
    axes[1].set_xlabel('t [s]')
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    finish(fig, 'E5: a 3-D mission against trajectory_ref; the 3 -> 5 m climb two ways')
    return {'e5_mission_3d': fig}


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
