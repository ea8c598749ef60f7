"""The four packages as a user of a ROS workspace gets them: a plain ``colcon build`` (no
--symlink-install) into a temporary workspace, then plant_sim started through its installed
entry point after ``source install/setup.bash``, with the project's venv python on PATH. It
publishes /quad/odom, and everything it and the graph runner read (parameter files, graph files,
scenarios, vehicles) comes from the install space's share/ through the ament index, not from the
source tree.

Under ``$QUAD_VENV/colcon_test/``: ``venv/``, colcon's own venv (every version pinned in
tests/system/colcon_requirements.txt), made from PyPI on the first run and kept until the pins
change; ``ws/``, the workspace, built from nothing by every run and removed after it;
``numba_cache/``, so the installed plant compiles its kernel once, not in every run (numba keys
its cache on the source path: the workspace keeps one path). Runs of one venv take turns (a
lock).
"""
import contextlib
import fcntl
import hashlib
import json
import os
from pathlib import Path
import shlex
import shutil
import subprocess
import sys
import time

from nav_msgs.msg import Odometry
import numpy as np
import pytest
import yaml

from quad_msgs_tools import qos
from quad_msgs_tools.node_process import NodeProcess
from quad_msgs_tools.probe import RosProbe

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')
PINS = Path(__file__).with_name('colcon_requirements.txt')
LOCK_TIMEOUT_S = 900.0            # another run may be making the venv or building
PIP_TIMEOUT_S = 600.0
BUILD_TIMEOUT_S = 600.0
ODOM_TIMEOUT_S = 240.0            # configure compiles the numba kernel: ~10 s idle, more loaded

# Run in the install space: where every package and file is found from there.
PROBE = r'''
import json, sys
from ament_index_python.packages import get_package_share_directory
import quad_plant.plant_node, quad_control.angle_node, quad_navigation.executive_node
import quad_msgs_tools.bag.recorder_node
from quad_msgs_tools import graph, paths
from quad_msgs_tools.operator._common import resolve_operator_file
from quad_plant.core.vehicle_file import find_vehicle
mods = ('quad_plant.plant_node', 'quad_control.angle_node', 'quad_navigation.executive_node',
        'quad_msgs_tools.paths')
print(json.dumps({
    'python': sys.executable,
    'modules': {m: sys.modules[m].__file__ for m in mods},
    'share': {p: get_package_share_directory(p) for p in
              ('quad_plant', 'quad_control', 'quad_navigation', 'quad_msgs_tools')},
    'source_tree': None if paths.source_tree() is None else str(paths.source_tree()),
    'config_dir': str(paths.config_dir()), 'scenarios_dir': str(paths.scenarios_dir()),
    'bags_dir': str(quad_msgs_tools.bag.recorder_node.default_bags_dir()),
    'graph_params': [str(f) for f in graph._params_files({'params': ['plant.yaml']})],
    'scenario': resolve_operator_file('table1_timetable.yaml'),
    'vehicle': str(find_vehicle('os4')),
}))
'''


def _run(argv, timeout_s, log: Path, **kw) -> subprocess.CompletedProcess:
    """Run a command to its end within a deadline, its output in a log; fail with the log."""
    with open(log, 'w') as out:
        res = subprocess.run(argv, stdout=out, stderr=subprocess.STDOUT, timeout=timeout_s, **kw)
    assert res.returncode == 0, f'{shlex.join(map(str, argv))} -> {res.returncode}:\n' \
                                f'{log.read_text()[-3000:]}'
    return res


@contextlib.contextmanager
def _cache_dir():
    """$QUAD_VENV/colcon_test, held (a lock with a deadline) while the test uses it."""
    cache = Path(os.environ.get('QUAD_VENV', sys.prefix)) / 'colcon_test'
    cache.mkdir(exist_ok=True)
    with open(cache / '.lock', 'w') as lock:
        deadline = time.monotonic() + LOCK_TIMEOUT_S
        while True:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                assert time.monotonic() < deadline, f'{cache}: held by another run'
                time.sleep(0.5)
        yield cache


def _colcon_venv(cache: Path, logs: Path) -> Path:
    """The cached venv with the pinned colcon (made, or remade when the pins changed)."""
    venv = cache / 'venv'
    want = hashlib.sha256(PINS.read_bytes() + sys.version.encode()).hexdigest()
    stamp = venv / '.quad_stamp'
    if stamp.is_file() and stamp.read_text() == want and (venv / 'bin' / 'colcon').is_file():
        return venv
    shutil.rmtree(venv, ignore_errors=True)
    # the project's own interpreter: the install space's lib/pythonX.Y matches its version
    _run([sys.executable, '-m', 'venv', str(venv)], 120, logs / 'venv.log')
    _run([venv / 'bin' / 'python', '-m', 'pip', 'install', '-q', '--disable-pip-version-check',
          '-r', PINS], PIP_TIMEOUT_S, logs / 'pip.log')
    stamp.write_text(want)
    return venv


def _user_env(ros_env: dict, cache: Path) -> dict:
    """What a user of the PyPI venv has: the venv active (its python3 first on PATH), no bag dir
    set; numba's cache of the installed kernel kept with the workspace."""
    env = dict(ros_env)
    env['PATH'] = f'{Path(sys.executable).parent}{os.pathsep}{env.get("PATH", "")}'
    env.pop('QUAD_BAG_DIR', None)
    env.pop('PYTHONPATH', None)
    env['NUMBA_CACHE_DIR'] = str(cache / 'numba_cache')
    return env


