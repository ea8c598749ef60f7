"""The shipped Foxglove layout, checked without a screen: valid JSON, generated (not hand-edited),
and naming only topics that a recorded bag or the live view actually carries.

The bag's topics are the recorder's default set (recorder_node: topics.QUAD_TOPICS under the
namespace plus /diagnostics and /joy); the live view's are the channels it serves
(live.channels). Panels other than the 3D panel must read topics that both have, so the same
layout works on a live connection and on an opened bag.
"""
import json

from quad_msgs_tools import topics as T
from quad_msgs_tools.live import channels as C
from quad_msgs_tools.live import layout as L

KNOWN_PANELS = {'3D', 'Plot', 'StateTransitions', 'RawMessages', 'DiagnosticSummary'}


def _bag_topics() -> set[str]:
    # what RecorderNode records by default (its __init__: QUAD_TOPICS + /diagnostics + /joy)
    return {C.absolute(t) for t in (*T.QUAD_TOPICS, T.DIAGNOSTICS, T.JOY)}


def _live_topics() -> set[str]:
    return set(C.live_channel_names()) | set(C.forwarded_names())


def test_layout_file_is_the_generated_json():
    text = L.LAYOUT_FILE.read_text(encoding='utf8')
    layout = json.loads(text)
    assert text == L.layout_text(), 'run python -m quad_msgs_tools.live.layout'
    assert L.main(['--check']) == 0
    assert set(layout) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig',
                           'layout'}
    ids = L.panel_ids(layout['layout'])
    assert sorted(ids) == sorted(layout['configById']) and len(set(ids)) == len(ids)
    assert {i.split('!')[0] for i in ids} <= KNOWN_PANELS
    # what the issue asks for: the 3D panel, plots, the mode, diagnostics
    kinds = [i.split('!')[0] for i in ids]
    assert kinds.count('3D') == 1 and kinds.count('Plot') >= 4
    assert 'StateTransitions' in kinds and 'DiagnosticSummary' in kinds


def test_layout_names_only_topics_the_bag_and_live_view_have():
    layout = L.build_layout()
    bag, live = _bag_topics(), _live_topics()
    by_panel = L.topics_by_panel(layout)
    named = set().union(*by_panel.values())
    assert named and named <= bag | live, named - (bag | live)
    for pid, names in by_panel.items():
        if not pid.startswith('3D!'):
            both = bag & live
            assert names and names <= both, (pid, names - both)
    three_d = by_panel['3D!quad']
    assert C.absolute(C.SCENE) in three_d           # live: the scene
    assert C.absolute(T.ODOM) in three_d and C.absolute(T.PLANNED_PATH) in three_d  # bag
    # the imu is neither forwarded (500 Hz) nor used
    assert C.absolute(T.IMU) not in named and C.absolute(T.IMU) not in live


def test_layout_paths_resolve_in_the_message_types():
    """Every plot path names real fields (typed from the bag recorder's message types)."""
    from quad_msgs_tools.bag.record import jazzy_typestore
    ts = jazzy_typestore()
    types = {C.absolute(T.ODOM): 'nav_msgs/msg/Odometry',
             C.absolute(T.TRAJECTORY_REF): 'nav_msgs/msg/Odometry',
             C.absolute(T.POSITION_REF): 'geometry_msgs/msg/PoseStamped',
             C.absolute(T.ATTITUDE_CMD): 'geometry_msgs/msg/QuaternionStamped',
             C.absolute(T.MOTOR_CMD): 'sensor_msgs/msg/JointState',
             C.absolute(T.MODE): 'std_msgs/msg/String',
             **{C.absolute(T.state_topic(x)): 'std_msgs/msg/String' for x in T.LAYERS}}
    paths = [s['value'] for cfg in L.build_layout()['configById'].values()
             for s in cfg.get('paths', [])]
    paths.append(L.build_layout()['configById']['RawMessages!mode']['topicPath'])
    assert len(paths) >= 15
    for p in paths:
        kind = L.resolve_path(p, types[L.topic_of(p)], ts)
        assert kind in ('float64', 'string'), (p, kind)
    for bad in ('/quad/odom.pose.position.x', '/quad/odom.twist.@rpy.roll',
                '/quad/mode.data[0]'):
        try:
            L.resolve_path(bad, types[L.topic_of(bad)], ts)
        except ValueError:
            continue
        raise AssertionError(f'{bad} should be refused')
