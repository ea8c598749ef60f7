"""E3 as a sweep -- rotor imbalance from -15 % to +15 % (MODEL_SPEC 9.4, paper section 5.3).

E3's six cases are six points of a curve. This script flies the curve with
quad_navigation.core.sweep (the ``square`` scenario: E2/E3's LQT + plan, handover, 5 s of
position hold): delta = -15 % ... +15 % in 1 % steps (31 points) on rotors 1 & 2 (k_1 = k_2 =
1 + delta: a pitch torque, x disturbed) and on rotors 2 & 3 (k_2 = k_3 = 1 + delta: a roll
torque, y disturbed), 62 flights on the local process pool (all cores). The mixer does not
compensate, as in E3.

Checks: every run flies; the sweep's points at delta = 0, +-5 % equal E3's own flights and
metrics (two implementations of the metrics, one flight construction); the decoupling of E3 holds
along the whole curve; the plateau is linear in delta while the steady tilt is below the 8 deg
clamp, and the sweep finds where it reaches the clamp.

Run:  .venv/bin/python -m experiments e3_sweep
      (the same sweep from the command line: quad-sweep --scenario square
       --grid rotor_scale.1,rotor_scale.2=0.85:1.15:31)
"""
from __future__ import annotations

import functools
import shutil
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import (Check, ExperimentResult, OUT_DIR, figure, finish,  # noqa: E402
                                experiment_main, legend_outside)

NAME = 'e3_sweep'
FIGURE = 'E3 sweep (Fig. 15 as a curve)'
DELTA_PCT = tuple(range(-15, 16))          # 31 points, 1 % apart
PAIRS = {'rotors 1&2': ('rotor_scale.1', 'rotor_scale.2'),
         'rotors 2&3': ('rotor_scale.2', 'rotor_scale.3')}
AXIS = {'rotors 1&2': 'x', 'rotors 2&3': 'y'}       # the disturbed axis
E3_CASES = {('rotors 1&2', 0): 'nominal', ('rotors 1&2', 5): 'k1=k2=1.05',
            ('rotors 1&2', -5): 'k1=k2=0.95', ('rotors 1&2', 10): 'k1=k2=1.10',
            ('rotors 2&3', 5): 'k2=k3=1.05', ('rotors 2&3', -5): 'k2=k3=0.95'}
DOCS_FIGURE = Path(__file__).resolve().parents[1] / 'docs' / 'figures' / 'e3_sweep.png'
LINEAR_PCT = 5       # the plateau's slope is fitted on |delta| <= this
REFUSED = 'from the planned start'   # the executive's refusal: the vehicle is not at the start


def spec(pair: str):
    from quad_navigation.core import sweep as sw
    values = tuple(round(1.0 + d / 100.0, 12) for d in DELTA_PCT)
    return sw.SweepSpec(scenario='square', grid=(sw.Axis(PAIRS[pair], values),))


@functools.lru_cache(maxsize=None)
def sweeps():
    """pair -> SweepResult (62 flights on the local pool; cached per process)."""
    from quad_navigation.core import sweep as sw
    return {pair: sw.run_sweep(spec(pair), engine='local') for pair in PAIRS}


def _arr(table, col: str) -> np.ndarray:
    return np.array([float(r[col]) for r in table.rows])


def _ranges(values: List[int]) -> str:
    """[-15, -14, -13, 12, 13] -> '-15 ... -13 %, +12 ... +13 %' ('none' if empty)."""
    if not values:
        return 'none'
    vals = sorted(values)
    blocks = [[vals[0]]]
    for v in vals[1:]:
        if v == blocks[-1][-1] + 1:
            blocks[-1].append(v)
        else:
            blocks.append([v])
    return ', '.join(f'{b[0]:+d} %' if len(b) == 1 else f'{b[0]:+d} ... {b[-1]:+d} %'
                     for b in blocks)


