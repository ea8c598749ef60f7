"""E2 -- square search pattern: position control vs LQT* vs LQT with planning (MODEL_SPEC 9.3,
paper figs. 8-14).

Hover at (0, 0, 5), waypoints (0,0) -> (5,0) -> (5,5) -> (0,5); the height layer holds z.

- POS: the executive's XY sequencing; next waypoint when |e| < 0.1 m and |v| < 0.2 m/s.
- LQT*: the straight polyline at 2 m/s (T = 7.5 s), Table 3 weights, 8 s hold.
- LQT + plan: the Ho-Cook spline (v_max 2, a_max 0.5, no refinement; T = 19.5 s), same LQT.

Run:  .venv/bin/python experiments/e2_search_pattern.py
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (SQUARE, Check, ExperimentResult, energy_deg2_s, figure,  # noqa
                                min_distance, os4, saturated_fraction, tilt_cmd_deg, window,
                                write_outputs)

START_T_S = 1.0        # mission sent at 1 s (retried until the height automaton is in HOVER)
VARIANTS = ('POS', 'LQT*', 'LQT+plan')
REFERENCE = {  # MODEL_SPEC 9.3 reference values (one implementation)
    'POS': {'E_u': 646, 'sat_pct': 42.6, 'v_peak': 2.30, 'd50': 0.00, 'd55': 0.00,
            'rms_ideal': 3.99, 'dev_poly': 0.32},
    'LQT*': {'E_u': 279, 'sat_pct': 5.2, 'v_peak': 2.16, 'd50': 1.91, 'd55': 1.34,
             'rms_ideal': 0.76, 'dev_poly': 1.35},
    'LQT+plan': {'E_u': 72, 'sat_pct': 0.0, 'v_peak': 1.21, 'd50': 0.16, 'd55': 0.21,
                 'rms_ideal': 4.45, 'dev_poly': 1.76},
}


def fly(variant: str, rotor_scale: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
        waypoints: np.ndarray = SQUARE, z_m: float = 5.0, t_end_s: Optional[float] = None,
        a_max: float = 0.5):
    """Fly one variant; returns (MissionRunner, t_start, t_end of the manoeuvre)."""
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.mission import MissionVariant
    params, design = os4()
    if variant == 'POS':
        entry = bm.pos_waypoints(START_T_S, waypoints)
    elif variant == 'LQT*':
        entry = bm.mission(START_T_S, waypoints, MissionVariant.LQT_STAR)
    elif variant == 'LQT+plan':
        entry = bm.mission(START_T_S, waypoints, MissionVariant.LQT, a_max=a_max)
    else:
        raise ValueError(variant)
    m = bm.MissionRunner(params, [entry], design=design, rotor_scale=rotor_scale,
                         initial_position_m=(float(waypoints[0, 0]), float(waypoints[0, 1]), z_m))
    if variant == 'POS':
        t_cap = 80.0 if t_end_s is None else t_end_s
        while m.t_s < t_cap:
            m.run(0.5)
            if m.stepper is not None and m.stepper.done:
                break
        t0 = [e[0] for e in m.events if e[2] == 'SET_POSITION' and e[3]][0]
        t1 = m.t_s
    else:
        m.run_until(START_T_S + 0.5)
        while m.tracker is None and m.t_s < 10.0:
            m.run(0.1)
        t0, plan = m.missions[0]
        t1 = t0 + plan.duration_s + 0.02
        m.run_until(t1 if t_end_s is None else t_end_s)
    return m, t0, t1


def metrics(m, t0: float, t1: float, waypoints: np.ndarray = SQUARE) -> Dict[str, float]:
    """The MODEL_SPEC 9.3 metrics of one run over [t0, t1]."""
    from quad_navigation.core.hocook import polyline_deviation, straight_line_reference
    b = m.runner.log()
    t = b.t_s
    j = window(t, t0, t1)
    tt = t[j]
    p = b.position_m[j, :2]
    v = b.velocity_m_s[j, :2]
    u = tilt_cmd_deg(b)[j]
    sat = saturated_fraction(u)
    ideal = straight_line_reference(waypoints, 2.0)
    r_ideal, _, _ = ideal.evaluate(tt - t0)
    sat_t = tt[sat] - t0
    out = {
        'E_u': energy_deg2_s(tt, u),
        'sat_pct': 100.0 * float(np.mean(sat)),
        'sat_last_s': float(sat_t.max()) if sat_t.size else 0.0,
        'v_peak': float(np.max(np.linalg.norm(v, axis=1))),
        'rms_ideal': float(np.sqrt(np.mean(np.sum((p - r_ideal) ** 2, axis=1)))),
        'dev_poly': float(np.max(polyline_deviation(p, waypoints))),
        'x_max': float(np.max(p[:, 0])),
        'duration_s': float(t1 - t0),
        'z_dev': float(np.max(np.abs(b.position_m[j, 2] - 5.0))),
    }
    for k, w in enumerate(waypoints):
        out[f'd_wp{k}'] = min_distance(p, w)
    out['d50'] = out['d_wp1']
    out['d55'] = out['d_wp2']
    out['d_wp_max'] = max(out[f'd_wp{k}'] for k in range(len(waypoints)))
    # straight legs: RMS of the distance to the timed ideal while the ideal is on a leg
    legs = (tt - t0) <= ideal.duration_s
    out['rms_ideal_legs'] = float(np.sqrt(np.mean(np.sum((p[legs] - r_ideal[legs]) ** 2,
                                                         axis=1))))
    return out


@functools.lru_cache(maxsize=None)
def flights():
    """The three E2 runs (cached per process: the tests and the script share them)."""
    return {v: fly(v) for v in VARIANTS}


def run() -> ExperimentResult:
    fl = flights()
    mets = {v: metrics(*fl[v]) for v in VARIANTS}
    cols = ['metric'] + [f'{v} (ours)' for v in VARIANTS] + [f'{v} (spec)' for v in VARIANTS]
    names = [('E_u', 'E_u [deg^2 s]'), ('sat_pct', 'time saturated at 8 deg [%]'),
             ('sat_last_s', 'last saturated instant after start [s]'),
             ('v_peak', 'peak horizontal speed [m/s]'), ('d50', 'min distance to (5,0) [m]'),
             ('d55', 'min distance to (5,5) [m]'), ('d_wp_max', 'worst waypoint miss [m]'),
             ('rms_ideal', 'RMS error vs timed ideal [m]'),
             ('rms_ideal_legs', 'RMS vs timed ideal while it moves (0-7.5 s) [m]'),
             ('dev_poly', 'max deviation from polyline [m]'), ('x_max', 'x_max [m]'),
             ('z_dev', 'max |z - 5| [m]'), ('duration_s', 'manoeuvre window [s]')]
    rows = []
    for key, label in names:
        rows.append([label] + [mets[v][key] for v in VARIANTS]
                    + [REFERENCE[v].get(key, '') for v in VARIANTS])
    P, S, L = (mets[v] for v in VARIANTS)
    checks = [
        Check('C1', 'E_u(POS) > E_u(LQT*) > E_u(LQT+plan), each ratio >= 1.5',
              f'{P["E_u"]:.0f} / {S["E_u"]:.0f} / {L["E_u"]:.0f} (ratios '
              f'{P["E_u"] / S["E_u"]:.2f}, {S["E_u"] / L["E_u"]:.2f})',
              P['E_u'] >= 1.5 * S['E_u'] and S['E_u'] >= 1.5 * L['E_u']),
        Check('C2a', 'POS saturated > 20 % of the manoeuvre', f'{P["sat_pct"]:.1f} %',
              P['sat_pct'] > 20.0),
        Check('C2b', 'LQT* saturates only in the first 2 s',
              f'last saturated at {S["sat_last_s"]:.2f} s', S['sat_last_s'] <= 2.0),
        Check('C2c', 'LQT+plan never saturates (|u| < 8 deg)', f'{L["sat_pct"]:.1f} %',
              L['sat_pct'] == 0.0),
        Check('C3a', 'POS within 0.25 m of every waypoint', f'worst {P["d_wp_max"]:.3f} m',
              P['d_wp_max'] <= 0.25),
        Check('C3b', 'LQT+plan within 0.25 m of every waypoint', f'worst {L["d_wp_max"]:.3f} m',
              L['d_wp_max'] <= 0.25),
        Check('C3c', 'LQT* misses a corner waypoint by > 0.5 m and never reaches x = 5 m',
              f'(5,0): {S["d50"]:.2f} m, (5,5): {S["d55"]:.2f} m, x_max {S["x_max"]:.2f}',
              max(S['d50'], S['d55']) > 0.5 and S['x_max'] < 5.0),
        Check('C4a', 'LQT* has the smallest RMS error vs the timed ideal',
              f'{P["rms_ideal"]:.2f} / {S["rms_ideal"]:.2f} / {L["rms_ideal"]:.2f}',
              S['rms_ideal'] < min(P['rms_ideal'], L['rms_ideal'])),
        Check('C4b', 'LQT+plan has the largest spatial deviation from the polyline',
              f'{P["dev_poly"]:.2f} / {S["dev_poly"]:.2f} / {L["dev_poly"]:.2f}',
              L['dev_poly'] > max(P['dev_poly'], S['dev_poly'])),
        Check('C5', 'POS has the highest peak speed',
              f'{P["v_peak"]:.2f} / {S["v_peak"]:.2f} / {L["v_peak"]:.2f}',
              P['v_peak'] > max(S['v_peak'], L['v_peak'])),
    ]
    notes = ['Window: POS from the first waypoint request to the last waypoint reached; LQT '
             'runs from the mission start to the end of the horizon (reference + 8 s hold).',
             'E_u uses the commanded tilt seen by the angle layer (position-layer output in POS, '
             'LQT output after the 8 deg clamp), |(u_x, u_y)| = |(roll_ref, pitch_ref)|.']
    return ExperimentResult('e2_search_pattern', cols, rows, checks,
                            data={'metrics': mets}, notes=notes)


def figures(res: ExperimentResult) -> Dict[str, object]:
    from quad_navigation.core.hocook import straight_line_reference
    fl = flights()
    figs = {}
    fig, ax = figure(figsize=(6, 6))
    ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'k--', lw=1, label='ideal polyline')
    for v, c in zip(VARIANTS, ('C0', 'C1', 'C2')):
        m, t0, t1 = fl[v]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        ax.plot(b.position_m[j, 0], b.position_m[j, 1], c, label=v)
        if m.missions:
            ref = m.missions[0][1].reference_xy
            if v == 'LQT+plan':
                ax.plot(ref[:, 0], ref[:, 1], c + ':', lw=1, label='Ho-Cook plan')
    ax.plot(SQUARE[:, 0], SQUARE[:, 1], 'ko')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal')
    ax.grid(True)
    ax.legend()
    ax.set_title('E2: xy paths (cf. paper figs. 8, 12)')
    figs['fig_e2_xy'] = fig
    ideal = straight_line_reference(SQUARE, 2.0)
    for axis, name in ((0, 'x'), (1, 'y')):
        fig, ax = figure(figsize=(8, 4))
        for v, c in zip(VARIANTS, ('C0', 'C1', 'C2')):
            m, t0, t1 = fl[v]
            b = m.runner.log()
            j = window(b.t_s, t0, t1)
            ax.plot(b.t_s[j] - t0, b.position_m[j, axis], c, label=v)
            if v == 'LQT+plan':
                ref = m.missions[0][1].reference_xy
                ax.plot(np.arange(len(ref)) * 0.01, ref[:, axis], c + ':', label='plan')
        tt = np.linspace(0, 40, 400)
        ax.plot(tt, ideal.evaluate(tt)[0][:, axis], 'k--', lw=1, label='timed ideal (2 m/s)')
        ax.set_xlabel('t - t_start [s]')
        ax.set_ylabel(f'{name} [m]')
        ax.grid(True)
        ax.legend()
        ax.set_title(f'E2: {name}(t) (cf. paper figs. {"9, 10" if axis == 0 else "11"})')
        figs[f'fig_e2_{name}_t'] = fig
    fig, axs = figure(3, 1, figsize=(8, 8), sharex=True)
    for ax, v in zip(axs, VARIANTS):
        m, t0, t1 = fl[v]
        b = m.runner.log()
        j = window(b.t_s, t0, t1)
        u = tilt_cmd_deg(b)[j]
        ax.plot(b.t_s[j] - t0, u[:, 1], label='pitch ref (u_x) [deg]')
        ax.plot(b.t_s[j] - t0, -u[:, 0], label='-roll ref (u_y) [deg]')
        ax.axhline(8, color='k', lw=0.5)
        ax.axhline(-8, color='k', lw=0.5)
        ax.set_ylabel(v)
        ax.grid(True)
    axs[0].legend(loc='upper right')
    axs[-1].set_xlabel('t - t_start [s]')
    axs[0].set_title('E2: commanded tilt (cf. paper figs. 13, 14)')
    figs['fig_e2_controls'] = fig
    return figs


def main() -> int:
    res = run()
    return write_outputs(res, figures(res))


if __name__ == '__main__':
    sys.exit(main())
