"""E1 -- the paper's Table 1 timetable (MODEL_SPEC 9.2): start hovering at (0, 0, 1), yaw 0.

    0 s   goal (0, 0, 5, 0)
    45 s  goal (0, 5, 5, pi/2)
    70 s  goal (5, 0, 5.5, pi/3)
    105 s goal (0, 0, 5, 0)
    130 s flip
    150 s end

Every goal goes through the executive's position sequencer (z -> xy -> yaw, MODEL_SPEC 6.8).
The paper's figures of this flight are drawn by fig07_third_leg_3d.py, fig08_timetable_3d.py,
fig09_altitude_leg.py and flip_loop.py from the same cached flight.

Run:  .venv/bin/python -m experiments e1_timetable
"""
from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (Check, ExperimentResult, figure, legend_outside,  # noqa
                                loop_metrics, os4, run_mission, settle_time, window,
                                experiment_main, finish, world_kwargs)
from quad_plant.core.rotation import wrap_angles  # noqa: E402

LEGS = [(0.0, (0.0, 0.0, 5.0, 0.0)), (45.0, (0.0, 5.0, 5.0, math.pi / 2)),
        (70.0, (5.0, 0.0, 5.5, math.pi / 3)), (105.0, (0.0, 0.0, 5.0, 0.0))]
T_FLIP_S = 130.0
T_END_S = 150.0
SETTLE_XY_M, SETTLE_Z_M, SETTLE_YAW_RAD = 0.1, 0.1, math.radians(2.0)


@functools.lru_cache(maxsize=None)
def flight(change_law: str = 'speed_feedback', t_end_s: float = T_END_S):
    """The Table 1 flight (cached per process).

    Args:
        change_law: the height automaton's CHANGE law (quad_control.core.height.ChangeLaw
            value): 'speed_feedback' (the project's, MODEL_SPEC 6.5) or 'pure_p' (the paper's
            saturating P, for the Fig. 9 comparison).
        t_end_s: end of the run [s] (the flip at 130 s needs the full 150 s).
    """
    from quad_control.core.height import ChangeLaw, HeightAutomaton
    from quad_navigation.core import batch_mission as bm
    params, design = os4()
    tt = [bm.goal(t, *ref) for t, ref in LEGS] + [bm.flip(T_FLIP_S)]
    m = bm.MissionRunner(params, tt, design=design, initial_position_m=(0.0, 0.0, 1.0),
                         initial_yaw_rad=0.0, log_rate_hz=500.0, **world_kwargs())
    law = ChangeLaw(change_law)
    if law is not ChangeLaw.SPEED_FEEDBACK:
        r = m.runner
        h = r.height
        r.height = HeightAutomaton(h.gains, h.characteristic, rate_hz=1.0 / h.dt_s,
                                   tilt_compensation=h.tilt_compensation, change_law=law)
    run_mission(m, t_end_s, f'E1 Table 1 timetable ({law.value})')
    return m


def request_times(m) -> List[float]:
    """When each leg's request and the flip took effect: the timetable's times, or those a
    recorded flight reports (``m.request_times_s``: the graph's executive stamps them, later
    than the timetable on a loaded machine)."""
    return list(getattr(m, 'request_times_s', None) or [t for t, _ in LEGS] + [T_FLIP_S])


