"""Fixtures for the quad_control core tests: designs are computed once per session."""
import os

import pytest

os.environ.setdefault('NUMBA_CACHE_DIR', os.path.join(
    os.path.dirname(__file__), '..', '..', '..', '.venv', 'numba_cache'))


@pytest.fixture(scope='session')
def os4():
    from quad_plant.core.params import os4_params
    return os4_params()


@pytest.fixture(scope='session')
def hummingbird():
    from quad_plant.core.params import hummingbird_params
    return hummingbird_params()


@pytest.fixture(scope='session')
def os4_design(os4):
    from quad_control.core.design import cached_design
    return cached_design(os4)


@pytest.fixture(scope='session')
def hummingbird_design(hummingbird):
    from quad_control.core.design import cached_design
    return cached_design(hummingbird)
