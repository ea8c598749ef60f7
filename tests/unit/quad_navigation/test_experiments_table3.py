"""Table 3 regenerated (experiments/table3_bryson.py): Bryson's rule (10) and iteration (11)
run on the vehicle, E2 flown with both weight sets.

The checks are computed from the logged nonlinear flights; the criterion text, the measured value
and the tolerance are in each check (and in docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import table3_bryson as exp

pytestmark = pytest.mark.slow

NAMES = [
    'iteration converged',
    'vehicle ~ linear',
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