def run() -> ExperimentResult:
    from experiments import e3_imbalance as e3
    res = sweeps()
    e3_mets = {n: e3.case_metrics(*e3.flights()[n]) for n in e3.CASES}
    delta = np.array(DELTA_PCT, dtype=float)
    checks: List[Check] = []
    data: Dict[str, Dict[str, np.ndarray]] = {}
    failed = [(p, r['run'], r['error']) for p, s in res.items() for r in s.failed]
    other_err = [f for f in failed if REFUSED not in f[2]]
    refused = {p: [DELTA_PCT[r['run']] for r in s.failed] for p, s in res.items()}
    checks.append(Check('every run flies or is refused by the executive',
                        'no run fails for another reason than the executive refusing the '
                        'mission (the vehicle drifted > 0.5 m from the start before it)',
                        f'{sum(len(s.table.rows) for s in res.values())} runs, '
                        f'{len(failed)} refused, {len(other_err)} other failures',
                        not other_err))
    worst = 0.0
    for (pair, d), case in E3_CASES.items():
        row = res[pair].table.rows[DELTA_PCT.index(d)]
        ref = e3_mets[case]
        pairs = [(row['x_rms_m'], ref['x_rms']), (row['y_rms_m'], ref['y_rms']),
                 (row['x_plateau_m'], ref['x_plateau']),
                 (row['y_plateau_m'], ref['y_plateau'] - 5.0),
                 (row['x_end_m'], ref['x_end']), (row['y_end_m'], ref['y_end'] - 5.0)]
        worst = max(worst, max(abs(a - b) for a, b in pairs))
    checks.append(Check('the sweep flies E3', "at delta = 0, +-5 %, +10 % the sweep's RMS, "
                        "plateau and end values equal E3's cases (its own flights and metric "
                        'code) within 1e-9 m', f'largest difference {worst:.1e} m',
                        worst <= 1e-9))
    notes = []
    rows = []
    for pair in PAIRS:
        t = res[pair].table
        ax = AXIS[pair]
        other = 'y' if ax == 'x' else 'x'
        d = {'delta_pct': delta, 'rms': _arr(t, f'{ax}_rms_m'),
             'rms_other': _arr(t, f'{other}_rms_m'), 'plateau': _arr(t, f'{ax}_plateau_m'),
             'end': _arr(t, f'{ax}_end_m'), 'sat_pct': _arr(t, 'sat_pct'),
             'energy_j': _arr(t, 'energy_j'), 'E_u': _arr(t, 'E_u_deg2_s'),
             'crash': np.array([bool(r['crash']) for r in t.rows])}
        data[pair] = d
        ok = np.array([r['status'] == 'ok' for r in t.rows])
        d['ok'] = ok
        nom = d['rms_other'][DELTA_PCT.index(0)]
        coupling = float(np.max(np.abs(d['rms_other'][ok] / nom - 1.0)))
        checks.append(Check(f'{pair}: {other} unaffected along the curve',
                            f'{other} RMS within 5 % of nominal for every delta flown',
                            f'largest change {100 * coupling:.1f} %', coupling < 0.05))
        lin = (np.abs(delta) <= LINEAR_PCT) & ok
        slope, icpt = np.polyfit(delta[lin] / 100.0, d['plateau'][lin], 1)
        resid = float(np.max(np.abs(np.polyval([slope, icpt], delta[lin] / 100.0)
                                    - d['plateau'][lin])))
        checks.append(Check(f'{pair}: plateau linear in delta', f'|delta| <= {LINEAR_PCT} %: '
                            'a line fits the plateau within 5 cm', f'slope {slope / 100:+.3f} '
                            f'm per %, largest residual {resid:.3f} m',
                            bool(np.all(ok[np.abs(delta) <= LINEAR_PCT])) and resid < 0.05))
        sat = delta[ok & (d['sat_pct'] > 0.0)]
        pos = sat[sat > 0]
        neg = sat[sat < 0]
        thr_pos = float(pos.min()) if pos.size else float('nan')
        thr_neg = float(neg.max()) if neg.size else float('nan')
        lo = thr_neg if np.isfinite(thr_neg) else -np.inf
        hi = thr_pos if np.isfinite(thr_pos) else np.inf
        unsat = (delta > lo) & (delta < hi) & ok
        mono = bool(np.all(np.diff(d['plateau'][unsat]) * np.sign(slope) > 0))
        checks.append(Check(f'{pair}: monotonic below the clamp', 'the plateau moves one way '
                            'with delta between the first saturated points', f'saturated from '
                            f'{thr_neg:+.0f} % and {thr_pos:+.0f} %', mono))
        ref = refused[pair]
        ref_txt = _ranges(ref)
        flown = delta[ok]
        rows.append([pair, f'{slope / 100:+.3f}', thr_neg, thr_pos,
                     float(d['plateau'][DELTA_PCT.index(-LINEAR_PCT)]),
                     float(d['plateau'][DELTA_PCT.index(LINEAR_PCT)]),
                     f'{flown.min():+.0f} ... {flown.max():+.0f} %', ref_txt,
                     float(d['rms'][ok][0]), float(d['rms'][ok][-1]),
                     int(np.sum(d['crash']))])
        notes.append(f'{pair}: the {ax} plateau moves {slope / 100:+.3f} m per % of delta '
                     f'while the steady tilt is below the 8 deg clamp; the LQT command '
                     f'first reaches the clamp at delta = {thr_neg:+.0f} % and '
                     f'{thr_pos:+.0f} %, beyond which {ax} runs away during the mission '
                     f'({ax} RMS {d["rms"][ok][0]:.2f} m at {flown.min():+.0f} %, '
                     f'{d["rms"][ok][-1]:.2f} m at {flown.max():+.0f} %). Refused missions '
                     f'(delta {ref_txt}): position hold cannot hold the start against the '
                     f'torque (its command at the clamp), the vehicle is more than 0.5 m from '
                     f'the start when the mission is sent at 1 s, and the executive refuses '
                     f'it, as the node graph would.')
    notes.append('Flown as two quad-sweep sweeps of 31 runs (square scenario, local engine, '
                 'all cores): the tables are '
                 f'experiments/out/e3_sweep/*.csv. The wall time depends on the machine and is '
                 f'not part of the generated block.')
    cols = ['pair', 'plateau slope [m per %]', 'first saturated delta < 0 [%]',
            'first saturated delta > 0 [%]', 'plateau at -5 % [m]', 'plateau at +5 % [m]',
            'flown', 'mission refused', 'RMS at the lowest delta flown [m]',
            'RMS at the highest delta flown [m]', 'crashes']
    return ExperimentResult(NAME, cols, rows, checks, data=data, notes=notes)