def leg_metrics(m, k: int) -> Dict[str, float]:
    b = m.runner.log()
    t = b.t_s
    times = request_times(m)
    t0, (x, y, z, yaw) = times[k], LEGS[k][1]
    t1 = times[k + 1]
    j = window(t, t0, t1 - 1e-3)
    p = b.position_m
    e_xy = np.hypot(p[:, 0] - x, p[:, 1] - y)
    e_z = p[:, 2] - z
    e_yaw = wrap_angles(b.euler_rad[:, 2] - yaw)
    ref = b.position_ref
    p_start = p[np.argmax(t >= t0)]
    # instants at which the applied references first move toward the target
    moved_xy = j & (np.hypot(ref[:, 0] - x, ref[:, 1] - y) < 1e-9)
    moved_yaw = j & (np.abs(wrap_angles(ref[:, 3] - yaw)) < 1e-9)
    t_xy = float(t[moved_xy][0]) if moved_xy.any() else math.nan
    t_yaw = float(t[moved_yaw][0]) if moved_yaw.any() else math.nan
    hs = b.height_state
    hover_after = j & (hs == 3) & (t >= t0 + 0.02)
    # HOVER reached after the new reference: first HOVER sample after the last non-HOVER one
    # that follows t0
    non_hover = np.where(j & (hs != 3))[0]
    t_hover = float(t[non_hover[-1] + 1]) if non_hover.size and non_hover[-1] + 1 < t.size \
        and hs[non_hover[-1] + 1] == 3 else (t0 if hover_after.any() else math.nan)
    # the first HOVER instant after the leg start (z settled the first time)
    first_h = np.where(j & (hs == 3) & (t > t0 + 0.05))[0]
    t_hover_first = float(t[first_h[0]]) if first_h.size else math.nan
    jj = j & (t < (t_xy if math.isfinite(t_xy) else t1))
    pre_xy_motion = float(np.max(np.hypot(p[jj, 0] - p_start[0], p[jj, 1] - p_start[1]))) \
        if jj.any() else 0.0
    jy = j & (t < (t_yaw if math.isfinite(t_yaw) else t1))
    pre_yaw_motion = float(np.degrees(np.max(np.abs(wrap_angles(
        b.euler_rad[jy, 2] - b.euler_rad[np.argmax(t >= t0), 2]))))) if jy.any() else 0.0
    i_yaw = np.argmax(t >= t_yaw) if math.isfinite(t_yaw) else None
    err_all = np.maximum.reduce([e_xy / SETTLE_XY_M, np.abs(e_z) / SETTLE_Z_M,
                                 np.abs(e_yaw) / SETTLE_YAW_RAD])
    tt, ee = t[j], err_all[j]
    bad = np.where(ee > 1.0)[0]
    settled = math.nan if bad.size and bad[-1] == ee.size - 1 else \
        (float(tt[bad[-1] + 1] - t0) if bad.size else 0.0)
    out = {
        't0': t0, 't_hover_first': t_hover_first - t0, 't_hover_last': t_hover - t0,
        't_xy_start': t_xy - t0, 't_yaw_start': t_yaw - t0,
        'z_max': float(np.max(p[j, 2])), 'z_min': float(np.min(p[j, 2])),
        'z_overshoot': float(np.max(p[j, 2]) - z) if z >= p_start[2] else
        float(z - np.min(p[j, 2])),
        'xy_pre_motion': pre_xy_motion, 'yaw_pre_motion_deg': pre_yaw_motion,
        'e_xy_at_yaw_start': float(e_xy[i_yaw]) if i_yaw is not None else math.nan,
        'v_xy_at_yaw_start': float(np.hypot(*b.velocity_m_s[i_yaw, :2]))
        if i_yaw is not None else math.nan,
        'e_z_at_xy_start': float(abs(e_z[np.argmax(t >= t_xy)])) if math.isfinite(t_xy)
        else math.nan,
        'hover_at_xy_start': bool(hs[np.argmax(t >= t_xy)] == 3) if math.isfinite(t_xy)
        else False,
        'xy_settle': settle_time(t[j], e_xy[j], SETTLE_XY_M, t0),
        'yaw_settle': settle_time(t[j], e_yaw[j], SETTLE_YAW_RAD, t0),
        'all_settled': settled,
        'xy_max_motion': float(np.max(np.hypot(p[j, 0] - p_start[0], p[j, 1] - p_start[1]))),
        'y_max': float(np.max(p[j, 1])), 'x_max': float(np.max(p[j, 0])),
        'y_overshoot': float(np.max(p[j, 1]) - y) if y > p_start[1] + 0.5 else math.nan,
    }
    return out


