"""The README's main command on a first run and on a loaded machine; the runner's start-up
checks and its honest reports.

- a fresh copy of the repository flies with EMPTY numba and design caches (the first run of a
  new user): the runner prints configure progress, the mission flies, the summary appears;
- the same with both cores kept busy by two CPU burners: only the wall time grows;
- a node that hangs in configure is named after the start-up time-out, every PID is stopped;
- ``--scenario`` with a bad path and an unknown ``--set`` key are refused before anything
  starts (exit 2, a message naming the problem).
"""
import json
import os
from pathlib import Path

import pytest
import yaml

from tests_common import alive, pids_started, REPO, run_script, short_mission_scenario

FLY = REPO / 'ros2_ws' / 'scripts' / 'fly.sh'
RUN_GRAPH = REPO / 'ros2_ws' / 'scripts' / 'run_graph.sh'


def _check_flight(run_dir: Path, out: str) -> dict:
    m = json.loads((run_dir / 'metrics.json').read_text())
    modes = [tr['to'].split(':')[0] for tr in m['transitions'] if tr['topic'] == 'mode']
    for mode in ('TAKE_OFF', 'POSITION', 'TRAJECTORY', 'LANDING', 'LANDED'):
        assert mode in modes, (mode, modes, out[-3000:])
    dists = [p['min_dist_m'] for w in m['waypoints'] for p in w['points']]
    assert len(dists) == 3 and max(dists) < 0.25, dists
    assert 'summary:' in out and 'INCOMPLETE' not in out
    return m


def test_first_run_on_a_fresh_copy_with_cold_caches(first_run_flight):
    """The session's first-run flight (tests/system/conftest.py): a fresh copy, empty caches."""
    fl = first_run_flight
    out, run_dir = fl.out, fl.run_dir
    assert fl.returncode == 0, out[-5000:]
    # the caches really were cold: the kernel was compiled and the design derived, here
    assert any((fl.tmp / 'numba_cache').rglob('*.nbi')), 'numba wrote no cache'
    assert list((fl.tmp / 'design_cache').glob('design_*.pkl')), 'no design was cached'
    # every managed node of the graph file (the flight nodes and the standby angle layer)
    from quad_msgs_tools.graph import is_managed, load_graph
    n_managed = sum(is_managed(n['module'])
                    for n in load_graph(fl.copy / 'ros2_ws' / 'config' / 'graph.yaml')['nodes'])
    assert n_managed >= 8, n_managed
    assert f'configuring {n_managed} managed nodes' in out
    assert 'designing the controllers' in (run_dir / 'angle_controller.log').read_text() + \
        (run_dir / 'height_controller.log').read_text() + \
        (run_dir / 'position_controller.log').read_text() + (run_dir / 'looping.log').read_text()
    assert f'all {n_managed} managed nodes active' in out and 'sim time starts' in out
    _check_flight(run_dir, out)
    assert not [n for n, p in pids_started(out).items() if alive(p)], out


def test_fly_with_both_cores_busy_and_a_third_vehicle(tmp_path, ros_env, cpu_burners):
    """Two CPU burners keep both cores busy: the mission still completes. The vehicle is the
    third vehicle file (os4_thesis: a new vehicle is only a file): the runner passes the one
    file to every node, which all derive their design from it and agree with the plant."""
    scenario = short_mission_scenario(tmp_path, goal_leg=False)
    run_dir = tmp_path / 'run'
    res = run_script(['bash', str(FLY), '--scenario', str(scenario), '--run-dir',
                          str(run_dir), '--set', 'plant_sim.real_time_factor=3.0',
                          '--vehicle', 'os4_thesis'],
                         env=ros_env, timeout=900)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-5000:]
    _check_flight(run_dir, out)
    assert 'vehicle os4_thesis' in out
    from quad_plant.core.vehicle_file import load_vehicle
    flown = load_vehicle(run_dir / 'vehicle.yaml')
    assert flown.params == load_vehicle('os4_thesis').params
    assert 'vehicle os4_thesis' in (run_dir / 'plant_sim.log').read_text()
    for layer in ('angle', 'height', 'position'):
        assert 'layer configured (os4_thesis design' in \
            (run_dir / f'{layer}_controller.log').read_text()
    assert not [n for n, p in pids_started(out).items() if alive(p)], out


def test_a_node_hanging_in_configure_is_named_and_everything_stops(tmp_path, ros_env):
    helpers = Path(__file__).resolve().parents[1] / 'helpers'
    graph = {
        'name': 'hang', 'namespace': '/quad', 'driver': 'scenario',
        'nodes': [
            {'name': 'plant_sim', 'module': 'quad_plant.plant_node', 'params': ['plant.yaml'],
             'use_sim_time': False},
            {'name': 'hang_configure', 'module': 'hang_configure_node'},
            {'name': 'scenario', 'module': 'quad_msgs_tools.operator.scenario_node',
             'standalone': True, 'wait_ready': True, 'params': ['operator.yaml'],
             'set': {'scenario_file': str(short_mission_scenario(tmp_path))}}]}
    gfile = tmp_path / 'graph.yaml'
    gfile.write_text(yaml.safe_dump(graph))
    env = dict(ros_env)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(helpers),
                                                      env.get('PYTHONPATH', '')]))
    res = run_script(['bash', str(RUN_GRAPH), '--graph', str(gfile), '--run-dir',
                          str(tmp_path / 'run'), '--startup-timeout', '12'],
                         env=env, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    last = [ln for ln in out.splitlines() if 'ERROR' in ln][-1]
    assert 'hang_configure' in last and 'did not finish configuring within 12 s' in last, last
    assert 'pretending to design something slow' in last, last
    assert 'died' not in out, out
    pids = pids_started(out)
    assert {'plant_sim', 'hang_configure', 'scenario'} <= set(pids), out
    assert not [n for n, p in pids.items() if alive(p)], out


def test_bad_scenario_path_is_refused_before_anything_starts(tmp_path, ros_env):
    run_dir = tmp_path / 'run'
    res = run_script(['bash', str(FLY), '--scenario', str(tmp_path / 'nope.yaml'),
                          '--run-dir', str(run_dir)],
                         env=ros_env, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert 'nope.yaml: no such file' in out, out
    assert 'started' not in out and not run_dir.exists(), out


@pytest.mark.parametrize('item, message', [
    ('scenario.scenario_fil=x.yaml', "scenario has no parameter 'scenario_fil'"),
    ('plant.real_time_factor=2.0', "no node 'plant' in the graph"),
])
def test_unknown_set_key_is_an_error_naming_it(tmp_path, ros_env, item, message):
    res = run_script(['bash', str(RUN_GRAPH), '--set', item, '--run-dir',
                          str(tmp_path / 'run')],
                         env=ros_env, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert message in out and 'started' not in out, out


def test_set_scenario_file_is_honoured(tmp_path, ros_env):
    """``--set scenario.scenario_file=X`` flies X (the graph file no longer wins)."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: bad\nentries: [{t: 1.0, request: teleport}]\n')
    res = run_script(['bash', str(RUN_GRAPH), '--set', f'scenario.scenario_file={bad}',
                          '--run-dir', str(tmp_path / 'run'), '--startup-timeout', '120'],
                         env=ros_env, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    assert 'teleport' in out, out      # the scenario player refused *that* file
    assert not [n for n, p in pids_started(out).items() if alive(p)], out
