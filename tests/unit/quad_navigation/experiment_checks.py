"""The acceptance-test scaffolding the four experiment test files share.

``acceptance_suite(module, names)`` returns a module-scoped ``result`` fixture (one run of
``module.run()``), a ``test_acceptance`` parametrised over ``names`` (one test per bold
criterion: the check must exist once and pass) and ``test_every_check_is_listed`` (the
experiment computes exactly these checks, so none is added or dropped silently).
"""
import pytest


def acceptance_suite(module, names):
    @pytest.fixture(scope='module')
    def result():
        return module.run()

    @pytest.mark.parametrize('name', names)
    def test_acceptance(result, name):
        found = [c for c in result.checks if c.name == name]
        assert len(found) == 1, f'no check named {name!r}'
        c = found[0]
        assert c.passed, f'{name}: {c.criterion}; measured {c.measured}'

    def test_every_check_is_listed(result):
        assert sorted(c.name for c in result.checks) == sorted(names)

    return result, test_acceptance, test_every_check_is_listed
