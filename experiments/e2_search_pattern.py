"""E2 -- square search pattern: position control vs LQT* vs LQT with planning (MODEL_SPEC 9.3,
paper figs. 10-14, drawn by fig10_x.py ... fig14_uy.py).

Hover at (0, 0, 5), waypoints (0,0) -> (5,0) -> (5,5) -> (0,5); the height layer holds z.

- POS: the executive's XY sequencing; next waypoint when |e| < 0.1 m and |v| < 0.2 m/s.
- LQT*: the straight polyline at 2 m/s (T = 7.5 s), Table 3 weights, 8 s hold.
- LQT + plan: the Ho-Cook spline (v_max 2, a_max 0.5, no refinement; T = 19.5 s), same LQT:
  the section 9.3 set-up, on which the C1-C5 checks are made. Its plan leaves the Table 2
  workspace (|x|, |y| <= 5.25 m), which is reported.
- LQT + plan, Table 2: the same plan with the workspace limit enforced (the planner inserts
  chord midpoints where the spline bulges out), asserted inside the limit.

Every LQT run hands over to position hold at the start of the end-of-horizon gain fade
(prepare_mission(handover=True)); the metric window still ends at the end of the horizon.

Run:  .venv/bin/python -m experiments e2_search_pattern
"""
from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (SQUARE, Check, ExperimentResult, energy_deg2_s,  # noqa
                                experiment_main, min_distance, os4, run_mission,
                                saturated_fraction, tilt_cmd_deg, window, world_kwargs)

START_T_S = 1.0        # mission sent at 1 s (retried until the height automaton is in HOVER)
WORKSPACE_LIMIT_M = 5.25   # Table 2 "max position": |x|, |y| <= 5.25 m ([PROP] reading)
SPEED_LIMIT_M_S = 2.0      # Table 2
HANDOVER_WINDOW_S = 2.0    # the handover check looks at the last 2 s of the LQT
HANDOVER_U_MAX_DEG = 1.0
VARIANTS = ('POS', 'LQT*', 'LQT+plan')            # the paper's three (section 9.3 checks)
T2 = 'LQT+plan T2'                                # the plan inside the Table 2 workspace
ALL_VARIANTS = VARIANTS + (T2,)
LABELS = {'POS': 'POS (position control)', 'LQT*': 'LQT* (ideal polyline)',
          'LQT+plan': 'LQT + plan (no refinement)', T2: 'LQT + plan, Table 2 workspace'}
