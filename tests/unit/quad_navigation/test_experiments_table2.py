"""Table 2 (experiments/table2_limits.py): the limits against the E2 references and flights.
A report (the bound itself is E2's check T2a); its generated table must match the docs.

The checks are computed from the logged nonlinear flights; the criterion text, the measured value
and the tolerance are in each check (and in docs/experiments.md).
"""
import pytest

from experiment_checks import acceptance_suite

from experiments import table2_limits as exp

pytestmark = pytest.mark.slow

NAMES = []


result, test_acceptance, test_every_check_is_listed, test_docs_match_run = \
    acceptance_suite(exp, NAMES)
