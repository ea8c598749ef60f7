"""Ho-Cook planner: MODEL_SPEC U4, limits after time scaling, refinement, section 7 numbers."""

import math

import numpy as np
import pytest

from quad_navigation.core import hocook
from quad_navigation.core.hocook import (
    PlannerError, plan_hocook, polyline_deviation, solve_tridiagonal, straight_line_reference)

SQUARE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


def _random_path(m, d, seed):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-4.0, 4.0, size=(m, d)), axis=0)


CASES = {
    'square': SQUARE,
    'm2_quintic': np.array([[0.0, 0.0], [3.0, 4.0]]),
    'm3_two_quartics': np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]),
    'm4_2d': _random_path(4, 2, 1),
    'm5_3d': _random_path(5, 3, 2),
    'm12_2d': _random_path(12, 2, 3),
    'm30_3d': _random_path(30, 3, 4),
}


def _segment_ends(traj):
    """Left/right limits of pos, vel, acc at every interior knot, from the coefficients."""
    c = traj.coefficients
    t = traj.durations_s
    n = c.shape[0]
    left = [hocook._poly_eval(c[:-1], t[:-1])[i] for i in range(3)]
    right = [hocook._poly_eval(c[1:], np.zeros(n - 1))[i] for i in range(3)]
    return left, right


@pytest.mark.parametrize('name', sorted(set(CASES) - {'m2_quintic'}))
def test_u4_c2_continuity_at_every_knot(name):
    traj = plan_hocook(CASES[name])
    assert traj.coefficients.shape[0] >= 2
    left, right = _segment_ends(traj)
    for k, what in enumerate(('position', 'velocity', 'acceleration')):
        jump = np.max(np.abs(left[k] - right[k]))
        assert jump < 1e-6, f'{what} jump {jump:.3e} at a knot'
    # numerically, through evaluate() on both sides of each knot (finite differences)
    h = 1e-6
    tk = traj.times_s[1:-1]
    _, v_lo, a_lo = traj.evaluate(tk - h)
    _, v_hi, a_hi = traj.evaluate(tk + h)
    assert np.max(np.abs(v_hi - v_lo)) < 1e-4
    assert np.max(np.abs(a_hi - a_lo)) < 1e-4


@pytest.mark.parametrize('name', sorted(CASES))
def test_u4_ends_at_rest_and_every_knot_interpolated(name):
    traj = plan_hocook(CASES[name])
    pos, vel, acc = traj.evaluate(np.array([0.0, traj.duration_s]))
    assert np.max(np.abs(vel)) < 1e-9
    assert np.max(np.abs(acc)) < 1e-9
    knots, _, _ = traj.evaluate(traj.times_s)
    np.testing.assert_allclose(knots, traj.waypoints, atol=1e-9, rtol=0)
    np.testing.assert_allclose(traj.waypoints, CASES[name], atol=0, rtol=0)


@pytest.mark.parametrize('name', sorted(CASES))
@pytest.mark.parametrize('v_max,a_max', [(2.0, 0.5), (2.0, 1.1), (0.5, 2.0)])
def test_limits_respected_after_time_scaling(name, v_max, a_max):
    traj = plan_hocook(CASES[name], v_max=v_max, a_max=a_max)
    t = np.linspace(0.0, traj.duration_s, 20001)
    _, vel, acc = traj.evaluate(t)
    v_peak = np.max(np.linalg.norm(vel, axis=1))
    a_peak = np.max(np.linalg.norm(acc, axis=1))
    assert v_peak <= v_max * (1 + 1e-3)
    assert a_peak <= a_max * (1 + 1e-3)
    # the scaling is tight: one limit is active (time is not wasted)
    assert max(v_peak / v_max, a_peak / a_max) > 0.99


def test_time_scaling_is_uniform_and_chord_proportional():
    traj = plan_hocook(CASES['m12_2d'])
    chords = np.linalg.norm(np.diff(traj.waypoints, axis=0), axis=1)
    np.testing.assert_allclose(traj.durations_s / chords, traj.time_scale / 1.0, rtol=1e-12)


def test_section7_reference_numbers_a_max_1_1():
    traj = plan_hocook(SQUARE, v_nom=1.0, v_max=2.0, a_max=1.1)
    assert traj.waypoints.shape[0] == 4
    assert traj.duration_s == pytest.approx(13.17, abs=0.01)
    assert traj.max_polyline_deviation() == pytest.approx(1.875, abs=0.005)
    assert traj.peak_speed_m_s == pytest.approx(1.98, abs=0.01)
    assert traj.peak_accel_m_s2 == pytest.approx(1.10, abs=0.005)
    assert traj.durations_s[0] == pytest.approx(4.39, abs=0.01)
    np.testing.assert_allclose(traj.knot_velocities[1], [1.709, 0.570], atol=2e-3)
    np.testing.assert_allclose(traj.knot_velocities[2], [-1.709, 0.570], atol=2e-3)
    pos, _, _ = traj.evaluate(np.linspace(0, traj.duration_s, 5001))
    assert np.max(pos[:, 0]) == pytest.approx(6.88, abs=0.01)


