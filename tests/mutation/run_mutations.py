"""Mutation check: deliberate faults that the suite must catch, one at a time.

For each fault the script copies the four packages (and what the tests read: tests/,
experiments/, ros2_ws/config, ros2_ws/scenarios) into a temporary folder, rewrites one line of
one core module there, and runs the tests that should catch it against the copy
(``PYTHONPATH`` puts the copy before the editable installs, also for spawned nodes). A fault
is *caught* when pytest fails; the script lists the failing tests of each fault and exits 1 if
any fault survived.

Usage (the README's environment)::

    source ros2_ws/scripts/env.sh
    python tests/mutation/run_mutations.py            # every fault
    python tests/mutation/run_mutations.py mixer_sign  # one fault

``tests/mutation/test_mutation_faults.py`` (part of the suite) checks that every fault still
applies to the current source, so this script cannot silently mutate nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')


@dataclass(frozen=True)
class Fault:
    """One deliberate fault: replace ``old`` (must occur exactly once) by ``new`` in ``path``."""

    name: str
    what: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


FAULTS = (
    Fault('wrong_table_row', 'executive: LOOP_DONE leads to FLY_BY_WIRE instead of POSITION',
          'quad_navigation/quad_navigation/core/executive.py',
          "Transition('loop_done', m.LOOPING, e.LOOP_DONE, _always, m.POSITION,",
          "Transition('loop_done', m.LOOPING, e.LOOP_DONE, _always, m.FLY_BY_WIRE,",
          ('tests/unit/quad_navigation/test_executive.py',)),
    Fault('extra_unguarded_row', 'executive: an unguarded TRAJECTORY + FLIP -> LOOPING row',
          'quad_navigation/quad_navigation/core/executive.py',
          'TRANSITIONS: Tuple[Transition, ...] = _rows()',
          'TRANSITIONS: Tuple[Transition, ...] = _rows() + (__import__("dataclasses").replace(\n'
          '    next(r for r in _rows() if r.name == "flip"), name="flip_in_mission",\n'
          '    source=Mode.TRAJECTORY, guard=_always),)',
          ('tests/unit/quad_navigation/test_executive.py',)),
    Fault('mixer_sign', 'mixer: the roll signs of the four rotors flipped',
          'quad_control/quad_control/core/mixer.py',
          '_SR = (1.0, -1.0, -1.0, 1.0)', '_SR = (-1.0, 1.0, 1.0, -1.0)',
          ('tests/unit/quad_control/test_control_mixer.py',
           'tests/unit/quad_control/test_control_batch.py::test_nonlinear_angle_step')),
    Fault('integrator_off', 'height layer: the SETTLE integrator never integrates',
          'quad_control/quad_control/core/height.py',
          'i_new = i_v + g.k_i2_v_per_m_s * e * self.dt_s', 'i_new = i_v',
          ('tests/unit/quad_control/test_control_layers.py',
           'tests/unit/quad_control/test_control_batch.py::test_climb_automaton')),
    Fault('gain_2x', 'position layer: K_P doubled in the PDT1 law (x axis)',
          'quad_control/quad_control/core/position.py',
          'ax = g.k_p_rad_per_m * (', 'ax = 2.0 * g.k_p_rad_per_m * (',
          ('tests/unit/quad_control/test_control_layers.py',
           'tests/unit/quad_control/test_control_batch.py::test_x_step_overshoot_and_settling',
           'tests/unit/quad_control/test_control_batch.py::test_u7_saturated_5m_step')),
    Fault('refusal_dropped', 'looping: the safe-altitude refusal of a flip request removed',
          'quad_navigation/quad_navigation/core/looping.py',
          'if z < cfg.safe_altitude_m:', 'if False:',
          ('tests/unit/quad_navigation/test_looping.py',)),
)


def apply(fault: Fault, root: Path) -> None:
    """Rewrite the fault's file under ``root``; ValueError if ``old`` is not there exactly once."""
    f = root / fault.path
    text = f.read_text()
    n = text.count(fault.old)
    if n != 1:
        raise ValueError(f'{fault.name}: {fault.old!r} occurs {n} times in {fault.path}')
    f.write_text(text.replace(fault.old, fault.new))


def _copy_tree(dst: Path) -> None:
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '.pytest_cache', 'bags', 'logs',
                                    '*.egg-info', 'out')
    for pkg in PACKAGES:
        shutil.copytree(REPO / pkg, dst / pkg, ignore=ignore)
    for d in ('tests', 'experiments', 'ros2_ws/config', 'ros2_ws/scenarios'):
        shutil.copytree(REPO / d, dst / d, ignore=ignore)
    shutil.copy2(REPO / 'pyproject.toml', dst / 'pyproject.toml')


def run_fault(fault: Fault) -> tuple[bool, list[str], float]:
    """(caught, failing test ids, seconds) of one fault on a fresh copy."""
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix=f'quad_mut_{fault.name}_') as tmp:
        root = Path(tmp)
        _copy_tree(root)
        apply(fault, root)
        env = dict(os.environ)
        env['PYTHONPATH'] = os.pathsep.join([str(root / p) for p in PACKAGES]
                                            + [str(root)] + [env.get('PYTHONPATH', '')])
        env['QUAD_CACHE_DIR'] = str(root / '.cache')   # no design cached from the real source
        cmd = [sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
               '-o', 'addopts=', '-rf', *fault.tests]
        res = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True,
                             timeout=1800)
        failed = re.findall(r'^FAILED (\S+)', res.stdout, flags=re.M)
        errors = re.findall(r'^ERROR (\S+)', res.stdout, flags=re.M)
        caught = res.returncode != 0 and bool(failed or errors)
        if res.returncode not in (0, 1):
            print(res.stdout[-3000:], res.stderr[-2000:])
    return caught, failed + errors, time.monotonic() - t0


def main(argv: list[str]) -> int:
    chosen = [f for f in FAULTS if not argv or f.name in argv]
    if argv and len(chosen) != len(argv):
        print(f'unknown fault; known: {[f.name for f in FAULTS]}', file=sys.stderr)
        return 2
    survived = []
    for fault in chosen:
        caught, failed, secs = run_fault(fault)
        verdict = 'CAUGHT' if caught else 'SURVIVED'
        print(f'{verdict:8s} {fault.name:20s} ({secs:5.1f} s) {fault.what}')
        for t in failed:
            print(f'         fails: {t}')
        if not caught:
            survived.append(fault.name)
    print(f'{len(chosen) - len(survived)} of {len(chosen)} faults caught'
          + (f'; survived: {survived}' if survived else ''))
    return 1 if survived else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
