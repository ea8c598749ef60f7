"""MODEL_SPEC section 9 acceptance criteria of experiment E2 (experiments/e2_search_pattern.py),
one test per bold criterion. The experiment computes every check from the logged nonlinear
flight; the criterion text, the measured value and the tolerance are in the check (and in
docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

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
    'T2a',   # the Table 2 workspace bound, asserted on E2's reference (issue 16)
    'T2b',
    'H1',    # the end-of-horizon handover (issue 16)
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
