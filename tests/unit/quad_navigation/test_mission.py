"""Mission glue: prepare_mission (LQT / LQT*), the yaw rotation, the online tracker."""

import math

import numpy as np
import pytest

from quad_navigation.core.lqt import double_integrator_zoh
from quad_navigation.core.mission import (
    MissionTracker, MissionVariant, PositionWaypointStepper, lqt_to_attitude, prepare_mission)

SQUARE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


def test_prepare_mission_variants():
    lqt = prepare_mission(SQUARE, MissionVariant.LQT)
    star = prepare_mission(SQUARE, MissionVariant.LQT_STAR)
    # MODEL_SPEC 9.3: T = 19.5 s for the Ho-Cook plan (v_max 2, a_max 0.5, no refinement); the
    # spec gives it to 0.1 s, so +-0.05 s is its tolerance (measured 19.54 s)
    assert lqt.reference_duration_s == pytest.approx(19.5, abs=0.05)
    assert star.reference_duration_s == pytest.approx(7.5, abs=1e-9)
    assert lqt.duration_s == pytest.approx(lqt.reference_duration_s + 8.0, abs=0.011)
    path = lqt.planned_path()
    np.testing.assert_allclose(path[0], SQUARE[0], atol=1e-12)
    np.testing.assert_allclose(path[-1], SQUARE[-1], atol=1e-12)
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 0.25
    with pytest.raises(ValueError):
        prepare_mission(np.zeros((3, 3)))


@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.0, math.pi])
def test_lqt_to_attitude_rotation_matches_section_6_6(yaw):
    roll, pitch = lqt_to_attitude([3.0, -2.0], yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    assert pitch == pytest.approx(math.radians(c * 3.0 - s * 2.0), abs=1e-12)
    assert roll == pytest.approx(-math.radians(-s * 3.0 - c * 2.0), abs=1e-12)
    roll, pitch = lqt_to_attitude([30.0, 0.0], 0.0)
    assert pitch == pytest.approx(math.radians(8.0)) and roll == 0.0


def test_tracker_closed_loop_on_double_integrator_reaches_waypoints():
    mission = prepare_mission(SQUARE, MissionVariant.LQT)
    tracker = MissionTracker(mission, t_start_s=10.0)
    a_d, b_d = double_integrator_zoh()
    x = np.zeros((2, 2))
    path = []
    t = 10.0
    cmd = None
    while True:
        cmd = tracker.update(t, x[:, 0], x[:, 1], 0.0)
        if cmd.done:
            break
        u = np.array(cmd.u_deg)
        # yaw 0: u_x -> pitch, u_y -> -roll (angle loop assumed ideal, deg)
        np.testing.assert_allclose([math.degrees(cmd.pitch_ref_rad),
                                    -math.degrees(cmd.roll_ref_rad)], u, atol=1e-12)
        x = x @ a_d.T + u[:, None] * b_d[None, :]
        path.append(x[:, 0].copy())
        t += 0.01
    path = np.array(path)
    assert tracker.saturated_steps == 0
    assert tracker.steps == mission.lqt.horizon + 1
    for wp in SQUARE:
        assert np.min(np.linalg.norm(path - wp, axis=1)) < 0.25
    np.testing.assert_allclose(path[-1], SQUARE[-1], atol=0.05)


def test_position_waypoint_stepper():
    st = PositionWaypointStepper(SQUARE[1:])
    np.testing.assert_allclose(st.update([0, 0, 5], [0, 0, 0]), [5.0, 0.0])
    np.testing.assert_allclose(st.update([4.95, 0, 5], [0.5, 0, 0]), [5.0, 0.0])   # too fast
    np.testing.assert_allclose(st.update([4.95, 0, 5], [0.1, 0, 0]), [5.0, 5.0])
    st.update([5.0, 5.0, 5], [0, 0, 0])
    assert st.update([0.0, 5.0, 5], [0, 0, 0]) is None and st.done