COLORS = {'POS': 'C0', 'LQT*': 'C1', 'LQT+plan': 'C2', T2: 'C4'}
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
        a_max: float = 0.5, extra_s: float = 0.0, **planner):
    """Fly one variant; returns (MissionRunner, t_start, t_end of the manoeuvre).

    Args:
        variant: one of ALL_VARIANTS.
        rotor_scale: plant thrust scale per rotor (E3).
        waypoints, z_m: the pattern and its height.
        t_end_s: run to this time instead of the end of the manoeuvre.
        a_max: planner acceleration limit [m/s^2].
        extra_s: keep flying this long after the end of the LQT horizon (position hold).
        planner: further prepare_mission keywords (e.g. q, r, p).
    """
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.mission import MissionVariant
    from quad_navigation.core.navigation_controller import NavigationConfig
    params, design = os4()
    if variant == 'POS':
        entry = bm.pos_waypoints(START_T_S, waypoints)
    elif variant == 'LQT*':
        entry = bm.mission(START_T_S, waypoints, MissionVariant.LQT_STAR, handover=True,
                           **planner)
    elif variant == 'LQT+plan':
        entry = bm.mission(START_T_S, waypoints, MissionVariant.LQT, a_max=a_max,
                           handover=True, **planner)
    elif variant == T2:
        entry = bm.mission(START_T_S, waypoints, MissionVariant.LQT, a_max=a_max,
                           handover=True, workspace_limit_m=WORKSPACE_LIMIT_M, **planner)
    else:
        raise ValueError(variant)
    desc = f'E2 {variant}' + ('' if tuple(rotor_scale) == (1.0,) * 4 else f' k={rotor_scale}')
    # every case flies the same reference from the pattern's first waypoint, as in the paper:
    # the navigation node's rule of prepending the vehicle's position when it is more than
    # 5 cm away (it is, by its steady offset, in the imbalance cases of E3) is widened here so
    # the cases stay comparable
    nav = NavigationConfig(prepend_tolerance_m=10.0)
    m = bm.MissionRunner(params, [entry], design=design, rotor_scale=rotor_scale,
                         navigation_config=nav,
                         initial_position_m=(float(waypoints[0, 0]), float(waypoints[0, 1]), z_m),
                         **world_kwargs())
    if variant == 'POS':
        t_cap = 80.0 if t_end_s is None else t_end_s
        while m.t_s < t_cap:
            run_mission(m, m.t_s + 0.5, desc)
            if m.stepper is not None and m.stepper.done:
                break
        t0 = [e[0] for e in m.events if e[2] == 'SET_POSITION' and e[3]][0]
        t1 = m.t_s
    else:
        m.run_until(START_T_S + 0.5)
        while m.tracker is None and m.t_s < 10.0:
            m.run(0.1)
        if not m.missions:      # e.g. in turbulence: never hovering, every request refused
            refused = [e[4] for e in m.events if not e[3]]
            raise RuntimeError(f'{desc}: the mission was not accepted by {m.t_s:.1f} s'
                               + (f' (last refusal: {refused[-1]})' if refused else ''))
        t0, plan = m.missions[0]
        t1 = t0 + plan.duration_s + 0.02
        run_mission(m, t1 + extra_s if t_end_s is None else t_end_s, desc)
    return m, t0, t1


def handover_metrics(m, t0: float, t1: float) -> Dict[str, float]:
    """The end of an LQT mission: when the tracker handed over, and the tilt command and the
    distance to the final waypoint from HANDOVER_WINDOW_S before the handover to the end of
    the horizon t1."""
    plan = m.missions[0][1]
    b = m.runner.log()
    t_h = t0 + plan.handover_s
    done = [e[0] for e in m.events if e[2] == 'MISSION_DONE' and e[3]]
    j = window(b.t_s, t_h - HANDOVER_WINDOW_S, t1)
    u = tilt_cmd_deg(b)[j]
    final = plan.waypoints[-1]
    d = np.linalg.norm(b.position_m[j, :2] - final[None, :], axis=1)
    return {'handover_s': float(plan.handover_s), 'before_end_s': float(t1 - t_h),
            'mission_done_s': (done[0] - t0) if done else math.nan,
            'u_max_deg': float(np.max(np.abs(u))), 'd_final_max': float(np.max(d))}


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
    if m.missions:
        plan = m.missions[0][1]
        ref = plan.lqt.reference
        out['ref_abs_max'] = float(np.max(np.abs(ref)))
        out['ref_x_max'] = float(np.max(ref[:, 0]))
        out['ref_speed_max'] = float(np.max(np.linalg.norm(np.diff(ref, axis=0), axis=1))
                                     / plan.lqt.ts_s)
        out['ref_duration_s'] = plan.reference_duration_s
        out['ref_knots'] = int(getattr(plan.trajectory, 'waypoints').shape[0])
    else:
        out['ref_abs_max'] = out['ref_x_max'] = out['ref_speed_max'] = math.nan
        out['ref_duration_s'] = math.nan
        out['ref_knots'] = len(waypoints)
    out['pos_abs_max'] = float(np.max(np.abs(p)))
    out['u_abs_max'] = float(np.max(np.abs(u)))
    out['d50'] = out['d_wp1']
    out['d55'] = out['d_wp2']
    out['d_wp_max'] = max(out[f'd_wp{k}'] for k in range(len(waypoints)))
    # each variant against its own reference (issue 14): what the vehicle was asked to be at
    # each instant -- the navigation layer's trajectory_ref while it tracks one (LQT*: the
    # straight-line ideal, LQT + plan: the timed Ho-Cook point), else the goal the position
    # layer holds (POS: the waypoint being flown to, position_ref)
    own = _own_reference_xy(m)[j]
    e_own = np.linalg.norm(p - own, axis=1)
    out['rms_own'] = float(np.sqrt(np.mean(e_own ** 2)))
    out['max_own'] = float(np.max(e_own))
    # straight legs: RMS of the distance to the timed ideal while the ideal is on a leg
    legs = (tt - t0) <= ideal.duration_s
    out['rms_ideal_legs'] = float(np.sqrt(np.mean(np.sum((p[legs] - r_ideal[legs]) ** 2,
                                                         axis=1))))
    return out


