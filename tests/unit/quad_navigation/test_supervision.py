"""Liveness supervision and the fault table (issue 10), without DDS.

The fault table is written out here as the issue asks for it (every lost node x every mode has a
response; the responses the issue names), the stream monitor's loss rule is checked on made-up
times, and the batch twin (the same ExecutiveController the executive node runs) flies each
node's loss from a hover at 3 m: detection within 100 ms of sim time, the response, no crash,
and a restarted node rejoins without an uncommanded climb.
"""
import math

import numpy as np
import pytest

from quad_navigation.core.executive import Mode
from quad_navigation.core.supervision import (expected_streams, FAULT_TABLE, fault_response,
                                              Response, STREAM_LIMITS, StreamMonitor,
                                              Supervised)

AIRBORNE = [m for m in Mode if m is not Mode.LANDED]


def test_every_lost_node_in_every_mode_has_a_response():
    assert set(FAULT_TABLE) == {(n, m) for n in Supervised for m in Mode}
    assert all(isinstance(v, Response) for v in FAULT_TABLE.values())


@pytest.mark.parametrize('mode', AIRBORNE)
def test_the_responses_the_issue_names(mode):
    assert fault_response(Supervised.PLANT, mode) is Response.STALE_STATE
    assert fault_response(Supervised.ANGLE, mode) is Response.STANDBY
    assert fault_response(Supervised.HEIGHT, mode) is Response.DESCENT_COLLECTIVE
    if mode in (Mode.TAKE_OFF, Mode.POSITION, Mode.LANDING):
        assert fault_response(Supervised.POSITION, mode) is Response.LEVEL_HOLD
    if mode in (Mode.FLY_BY_WIRE, Mode.TRAJECTORY):
        assert fault_response(Supervised.NAVIGATION, mode) is Response.HOLD_POSITION
    want = Response.ABORT_FLIP if mode is Mode.LOOPING else Response.REPORT
    assert fault_response(Supervised.LOOPING, mode) is want
    # a lost estimate of the position: the position/navigation layers off, the executive
    # brakes level on the IMU-propagated estimate; the flip (open loop) and FAILSAFE need none
    want = Response.REPORT if mode in (Mode.LOOPING, Mode.FAILSAFE) else Response.LEVEL_HOLD
    assert fault_response(Supervised.ESTIMATOR, mode) is want


def test_on_the_ground_a_loss_is_only_reported():
    assert all(fault_response(n, Mode.LANDED) is Response.REPORT for n in Supervised)


def test_expected_streams_follow_the_enables_and_the_mode():
    en = {'angle': True, 'height': True, 'position': False, 'navigation': True,
          'looping': False}
    e = expected_streams(en, 'FLY_BY_WIRE:ACTIVE')
    assert e[Supervised.NAVIGATION] and not e[Supervised.POSITION] and e[Supervised.PLANT]
    assert not expected_streams(en, 'POSITION:HOLD')[Supervised.NAVIGATION]
    assert expected_streams({'looping': True}, 'LOOPING:SPINNING')[Supervised.LOOPING]
    assert not expected_streams({'looping': True}, 'LOOPING:ARMING')[Supervised.LOOPING]


def test_monitor_sim_time_rule_and_return():
    lim = STREAM_LIMITS[Supervised.HEIGHT]
    mon = StreamMonitor()
    mon.expect({Supervised.HEIGHT: True}, 0.0, 100.0)
    for k in range(10):
        mon.sample(Supervised.HEIGHT, 0.01 * k, 100.0 + 0.01 * k)
        assert mon.check(0.01 * k, 100.0 + 0.01 * k) == []
    # the stream stops after t = 0.09: lost once timeout_sim_s of sim time has passed (the wall
    # clock runs with it, below its own limit)
    t_lost = 0.09 + lim.timeout_sim_s
    assert mon.check(t_lost - 0.005, 100.0 + 0.09 + 0.3 * lim.timeout_wall_s) == []
    lost = mon.check(t_lost + 0.005, 100.0 + 0.09 + 0.4 * lim.timeout_wall_s)
    assert [n for n, _ in lost] == [Supervised.HEIGHT] and 'sim time' in lost[0][1]
    assert mon.check(t_lost + 0.1, 100.0 + 0.09 + 0.5 * lim.timeout_wall_s) == []   # once
    assert mon.sample(Supervised.HEIGHT, t_lost + 0.2, 101.0) is True    # back


