"""Paper Table 3 regenerated: Bryson's rule (10) and the iteration (11) run from the vehicle and
the Table 2 limits, next to the paper's weights, and E2 (LQT + plan) flown with both.

- Rule (10), the paper's 1/max form (MODEL_SPEC 8.4): Q_0 = 1/5.25, R_0 = 1/8, P_0 = Q_0.
- Iteration (11) (quad_navigation.core.lqt.iterate_weights): after each simulation
  Q <- Q |max e / 5.25|, R <- R |max u / 8|, P <- P |final e / 5.25|, until the run is within
  the limits and Q/R changes by less than 2 %.
- The simulation: the vehicle (nonlinear plant, layers 1-3 on the batch runner, hovering at
  (0, 0, 5), height layer holding z) flown by the LQT on the largest position step inside the
  Table 2 workspace, 5 m in x and in y at once (2 s of reference + the 8 s hold); e = r - p,
  u the unclamped LQT output. The same iteration on the linear double integrator
  (T_u = g pi/180, the vehicle's g) is the cross-check.

Run:  .venv/bin/python -m experiments table3_bryson
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import List

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402
from experiments.common import (Check, ExperimentResult, experiment_main,  # noqa: E402
                                figure, finish, legend_outside, lqt_tracking_error, os4,
                                progress_bar)

NAME = 'table3_bryson'
FIGURE = 'Table 3'
STEP_M = 5.0             # the square's side: the largest step inside the 5.25 m workspace
STEP_SAMPLES = 200       # 2 s of reference at T_s = 0.01 s, then the 8 s hold
Z_M = 5.0
E2_VARIANTS = ('LQT+plan', 'LQT+plan T2')


def _maxima(err: np.ndarray, u_raw: np.ndarray):
    from quad_navigation.core.lqt import SimulationMaxima
    return SimulationMaxima(np.abs(err).max(axis=0), np.abs(u_raw).max(axis=0),
                            np.abs(err[-1]))


def simulate_vehicle(w, trace: bool = False):
    """Fly the step with weights w on the nonlinear vehicle; SimulationMaxima (and the trace)."""
    from quad_control.core.batch import BatchRunner
    from quad_navigation.core.lqt import plan_lqt
    from quad_navigation.core.mission import lqt_to_attitude
    params, design = os4()
    plan = plan_lqt(np.full((STEP_SAMPLES, 2), STEP_M), q=w.q, r=w.r, p=w.p)
    runner = BatchRunner(params, design=design, initial_position_m=(0.0, 0.0, Z_M))
    raw: List[np.ndarray] = []
    pos: List[np.ndarray] = []
    times: List[float] = []

    def hook(r, t):
        k = int(round(t / plan.ts_s))
        if k >= plan.horizon:
            return
        s = r.state
        c = plan.control(k, np.array([[s[0], s[3]], [s[1], s[4]]]))
        raw.append(c.u_unclamped_deg)
        pos.append(np.array(s[0:2]))
        times.append(t)
        roll, pitch = lqt_to_attitude(c.u_deg, r.euler()[2], plan.tilt_limit_deg)
        r.set_attitude_ref(roll, pitch, 0.0, disable_position=True)
    runner.add_hook(hook)
    runner.run(plan.horizon * plan.ts_s + 0.005)
    ref = plan.reference[:len(pos)]
    err = ref - np.array(pos)
    res = _maxima(err, np.array(raw))
    if trace:
        return res, {'t_s': np.array(times), 'p': np.array(pos), 'u_raw': np.array(raw)}
    return res


def simulate_linear_step(w):
    """The same step on the linear double integrator (unclamped), the cross-check."""
    from quad_navigation.core.lqt import plan_lqt, simulate_linear
    plan = plan_lqt(np.full((STEP_SAMPLES, 2), STEP_M), q=w.q, r=w.r, p=w.p)
    sim = simulate_linear(plan, np.zeros((2, 2)), clamp=False)
    err = plan.reference[:-1] - sim['x'][:-1, :, 0]
    return _maxima(err, sim['u_raw_deg'])


@functools.lru_cache(maxsize=None)
def iterations():
    """(vehicle iteration result, linear iteration result)."""
    from quad_navigation.core.lqt import iterate_weights
    with progress_bar(20, 'Table 3: iteration (11) on the vehicle', unit='run') as bar:
        def sim(w):
            bar.update(1)
            return simulate_vehicle(w)
        vehicle = iterate_weights(sim)
    return vehicle, iterate_weights(simulate_linear_step)


@functools.lru_cache(maxsize=None)
def e2_flights():
    """E2 LQT + plan (both plans) flown with the regenerated weights (Table 3 runs: E2's)."""
    from experiments import e2_search_pattern as e2
    w = iterations()[0].weights
    return {v: e2.fly(v, q=w.q, r=w.r, p=w.p) for v in E2_VARIANTS}


def _plan_rms(m, t0: float) -> float:
    return float(np.sqrt(np.mean(np.sum(lqt_tracking_error(m, t0) ** 2, axis=1))))


def run() -> ExperimentResult:
    from experiments import e2_search_pattern as e2
    from quad_navigation.core.lqt import (LqtWeights, TABLE3_P, TABLE3_Q, TABLE3_R,
                                          bryson_weights, closed_loop_natural_frequency,
                                          steady_state_gain)
    vehicle, linear = iterations()
    table3 = LqtWeights(TABLE3_Q, TABLE3_R, TABLE3_P)
    bry = bryson_weights()
    sets = [('paper Table 3', table3), ('Bryson (10)', bry),
            ('iteration (11), vehicle', vehicle.weights),
            ('iteration (11), linear model', linear.weights)]
    cols = ['weights', 'Q_x', 'Q_y', 'R_x', 'R_y', 'P_x', 'P_y', 'Q/R x', 'Q/R y',
            'K_x [deg/m, deg/(m/s)]', 'omega_n x [rad/s]', 'simulations']
    rows: List[List[object]] = []
    for name, w in sets:
        k = steady_state_gain(w.q[0], w.r[0])
        wn, _ = closed_loop_natural_frequency(k)
        n = {'iteration (11), vehicle': len(vehicle.history),
             'iteration (11), linear model': len(linear.history)}.get(name, '')
        rows.append([name] + [f'{v:.4g}' for v in (w.q[0], w.q[1], w.r[0], w.r[1], w.p[0],
                                                    w.p[1])]
                    + [w.q[0] / w.r[0], w.q[1] / w.r[1], f'{k[0]:.2f}, {k[1]:.2f}', wn, n])
    last = vehicle.history[-1][1]
    rows.append(['last vehicle run: max e / max u / final e (x, y)',
                 f'{last.max_abs_error_m[0]:.2f} m', f'{last.max_abs_error_m[1]:.2f} m',
                 f'{last.max_abs_u_deg[0]:.2f} deg', f'{last.max_abs_u_deg[1]:.2f} deg',
                 f'{last.final_abs_error_m[0]:.3f} m', f'{last.final_abs_error_m[1]:.3f} m',
                 '', '', '', '', ''])
    # E2 flown with both weight sets
    fl_new = e2_flights()
    fl_t3 = e2.flights()
    cols2 = ['E2 run', 'weights', 'E_u [deg^2 s]', 'saturated [%]', 'worst waypoint miss [m]',
             'RMS vs plan [m]', 'max deviation from polyline [m]', 'peak speed [m/s]']
    rows2: List[List[object]] = []
    for v in E2_VARIANTS:
        for wname, fl in (('Table 3', fl_t3), ('iteration (11), vehicle', fl_new)):
            mm = e2.metrics(*fl[v])
            rows2.append([e2.LABELS[v], wname, mm['E_u'], mm['sat_pct'], mm['d_wp_max'],
                          _plan_rms(fl[v][0], fl[v][1]), mm['dev_poly'], mm['v_peak']])
    wv = vehicle.weights
    checks = [Check('iteration converged', 'iteration (11) on the vehicle ends within the '
                    'Table 2 limits (max e <= 5.25 m, max u <= 8 deg) with Q/R settled (2 %)',
                    f'{len(vehicle.history)} runs, max u {last.max_abs_u_deg.max():.2f} deg, '
                    f'converged {vehicle.converged}',
                    vehicle.converged and vehicle.within_limits),
              Check('vehicle ~ linear', 'the vehicle and the linear model give the same Q/R '
                    'within 10 % (the step is flown on the same double-integrator design)',
                    f'{wv.q[0] / wv.r[0]:.2f} vs '
                    f'{linear.weights.q[0] / linear.weights.r[0]:.2f}',
                    abs((wv.q[0] / wv.r[0]) / (linear.weights.q[0] / linear.weights.r[0]) - 1)
                    < 0.10)]
    ratio = (TABLE3_Q[0] / TABLE3_R[0]) / (wv.q[0] / wv.r[0])
    notes = [f'Only Q/R (and P/R) set the gains. The iteration converges to Q/R = '
             f'{wv.q[0] / wv.r[0]:.2f} (x) / {wv.q[1] / wv.r[1]:.2f} (y); Table 3 has '
             f'{TABLE3_Q[0] / TABLE3_R[0]:.1f} / {TABLE3_Q[1] / TABLE3_R[1]:.1f}, {ratio:.1f}x '
             'stiffer. With e limited to 5.25 m and a 5 m step the error budget is used from '
             'the first sample, so the rule only scales R until max u = 8 x 5/5.25 deg; '
             "the paper's Table 3 is not the fixed point of (11) on this scenario (the paper "
             'does not give its simulation).',
             'E2 rows: "Table 3" are the E2 runs of e2_search_pattern; RMS vs plan from the '
             'mission start to the handover.']
    return ExperimentResult(NAME, cols, rows, checks,
                            data={'vehicle': vehicle, 'linear': linear}, notes=notes,
                            tables=[('E2 flown with both weight sets:', cols2, rows2)])


def figures(res=None):
    from quad_navigation.core.lqt import LqtWeights, TABLE3_P, TABLE3_Q, TABLE3_R
    vehicle, _ = iterations()
    fig, axs = figure(3, 1, figsize=(11, 10))
    ratios = [w.q[0] / w.r[0] for w, _ in vehicle.history]
    umax = [m.max_abs_u_deg[0] for _, m in vehicle.history]
    axs[0].plot(range(1, len(ratios) + 1), ratios, 'o-', label='Q/R (x) of each run')
    axs[0].axhline(TABLE3_Q[0] / TABLE3_R[0], color='k', ls='--', lw=0.8,
                   label='paper Table 3, Q/R (x)')
    axs[0].set_ylim(0.0, 1.1 * TABLE3_Q[0] / TABLE3_R[0])
    axs[0].set_xlabel('simulation run of the iteration')
    axs[0].set_ylabel('Q/R (x) [deg^2/m^2]')
    ax2 = axs[1]
    ax2.plot(range(1, len(umax) + 1), umax, 's-', color='C1', label='max |u_x| of each run')
    ax2.axhline(TILT_LIMIT_DEG, color='k', ls='--', lw=0.8,
                label=f'Table 2: {TILT_LIMIT_DEG:g} deg')
    ax2.set_xlabel('simulation run of the iteration')
    ax2.set_ylabel('max |u_x| [deg]')
    for w, label, c in ((vehicle.weights, 'iteration (11)', 'C0'),
                        (LqtWeights(TABLE3_Q, TABLE3_R, TABLE3_P), 'Table 3', 'C3')):
        _, tr = simulate_vehicle(w, trace=True)
        axs[2].plot(tr['t_s'], tr['p'][:, 0], c, label=f'x, {label} weights')
        axs[2].plot(tr['t_s'], np.clip(tr['u_raw'][:, 0], -30, 30) / 10.0, c, ls=':',
                    label=f'u_x / 10 [deg/10] (unclamped LQT output), {label}')
    axs[2].axhline(STEP_M, color='k', lw=0.6, ls='--', label=f'step reference {STEP_M:g} m')
    axs[2].set_xlabel('t [s]')
    axs[2].set_ylabel('x [m]; u_x / 10 [deg]')
    from matplotlib.ticker import MaxNLocator
    for ax in axs[:2]:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in axs:
        ax.grid(True)
        legend_outside(ax)
    finish(fig, 'Table 3 regenerated: iteration (11) on the vehicle, 5 m step in x and y '
           f'(runs: {len(ratios)}; E2 with both: see the table)')
    return {'table3_iteration': fig}


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
