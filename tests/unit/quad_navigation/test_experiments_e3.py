"""MODEL_SPEC section 9 acceptance criteria of experiment E3 (experiments/e3_imbalance.py), one
test per bold criterion. The experiment computes every check from the logged nonlinear flight;
the criterion text, the measured value and the tolerance are in the check (and in
docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import e3_imbalance as exp

pytestmark = pytest.mark.slow

NAMES = [
    'k1=k2=1.05: y unaffected',
    'k1=k2=0.95: y unaffected',
    'k1=k2=1.10: y unaffected',
    'k1=k2=1.05: x disturbed',
    'k1=k2=0.95: x disturbed',
    'x grows with |delta|',
    'k2=k3=1.05: mirrors (x unaffected)',
    'k2=k3=1.05: mirrors (y disturbed)',
    'k2=k3=0.95: mirrors (x unaffected)',
    'k2=k3=0.95: mirrors (y disturbed)',
    'k1=k2=1.05: held after handover',    # no drift after the LQT hands over (issue 16)
    'k1=k2=0.95: held after handover',
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