def run(m=None) -> ExperimentResult:
    """E1's table and section 9 checks of a flight: the batch twin's (default) or any flight
    with the same view, e.g. a recorded node-graph flight (experiments.bag_flight.BagFlight)."""
    m = flight() if m is None else m
    b = m.runner.log()
    legs = [leg_metrics(m, k) for k in range(len(LEGS))]
    fl = loop_metrics(b, m.log(), request_times(m)[-1], (0.0, 0.0, 5.0))
    fl['ground'] = bool(np.min(b.position_m[:, 2]) <= 0.05)
    L0, L1, L2, L3 = legs
    cols = ['leg', 'ours', 'spec reference']
    rows: List[List[object]] = [
        ['0 s -> (0,0,5,0)', f'z_max {L0["z_max"]:.2f}; HOVER after {L0["t_hover_first"]:.2f} s; '
         f'max xy motion {L0["xy_max_motion"]:.3f} m', 'z_max 5.18; HOVER after 4.7 s'],
        ['45 s -> (0,5,5,pi/2)', f'xy starts +{L1["t_xy_start"]:.2f} s, y within 0.1 m after '
         f'{L1["xy_settle"]:.2f} s, y_max {L1["y_max"]:.2f}; yaw starts '
         f'+{L1["t_yaw_start"]:.2f} s '
         f'(|e_xy| {L1["e_xy_at_yaw_start"]:.2f} m, |v| {L1["v_xy_at_yaw_start"]:.2f} m/s), yaw '
         f'within 2 deg after {L1["yaw_settle"]:.2f} s; z in [{L1["z_min"]:.2f}, '
         f'{L1["z_max"]:.2f}]',
         'y within 0.1 m after 5.4 s, y_max 5.32; yaw within 2 deg after 6.2 s; '
         'z in [4.88, 5.17]'],
        ['70 s -> (5,0,5.5,pi/3)', f'HOVER (|e_z| {L2["e_z_at_xy_start"]:.3f} m) -> xy starts '
         f'{70 + L2["t_xy_start"]:.2f} s -> yaw starts {70 + L2["t_yaw_start"]:.2f} s; xy motion '
         f'before xy start {L2["xy_pre_motion"]:.3f} m; all settled after '
         f'{L2["all_settled"]:.2f} s',
         'z within 0.1 m at 70.3 s -> xy 73.6 s -> yaw 79.2 s; all settled by 80 s'],
        ['105 s -> (0,0,5,0)', f'xy settled {L3["xy_settle"]:.2f} s, yaw '
         f'{L3["yaw_settle"]:.2f} s, '
         f'z in [{L3["z_min"]:.2f}, {L3["z_max"]:.2f}]; all settled after '
         f'{L3["all_settled"]:.2f} s', 'xy 8.0 s, yaw 8.2 s, z in [4.80, 5.48]'],
        ['130 s flip', f'loop {fl["loop_deg"]:.1f} deg (open-loop part '
         f'{fl["open_loop_deg"]:.1f}); '
         f'z in [{fl["z_min"]:.2f}, {fl["z_max"]:.2f}]; back within 0.2 m after '
         f'{fl["recovery_s"]:.2f} s; max |x| {fl["x_exc"]:.2f}, max |y| {fl["y_exc"]:.3f}',
         'loop 355-365 deg; z in [3.41, 6.40]; back within 0.1 m after 6.6 s; max |x| 1.78'],
    ]

    def ok(v, lim):
        return math.isfinite(v) and v <= lim
    checks = [
        Check('leg0 z overshoot', 'z overshoot <= 0.3 m', f'{L0["z_max"] - 5:.3f} m',
              L0['z_max'] - 5.0 <= 0.3),
        Check('leg0 HOVER', 'HOVER reached <= 8 s', f'{L0["t_hover_first"]:.2f} s',
              ok(L0['t_hover_first'], 8.0)),
        Check('leg0 no xy motion', 'no xy motion > 0.05 m', f'{L0["xy_max_motion"]:.4f} m',
              L0['xy_max_motion'] <= 0.05),
        Check('leg1 yaw after xy', 'yaw starts only after xy is reached (|e_xy| < 0.3 m, '
              '|v| < 0.3 m/s at the yaw start; yaw moved < 1 deg before)',
              f'|e_xy| {L1["e_xy_at_yaw_start"]:.3f} m, |v| {L1["v_xy_at_yaw_start"]:.3f} m/s, '
              f'yaw before {L1["yaw_pre_motion_deg"]:.2f} deg',
              L1['e_xy_at_yaw_start'] < 0.3 and L1['v_xy_at_yaw_start'] < 0.3
              and L1['yaw_pre_motion_deg'] < 1.0 and L1['t_yaw_start'] > L1['t_xy_start']),
        Check('leg1 y overshoot', 'y overshoot <= 0.6 m', f'{L1["y_overshoot"]:.3f} m',
              ok(L1['y_overshoot'], 0.6)),
        Check('leg1 z', '|z - 5| <= 0.25 m', f'z in [{L1["z_min"]:.3f}, {L1["z_max"]:.3f}]',
              max(L1['z_max'] - 5.0, 5.0 - L1['z_min']) <= 0.25),
        Check('leg2 order', 'strict order z -> xy -> yaw; xy starts only with the height '
              'automaton in HOVER and |e_z| < 0.1 m; xy does not move before (< 0.05 m)',
              f'xy +{L2["t_xy_start"]:.2f} s (HOVER {L2["hover_at_xy_start"]}, |e_z| '
              f'{L2["e_z_at_xy_start"]:.3f}), yaw +{L2["t_yaw_start"]:.2f} s, pre-xy motion '
              f'{L2["xy_pre_motion"]:.3f} m, pre-yaw yaw motion '
              f'{L2["yaw_pre_motion_deg"]:.2f} deg',
              L2['hover_at_xy_start'] and L2['e_z_at_xy_start'] < 0.1
              and L2['t_yaw_start'] > L2['t_xy_start'] > 0.0 and L2['xy_pre_motion'] < 0.05
              and L2['yaw_pre_motion_deg'] < 1.0),
        Check('leg2 settled', 'everything settled within 15 s', f'{L2["all_settled"]:.2f} s',
              ok(L2['all_settled'], 15.0)),
        Check('leg3 settled', 'settled within 15 s', f'{L3["all_settled"]:.2f} s',
              ok(L3['all_settled'], 15.0)),
        Check('flip loop', 'one full loop: rotation SPIN -> levelled = 360 +- 20 deg',
              f'{fl["loop_deg"]:.1f} deg', abs(fl['loop_deg'] - 360.0) <= 20.0),
        Check('flip ground', 'no ground contact; min z >= 2.5 m', f'min z {fl["z_min"]:.2f} m',
              not fl['ground'] and fl['z_min'] >= 2.5),
        Check('flip recovery', 'back within 0.2 m of (0,0,5) in <= 15 s',
              f'{fl["recovery_s"]:.2f} s', ok(fl['recovery_s'], 15.0)),
        Check('flip excursion', '|x| <= 3 m, |y| <= 0.5 m',
              f'{fl["x_exc"]:.2f} / {fl["y_exc"]:.3f} m', fl['x_exc'] <= 3.0
              and fl['y_exc'] <= 0.5),
    ]
    notes = [f'"Settled": |e_xy| <= {SETTLE_XY_M} m, |e_z| <= {SETTLE_Z_M} m and |e_yaw| <= 2 deg '
             'from then until the next leg.',
             'xy/yaw start: first instant the applied position/yaw reference equals the target.',
             'Loop angle: integral of omega_y (500 Hz log) from SPIN start to levelled; the '
             'open-loop value (to CONTROL_ACTIVATION) is also given.']
    return ExperimentResult('e1_timetable', cols, rows, checks,
                            data={'legs': legs, 'flip': fl}, notes=notes)


