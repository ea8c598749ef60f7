"""Fig. 9 companion (experiments/fig09_altitude_leg.py): the paper's pure saturating P
against the vertical-speed-feedback CHANGE law on the E1 climbs.

The checks are computed from the logged nonlinear flights; the criterion text, the measured value
and the tolerance are in each check (and in docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import fig09_altitude_leg as exp

pytestmark = pytest.mark.slow

NAMES = [
    '0 s: ours rate-limited',
    '0 s: pure P bang-bang',
    '0 s: pure P overshoots more',
    '70 s: ours rate-limited',
    '70 s: pure P bang-bang',
    '70 s: pure P overshoots more',
]


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
