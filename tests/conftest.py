"""Session set-up for the whole suite.

- One fresh ROS_DOMAIN_ID per test session (reserved with domain_coordinator, so parallel runs on
  one machine never cross-talk), ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS logs in a temporary
  folder. Set before any rclpy.init in this process and inherited by every spawned node.
- ``ros_env`` gives tests the environment for their subprocesses; ``node_logs`` a log folder;
  ``cpu_burners`` keeps both cores busy with two child processes for the test's duration.
"""
import os
from pathlib import Path
import random

import pytest


def _reserve_domain():
    try:
        from domain_coordinator import domain_id
    except ImportError:  # pure-core runs without the ROS wheels
        return None
    start = random.randrange(100)

    class _Sel:
        def __init__(self):
            self.v = start

        def __call__(self):
            self.v += 1
            return (self.v % 100) + 1
    return domain_id(_Sel())


_DOMAIN_CM = _reserve_domain()
if _DOMAIN_CM is not None:
    os.environ['ROS_DOMAIN_ID'] = str(_DOMAIN_CM.__enter__())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('PYTHONUNBUFFERED', '1')


@pytest.fixture(scope='session', autouse=True)
def _ros_session_env(tmp_path_factory):
    log_dir = tmp_path_factory.mktemp('ros_log')
    os.environ['ROS_LOG_DIR'] = str(log_dir)
    yield
    if _DOMAIN_CM is not None:
        try:
            _DOMAIN_CM.__exit__(None, None, None)
        except Exception:  # noqa: BLE001
            pass


@pytest.fixture
def ros_env() -> dict[str, str]:
    """The environment for spawned nodes (same domain, localhost discovery)."""
    return dict(os.environ)


@pytest.fixture
def node_logs(tmp_path) -> Path:
    d = tmp_path / 'logs'
    d.mkdir()
    return d


@pytest.fixture
def cpu_burners():
    """Two busy child processes (both cores loaded) for the test's duration, killed by PID."""
    from quad_msgs_tools.node_process import CpuBurners
    with CpuBurners(2) as b:
        yield b