def figures(res: ExperimentResult):
    """Overview of the whole timetable (the paper's figures are the figNN scripts)."""
    m = flight()
    b = m.runner.log()
    fig, axs = figure(5, 1, figsize=(11, 12), sharex=True)
    t = b.t_s
    for i, lab in enumerate(('x', 'y', 'z')):
        axs[i].plot(t, b.position_m[:, i], label=lab)
        axs[i].plot(t, b.position_ref[:, i], 'k--', lw=0.8, label=f'{lab} ref (sequenced)')
        axs[i].set_ylabel(f'{lab} [m]')
    axs[3].plot(t, np.degrees(b.euler_rad[:, 2]), label='yaw')
    axs[3].plot(t, np.degrees(b.position_ref[:, 3]), 'k--', lw=0.8, label='yaw ref')
    axs[3].set_ylabel('yaw [deg]')
    axs[4].step(t, b.height_state, where='post', label='height automaton')
    axs[4].set_yticks([-1, 1, 2, 3], ['off', 'CHANGE', 'SETTLE', 'HOVER'])
    axs[4].set_ylabel('height state')
    for ax in axs:
        ax.grid(True)
        legend_outside(ax)
        for t0, _ in LEGS:
            ax.axvline(t0, color='0.6', lw=0.6, ls=':')
        ax.axvline(T_FLIP_S, color='C3', lw=0.6, ls=':')
    axs[-1].set_xlabel('t [s]')
    finish(fig, 'E1: the Table 1 timetable, all states (goals at 0/45/70/105 s dotted, '
           'flip at 130 s red)')
    return {'fig_e1_timetable': fig}


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
