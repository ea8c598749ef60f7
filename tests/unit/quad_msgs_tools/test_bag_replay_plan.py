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


def test_header_order_replays_a_late_recorded_reference_at_its_stamp(tmp_path):
    # odom every 10 ms; a position_ref sent right after odom 5 (stamp 50 ms) reached the recorder
    # only after odom 8 (bag time 85 ms); mode (no header) at its bag time; a pose whose stamp
    # is 0 (never set; more than HEADER_WINDOW_NS old) falls back to its bag time
    from quad_msgs_tools.bag.replay import header_stamp_ns
    ms = 1_000_000
    with SyntheticBag(tmp_path / 'b') as b:
        for k in range(12):
            b.odom(10_000 * ms + k * 10 * ms, (k, 0, 0))
        ref = b.pose('position_ref', 10_085 * ms, (1, 2, 3), stamp_ns=10_050 * ms)
        b.string('mode', 10_087 * ms, 'POSITION')
        b.pose('goal_pose', 10_095 * ms, (0, 0, 1), stamp_ns=0)
    assert header_stamp_ns(ref) == 10_050 * ms
    plan = ReplayPlan(tmp_path / 'b', redrive=True)
    try:
        by_bag = [(t, topic) for t, topic, _ in plan.messages('bag')]
        by_header = [(t, topic) for t, topic, _ in plan.messages('header')]
        with pytest.raises(ValueError):
            list(plan.messages('receive'))
    finally:
        plan.close()
    assert by_bag.index((10_085 * ms, '/quad/position_ref')) == 9          # after odom 8
    i = by_header.index((10_050 * ms, '/quad/position_ref'))
    assert by_header[i - 1] == (10_050 * ms, '/quad/odom')                # right after odom 5
    assert by_header[i + 1] == (10_060 * ms, '/quad/odom')
    assert (10_087 * ms, '/quad/mode') in by_header                        # no header: bag time
    assert (10_095 * ms, '/quad/goal_pose') in by_header                   # stamp 0: bag time
    assert [t for t, _ in by_header] == sorted(t for t, _ in by_header)
    assert sorted(by_header) == sorted(
        [(t, x) for t, x in by_bag if x != '/quad/position_ref'] + [(10_050 * ms,
                                                                     '/quad/position_ref')])