def test_section7_reference_numbers_a_max_0_5():
    traj = plan_hocook(SQUARE)          # defaults: v_nom 1, v_max 2, a_max 0.5
    assert traj.waypoints.shape[0] == 4
    assert traj.duration_s == pytest.approx(19.5, abs=0.1)
    assert traj.max_polyline_deviation() == pytest.approx(1.88, abs=0.01)
    assert traj.peak_speed_m_s <= 2.0
    assert traj.peak_accel_m_s2 == pytest.approx(0.5, abs=1e-3)


def test_section7_reference_numbers_refined_eps_0_3():
    traj = plan_hocook(SQUARE, a_max=1.1, refine_eps_m=0.3)
    assert traj.waypoints.shape[0] == 15
    assert traj.duration_s == pytest.approx(31.7, abs=0.05)
    assert traj.max_polyline_deviation() == pytest.approx(0.106, abs=0.002)
    assert traj.peak_speed_m_s == pytest.approx(0.84, abs=0.01)
    assert traj.peak_accel_m_s2 == pytest.approx(1.10, abs=0.005)


def test_refinement_triggers_when_deviation_exceeds_eps():
    plain = plan_hocook(SQUARE)
    refined = plan_hocook(SQUARE, refine_eps_m=0.5)
    assert refined.refinement_rounds >= 1
    assert refined.waypoints.shape[0] > plain.waypoints.shape[0]
    assert refined.max_polyline_deviation() < plain.max_polyline_deviation()
    # the original waypoints are still knots, and still interpolated
    for wp in SQUARE:
        assert np.min(np.linalg.norm(refined.waypoints - wp, axis=1)) < 1e-12
    # after refinement every segment midpoint is within eps of its chord midpoint
    t_mid = refined.times_s[:-1] + 0.5 * refined.durations_s
    mid, _, _ = refined.evaluate(t_mid)
    chord_mid = 0.5 * (refined.waypoints[:-1] + refined.waypoints[1:])
    assert np.max(np.linalg.norm(mid - chord_mid, axis=1)) <= 0.5


def test_refinement_not_triggered_when_path_is_close():
    # The section 7 test compares the spline at the segment's time midpoint with the chord
    # midpoint, so the along-track lag of the quartic end segments counts too: on this
    # straight path it is 0.5625 m on both end segments (and 0 in the middle).
    collinear = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [6.0, 0.0]])
    traj = plan_hocook(collinear, refine_eps_m=0.6)
    assert traj.refinement_rounds == 0
    assert traj.waypoints.shape[0] == 4
    split = plan_hocook(collinear, refine_eps_m=0.55)
    assert split.refinement_rounds >= 1
    assert split.waypoints.shape[0] > 4
    big_eps = plan_hocook(SQUARE, refine_eps_m=5.0)
    assert big_eps.refinement_rounds == 0
    off = plan_hocook(SQUARE, refine_eps_m=None)
    assert off.refinement_rounds == 0


def test_refinement_stops_after_six_rounds():
    traj = plan_hocook(SQUARE, refine_eps_m=1e-4)
    assert traj.refinement_rounds == hocook.MAX_REFINEMENT_ROUNDS


@pytest.mark.parametrize('n, rhs_shape', [(9, (9, 3)), (9, (9,)), (2, (2, 2)), (1, (1, 2))])
def test_tridiagonal_solve_matches_dense_solve(n, rhs_shape):
    rng = np.random.default_rng(7)
    lower, upper = rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    diag = lower + upper + rng.uniform(0.5, 2.0, n)
    rhs = rng.normal(size=rhs_shape)
    dense = np.diag(diag) + np.diag(lower[1:], -1) + np.diag(upper[:-1], 1)
    x = solve_tridiagonal(lower, diag, upper, rhs)
    assert x.shape == rhs.shape
    np.testing.assert_allclose(x, np.linalg.solve(dense, rhs), rtol=1e-12, atol=1e-12)


def test_two_waypoints_give_rest_to_rest_quintic():
    traj = plan_hocook(np.array([[0.0, 0.0], [3.0, 4.0]]), v_max=10.0, a_max=0.5)
    tt = traj.duration_s
    pos, vel, _ = traj.evaluate(0.5 * tt)
    np.testing.assert_allclose(pos, [1.5, 2.0], atol=1e-12)
    assert np.linalg.norm(vel) == pytest.approx(1.875 * 5.0 / tt, rel=1e-9)
    # quintic peak acceleration 10/sqrt(3) * D / T^2 = a_max
    assert 10.0 / np.sqrt(3.0) * 5.0 / tt ** 2 == pytest.approx(0.5, rel=1e-4)


