"""E4 -- flip in isolation (MODEL_SPEC 9.5): hover at (0, 0, 5), flip requested at t = 8 s.

tau_1 from the vehicle parameters (batch_mission.flip_tau1: T_max at 12 V climbing at 2.6 m/s
from the blade-element rotor and the motor model, Omega_flip = 4 pi, motor-lag correction
+0.5 tau_m). Level-first CONTROL_ACTIVATION on the quaternion tilt error, attitude-priority
mixing (the runner's mixer). Two negative cases are also flown and reported (not asserted):
the Euler angle layer instead of the level-first law, and plain per-motor clipping instead of
attitude priority. A refused request at low altitude (hover at 1.5 m) is part of the checks.

Run:  .venv/bin/python -m experiments e4_flip
"""
from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (Check, ExperimentResult, experiment_main, figure,  # noqa
                                finish, legend_outside, loop_metrics, os4, run_mission,
                                world_kwargs)

T_FLIP_S = 8.0
HOME = (0.0, 0.0, 5.0)
ANALYTIC_TAU1_S = 0.0604  # tau1_analytic for OS4 (no motor-lag correction), the spec's E4 run
REFERENCE = {'loop_deg': 355.0, 'peak_omega_y': 8.5, 'recovery_s': 4.0, 'x_exc': 0.76,
             'z_end': 3.6}