def _in_install(install: Path, command: str) -> list[str]:
    """A shell command line run after ``source install/setup.bash`` (exec: the PID is its own)."""
    return ['bash', '-c', f'source {shlex.quote(str(install / "setup.bash"))} && exec {command}']


@pytest.fixture
def workspace(tmp_path):
    """(cache dir, the colcon venv, an empty workspace with src/ linking the four packages)."""
    with _cache_dir() as cache:
        venv = _colcon_venv(cache, tmp_path)
        ws = cache / 'ws'
        shutil.rmtree(ws, ignore_errors=True)     # a crashed run's leftovers
        (ws / 'src').mkdir(parents=True)
        for pkg in PACKAGES:
            (ws / 'src' / pkg).symlink_to(REPO / pkg)
        try:
            yield cache, venv, ws
        finally:
            shutil.rmtree(ws, ignore_errors=True)


def test_plain_colcon_build_runs_plant_sim_from_the_install_space(workspace, tmp_path, ros_env):
    cache, venv, ws = workspace
    logs = tmp_path / 'logs'
    logs.mkdir()
    t0 = time.monotonic()
    _run([venv / 'bin' / 'colcon', '--log-base', ws / 'log', 'build', '--base-paths', ws / 'src',
          '--build-base', ws / 'build', '--install-base', ws / 'install',
          '--event-handlers', 'desktop_notification-', 'status-', 'terminal_title-'],
         BUILD_TIMEOUT_S, logs / 'colcon_build.log', cwd=ws,
         env=dict(os.environ, COLCON_HOME=str(tmp_path / 'colcon_home')))
    print(f'colcon build: {time.monotonic() - t0:.1f} s')
    install = ws / 'install'
    env = _user_env(ros_env, cache)

    # every console script is installed to lib/<pkg> and runs the python3 on PATH
    for pkg in PACKAGES:
        egg = next((install / pkg / 'lib').glob('python3.*/site-packages/*.egg-info'))
        names = [line.split('=')[0].strip() for line in (egg / 'entry_points.txt').read_text()
                 .splitlines() if '=' in line]
        assert names, pkg
        for name in names:
            script = install / pkg / 'lib' / pkg / name
            assert script.read_text().splitlines()[0] == '#!/usr/bin/env python3', script

    # the code and the files come from the install space, found through the ament index
    res = subprocess.run(_in_install(install, f'python3 -c {shlex.quote(PROBE)}'), env=env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    found = json.loads(res.stdout.strip().splitlines()[-1])
    assert Path(found['python']).parent == Path(sys.executable).parent
    for module, f in found['modules'].items():
        assert Path(f).is_relative_to(install), f'{module} imported from {f}'
    assert found['share'] == {p: str(install / p / 'share' / p) for p in PACKAGES}
    share = install / 'quad_msgs_tools' / 'share' / 'quad_msgs_tools'
    assert found['source_tree'] is None
    assert (found['config_dir'], found['scenarios_dir']) == (str(share / 'config'),
                                                             str(share / 'scenarios'))
    assert found['graph_params'] == [str(share / 'config' / 'plant.yaml')]
    assert found['scenario'] == str(share / 'scenarios' / 'table1_timetable.yaml')
    assert found['bags_dir'] == 'bags'          # ./bags: an install space is no place for data
    assert found['vehicle'] == str(install / 'quad_plant' / 'share' / 'quad_plant' / 'vehicles'
                                   / 'os4.yaml')
    for folder in ('config', 'scenarios'):
        for src in (REPO / 'ros2_ws' / folder).rglob('*'):
            if src.is_file() and not src.name.startswith('.'):
                dst = share / src.relative_to(REPO / 'ros2_ws')
                assert dst.is_file() and dst.read_bytes() == src.read_bytes(), dst
    for src in (REPO / 'ros2_ws' / 'config' / 'vehicles').glob('*.yaml'):
        dst = install / 'quad_plant' / 'share' / 'quad_plant' / 'vehicles' / src.name
        assert dst.is_file() and dst.read_bytes() == src.read_bytes(), dst

    # the graph runner reads its default graph file and resolves a scenario name in share/
    run_graph = install / 'quad_msgs_tools' / 'lib' / 'quad_msgs_tools' / 'run_graph'
    res = subprocess.run(_in_install(install, f'{shlex.quote(str(run_graph))} --scenario '
                                              'table1_timetable.yaml --set no_such_node.x=1'),
                         env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "no node 'no_such_node' in the graph (nodes: recorder, plant_sim," in res.stderr, \
        res.stderr

    # plant_sim through its installed entry point, its parameters from share/
    plant = NodeProcess(_in_install(install, shlex.join([
        str(install / 'quad_plant' / 'lib' / 'quad_plant' / 'plant_sim'), '--ros-args',
        '-r', '__ns:=/quad', '--params-file', str(share / 'config' / 'plant.yaml'),
        '-p', 'use_sim_time:=false'])), logs / 'plant_sim.log', env=env)
    with RosProbe('colcon_install_probe') as probe:
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        plant.start()
        try:
            t0 = time.monotonic()
            assert probe.spin_until(lambda: len(odom) >= 10, ODOM_TIMEOUT_S), plant.output()
            print(f'plant_sim from the install space: odom after {time.monotonic() - t0:.1f} s')
            # at the initial position of the installed plant.yaml (on the ground, motors off)
            initial = yaml.safe_load((share / 'config' / 'plant.yaml').read_text())[
                '/**/plant_sim']['ros__parameters']['initial.position_m']
            p = odom[-1].pose.pose.position
            assert np.allclose([p.x, p.y, p.z], initial, atol=0.05), (p, initial)
        finally:
            code = plant.stop()
        assert code == 0, plant.output()
