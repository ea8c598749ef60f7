"""E3 -- imbalanced rotors (MODEL_SPEC 9.4, paper section 5.3, fig. 15).

LQT + plan on the square of E2 with the plant's rotor thrust scaled, T_i = k_i T(u_i):
k_1 = k_2 = 1 + delta (front pair: a constant pitch torque -> disturbs x, not y) and, as the
control case, k_2 = k_3 = 1 + delta (right pair: roll torque -> disturbs y, not x). The mixer
does not compensate (BatchRunner mixer_rotor_scale=None), as in the paper.

The LQT hands over to position hold at the start of its end-of-horizon gain fade
(prepare_mission(handover=True)), and the flight goes on for POSITION_HOLD_S after the end of
the horizon. Two offsets are measured: the plateau (mean over the last second before the
handover, the LQT's steady offset against the constant torque) and the end value (the last
sample, after position hold). The paper's figure is drawn by fig15_imbalance.py.

Run:  .venv/bin/python -m experiments e3_imbalance
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Dict

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402
from experiments.common import (  # noqa: E402
    SQUARE, Check, ExperimentResult, experiment_main, lqt_tracking_error, saturated_fraction,
    tilt_cmd_deg, window)
from experiments.e2_search_pattern import fly  # noqa: E402

POSITION_HOLD_S = 5.0    # flown after the end of the LQT horizon
PLATEAU_S = 1.0          # the plateau is the mean offset over this long before the handover

CASES = {  # name -> (k1, k2, k3, k4)
    'nominal': (1.0, 1.0, 1.0, 1.0),
    'k1=k2=1.05': (1.05, 1.05, 1.0, 1.0),
    'k1=k2=0.95': (0.95, 0.95, 1.0, 1.0),
    'k1=k2=1.10': (1.10, 1.10, 1.0, 1.0),
    'k2=k3=1.05': (1.0, 1.05, 1.05, 1.0),
    'k2=k3=0.95': (1.0, 0.95, 0.95, 1.0),
}
SPEC_FINAL_5PCT = {'k1=k2=1.05': -0.91, 'k1=k2=0.95': 0.99}
REFERENCE = {  # MODEL_SPEC 9.4: (x RMS, y RMS, final x offset / y final)
    'nominal': (0.147, 0.084, '0.00'),
    'k1=k2=1.05': (0.675, 0.084, '-0.91'),
    'k1=k2=0.95': (0.740, 0.084, '+0.99'),
    'k1=k2=1.10': (1.594, 0.084, '-1.76 (22 % saturated)'),
    'k2=k3=1.05': ('', '', ''),
    'k2=k3=0.95': (0.147, 0.750, 'y_final 4.02'),
}


def case_metrics(m, t0: float, t1: float) -> Dict[str, float]:
    """Metrics of one case: tracking RMS over the LQT part (mission start to handover), the
    plateau before the handover, the end value after position hold, saturation."""
    b = m.runner.log()
    t_h = t0 + m.missions[0][1].handover_s
    j = window(b.t_s, t0, t_h)
    p = b.position_m[:, :2]
    e = lqt_tracking_error(m, t0)
    u = tilt_cmd_deg(b)
    # yaw 0 throughout: u_x = pitch_ref, u_y = -roll_ref
    u_x = u[:, 1]
    jp = window(b.t_s, t_h - PLATEAU_S, t_h - 1e-6)
    jh = b.t_s >= t_h
    final = SQUARE[-1]
    return {'x_rms': float(np.sqrt(np.mean(e[:, 0] ** 2))),
            'y_rms': float(np.sqrt(np.mean(e[:, 1] ** 2))),
            'x_plateau': float(np.mean(p[jp, 0] - final[0])),
            'y_plateau': float(np.mean(p[jp, 1])),
            'u_x_plateau_deg': float(np.mean(u_x[jp])),
            'x_end': float(p[-1, 0] - final[0]), 'y_end': float(p[-1, 1]),
            'x_excursion_after': float(np.max(np.abs(p[jh, 0] - final[0]))),
            'u_max_after_deg': float(np.max(np.abs(u[jh]))),
            'sat_pct': 100.0 * float(np.mean(saturated_fraction(u[j]))),
            't_handover': float(t_h - t0), 't_end': float(b.t_s[-1] - t0)}


@functools.lru_cache(maxsize=None)
def flights():
    return {name: fly('LQT+plan', rotor_scale=k, extra_s=POSITION_HOLD_S)
            for name, k in CASES.items()}


def run() -> ExperimentResult:
    fl = flights()
    mets = {n: case_metrics(*fl[n]) for n in CASES}
    cols = ['case', 'x RMS vs plan [m]', 'y RMS vs plan [m]', 'x plateau [m]',
            'u_x plateau [deg]', 'x end [m]', 'y plateau [m]', 'y end [m]', 'saturated [%]',
            'max |u| after handover [deg]', 'spec x RMS', 'spec y RMS', 'spec final']
    rows = [[n, mets[n]['x_rms'], mets[n]['y_rms'], mets[n]['x_plateau'],
             mets[n]['u_x_plateau_deg'], mets[n]['x_end'], mets[n]['y_plateau'],
             mets[n]['y_end'], mets[n]['sat_pct'], mets[n]['u_max_after_deg']]
            + list(REFERENCE[n]) for n in CASES]
    nom = mets['nominal']

    def rel(a: float, b: float) -> float:
        return abs(a - b) / b

    checks = []
    for n in ('k1=k2=1.05', 'k1=k2=0.95', 'k1=k2=1.10'):
        checks.append(Check(f'{n}: y unaffected', 'y RMS changes by < 5 %',
                            f'{mets[n]["y_rms"]:.3f} vs {nom["y_rms"]:.3f} m '
                            f'({100 * rel(mets[n]["y_rms"], nom["y_rms"]):.1f} %)',
                            rel(mets[n]['y_rms'], nom['y_rms']) < 0.05))
    for n in ('k1=k2=1.05', 'k1=k2=0.95'):
        checks.append(Check(f'{n}: x disturbed', 'x RMS grows >= 3x at |delta| = 5 %',
                            f'{mets[n]["x_rms"] / nom["x_rms"]:.1f}x',
                            mets[n]['x_rms'] >= 3.0 * nom['x_rms']))
    checks.append(Check('x grows with |delta|', 'x RMS(1.10) > x RMS(1.05)',
                        f'{mets["k1=k2=1.10"]["x_rms"]:.3f} > {mets["k1=k2=1.05"]["x_rms"]:.3f}',
                        mets['k1=k2=1.10']['x_rms'] > mets['k1=k2=1.05']['x_rms']))
    for n in ('k2=k3=1.05', 'k2=k3=0.95'):
        checks.append(Check(f'{n}: mirrors (x unaffected)', 'x RMS changes by < 5 %',
                            f'{mets[n]["x_rms"]:.3f} vs {nom["x_rms"]:.3f} m '
                            f'({100 * rel(mets[n]["x_rms"], nom["x_rms"]):.1f} %)',
                            rel(mets[n]['x_rms'], nom['x_rms']) < 0.05))
        checks.append(Check(f'{n}: mirrors (y disturbed)', 'y RMS grows >= 3x',
                            f'{mets[n]["y_rms"] / nom["y_rms"]:.1f}x',
                            mets[n]['y_rms'] >= 3.0 * nom['y_rms']))
    for n in ('k1=k2=1.05', 'k1=k2=0.95'):
        c = mets[n]
        checks.append(Check(f'{n}: held after handover', 'position hold after the LQT '
                            'handover: no drift (the offset never exceeds the plateau by more '
                            'than 0.05 m) and no command at the 8 deg clamp',
                            f'plateau {c["x_plateau"]:+.3f} m, max |x| after '
                            f'{c["x_excursion_after"]:.3f} m, end {c["x_end"]:+.3f} m, '
                            f'max |u| {c["u_max_after_deg"]:.2f} deg',
                            c['x_excursion_after'] <= abs(c['x_plateau']) + 0.05
                            and c['u_max_after_deg'] < TILT_LIMIT_DEG - 1e-6))
    p5, m5 = mets['k1=k2=1.05'], mets['k1=k2=0.95']
    r5 = p5['x_plateau'] / SPEC_FINAL_5PCT['k1=k2=1.05']
    r95 = m5['x_plateau'] / SPEC_FINAL_5PCT['k1=k2=0.95']
    big = mets['k1=k2=1.10']
    notes = ['RMS from the mission start to the handover against the LQT reference (the '
             'Ho-Cook plan, then the hold at (0, 5)).',
             f'Plateau: mean offset from (0, 5) over the {PLATEAU_S:g} s before the handover '
             f'({nom["t_handover"]:.2f} s after the start); end: the last sample, '
             f'{POSITION_HOLD_S:g} s after the end of the horizon, in position hold.',
             f'Sensitivity: at |delta| = 5 % the plateau is {p5["x_plateau"]:+.2f} / '
             f'{m5["x_plateau"]:+.2f} m against the spec\'s final offsets -0.91 / +0.99 m, '
             f'i.e. {r5:.2f}x / {r95:.2f}x the reference. The LQT holds it with a steady '
             f'u_x of {p5["u_x_plateau_deg"]:+.2f} / {m5["u_x_plateau_deg"]:+.2f} deg.',
             f'At +10 % the steady tilt needed (about twice the 5 % value) is at the 8 deg '
             f'clamp: {big["sat_pct"]:.0f} % of the LQT part is saturated and x runs to '
             f'{big["x_plateau"]:+.2f} m before the handover (end {big["x_end"]:+.2f} m).']
    return ExperimentResult('e3_imbalance', cols, rows, checks, data={'metrics': mets},
                            notes=notes)


def figures(res: ExperimentResult):
    """The paper's Fig. 15 (fig15_imbalance.py)."""
    from experiments import fig15_imbalance
    return fig15_imbalance.figures()


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
