"""MODEL_SPEC section 9 acceptance criteria of experiment E2 (experiments/e2_search_pattern.py),
one test per bold criterion. The experiment computes every check from the logged nonlinear
flight; the criterion text, the measured value and the tolerance are in the check (and in
docs/experiments.md).
"""
import pytest

from experiments import e2_search_pattern as exp

pytestmark = pytest.mark.slow

NAMES = [
    'C1',
    'C2a',
    'C2b',
    'C2c',
    'C3a',
    'C3b',
    'C3c',
    'C4a',
    'C4b',
    'C5',
]


@pytest.fixture(scope='module')
def result():
    return exp.run()


def _check(result, name):
    found = [c for c in result.checks if c.name == name]
    assert len(found) == 1, f'no check named {name!r}'
    return found[0]


@pytest.mark.parametrize('name', NAMES)
def test_acceptance(result, name):
    c = _check(result, name)
    assert c.passed, f'{name}: {c.criterion}; measured {c.measured}'


def test_every_check_is_listed(result):
    assert sorted(c.name for c in result.checks) == sorted(NAMES)