def _own_reference_xy(m) -> np.ndarray:
    """(N, 2) the reference tracked at each runner log row: the navigation layer's
    trajectory_ref where it computed one, the position layer's goal elsewhere."""
    b, log = m.runner.log(), m.log()
    n = len(b.t_s)
    ref = b.position_ref[:, :2].copy()
    tr = log.trajectory_ref[:n, :2]
    k = min(n, tr.shape[0])
    have = np.isfinite(tr[:k, 0])
    ref[:k][have] = tr[:k][have]
    return ref


@functools.lru_cache(maxsize=None)
def flights():
    """The four E2 runs (cached per process: the tests and the scripts share them)."""
    return {v: fly(v) for v in ALL_VARIANTS}


def run() -> ExperimentResult:
    fl = flights()
    mets = {v: metrics(*fl[v]) for v in ALL_VARIANTS}
    hand = {v: handover_metrics(*fl[v]) for v in ('LQT*', 'LQT+plan', T2)}
    cols = (['metric'] + [f'{v} (ours)' for v in ALL_VARIANTS]
            + [f'{v} (spec)' for v in VARIANTS])
    names = [('E_u', 'E_u [deg^2 s]'), ('sat_pct', 'time saturated at 8 deg [%]'),
             ('sat_last_s', 'last saturated instant after start [s]'),
             ('v_peak', 'peak horizontal speed [m/s]'), ('d50', 'min distance to (5,0) [m]'),
             ('d55', 'min distance to (5,5) [m]'), ('d_wp_max', 'worst waypoint miss [m]'),
             ('rms_own', 'RMS error vs its own reference (xy) [m]'),
             ('max_own', 'max error vs its own reference (xy) [m]'),
             ('rms_ideal', 'RMS error vs timed ideal [m]'),
             ('rms_ideal_legs', 'RMS vs timed ideal while it moves (0-7.5 s) [m]'),
             ('dev_poly', 'max deviation from polyline [m]'), ('x_max', 'x_max [m]'),
             ('z_dev', 'max |z - 5| [m]'), ('duration_s', 'manoeuvre window [s]'),
             ('ref_knots', 'reference knots'), ('ref_duration_s', 'reference duration [s]'),
             ('ref_abs_max', 'reference max |x|, |y| [m] (Table 2: 5.25)'),
             ('ref_speed_max', 'reference peak speed [m/s] (Table 2: 2)'),
             ('pos_abs_max', 'flown max |x|, |y| [m]'),
             ('u_abs_max', 'peak |u| [deg] (Table 2: 8)')]
    rows = []
    for key, label in names:
        rows.append([label] + [('' if v == 'POS' and key.startswith('ref_') and key != 'ref_knots'
                                else mets[v][key]) for v in ALL_VARIANTS]
                    + [REFERENCE[v].get(key, '') for v in VARIANTS])
    for key, label in (('handover_s', 'handover to position hold after [s]'),
                       ('before_end_s', 'handover before the horizon end [s]'),
                       ('u_max_deg', 'max |u| from 2 s before the handover to the end [deg]'),
                       ('d_final_max', 'max distance to (0,5) in that window [m]')):
        rows.append([label, ''] + [hand[v][key] for v in ('LQT*', 'LQT+plan', T2)]
                    + [''] * len(VARIANTS))
    P, S, L = (mets[v] for v in VARIANTS)
    W = mets[T2]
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
        Check('T2a', 'Table 2 plan: the whole LQT reference inside |x|, |y| <= 5.25 m, '
              'peak reference speed <= 2 m/s',
              f'max |x|, |y| {W["ref_abs_max"]:.3f} m, {W["ref_speed_max"]:.2f} m/s',
              W['ref_abs_max'] <= WORKSPACE_LIMIT_M
              and W['ref_speed_max'] <= SPEED_LIMIT_M_S),
        Check('T2b', 'Table 2 plan: never saturates, within 0.25 m of every waypoint',
              f'{W["sat_pct"]:.1f} % saturated, worst miss {W["d_wp_max"]:.3f} m',
              W['sat_pct'] == 0.0 and W['d_wp_max'] <= 0.25),
        Check('H1', 'end of the horizon (LQT+plan, both plans): the tracker hands over to '
              'position hold before the gain fade; from 2 s before the handover to the '
              'horizon end the vehicle stays within 0.1 m of the final waypoint and no '
              '|u| > 1 deg',
              '; '.join(f'{v}: handover {hand[v]["before_end_s"]:.2f} s before the end, '
                        f'|u| <= {hand[v]["u_max_deg"]:.3f} deg, d <= '
                        f'{hand[v]["d_final_max"]:.3f} m' for v in ('LQT+plan', T2)),
              all(hand[v]['before_end_s'] > 0.0 and abs(hand[v]['mission_done_s']
                                                        - hand[v]['handover_s']) < 0.011
                  and hand[v]['u_max_deg'] <= HANDOVER_U_MAX_DEG
                  and hand[v]['d_final_max'] <= 0.1 for v in ('LQT+plan', T2))),
    ]
    notes = ['Window: POS from the first waypoint request to the last waypoint reached; LQT '
             'runs from the mission start to the end of the horizon (reference + 8 s hold).',
             'Own reference: what each variant was asked to be at each instant, the reference a '
             'bag records for it and quad-bag metrics scores it against -- POS: the goal '
             '(position_ref, the waypoint being flown to, a step); LQT*: the straight-line '
             'ideal at 2 m/s (trajectory_ref); LQT + plan: the timed Ho-Cook point '
             '(trajectory_ref); after the handover, the final waypoint held.',
             'E_u uses the commanded tilt seen by the angle layer (position-layer output in POS, '
             'LQT output after the 8 deg clamp), |(u_x, u_y)| = |(roll_ref, pitch_ref)|.',
             f'The section 9.3 plan (no refinement) reaches {L["ref_abs_max"]:.2f} m, outside '
             f'the Table 2 workspace. Inside the limit ({T2}: {W["ref_knots"]} knots, '
             f'{W["ref_duration_s"]:.1f} s) the plan deviates {W["dev_poly"]:.2f} m from the '
             f'polyline, ' + ('more' if W['dev_poly'] > S['dev_poly'] else 'less')
             + f' than LQT* ({S["dev_poly"]:.2f} m): C4b (LQT+plan has the largest deviation) '
             + ('holds for both plans.' if W['dev_poly'] > S['dev_poly'] else
                'holds only for the plan that leaves the workspace.')]
    return ExperimentResult('e2_search_pattern', cols, rows, checks,
                            data={'metrics': mets, 'handover': hand}, notes=notes)


def figures(res: ExperimentResult) -> Dict[str, object]:
    """The paper's Figs. 10-14 of this experiment (fig10_x.py ... fig14_uy.py)."""
    from experiments import fig10_x, fig11_y, fig12_xy, fig13_ux, fig14_uy
    figs: Dict[str, object] = {}
    for mod in (fig10_x, fig11_y, fig12_xy, fig13_ux, fig14_uy):
        figs.update(mod.figures())
    return figs


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
