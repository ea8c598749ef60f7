"""LQT: MODEL_SPEC U5 (recursion == batch least squares), section 8.3 gains, tracking on the
linear double integrator, clamp reporting, Bryson weights and the iteration (11)."""

import numpy as np
import pytest

from quad_navigation.core.hocook import plan_hocook, straight_line_reference
from quad_navigation.core.lqt import (
    TABLE3_P, TABLE3_Q, TABLE3_R, T_U_M_S2_PER_DEG, LqtWeights, SimulationMaxima,
    batch_least_squares_lqt, bryson_weights, closed_loop_natural_frequency,
    double_integrator_zoh, iterate_weights, plan_lqt, plan_lqt_axis, simulate_linear,
    steady_state_gain)

SQUARE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


def _closed_loop_controls(axis_plan, x0):
    a_d, b_d = double_integrator_zoh(axis_plan.ts_s, axis_plan.t_u)
    x = np.array(x0, dtype=float)
    us = []
    for k in range(axis_plan.horizon):
        u = axis_plan.control(k, x)
        us.append(u)
        x = a_d @ x + b_d * u
    return np.array(us)


@pytest.mark.parametrize('axis', [0, 1])
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_u5_recursion_equals_batch_least_squares(axis, seed):
    rng = np.random.default_rng(seed)
    n = 400
    ref = np.cumsum(rng.normal(0.0, 0.05, n + 1)) + rng.normal(0.0, 1.0)
    x0 = rng.normal(0.0, 1.0, 2)
    q, r, p = TABLE3_Q[axis], TABLE3_R[axis], TABLE3_P[axis]
    plan = plan_lqt_axis(ref, q, r, p)
    u_rec = _closed_loop_controls(plan, x0)
    u_ls = batch_least_squares_lqt(ref, x0, q, r, p)
    assert np.max(np.abs(u_rec - u_ls)) < 1e-9


def test_u5_with_large_terminal_weight():
    ref = np.linspace(0.0, 3.0, 301)
    plan = plan_lqt_axis(ref, 0.6569, 0.0328, 50.0)
    u_rec = _closed_loop_controls(plan, [0.5, -0.2])
    u_ls = batch_least_squares_lqt(ref, [0.5, -0.2], 0.6569, 0.0328, 50.0)
    assert np.max(np.abs(u_rec - u_ls)) < 1e-9


def test_steady_state_gain_and_natural_frequency_section_8_3():
    k = steady_state_gain(TABLE3_Q[0], TABLE3_R[0])
    np.testing.assert_allclose(k, [4.45, 7.21], atol=0.01)
    wn, zeta = closed_loop_natural_frequency(k)
    assert wn == pytest.approx(0.875, abs=0.005)
    assert zeta == pytest.approx(0.707, abs=0.005)
    # the finite-horizon gain far from the horizon end equals the DARE gain
    plan = plan_lqt(np.zeros((6000, 1)), q=TABLE3_Q[0], r=TABLE3_R[0], p=TABLE3_P[0])
    np.testing.assert_allclose(plan.axes[0].gains[0], k, rtol=1e-9)


def test_units_u_in_degrees():
    assert T_U_M_S2_PER_DEG == pytest.approx(0.1711, abs=1e-4)
    a_d, b_d = double_integrator_zoh(0.01)
    np.testing.assert_allclose(a_d, [[1.0, 0.01], [0.0, 1.0]])
    np.testing.assert_allclose(b_d, T_U_M_S2_PER_DEG * np.array([5e-5, 0.01]))


def test_horizon_is_reference_plus_hold():
    plan = plan_lqt(np.zeros((500, 2)), hold_s=8.0)
    assert plan.horizon == 500 + 800 - 1
    assert plan.n_reference == 500
    assert plan.duration_s == pytest.approx(12.99)
    with pytest.raises(ValueError):
        plan_lqt(np.zeros((10, 2)), r=(0.0, 0.0))


def test_5m_step_linear_peak_speed_about_2_m_s():
    plan = plan_lqt(np.full((1, 2), 5.0), hold_s=15.0)
    sim = simulate_linear(plan, np.zeros((2, 2)), clamp=False)
    v = sim['x'][:, 0, 1]
    assert np.max(v) == pytest.approx(2.0, abs=0.1)
    assert sim['x'][-1, 0, 0] == pytest.approx(5.0, abs=0.02)
    # a pure double-integrator step with zeta 0.707 overshoots ~4 % at most
    assert np.max(sim['x'][:, 0, 0]) < 5.0 * 1.06


