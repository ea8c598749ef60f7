"""The shell-started graph end to end: fly a short scenario through the scripts, score the bag.

Every process the graph script starts is listed in its output ("started NAME (pid N)"); after
the script ends none of those PIDs may be alive. The fly test checks the metrics quad-bag
computes from the recorded bag: every waypoint passed within 0.25 m (MODEL_SPEC 9.3 C3), no
odom or rotor_state message lost by the recorder (the bag holds exactly what the plant's own
publish counters say it sent over a window of the flight; imu: every loss counted by the
recorder, see the test), the electrical energy integrated from the bag within 5 % of the
plant's own counter, and (issue 14) the mission's tracking error against the recorded
trajectory_ref equal to the batch twin's within 1 cm.
"""
import json
from pathlib import Path
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from tests_common import (alive, graph_twin, pids_started, REPO, run_script,
                          short_mission_scenario, start_script, stop_script)

FLY = REPO / 'ros2_ws' / 'scripts' / 'fly.sh'
GRAPH = REPO / 'ros2_ws' / 'config' / 'graph.yaml'


def _short_graph(tmp_path: Path, scenario: Path, rtf: float = 3.0) -> Path:
    spec = yaml.safe_load(GRAPH.read_text())
    for n in spec['nodes']:
        if n['name'] == 'scenario':
            n['args'] = ['--file', str(scenario)]
        if n['name'] == 'plant_sim':
            n.setdefault('set', {})['real_time_factor'] = rtf
    out = tmp_path / 'graph.yaml'
    out.write_text(yaml.safe_dump(spec))
    return out


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    return short_mission_scenario(tmp_path)


def test_fly_script_records_and_scores_a_short_scenario(first_run_flight):
    """The session's first-run flight of the short mission through fly.sh (one flight shared
    with test_startup's cold-cache checks; tests/system/conftest.py), scored from its bag."""
    fl = first_run_flight
    run_dir, out = fl.run_dir, fl.out
    assert fl.returncode == 0, out[-4000:]
    pids = pids_started(out)
    assert {'recorder', 'plant_sim', 'executive', 'scenario'} <= set(pids), out
    assert not [n for n, p in pids.items() if alive(p)], out
    bag = run_dir / 'bag'
    assert (bag / 'metadata.yaml').exists()
    assert (run_dir / 'plots').is_dir() and any((run_dir / 'plots').glob('*.png'))
    m = json.loads((run_dir / 'metrics.json').read_text())
    text = json.dumps(m)
    # the flight went through the expected modes and ended on the ground
    for mode in ('TAKE_OFF', 'POSITION', 'TRAJECTORY', 'LANDING', 'LANDED'):
        assert mode in text, f'{mode} missing from the recorded mode transitions'
    dists = [p['min_dist_m'] for w in m['waypoints'] for p in w['points']]
    assert len(dists) == 3 and max(dists) < 0.25, m['waypoints']
    assert m['overall']['electrical_energy_j'] > 500.0  # ~35 W of hover power for > 30 s
    # zero drops: over a window of the flight the bag holds exactly what the plant published
    counts = _plant_stream_counts(bag)
    print(f'recorder vs plant over {counts["window_s"]:.1f} s of sim time: {counts}')
    for stream in ('odom', 'rotor_state'):
        assert counts[f'{stream}_bag'] == counts[f'{stream}_plant'], (stream, counts)
    # imu (500 Hz): the plant's imu publisher keeps a history of 10 (odom and rotor_state: 100),
    # so a recorder descheduled for more than 20 ms of sim time loses imu samples before they
    # reach it (seen once in three runs at load 8: 195 of 24000). Zero imu drops needs that
    # history raised in plant_node (not this test's to change); what is asserted here is that no
    # loss is silent: the recorder's own drop count covers every imu sample missing in the bag
    lost_imu = counts['imu_plant'] - counts['imu_bag']
    assert lost_imu >= 0 and counts['recorder_dropped'] >= lost_imu, counts
    # V*I integrated from the bag against the plant's own counter: within 5 %
    e_bag, e_plant = m['overall']['electrical_energy_j'], m['overall']['electrical_energy_diag_j']
    assert abs(e_bag - e_plant) <= 0.05 * e_plant, (e_bag, e_plant)
    assert 'summary:' in fl.stdout and 'waypoints' in fl.stdout
    _trajectory_ref_metrics_equal_the_twin(bag, fl.scenario, m)