def test_evaluate_is_vectorised_and_clamped_outside():
    traj = plan_hocook(SQUARE)
    ts = np.array([-1.0, 0.3, 7.7, traj.duration_s + 5.0])
    pos, vel, acc = traj.evaluate(ts)
    assert pos.shape == (4, 2)
    for i, t in enumerate(ts):
        p1, v1, a1 = traj.evaluate(float(t))
        np.testing.assert_allclose(p1, pos[i], atol=1e-12)
    np.testing.assert_allclose(pos[0], SQUARE[0])
    np.testing.assert_allclose(pos[-1], SQUARE[-1], atol=1e-12)
    assert np.all(vel[[0, -1]] == 0.0) and np.all(acc[[0, -1]] == 0.0)
    t, p, v, a = traj.sample(0.01)
    assert t[0] == 0.0 and traj.duration_s <= t[-1] < traj.duration_s + 0.01
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-9)
    np.testing.assert_allclose(p[-1], SQUARE[-1], atol=1e-12)
    assert p.shape == (t.size, 2)


def test_straight_line_reference_constant_speed():
    ref = straight_line_reference(SQUARE, speed_m_s=2.0)
    assert ref.duration_s == pytest.approx(7.5)
    pos, vel, _ = ref.evaluate(np.array([1.25, 2.5, 5.0, 6.25]))
    np.testing.assert_allclose(pos, [[2.5, 0.0], [5.0, 0.0], [5.0, 5.0], [2.5, 5.0]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vel[[0, 3]], axis=1), 2.0)
    t, p, _, _ = ref.sample(0.01)
    assert np.max(polyline_deviation(p, SQUARE)) < 1e-12


@pytest.mark.parametrize('bad', [np.zeros((1, 2)), np.zeros((3, 2)), np.zeros(4),
                                 np.array([[0.0, np.nan], [1.0, 1.0]])])
def test_bad_waypoints_raise(bad):
    with pytest.raises(PlannerError):
        plan_hocook(bad)


def test_duplicate_waypoints_are_merged():
    traj = plan_hocook(np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.0], [5.0, 5.0]]))
    assert traj.waypoints.shape[0] == 3


def test_bad_limits_raise():
    with pytest.raises(PlannerError):
        plan_hocook(SQUARE, a_max=0.0)
    with pytest.raises(PlannerError):
        plan_hocook(SQUARE, refine_eps_m=-1.0)


def test_workspace_limit_refines_the_square_inside_table2():
    plain = plan_hocook(SQUARE)
    assert np.max(np.abs(plain.evaluate(np.linspace(0, plain.duration_s, 4000))[0])) > 6.8
    tr = plan_hocook(SQUARE, workspace_limit_m=5.25)
    grid = np.linspace(0.0, tr.duration_s, 20001)
    pos = tr.evaluate(grid)[0]
    assert np.max(np.abs(pos)) <= 5.25 + 1e-6
    assert 1 <= tr.workspace_rounds <= 6 and tr.refinement_rounds == 0
    np.testing.assert_allclose(tr.workspace_m, [[-5.25, 5.25], [-5.25, 5.25]])
    # every requested waypoint is still a knot, in order; the added ones are chord midpoints
    idx = [int(np.argmin(np.linalg.norm(tr.waypoints - w, axis=1))) for w in SQUARE]
    assert idx == sorted(idx)
    np.testing.assert_allclose(tr.waypoints[idx], SQUARE, atol=1e-12)
    assert tr.peak_speed_m_s <= 2.0 + 1e-9 and tr.peak_accel_m_s2 <= 0.5 + 1e-9
    # a box form: the square plus 0.25 m on every side
    box = plan_hocook(SQUARE, workspace_limit_m=[[-0.25, 5.25], [-0.25, 5.25]])
    pb = box.evaluate(np.linspace(0.0, box.duration_s, 20001))[0]
    assert pb.min() >= -0.25 - 1e-6 and pb.max() <= 5.25 + 1e-6
    # a plan already inside is left alone
    inside = plan_hocook(SQUARE, workspace_limit_m=10.0)
    assert inside.workspace_rounds == 0
    np.testing.assert_array_equal(inside.coefficients, plain.coefficients)


def test_workspace_limit_refuses_with_a_reason():
    with pytest.raises(PlannerError, match='waypoint 1 .* outside the workspace'):
        plan_hocook(SQUARE, workspace_limit_m=4.0)
    # waypoints on the edge: the spline must overshoot a corner, refinement cannot remove it
    with pytest.raises(PlannerError, match=r'leaves the workspace .* after 6 refinement'):
        plan_hocook(SQUARE, workspace_limit_m=5.0)
    for bad in (0.0, -1.0, math.nan, [[0.0, 5.0]], [[1.0, 0.0], [0.0, 1.0]]):
        with pytest.raises(PlannerError):
            plan_hocook(SQUARE, workspace_limit_m=bad)
