"""Command line of the paper's experiments: ``python -m experiments <command>``.

    all             run every experiment, table and figure script (in the order below), write
                    experiments/out/<name>/ (PNG figures, metrics.md, metrics.json) and the
                    generated tables of docs/experiments.md; exit 1 if a check fails
    check-docs      run the experiments and tables, compare with docs/experiments.md (exit 1 if
                    they differ); the figures are not drawn
    list            the scripts, with the paper figure or table each one reproduces
    NAME [NAME...]  run these scripts only (e.g. fig09_altitude_leg e3_imbalance)

Each script is also runnable on its own (``python experiments/fig10_x.py``). Flights are
cached per process, so ``all`` flies each of them once.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import List

#: (module, what it reproduces), in run order. Modules with run() produce a table (and a
#: generated block of docs/experiments.md); the others draw figures only.
SCRIPTS = [
    ('e1_timetable', 'E1 / Table 1 timetable: acceptance checks, overview figure'),
    ('fig07_third_leg_3d', 'Fig. 7: 3D views of the third timetable leg'),
    ('fig08_timetable_3d', 'Fig. 8: the Table 1 flight in 3D with attitude; the flip'),
    ('fig09_altitude_leg', 'Fig. 9: the 70 s leg zoomed; CHANGE law comparison (table)'),
    ('flip_loop', 'section 4.5: the looping of the timetable at 130 s'),
    ('e2_search_pattern', 'E2: POS vs LQT* vs LQT + plan, acceptance checks'),
    ('fig10_x', 'Fig. 10: x(t) of the three E2 variants'),
    ('fig11_y', 'Fig. 11: y(t) of the three E2 variants'),
    ('fig12_xy', 'Fig. 12: xy plane of the E2 variants, Table 2 workspace'),
    ('fig13_ux', 'Fig. 13: u_x of the three E2 variants'),
    ('fig14_uy', 'Fig. 14: u_y of the three E2 variants'),
    ('table2_limits', 'Table 2: the limits against the E2 references and flights'),
    ('table3_bryson', 'Table 3: Bryson (10) + iteration (11) on the vehicle; E2 with both'),
    ('e3_imbalance', 'E3: rotor imbalance, acceptance checks'),
    ('fig15_imbalance', 'Fig. 15: imbalanced rotors 1&2 move x, 2&3 move y'),
    ('e3_sweep', 'E3 as a sweep: delta -15 % ... +15 % on rotors 1&2 and 2&3 (62 flights)'),
    ('e4_flip', 'E4: the flip in isolation, acceptance checks and figures'),
    ('e5_mission_3d', 'E5 (issue 14): a mission that flies its z; the climb as step and ramp'),
    ('realism', 'issue 11: the E1-E4 checks again in light turbulence, on sensors + estimator'),
]
NAMES = [n for n, _ in SCRIPTS]
#: the figure-only scripts are drawn by their experiment's figures() already
DRAWN_BY = {'fig10_x': 'e2_search_pattern', 'fig11_y': 'e2_search_pattern',
            'fig12_xy': 'e2_search_pattern', 'fig13_ux': 'e2_search_pattern',
            'fig14_uy': 'e2_search_pattern', 'fig15_imbalance': 'e3_imbalance'}


def _module(name: str):
    return importlib.import_module(f'experiments.{name}')


def table_modules() -> List[str]:
    """The scripts that produce a table (a generated block of docs/experiments.md)."""
    return [n for n in NAMES if hasattr(_module(n), 'run')]


def run_tables():
    return [_module(n).run() for n in table_modules()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m experiments', description=__doc__.split(
        '\n\n')[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('command', nargs='+', help='all | check-docs | list | script names')
    args = ap.parse_args(argv)
    cmd = args.command
    from experiments.common import markdown, read_docs_block, update_docs
    if cmd == ['list']:
        for n, what in SCRIPTS:
            print(f'{n:22s} {what}')
        return 0
    if cmd == ['check-docs']:
        bad = []
        for res in run_tables():
            if read_docs_block(res.name) != markdown(res):
                bad.append(res.name)
        if bad:
            print('docs/experiments.md differs from a fresh run in: ' + ', '.join(bad)
                  + '\n(run `python -m experiments all` and commit the result)')
            return 1
        print('docs/experiments.md matches a fresh run')
        return 0
    names = NAMES if cmd == ['all'] else cmd
    unknown = [n for n in names if n not in NAMES]
    if unknown:
        ap.error(f'unknown script(s) {unknown}; `python -m experiments list` shows them')
    status = 0
    results = []
    for n in names:
        if cmd == ['all'] and n in DRAWN_BY:
            continue
        print(f'== {n}', flush=True)
        mod = _module(n)
        if hasattr(mod, 'run'):
            from experiments.common import write_outputs
            res = mod.run()
            results.append(res)
            status |= write_outputs(res, mod.figures(res))
        else:
            status |= mod.main()
    if cmd == ['all']:
        changed = update_docs(results)
        print('docs/experiments.md: ' + (('regenerated ' + ', '.join(changed)) if changed
                                         else 'already up to date'))
    return status


if __name__ == '__main__':
    sys.exit(main())