def test_clamp_applied_after_lqt_and_saturation_reported():
    plan = plan_lqt(np.full((1, 2), 5.0))
    c = plan.control(0, np.zeros((2, 2)))
    assert c.saturated
    assert np.all(np.abs(c.u_unclamped_deg) > 8.0)
    np.testing.assert_allclose(c.u_deg, [8.0, 8.0])
    quiet = plan.control(plan.horizon - 1, [[5.0, 0.0], [5.0, 0.0]])
    assert not quiet.saturated
    assert np.all(np.abs(quiet.u_deg) < 1e-6)


def test_lqt_tracks_planned_square_without_saturation():
    traj = plan_hocook(SQUARE)
    _, pos, _, _ = traj.sample(0.01)
    plan = plan_lqt(pos)
    sim = simulate_linear(plan, np.zeros((2, 2)))
    assert not np.any(sim['saturated'])
    assert np.max(np.abs(sim['u_raw_deg'])) < 8.0
    path = sim['x'][:, :, 0]
    for wp in SQUARE:
        assert np.min(np.linalg.norm(path - wp, axis=1)) < 0.25


def test_lqt_star_on_straight_legs_misses_a_corner():
    ref = straight_line_reference(SQUARE, 2.0)
    _, pos, _, _ = ref.sample(0.01)
    plan = plan_lqt(pos)
    sim = simulate_linear(plan, np.zeros((2, 2)))
    path = sim['x'][:, :, 0]
    sat_t = sim['t_s'][:-1][sim['saturated']]
    assert sat_t.size > 0 and sat_t.max() < 2.0          # saturates only at the start
    assert np.min(np.linalg.norm(path - SQUARE[1], axis=1)) > 0.5
    assert np.max(path[:, 0]) < 5.0


def test_only_weight_ratios_matter():
    ref = np.linspace(0.0, 5.0, 300)
    a = plan_lqt_axis(ref, 0.6569, 0.0328, 0.0328)
    b = plan_lqt_axis(ref, 7 * 0.6569, 7 * 0.0328, 7 * 0.0328)
    np.testing.assert_allclose(a.gains, b.gains, rtol=1e-9)
    np.testing.assert_allclose(a.feedforward_deg, b.feedforward_deg, rtol=1e-9, atol=1e-12)


def test_bryson_initial_weights():
    w = bryson_weights()
    assert w.q[0] == pytest.approx(0.190, abs=5e-4)
    assert w.r[0] == pytest.approx(0.125)
    assert w.p == w.q


def _step_simulator(calls):
    def simulate(w):
        calls.append(w)
        plan = plan_lqt(np.full((200, 2), 5.0), q=w.q, r=w.r, p=w.p)
        sim = simulate_linear(plan, np.zeros((2, 2)), clamp=False)
        err = plan.reference - sim['x'][:, :, 0]
        return SimulationMaxima(np.abs(err).max(axis=0), np.abs(sim['u_raw_deg']).max(axis=0),
                                np.abs(err[-1]))
    return simulate


def test_weight_iteration_update_rule_and_convergence():
    calls = []
    res = iterate_weights(_step_simulator(calls))
    assert len(res.history) >= 2
    (w0, m0), (w1, _) = res.history[0], res.history[1]
    np.testing.assert_allclose(w1.q, np.asarray(w0.q) * m0.max_abs_error_m / 5.25, rtol=1e-12)
    np.testing.assert_allclose(w1.r, np.asarray(w0.r) * m0.max_abs_u_deg / 8.0, rtol=1e-12)
    np.testing.assert_allclose(w1.p, np.asarray(w0.p) * m0.final_abs_error_m / 5.25,
                               rtol=1e-12)
    assert res.converged and res.within_limits
    last = res.history[-1][1]
    assert np.all(last.max_abs_u_deg <= 8.0)
    assert np.all(last.max_abs_u_deg > 7.0)        # the iteration uses the authority
    ratios = [w.q[0] / w.r[0] for w, _ in res.history]
    assert np.all(np.diff(ratios) > 0)


def test_weight_iteration_respects_budget():
    calls = []
    res = iterate_weights(_step_simulator(calls), initial=LqtWeights(q=(100.0, 100.0)),
                          max_iter=3)
    assert len(calls) == 3
    assert not res.converged
