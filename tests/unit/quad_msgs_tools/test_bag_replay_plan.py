"""Replay selection (topic filter, exclusions, re-drive preset) and the plan's message window."""
import pytest

from quad_msgs_tools.bag.common import BagError
from quad_msgs_tools.bag.replay import matches, ReplayPlan, select_topics
from quad_msgs_tools.bag.synth import SyntheticBag

BAG_TOPICS = ['/clock', '/diagnostics', '/joy', '/quad/attitude_cmd', '/quad/height/enable',
              '/quad/height/state', '/quad/imu', '/quad/mode', '/quad/motor_cmd', '/quad/odom',
              '/quad/position_ref', '/quad/thrust_cmd', '/uav2/odom']


def test_matches():
    assert matches('/quad/odom', 'odom')
    assert matches('/uav2/odom', 'odom')
    assert not matches('/quad/odom_raw', 'odom')
    assert matches('/quad/height/enable', 'height/enable')
    assert matches('/quad/odom', '/quad/odom') and not matches('/uav2/odom', '/quad/odom')


def test_select_all_filter_exclude():
    assert select_topics(BAG_TOPICS) == BAG_TOPICS
    assert select_topics(BAG_TOPICS, ['odom']) == ['/quad/odom', '/uav2/odom']
    assert select_topics(BAG_TOPICS, ['/quad/odom', 'mode']) == ['/quad/mode', '/quad/odom']
    assert '/quad/motor_cmd' not in select_topics(BAG_TOPICS, exclude=['motor_cmd'])


def test_redrive_preset_drops_every_controller_output():
    sel = select_topics(BAG_TOPICS, redrive=True)
    assert {'/quad/odom', '/quad/imu', '/quad/position_ref', '/quad/mode',
            '/quad/height/enable', '/joy'} <= set(sel)
    for out in ('/quad/motor_cmd', '/quad/thrust_cmd', '/quad/attitude_cmd',
                '/quad/height/state', '/diagnostics', '/clock'):
        assert out not in sel
    # an explicit list with redrive still never replays a command
    assert select_topics(BAG_TOPICS, ['odom', 'motor_cmd'], redrive=True) == [
        '/quad/odom', '/uav2/odom']


def test_plan_window(tmp_path):
    with SyntheticBag(tmp_path / 'b') as b:
        for k in range(100):
            b.odom(k * 10_000_000, (k, 0, 0))
            b.joints('motor_cmd', k * 10_000_000, [1, 2, 3, 4])
    plan = ReplayPlan(tmp_path / 'b', start_offset_s=0.5, duration_s=0.2, redrive=True)
    try:
        msgs = list(plan.messages())
        assert {t for _, t, _ in msgs} == {'/quad/odom'}
        assert [t for t, _, _ in msgs] == [k * 10_000_000 for k in range(50, 71)]
    finally:
        plan.close()
    with pytest.raises(BagError, match='past the end'):
        ReplayPlan(tmp_path / 'b', start_offset_s=5.0)
    with pytest.raises(BagError, match='no topic selected'):
        ReplayPlan(tmp_path / 'b', topics=['imu'])
