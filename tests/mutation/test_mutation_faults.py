"""The mutation script's faults still apply to the source (each pattern exactly once), so
``tests/mutation/run_mutations.py`` never reports a fault caught that it did not make."""
import importlib.util
from pathlib import Path
import sys

import pytest

_spec = importlib.util.spec_from_file_location(
    'run_mutations', Path(__file__).with_name('run_mutations.py'))
mut = importlib.util.module_from_spec(_spec)
sys.modules['run_mutations'] = mut      # dataclasses look their module up there
_spec.loader.exec_module(mut)


@pytest.mark.parametrize('fault', mut.FAULTS, ids=lambda f: f.name)
def test_fault_applies_once_and_names_existing_tests(fault, tmp_path):
    src = mut.REPO / fault.path
    (tmp_path / fault.path).parent.mkdir(parents=True)
    (tmp_path / fault.path).write_text(src.read_text())
    mut.apply(fault, tmp_path)
    changed = (tmp_path / fault.path).read_text()
    assert changed != src.read_text() and fault.new in changed
    for t in fault.tests:
        file, _, name = t.partition('::')
        assert (mut.REPO / file).is_file(), t
        assert not name or f'def {name}(' in (mut.REPO / file).read_text(), t


def test_five_kinds_of_fault():
    names = {f.name for f in mut.FAULTS}
    assert {'wrong_table_row', 'mixer_sign', 'integrator_off', 'gain_2x',
            'refusal_dropped'} <= names