class PlainClipMixer:
    """Negative case: the runner's mixer without attitude priority (per-motor clipping)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.u_max_v = inner.u_max_v
        self.characteristic = inner.characteristic

    def collective_voltage(self, thrust_n):
        return self.inner.collective_voltage(thrust_n)

    def mix(self, thrust_n, u_roll_v, u_pitch_v, u_yaw_v):
        from quad_control.core.mixer import MIX_SIGNS, MixResult
        uz = self.inner.collective_voltage(thrust_n)
        d = MIX_SIGNS @ np.array([u_roll_v, u_pitch_v, u_yaw_v])
        v = np.clip(uz + d, 0.0, self.u_max_v)
        sat = bool(np.any(v != uz + d))
        return MixResult(v, uz, uz, u_roll_v, u_pitch_v, u_yaw_v, 1.0, 1.0, 0.0, sat)

    def hold_voltages(self, thrust_n):
        return self.inner.hold_voltages(thrust_n)


def fly(level_first: bool = True, priority: bool = True, z0: float = 5.0,
        t_end_s: float = 30.0, t_flip_s: float = T_FLIP_S, tau1_s=None, desc: str = 'E4 flip'):
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.looping import LoopingConfig
    params, design = os4()
    cfg = None if tau1_s is None else LoopingConfig(u_max_v=params.u_max_v, tau1_s=tau1_s)
    m = bm.MissionRunner(params, [bm.flip(t_flip_s)], design=design,
                         initial_position_m=(0.0, 0.0, z0), level_first=level_first,
                         looping_config=cfg, log_rate_hz=500.0, **world_kwargs())
    if not priority:
        plain = PlainClipMixer(m.runner.mixer)
        m.runner.angle.mixer = plain
    run_mission(m, t_end_s, desc)
    return m


@functools.lru_cache(maxsize=None)
def flights():
    return {'nominal': fly(desc='E4 nominal'),
            'euler_recovery': fly(level_first=False, desc='E4 Euler recovery'),
            'plain_clipping': fly(priority=False, desc='E4 plain clipping'),
            'analytic_tau1': fly(tau1_s=ANALYTIC_TAU1_S, desc='E4 analytic tau1'),
            'analytic_tau1_plain': fly(tau1_s=ANALYTIC_TAU1_S, priority=False,
                                       desc='E4 analytic tau1, plain clipping'),
            'low_altitude': fly(z0=1.5, t_end_s=12.0, desc='E4 refused at 1.5 m')}


def _ground(m) -> bool:
    return bool(np.min(m.runner.log().position_m[:, 2]) <= 0.05)


def run() -> ExperimentResult:
    from quad_navigation.core.batch_mission import flip_tau1
    fl = flights()
    params, design = os4()
    tau = flip_tau1(params, motor_time_constant_s=design.models.motor_time_constant_s)
    mets = {}
    variants = ('nominal', 'euler_recovery', 'plain_clipping', 'analytic_tau1',
                'analytic_tau1_plain')
    for k in variants:
        m = fl[k]
        lm = loop_metrics(m.runner.log(), m.log(), T_FLIP_S, HOME)
        b = m.runner.log()
        lm['z_end'] = (float(np.interp(lm['leveled_t_s'], b.t_s, b.position_m[:, 2]))
                       if math.isfinite(lm['leveled_t_s']) else math.nan)
        lm['ground'] = _ground(m)
        lm['final_err'] = float(np.linalg.norm(b.position_m[-1] - np.array(HOME)))
        mets[k] = lm
    cols = ['metric', 'ours (level-first + priority)', 'Euler recovery', 'plain clipping',
            'analytic tau_1 0.060 s', 'analytic tau_1, plain clipping',
            'spec reference (tau_1 0.060 s)']
    keys = [('open_loop_deg', 'rotation at the end of the open-loop part [deg]'),
            ('loop_deg', 'rotation SPIN -> levelled [deg]'),
            ('pitch_at_activation_deg', 'pitch at CONTROL_ACTIVATION start [deg]'),
            ('peak_omega_y', 'peak omega_y [rad/s]'), ('z_min', 'min z [m]'),
            ('z_max', 'max z [m]'), ('z_end', 'z when levelled [m]'),
            ('x_exc', 'max |x| [m]'), ('y_exc', 'max |y| [m]'),
            ('recovery_s', 'back within 0.2 m of (0,0,5) after [s]'),
            ('final_err', 'distance to (0,0,5) at 30 s [m]'), ('ground', 'ground contact')]
    rows = [[label] + [mets[k][key] for k in variants]
            + [REFERENCE.get(key, '')] for key, label in keys]
    rows.append(['tau_1 analytic / lag-corrected [s]', f'{tau["tau1_analytic_s"]:.4f} / '
                 f'{tau["tau1_s"]:.4f}', '', '', f'{ANALYTIC_TAU1_S}', f'{ANALYTIC_TAU1_S}',
                 '0.060 (analytic)'])
    rows.append(['T_max at 12 V, 2.6 m/s climb [N]; alpha [rad/s^2]',
                 f'{tau["thrust_max_n"]:.3f}; {tau["alpha_rad_s2"]:.0f}', '', '', '', '',
                 '3.95; 208'])
    n = mets['nominal']
    low = fl['low_altitude']
    low_ev = [e for e in low.events if e[2] == 'FLIP']
    low_b = low.runner.log()
    checks = [
        Check('one loop', 'rotation SPIN -> levelled = 360 +- 20 deg', f'{n["loop_deg"]:.1f}',
              abs(n['loop_deg'] - 360.0) <= 20.0),
        Check('no ground contact', 'min z > 0.05 m', f'{n["z_min"]:.2f} m', not n['ground']),
        Check('recovery', 'back within 0.2 m of (0,0,5) in <= 15 s', f'{n["recovery_s"]:.2f} s',
              math.isfinite(n['recovery_s']) and n['recovery_s'] <= 15.0),
        Check('refused at 1.5 m', 'FLIP refused, mode kept, no motor override, hover kept',
              f'{low_ev[0][4] if low_ev else "no request"}; max |p - (0,0,1.5)| '
              f'{np.max(np.linalg.norm(low_b.position_m - [0, 0, 1.5], axis=1)):.3f} m',
              bool(low_ev) and not low_ev[0][3] and low.mode.value == 'POSITION'
              and not any(e[2] == 'SPIN_STARTED' for e in low.events)
              and float(np.max(np.linalg.norm(low_b.position_m - [0, 0, 1.5], axis=1))) < 0.05),
    ]
    notes = ['The automaton integrates omega_y from the start of SPIN; it starts COUNTER_SPIN at '
             '2 pi, and with the motor lag the rotation overshoots until omega_y <= 0 (early '
             'end of COUNTER_SPIN); the level-first step then rotates back. "One loop" is '
             'checked on the net rotation SPIN -> levelled; the open-loop value is reported.',
             'Negative cases (Euler recovery, plain clipping) and the analytic tau_1 run are '
             'reported, not asserted.']
    return ExperimentResult('e4_flip', cols, rows, checks, data={'metrics': mets, 'tau': tau},
                            notes=notes)


LABELS = {'nominal': 'lag-corrected tau_1, level-first, priority (ours)',
          'euler_recovery': 'Euler recovery law', 'plain_clipping': 'plain per-motor clipping',
          'analytic_tau1': 'analytic tau_1 = 0.060 s',
          'analytic_tau1_plain': 'analytic tau_1, plain clipping'}


def figures(res: ExperimentResult):
    from experiments.plots import plot_rotors, rotation_since_spin_deg
    fl = flights()
    figs = {}
    fig, axs = figure(4, 1, figsize=(11, 10), sharex=True)
    for k, style in (('nominal', 'C0-'), ('euler_recovery', 'C1--'), ('plain_clipping', 'C2:'),
                     ('analytic_tau1', 'C4-.'), ('analytic_tau1_plain', 'C5:')):
        b = fl[k].runner.log()
        axs[0].plot(b.t_s, b.position_m[:, 2], style, label=LABELS[k])
        axs[1].plot(b.t_s, b.position_m[:, 0], style, label=LABELS[k])
        axs[2].plot(b.t_s, b.state[:, 11], style, label=LABELS[k])
    b = fl['nominal'].runner.log()
    plot_rotors(axs[3], b.t_s, b.voltages_v, ' (ours)')
    for ax, lab in zip(axs, ('z [m]', 'x [m]', 'omega_y [rad/s]', 'motor voltage [V]')):
        ax.set_ylabel(lab)
        ax.grid(True)
        legend_outside(ax)
    axs[-1].set_xlabel('t [s]')
    finish(fig, 'E4: flip in isolation from hover at (0, 0, 5), requested at 8 s '
           '(paper section 4.5; the variants of MODEL_SPEC 9.5)')
    figs['fig_e4_flip'] = fig
    fig, axs = figure(3, 1, figsize=(10, 8), sharex=True)
    j = (b.t_s > 7.5) & (b.t_s < 12.0)
    n = fl['nominal'].log()
    axs[0].plot(b.t_s[j], rotation_since_spin_deg(b, n)[j],
                label='rotation about body y since SPIN')
    axs[0].axhline(360.0, color='k', lw=0.6, ls='--', label='one loop (360 deg)')
    axs[0].set_ylabel('integral of omega_y [deg]')
    axs[1].plot(b.t_s[j], b.state[j, 11], label='omega_y')
    axs[1].set_ylabel('omega_y [rad/s]')
    plot_rotors(axs[2], b.t_s[j], b.voltages_v[j])
    axs[2].set_ylabel('motor voltage [V]')
    axs[2].set_xlabel('t [s]')
    for ax in axs:
        ax.grid(True)
        legend_outside(ax)
    finish(fig, 'E4: flip zoom, nominal case (SPIN: rotors 1, 2 off; COUNTER_SPIN: 3, 4 off)')
    figs['fig_e4_flip_zoom'] = fig
    return figs


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