def test_monitor_wall_rule_needs_sim_time_to_advance():
    lim = STREAM_LIMITS[Supervised.ANGLE]
    mon = StreamMonitor()
    mon.expect({Supervised.ANGLE: True}, 1.0, 10.0)
    mon.sample(Supervised.ANGLE, 1.0, 10.0)
    # the whole graph stalls (no clock advance): never taken for a dead node
    assert mon.check(1.0, 10.0 + 5 * lim.timeout_wall_s) == []
    # a lockstepped plant crawls 2 ms per 20 ms of wall time without its angle layer: the wall
    # limit with min_sim_s of sim time is a loss, well before timeout_sim_s of sim
    assert mon.check(1.0 + lim.min_sim_s / 2, 10.0 + 1.5 * lim.timeout_wall_s) == []
    sim = 1.0 + (lim.timeout_wall_s / 0.02) * 0.002          # what the crawl gives
    assert sim - 1.0 < lim.timeout_sim_s
    lost = mon.check(sim, 10.0 + lim.timeout_wall_s + 0.01)
    assert [n for n, _ in lost] == [Supervised.ANGLE] and 'wall time' in lost[0][1]


@pytest.mark.parametrize('layer', [Supervised.HEIGHT, Supervised.POSITION,
                                   Supervised.NAVIGATION])
def test_an_outer_layer_starved_by_the_machine_is_not_lost(layer):
    """Seen in a burner run of the suite: height and position silent for 181 / 276 ms of wall
    time while the plant (lockstepped on the angle layer only) advanced 20 ms of sim time. A
    dead outer layer does not slow sim time, so for them only the sim rule counts."""
    lim = STREAM_LIMITS[layer]
    mon = StreamMonitor()
    mon.expect({layer: True}, 10.0, 50.0)
    mon.sample(layer, 10.0, 50.0)
    assert mon.check(10.02, 50.0 + 0.276) == []          # 20 ms sim, 276 ms wall: alive
    assert mon.check(10.0 + lim.timeout_sim_s - 0.001, 50.0 + 5.0) == []
    lost = mon.check(10.0 + lim.timeout_sim_s + 0.001, 50.0 + 5.0)   # then the sim rule
    assert [n for n, _ in lost] == [layer]


def test_a_newly_expected_stream_gets_its_full_timeout():
    lim = STREAM_LIMITS[Supervised.POSITION]
    mon = StreamMonitor()
    mon.expect({Supervised.POSITION: False}, 0.0, 0.0)
    mon.expect({Supervised.POSITION: True}, 5.0, 5.0)    # enabled now, no sample yet
    t = 5.0 + lim.timeout_sim_s
    assert mon.check(t - 0.01, 5.0 + lim.lag_wall_s + 0.01) == []
    # sim time alone is not enough: a node a few frames late on a loaded machine is not dead
    assert mon.check(t + 0.01, 5.0 + lim.lag_wall_s - 0.01) == []
    assert [n for n, _ in mon.check(t + 0.01, 5.0 + lim.lag_wall_s + 0.01)] == \
        [Supervised.POSITION]


# ---------------------------------------------------------------------- the twin
def _fly(node, restart=None, joystick=None, t_end=25.0):
    from quad_navigation.core import batch_mission as bm
    from quad_plant.core.params import os4_params
    m = bm.MissionRunner(os4_params(), [], joystick=joystick, initial_position_m=(0, 0, 3.0),
                         faults=[(5.0, node, restart)])
    m.run_until(t_end)
    return m, m.runner.log()


def _safe(b, t0=5.0):
    """No crash: never at the ground faster than 1 m/s, tilt < 30 deg."""
    j = b.t_s >= t0
    z, vz = b.position_m[j, 2], b.velocity_m_s[j, 2]
    assert not np.any((z <= 0.01) & (vz < -1.0)), float(vz[z <= 0.01].min())
    assert np.degrees(np.max(np.abs(b.euler_rad[j, :2]))) < 30.0


def _labels(m):
    return [label for _, label in m.mode_labels]


@pytest.fixture(scope='module')
def position_lost_and_back():
    return _fly('position', restart=9.0)


def test_position_lost_is_detected_and_held_level(position_lost_and_back):
    m, b = position_lost_and_back
    (t, node, _), = m.losses
    assert node == 'position' and t - 5.0 <= 0.1
    assert _labels(m)[:3] == ['POSITION:HOLD', 'POSITION:DEGRADED', 'POSITION:HOLD']
    j = (b.t_s >= 5.0) & (b.t_s < 9.0)
    assert np.max(np.abs(b.position_m[j, 2] - 3.0)) < 0.05          # the height layer holds
    assert np.max(np.hypot(*b.position_m[j, :2].T)) < 0.1             # braked and level
    _safe(b)


