"""MODEL_SPEC section 9 acceptance criteria of experiment E1 (experiments/e1_timetable.py), one
test per bold criterion. The experiment computes every check from the logged nonlinear flight;
the criterion text, the measured value and the tolerance are in the check (and in
docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import e1_timetable as exp

pytestmark = pytest.mark.slow

NAMES = [
    'leg0 z overshoot',
    'leg0 HOVER',
    'leg0 no xy motion',
    'leg1 yaw after xy',
    'leg1 y overshoot',
    'leg1 z',
    'leg2 order',
    'leg2 settled',
    'leg3 settled',
    'flip loop',
    'flip ground',
    'flip recovery',
    'flip excursion',
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