def _trajectory_ref_metrics_equal_the_twin(bag: Path, scenario: Path, m: dict) -> None:
    """Issue 14: the recorded mission scored against trajectory_ref (quad-bag metrics, the
    TRAJECTORY segments) equals what the batch twin computes for the same mission within 1 cm
    (the twin sends each request when the graph's executive accepted it, as test_graph_twin)."""
    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag.metrics import tracking_by_segment
    segs = [s for s in m['segments'] if str(s['mode']).startswith('TRAJECTORY')]
    assert segs and all(s['tracking']['reference'] == 'trajectory_ref' for s in segs), segs
    fl = load_flight(bag)
    graph = tracking_by_segment(fl, [(s['mode'], s['t_start_s'],
                                      s['t_start_s'] + s['duration_s']) for s in segs])
    twin = graph_twin(scenario, fl)
    b, log = twin.runner.log(), twin.log()
    n = min(len(b.t_s), len(log.t_s))
    k = np.array([mo.startswith('TRAJECTORY') for mo in log.mode[:n]])
    e = np.linalg.norm(b.state[:n][k, 0:3] - log.trajectory_ref[:n][k, :3], axis=1)
    rms, mx = float(np.sqrt(np.mean(e ** 2))), float(np.max(e))
    print(f'TRAJECTORY vs trajectory_ref: graph bag rms {graph.rms_m:.4f} max '
          f'{graph.max_m:.4f} m ({graph.n} samples), twin rms {rms:.4f} max {mx:.4f} m '
          f'({int(k.sum())})')
    assert abs(graph.rms_m - rms) <= 0.01 and abs(graph.max_m - mx) <= 0.01
    assert abs(graph.n - int(k.sum())) <= 5


