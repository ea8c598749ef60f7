"""The paper's claims under realism (issue 11, item 5): E1-E4 flown again on the sensor models
and the state estimator, in calm air and in light turbulence.

Every section 9 check of E1, E2, E3 and E4 is evaluated by the experiment's own code in three
worlds: the paper's (no wind, the layers read the exact state);
:data:`experiments.common.SENSORS_CALM` (calm air; the data-sheet IMU with its noise, bias walk
and 0.5 deg board misalignment, the motion-capture position sensor, the barometer and the
error-state EKF between them and the layers: what the sensors and the filter alone cost); and
:data:`experiments.common.LIGHT_TURBULENCE` (the same, in MIL-F-8785C light turbulence, W20 =
15 kt, no steady wind). The metrics are taken on the true state (ground truth), as in the clean
runs. Nothing is retuned: where a check fails, the table says so with the measured value; a
flight that cannot be flown as specified (a request refused for good) is reported as not flown,
with the refusal. This is a report, not an acceptance test (no checks of its own;
``python -m experiments realism``).
"""
from __future__ import annotations

import importlib
from typing import List, Sequence

from experiments.common import (ExperimentResult, LIGHT_TURBULENCE, SENSORS_CALM,  # noqa
                                experiment_main, in_world, World)

EXPERIMENTS = ('e1_timetable', 'e2_search_pattern', 'e3_imbalance', 'e4_flip')
WORLDS = (SENSORS_CALM, LIGHT_TURBULENCE)


def _verdict(c) -> str:
    return f'{"PASS" if c.passed else "**FAIL**"}: {c.measured}'


def _fly_all(mods, world) -> list:
    out = []
    with in_world(world):
        for m in mods:
            try:
                out.append(m.run())
            except RuntimeError as exc:     # a flight that could not be flown as specified
                out.append(exc)
    return out


def run(worlds: Sequence[World] = WORLDS) -> ExperimentResult:
    mods = [importlib.import_module(f'experiments.{n}') for n in EXPERIMENTS]
    results = [_fly_all(mods, None)] + [_fly_all(mods, w) for w in worlds]
    rows: List[List[object]] = []
    notes = []
    for k, name in enumerate(EXPERIMENTS):
        exp = name.split('_')[0].upper()
        clean = results[0][k]
        checked = []
        for res in results[1:]:
            r = res[k]
            checked.append({c.name: c for c in r.checks} if not isinstance(r, Exception)
                           else r)
        for c in clean.checks:
            row = [exp, c.name, c.criterion, _verdict(c)]
            for by_name in checked:
                if isinstance(by_name, Exception):
                    row.append('**not flown**')
                else:
                    r = by_name.get(c.name)
                    row.append(_verdict(r) if r is not None else 'not evaluated')
            rows.append(row)
        for w, by_name in zip(worlds, checked):
            if isinstance(by_name, Exception):
                notes.append(f'{exp}, {w.name}: not flown: {by_name}')
            else:
                held = sum(bool(by_name.get(c.name) and by_name[c.name].passed)
                           for c in clean.checks)
                notes.append(f'{exp}, {w.name}: {held} of {len(clean.checks)} checks hold')
    notes.append('seeds: ' + ', '.join(f'{w.name} {w.seed}' for w in worlds))
    return ExperimentResult(
        name='realism',
        columns=['exp.', 'check', 'criterion', "paper's world (exact state, no wind)"]
        + [w.name for w in worlds],
        rows=rows, checks=[], notes=notes)


def figures(res: ExperimentResult):
    return {}


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    raise SystemExit(main())