def test_position_back_rejoins_without_a_jump(position_lost_and_back):
    m, b = position_lost_and_back
    j = b.t_s >= 9.0
    p = b.position_m
    assert np.max(p[j, 2]) - p[np.argmax(j), 2] < 0.05          # no uncommanded climb
    assert np.max(np.linalg.norm(p[j] - p[np.argmax(j)], axis=1)) < 0.1


def test_position_not_back_lands_after_the_timeout():
    m, b = _fly('position')
    assert _labels(m) == ['POSITION:HOLD', 'POSITION:DEGRADED', 'LANDING:DEGRADED', 'LANDED']
    t_land = [t for t, label in m.mode_labels if label == 'LANDING:DEGRADED'][0]
    assert t_land == pytest.approx(m.losses[0][0] + 10.0, abs=0.05)
    _safe(b)


def test_height_lost_gives_a_controlled_descent():
    m, b = _fly('height')
    assert m.losses[0][1] == 'height' and m.losses[0][0] - 5.0 <= 0.1
    # held at once (the collective), confirmed after loss_confirm_s: the controlled descent
    assert _labels(m) == ['POSITION:HOLD', 'POSITION:HEIGHT_LOST', 'LANDING:HEIGHT_LOST',
                          'LANDED']
    t_hold, t_land = [t for t, label in m.mode_labels if 'HEIGHT_LOST' in label]
    assert t_land - t_hold == pytest.approx(0.5, abs=0.03)
    j = (b.t_s >= t_hold) & (b.t_s < t_land)
    assert np.ptp(b.position_m[j, 2]) < 0.05                 # the hold holds
    _safe(b)
    assert b.position_m[-1, 2] < 0.05


def test_navigation_lost_in_fly_by_wire_holds_the_position():
    from quad_navigation.core.fly_by_wire import StickInput
    m, b = _fly('navigation', joystick=lambda t: StickInput(x=0.5) if 2.0 <= t < 30 else None,
                t_end=15.0)
    assert m.losses[0][1] == 'navigation'
    assert _labels(m) == ['POSITION:HOLD', 'FLY_BY_WIRE:ACTIVE', 'FLY_BY_WIRE:NAVIGATION_LOST',
                          'POSITION:NAVIGATION_LOST']
    p = b.position_m
    j = b.t_s >= 10.0
    assert np.max(np.linalg.norm(p[j] - p[-1], axis=1)) < 0.05      # stopped and held
    _safe(b)


# ---------------------------------------------------------------------- the estimator
def _fly_on_estimator(restart=None, joystick=None, t_end=25.0):
    """The twin on the sensors and the state estimator; the position sensor's stream is lost
    at 5 s (the plant node's sensors.position_stream false) and, if given, back at restart."""
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.estimator import EstimatorConfig, StateEstimator
    from quad_plant.core.params import os4_params
    from quad_plant.core.sensors import SensorSuiteConfig
    sensors = SensorSuiteConfig(seed=2)
    est = StateEstimator(EstimatorConfig.from_sensors(sensors))
    m = bm.MissionRunner(os4_params(), [], joystick=joystick, initial_position_m=(0, 0, 3.0),
                         faults=[(5.0, bm.POSITION_SENSOR, restart)], sensors=sensors,
                         estimator=est)
    m.run_until(t_end)
    return m, m.runner.log()


def test_position_fixes_lost_lands_level_on_the_imu_and_the_barometer():
    m, b = _fly_on_estimator(t_end=25.0)
    (t_lost, node, why), = m.losses
    timeout = m.runner.estimator.config.position_timeout_s
    assert node == 'estimator' and 'STALE' in why
    assert 5.0 + timeout - 0.01 <= t_lost <= 5.0 + timeout + 0.03
    assert _labels(m) == ['POSITION:HOLD', 'POSITION:DEGRADED', 'LANDING:DEGRADED', 'LANDED']
    t_land = [t for t, label in m.mode_labels if label == 'LANDING:DEGRADED'][0]
    assert t_land == pytest.approx(t_lost + 10.0, abs=0.05)
    j = (b.t_s >= 5.0) & (b.t_s < t_land)
    assert np.max(np.abs(b.position_m[j, 2] - 3.0)) < 0.1     # the barometer holds the height
    p5 = b.position_m[int(np.searchsorted(b.t_s, 5.0)), :2]
    drift = np.linalg.norm(b.position_m[j, :2] - p5, axis=1).max()
    assert 0.05 < drift < 1.0      # braked level on the estimate: it drifts, slowly
    _safe(b)
    assert b.position_m[-1, 2] < 0.05


