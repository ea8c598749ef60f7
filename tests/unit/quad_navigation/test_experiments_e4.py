"""MODEL_SPEC section 9 acceptance criteria of experiment E4 (experiments/e4_flip.py), one test
per bold criterion. The experiment computes every check from the logged nonlinear flight; the
criterion text, the measured value and the tolerance are in the check (and in docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import e4_flip as exp

pytestmark = pytest.mark.slow

NAMES = [
    'one loop',
    'no ground contact',
    'recovery',
    'refused at 1.5 m',
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
