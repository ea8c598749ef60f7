"""waypoints / goal publishers as processes: bad files refused naming the entry; good published."""
import math
import subprocess

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import pytest

from quad_msgs_tools import qos
from quad_msgs_tools.convert import parse_pose
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe

PARAMS_FILE = CONFIG_DIR / 'operator.yaml'
WAYPOINTS = 'quad_msgs_tools.operator.waypoints_node'
GOAL = 'quad_msgs_tools.operator.goal_node'


def _run(module, extra, ros_env, params=None, timeout=30):
    argv = node_argv(module, params_files=[PARAMS_FILE], params=params or {},
                     use_sim_time=False, extra=extra)
    return subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def _published(module, extra, msg_type, topic, node_logs, ros_env) -> list:
    """What the one-shot publisher ``module`` publishes on ``topic`` to a probe subscribed before
    it starts: the node publishes and exits by itself (20 s), stopped by its PID in any case,
    with exit code 0."""
    name = module.rpartition('.')[2].removesuffix('_node')
    argv = node_argv(module, params_files=[PARAMS_FILE], use_sim_time=False, extra=extra)
    with RosProbe(f'{name}_probe') as probe:
        got = probe.collect(msg_type, topic, qos.COMMAND)
        proc = NodeProcess(argv, node_logs / f'{name}.log', env=ros_env).start()
        try:
            assert probe.spin_until(lambda: got and not proc.alive(), 20.0), proc.output()
        finally:
            code = proc.stop()
    assert code == 0, proc.output()
    return got


BAD_FILES = {
    'nan.yaml': ('waypoints:\n  - [0, 0, 5]\n  - [1, .nan, 5]\n',
                 r'nan.yaml: point 2 (line 3): y=nan is not a finite number'),
    'low.yaml': ('# mission\nwaypoints:\n  - [0, 0, 5]\n  - [1, 0, 5]\n\n\n  - [2, 0, -1.0]\n',
                 'low.yaml: point 3 (line 7): z=-1 is below the envelope minimum 0.3'),
    'far.csv': ('x,y,z\n0,0,5\n10.5,0,5\n', 'far.csv: point 2 (line 3): x=10.5 is above the '
                                            'envelope maximum 10'),
    'many.yaml': ('waypoints:\n' + ''.join(f'  - [{i}, 0, 5]\n' for i in range(5)),
                  'many.yaml: 5 points, more than the maximum 4 (the first extra is point 5, '
                  'line 6)'),
    'broken.yaml': ('waypoints:\n  - [0, 0, 5\n  - [1, 0, 5]\n', 'broken.yaml: line 3: '
                                                                 'malformed YAML'),
    'broken.csv': ('x,y,z\n0,0,5\n1,0\n', 'broken.csv: point 2 (line 3): expected 3 columns'),
}


@pytest.mark.parametrize('name', sorted(BAD_FILES))
def test_invalid_waypoint_files_are_refused_naming_the_entry(name, tmp_path, ros_env):
    text, message = BAD_FILES[name]
    f = tmp_path / name
    f.write_text(text)
    r = _run(WAYPOINTS, ['--file', str(f)], ros_env, params={'max_points': 4})
    assert r.returncode == 1, r.stdout + r.stderr
    assert message in r.stderr, r.stderr
    assert 'Traceback' not in r.stderr


def test_invalid_goal_and_points_arguments(ros_env):
    r = _run(GOAL, ['--x', '1', '--y', '0', '--z', '0.1'], ros_env)
    assert r.returncode == 1 and 'goal: z=0.1 is below the envelope minimum 0.3' in r.stderr
    r = _run(WAYPOINTS, ['--points', '0,0,5;1,0,nan'], ros_env)
    assert r.returncode == 1 and '--points: point 2: z=nan is not a finite number' in r.stderr
    r = _run(WAYPOINTS, ['--points', '0,0,5'], ros_env, params={'envelope.z_min_m': 20.0})
    assert r.returncode == 2 and "envelope" in r.stderr   # a refused parameter set


def test_valid_csv_file_publishes_the_path(tmp_path, node_logs, ros_env):
    f = tmp_path / 'mission.csv'
    f.write_text('# E2\nx,y,z,yaw_deg\n0,0,5,0\n5,0,5,90\n5,5,5,180\n0,5,5,-90\n')
    paths = _published(WAYPOINTS, ['--file', str(f)], Path, '/quad/waypoints', node_logs, ros_env)
    assert len(paths) == 1
    msg = paths[0]
    assert msg.header.frame_id == 'world'
    got = [parse_pose(p) for p in msg.poses]
    want = [(0, 0, 5, 0), (5, 0, 5, math.pi / 2), (5, 5, 5, math.pi), (0, 5, 5, -math.pi / 2)]
    assert len(got) == 4
    for g, w in zip(got, want):
        assert g[:3] == pytest.approx(w[:3])
        assert math.cos(g[3] - w[3]) == pytest.approx(1.0)


def test_goal_cli_publishes_the_pose(node_logs, ros_env):
    goals = _published(GOAL, ['--x', '1', '--y', '-2', '--z', '3', '--yaw-deg', '90'],
                       PoseStamped, '/quad/goal_pose', node_logs, ros_env)
    assert len(goals) == 1
    assert parse_pose(goals[0]) == pytest.approx((1.0, -2.0, 3.0, math.pi / 2))


def test_no_subscriber_is_a_bounded_wait_and_an_error(ros_env):
    r = _run(WAYPOINTS, ['--points', '0,0,5;1,0,5'], ros_env,
             params={'wait_for_subscriber_s': 0.5})
    assert r.returncode == 3 and 'nobody subscribed to /quad/waypoints' in r.stderr
