"""One first-run flight shared by the system tests that score a short mission.

The first run of a new user (a fresh copy of the repository, EMPTY numba and design caches)
flies the short mission through the README's main command once per session; the cold-start
checks (test_startup) and the bag scoring (test_scripts: zero recorder drops, energy,
waypoints, trajectory_ref against the batch twin) read that one run instead of flying twice.
The plant waits up to 1 s of wall time for the angle layer's answer (lockstep as a readiness
signal, not a 20 ms deadline): on a loaded machine it waits instead of flying on without it.
"""
from dataclasses import dataclass
import os
from pathlib import Path
import shutil
import subprocess

import pytest

from tests_common import REPO, run_script, short_mission_scenario

PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')


def fresh_copy(dest: Path) -> Path:
    """The repository's files (tracked and new, not ignored) copied to ``dest``."""
    files = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '-z'], cwd=REPO,
                           capture_output=True, check=True).stdout.split(b'\0')
    for f in files:
        if not f:
            continue
        src = REPO / f.decode()
        if src.is_file():
            (dest / f.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f.decode())
    return dest


def env_for_copy(copy: Path, ros_env: dict, tmp: Path) -> dict:
    env = dict(ros_env)
    # the project's venv (its inputs are the copy's too, so set-up returns at once), but the
    # copy's own code first on the path and empty numba and design caches
    env['QUAD_VENV'] = os.environ.get('QUAD_VENV') or os.environ['VIRTUAL_ENV']
    env['PYTHONPATH'] = os.pathsep.join(str(copy / p) for p in PACKAGES)
    env['NUMBA_CACHE_DIR'] = str(tmp / 'numba_cache')
    env['QUAD_CACHE_DIR'] = str(tmp / 'design_cache')
    env.pop('ROS_LOG_DIR', None)
    return env


@dataclass
class Flight:
    tmp: Path           # numba_cache/, design_cache/ (the run's own, empty at its start)
    copy: Path          # the fresh copy of the repository that flew
    scenario: Path
    run_dir: Path
    returncode: int
    stdout: str
    out: str            # stdout + stderr


@pytest.fixture(scope='session')
def first_run_flight(tmp_path_factory) -> Flight:
    tmp = tmp_path_factory.mktemp('first_run')
    copy = fresh_copy(tmp / 'repo')
    env = env_for_copy(copy, dict(os.environ), tmp)
    scenario = short_mission_scenario(tmp)
    run_dir = tmp / 'run'
    res = run_script(['bash', str(copy / 'ros2_ws' / 'scripts' / 'fly.sh'), '--scenario',
                          str(scenario), '--run-dir', str(run_dir),
                          '--set', 'plant_sim.real_time_factor=3.0',
                          '--set', 'plant_sim.lockstep_timeout_s=1.0'],
                         env=env, timeout=900, cwd=copy)
    return Flight(tmp, copy, scenario, run_dir, res.returncode, res.stdout,
                  res.stdout + res.stderr)