def test_position_fixes_back_hold_where_the_vehicle_is():
    m, b = _fly_on_estimator(restart=9.0, t_end=14.0)
    assert _labels(m) == ['POSITION:HOLD', 'POSITION:DEGRADED', 'POSITION:HOLD']
    p, k5, k9 = b.position_m, int(np.searchsorted(b.t_s, 5.0)), int(np.searchsorted(b.t_s, 9.0))
    # it stops where the fixes found it (braking from the drift's 0.06 m/s), not back home
    assert np.max(np.linalg.norm(p[k9:] - p[k9], axis=1)) < 0.15
    assert np.linalg.norm(p[-1, :2] - p[k5, :2]) > 0.15
    assert np.max(np.abs(p[k9:, 2] - 3.0)) < 0.05
    _safe(b)


def test_position_fixes_lost_in_fly_by_wire_stop_the_pilot_and_hold():
    from quad_navigation.core.fly_by_wire import StickInput
    m, b = _fly_on_estimator(joystick=lambda t: StickInput(x=0.5) if 2.0 <= t < 30 else None,
                             t_end=9.0)
    assert _labels(m) == ['POSITION:HOLD', 'FLY_BY_WIRE:ACTIVE', 'FLY_BY_WIRE:ESTIMATOR_LOST',
                          'POSITION:DEGRADED']
    t_lost = m.losses[0][0]
    t_hold = [t for t, label in m.mode_labels if label == 'POSITION:DEGRADED'][0]
    assert t_hold - t_lost == pytest.approx(m.executive.cfg.loss_confirm_s, abs=0.03)
    en = m.executive.enables()
    assert not en['position'] and not en['navigation'] and en['height'] and en['angle']
    v = np.hypot(*b.velocity_m_s[b.t_s >= 8.0, :2].T)
    assert v.max() < 0.2            # the pilot's 0.5 stick no longer flies it: braked
    _safe(b)


def test_angle_lost_without_a_standby_is_a_named_failsafe():
    m, b = _fly('angle', t_end=8.0)
    assert m.losses[0][1] == 'angle' and m.losses[0][0] - 5.0 <= 0.1
    assert 'FAILSAFE:ANGLE_LOST' in _labels(m)
    assert any('angle lost' in str(e[4]) or e[4] == 'angle' for e in m.events
               if e[1] == 'supervision')
    assert math.isfinite(b.position_m[-1, 2])


def test_executive_restarted_mid_air_holds_where_the_vehicle_is():
    """The executive dies in a goal and comes back 2 s later: the layers fly on (last enables,
    last reference); the new executive starts in POSITION:HOLD at the current pose (never
    LANDED, never a disable)."""
    from quad_navigation.core import batch_mission as bm
    from quad_navigation.core.batch_mission import TimetableEntry
    from quad_navigation.core.executive import PositionRequest
    from quad_plant.core.params import os4_params
    m = bm.MissionRunner(os4_params(), [TimetableEntry(1.0, 'goal', {'request': PositionRequest(2.0, 0.0, 3.0, 0.0)})],
                         initial_position_m=(0, 0, 3.0), faults=[(3.0, 'executive', 5.0)])
    m.run_until(12.0)
    b = m.runner.log()
    labels = _labels(m)
    assert 'LANDED' not in labels and labels[-1] == 'POSITION:HOLD'
    k = int(np.searchsorted(b.t_s, 5.0))
    p5 = b.position_m[k]
    j = b.t_s >= 5.0
    assert np.max(np.linalg.norm(b.position_m[j] - p5, axis=1)) < 0.3   # held where it was
    assert np.max(np.abs(b.position_m[b.t_s >= 1.0, 2] - 3.0)) < 0.3
    _safe(b, 1.0)


def test_a_node_only_late_resumes_without_the_full_response():
    """A stream missing for less than loss_confirm_s (a node answering late on a loaded
    machine): the executive holds the collective meanwhile and the mission is not touched."""
    m, b = _fly('height', restart=5.3, t_end=8.0)
    assert m.losses and m.losses[0][1] == 'height'
    labels = _labels(m)
    assert labels == ['POSITION:HOLD', 'POSITION:HEIGHT_LOST', 'POSITION:HOLD'], labels
    j = b.t_s >= 5.0
    assert np.max(np.abs(b.position_m[j, 2] - 3.0)) < 0.05


def test_docs_carry_the_fault_table_as_the_code_has_it():
    from pathlib import Path
    from quad_navigation.core.supervision import fault_table_markdown
    doc = (Path(__file__).resolve().parents[3] / 'docs' / 'executive.md').read_text()
    start = doc.index('checks it -->\n') + len('checks it -->\n')
    end = doc.index('\n<!-- end of the fault table -->')
    assert doc[start:end] == fault_table_markdown(), \
        'docs/executive.md: regenerate the fault table (fault_table_markdown())'