def figures(res: ExperimentResult = None):
    """Plateau, RMS (disturbed and other axis) and saturation against delta, both pairs, E3's
    six cases marked; also saved as docs/figures/e3_sweep.png and the tables as CSV."""
    from experiments import e3_imbalance as e3
    if res is None:
        res = run()
    out = OUT_DIR / NAME
    out.mkdir(parents=True, exist_ok=True)
    for pair, s in sweeps().items():
        s.table.to_csv(out / f'sweep_{pair.replace(" ", "_").replace("&", "")}.csv')
    e3_mets = {n: e3.case_metrics(*e3.flights()[n]) for n in e3.CASES}
    fig, axs = figure(3, 2, figsize=(14, 10), sharex=True)
    for col, pair in enumerate(PAIRS):
        d = res.data[pair]
        ax_name = AXIS[pair]
        other = 'y' if ax_name == 'x' else 'x'
        off = 0.0 if ax_name == 'x' else -5.0
        dp = d['delta_pct']
        a = axs[0, col]
        a.plot(dp, d['plateau'], 'C0.-', label=f'{ax_name} plateau (before the handover)')
        a.plot(dp, d['end'], 'C1.-', label=f'{ax_name} end (5 s of position hold)')
        cases = [(dd, c) for (p, dd), c in E3_CASES.items() if p == pair]
        a.plot([dd for dd, _ in cases], [e3_mets[c][f'{ax_name}_plateau'] + off
                                         for _, c in cases], 'kx', ms=9,
               label='E3 cases (plateau)')
        bad = dp[~d['ok']]
        for a2 in axs[:, col]:
            for i, b in enumerate(bad):
                a2.axvspan(b - 0.5, b + 0.5, color='0.85', zorder=0, lw=0,
                           label='mission refused (vehicle > 0.5 m from the start)'
                           if i == 0 else None)
        a.set_yscale('symlog', linthresh=2.0)
        a.set_ylabel('offset from the final waypoint [m] (symlog)')
        a.set_title(f'{pair}: k = 1 + delta, {ax_name} disturbed', fontsize=9, loc='left')
        a = axs[1, col]
        a.semilogy(dp, d['rms'], 'C0.-', label=f'{ax_name} RMS vs plan')
        a.semilogy(dp, d['rms_other'], 'C2.-', label=f'{other} RMS vs plan')
        a.plot([dd for dd, _ in cases], [e3_mets[c][f'{ax_name}_rms'] for _, c in cases],
               'kx', ms=9, label=f'E3 cases ({ax_name} RMS)')
        a.set_ylabel('tracking RMS [m]')
        a = axs[2, col]
        a.plot(dp, d['sat_pct'], 'C3.-', label='time at the 8 deg clamp')
        a.set_ylabel('saturated [%]')
        a.set_xlabel('delta [%]')
        for a in axs[:, col]:
            a.grid(True, which='both')
            a.axvline(0.0, color='0.5', lw=0.8)
            legend_outside(a)
    finish(fig, f'{FIGURE}: rotor imbalance from -15 % to +15 %, LQT + plan, 62 flights')
    DOCS_FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(DOCS_FIGURE, dpi=80, bbox_inches='tight')
    return {NAME: fig}


def main() -> int:
    status = experiment_main(run, figures)
    shutil.copy(DOCS_FIGURE, OUT_DIR / NAME / 'e3_sweep_docs.png')
    return status


if __name__ == '__main__':
    sys.exit(main())
