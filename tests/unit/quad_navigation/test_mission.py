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


def test_prepare_mission_workspace_limit():
    plain = prepare_mission(SQUARE)
    assert plain.workspace_m is None and np.max(np.abs(plain.reference_xy)) > 6.8
    m = prepare_mission(SQUARE, workspace_limit_m=5.25)
    assert np.max(np.abs(m.lqt.reference)) <= 5.25       # every sample the LQT sees
    np.testing.assert_allclose(m.waypoints, SQUARE)
    star = prepare_mission(SQUARE, MissionVariant.LQT_STAR, workspace_limit_m=5.25)
    assert np.max(np.abs(star.lqt.reference)) <= 5.0 + 1e-12
    with pytest.raises(ValueError, match='workspace'):     # refused, with the reason
        prepare_mission(SQUARE, workspace_limit_m=5.0)
    with pytest.raises(ValueError, match='outside the workspace'):
        prepare_mission(SQUARE, MissionVariant.LQT_STAR, workspace_limit_m=4.0)


def _fly_double_integrator(mission, disturbance_m_s2=0.0, extra_steps=0):
    """LQT on the ZOH double integrator with a constant acceleration disturbance (the pitch
    torque of a rotor imbalance, seen through a P-P angle loop, acts like one); returns
    (positions (n, 2), commands (n, 2) [deg], done flags)."""
    tracker = MissionTracker(mission, t_start_s=0.0)
    a_d, b_d = double_integrator_zoh()
    dist = np.array([disturbance_m_s2 * 0.5e-4, disturbance_m_s2 * 0.01])
    x = np.zeros((2, 2))
    pos, us, done = [], [], []
    for k in range(mission.lqt.horizon + extra_steps):
        cmd = tracker.update(k * 0.01, x[:, 0], x[:, 1], 0.0)
        u = np.array(cmd.u_deg)
        pos.append(x[:, 0].copy())
        us.append(u)
        done.append(cmd.done)
        x = x @ a_d.T + u[:, None] * b_d[None, :] + dist[None, :]
    return np.array(pos), np.array(us), np.array(done)


def test_handover_before_the_gain_fade():
    from quad_navigation.core.lqt import steady_state_gain
    base = prepare_mission(SQUARE)
    m = prepare_mission(SQUARE, handover=True)
    assert base.handover_step is None and base.handover_s is None
    lqt = m.lqt
    h = m.handover_step
    # inside the hold, before the end of the horizon
    assert lqt.n_reference <= h < lqt.horizon
    assert m.handover_s == pytest.approx(h * lqt.ts_s)
    # at the handover the gains are still within 5 % of the steady state, and they fall
    # below half of it before the end: that is the fade the handover avoids
    k_ss = steady_state_gain(m.lqt.axes[0].q, m.lqt.axes[0].r)
    g = lqt.axes[0].gains
    assert np.all(np.abs(g[:h] / k_ss - 1.0) <= 0.05)
    assert np.all(g[-1] < 0.5 * k_ss)
    # the tracker reports done exactly from the handover step on
    _, _, done = _fly_double_integrator(m)
    assert not done[:h].any() and done[h:].all()
    _, _, done = _fly_double_integrator(base)
    assert not done.any()          # the old behaviour: done only after the horizon


def test_without_handover_a_steady_disturbance_drifts_at_the_end():
    """With a constant disturbance the LQT holds a steady offset (the plateau); the fading
    gains let the vehicle drift in the last seconds. Until the handover step there is none."""
    m = prepare_mission(SQUARE, handover=True)
    h = m.handover_step
    pos, us, _ = _fly_double_integrator(m, disturbance_m_s2=-0.7)
    plateau = pos[h - 100:h, 0].mean()
    assert plateau < -0.3                                    # a real steady offset
    assert np.ptp(pos[h - 100:h, 0]) < 0.01                  # and it is steady
    assert abs(us[h - 1, 0]) > 2.0                           # held by a steady command
    drift = pos[-1, 0] - plateau
    assert drift < 0.3 * plateau                              # after the fade it drifts away
    assert abs(us[-1, 0]) < 0.1 * abs(us[h - 1, 0])          # because the command fades
