"""Shared fixtures for the quad_plant core unit tests (no rclpy)."""
import os

os.environ.setdefault('NUMBA_CACHE_DIR', os.path.join(
    os.path.dirname(os.path.abspath(__file__)), '..', '..', '..', '.venv', 'numba_cache'))

import pytest  # noqa: E402

from quad_plant.core.params import os4_params  # noqa: E402


@pytest.fixture(scope='session')
def os4():
    """The recommended OS4 parameter set."""
    return os4_params()
