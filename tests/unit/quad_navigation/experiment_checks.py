"""The acceptance-test scaffolding the experiment test files share.

``acceptance_suite(module, names)`` returns a module-scoped ``result`` fixture (one run of
``module.run()``), a ``test_acceptance`` parametrised over ``names`` (one test per bold
criterion: the check must exist once and pass), ``test_every_check_is_listed`` (the
experiment computes exactly these checks, so none is added or dropped silently) and
``test_docs_match_run`` (the generated block of docs/experiments.md is exactly the table this
fresh run writes: the docs cannot drift from the code).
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

    if not names:          # a report with no checks: nothing to parametrise (no empty skip)
        test_acceptance = None

    def test_every_check_is_listed(result):
        assert sorted(c.name for c in result.checks) == sorted(names)

    def test_docs_match_run(result):
        from experiments.common import markdown, read_docs_block
        block = read_docs_block(result.name)
        assert block is not None, (f'docs/experiments.md has no generated block for '
                                   f'{result.name}')
        fresh = markdown(result)
        if block != fresh:
            old, new = block.splitlines(), fresh.splitlines()
            diff = [f'docs: {a}\nrun:  {b}' for a, b in zip(old, new) if a != b]
            pytest.fail(f'docs/experiments.md ({result.name}) differs from a fresh run; '
                        'regenerate it with `python -m experiments all`. First difference:\n'
                        + (diff[0] if diff else f'{len(old)} vs {len(new)} lines'))

    return result, test_acceptance, test_every_check_is_listed, test_docs_match_run