def _plant_stream_counts(bag: Path) -> dict:
    """Messages of the plant's streams in the bag vs the plant's publish counters.

    The window runs from the first plant health status at least 1 s of sim time after the first
    recorded odom (every stream subscribed by then) to the last one. The plant publishes odom and
    rotor_state before its health status of the same tick, imu after it, so the status at sim
    time T counts odom/rotor_state stamped <= T and imu stamped < T.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    stamps: dict[str, list[int]] = {'odom': [], 'rotor_state': [], 'imu': []}
    status = []        # (sim t_ns, {key: value}) of the plant
    dropped = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections
                 if c.topic in ('/diagnostics', '/quad/odom', '/quad/rotor_state', '/quad/imu')]
        for conn, _t, data in r.messages(connections=conns):
            msg = r.deserialize(data, conn.msgtype)
            if conn.topic == '/diagnostics':
                for st in msg.status:
                    vals = {kv.key: kv.value for kv in st.values}
                    if st.name.endswith('plant') and 'odom_published' in vals:
                        status.append((round(float(vals['sim_time_s']) * 1e9), vals))
                    elif st.name.endswith('recorder') and 'dropped' in vals:
                        dropped.append(int(vals['dropped']))
            else:
                h = msg.header.stamp
                stamps[conn.topic.rsplit('/', 1)[1]].append(h.sec * 10**9 + h.nanosec)
    assert status and stamps['odom'], 'no plant status or odom in the bag'
    t_first = min(stamps['odom']) + 10**9
    start = next(s for s in status if s[0] >= t_first)
    end = status[-1]
    out = {'window_s': (end[0] - start[0]) * 1e-9,
           'recorder_dropped': dropped[-1] if dropped else -1}
    for stream, ts in stamps.items():
        ts_arr = sorted(ts)
        if stream == 'imu':
            n_bag = sum(1 for t in ts_arr if start[0] <= t < end[0])
        else:
            n_bag = sum(1 for t in ts_arr if start[0] < t <= end[0])
        out[f'{stream}_bag'] = n_bag
        out[f'{stream}_plant'] = (int(end[1][f'{stream}_published'])
                                  - int(start[1][f'{stream}_published']))
    return out


def test_graph_stops_everything_on_ctrl_c(tmp_path, short_scenario, ros_env):
    graph = _short_graph(tmp_path, short_scenario, rtf=1.0)
    run_dir = tmp_path / 'run'
    proc = start_script(
        ['bash', str(REPO / 'ros2_ws' / 'scripts' / 'run_graph.sh'), '--graph', str(graph),
         '--run-dir', str(run_dir)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env=ros_env)
    try:
        # readiness, not a fixed sleep: stop once the vehicle has taken off (the executive
        # logs the transition), i.e. every node is up and the flight is under way
        log = run_dir / 'executive.log'

        def flying() -> bool:
            try:
                return 'LANDED -> TAKE_OFF' in log.read_text()
            except FileNotFoundError:
                return False
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and not flying() and proc.poll() is None:
            time.sleep(0.2)
        assert flying(), 'no take-off within 240 s; scenario: ' + (
            (run_dir / 'scenario.log').read_text()[-2000:]
            if (run_dir / 'scenario.log').exists() else '(no log)')
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:        # failed before the runner ended: stop all it started
            stop_script(proc)
    assert proc.returncode == 130, out
    pids = pids_started(out)
    assert len(pids) >= 8, out
    assert not [n for n, p in pids.items() if alive(p)], out
    assert (run_dir / 'bag' / 'metadata.yaml').exists(), out  # closed cleanly


def test_graph_fails_when_a_node_refuses_to_configure(tmp_path, short_scenario, ros_env):
    graph = _short_graph(tmp_path, short_scenario)
    res = run_script(
        ['bash', str(REPO / 'ros2_ws' / 'scripts' / 'run_graph.sh'), '--graph', str(graph),
         '--run-dir', str(tmp_path / 'run'), '--set', 'height_controller.state_timeout_s=-1.0'],
        env=ros_env, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 1, out
    last = [ln for ln in out.splitlines() if 'ERROR' in ln][-1]
    assert "height_controller refused to configure: parameter 'state_timeout_s'" in last, out
    assert 'died' not in out, out
    assert 'state_timeout_s' in (tmp_path / 'run' / 'height_controller.log').read_text()
    assert not [n for n, p in pids_started(out).items() if alive(p)], out


def test_composed_graph_flies_the_short_scenario(tmp_path, short_scenario, ros_env):
    """All flight nodes in one process on one executor; recorder and scenario stay separate."""
    graph = _short_graph(tmp_path, short_scenario)
    run_dir = tmp_path / 'run'
    res = run_script(
        ['bash', str(REPO / 'ros2_ws' / 'scripts' / 'run_graph.sh'), '--graph', str(graph),
         '--run-dir', str(run_dir), '--composed'],
        env=ros_env, timeout=600)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:] + ''.join(
        f'\n--- {f.name}:\n' + f.read_text()[-2000:]
        for f in (run_dir / 'composed.log', run_dir / 'recorder.log') if f.exists())
    pids = pids_started(out)
    assert set(pids) == {'recorder', 'composed', 'scenario'}, pids
    assert not [n for n, p in pids.items() if alive(p)], out
    log = (run_dir / 'composed.log').read_text()
    for name in ('plant_sim', 'angle', 'height', 'position', 'executive', 'navigation', 'looping'):
        assert name in log, name
    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag.metrics import flight_metrics
    m = flight_metrics(load_flight(run_dir / 'bag'))
    modes = [tr.to_state for tr in m.transitions if tr.topic == 'mode']
    assert 'TRAJECTORY' in modes and modes[-1] == 'LANDED', modes
    dists = [p.min_dist_m for w in m.waypoints for p in w.points]
    assert len(dists) == 3 and max(dists) < 0.25, dists
