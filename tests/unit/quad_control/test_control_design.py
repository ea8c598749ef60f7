"""Design module: MODEL_SPEC 9.1 U3, the position 10 % design, the height ITAE gains.

Metrics are measured here independently with python-control step_info on the linear models, so a
wrong gain (or a wrong plant constant) fails these tests.
"""
from dataclasses import replace

import control
import numpy as np
import pytest

from quad_control.core import design as D


def _step_info(num, den, t_end):
    t = np.arange(0.0, t_end, 1e-3)
    return control.step_info(control.tf(num, den), T=t)


def _angle_info(k_plant, tau, kw, ka, d=0.0, b=0.0):
    # cascade on (K + b s)/(s (s + d)(tau s + 1)), closed with python-control's own algebra
    plant = control.tf([b, k_plant], [tau, 1.0 + tau * d, d, 0.0])
    inner = control.feedback(kw * plant * control.tf([1, 0], [1]), 1)  # rate loop on s alpha
    outer = control.feedback(ka * inner * control.tf([1], [1, 0]), 1)
    return control.step_info(control.minreal(outer, verbose=False), T=np.arange(0.0, 5.0, 1e-3))


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
@pytest.mark.parametrize('axis', ['roll', 'pitch'])
def test_u3_linear_angle_loop(request, which, axis):
    d = request.getfixturevalue(which)
    m, a = d.models, d.angle
    ax = getattr(m, axis)
    kw = getattr(a, f'k_rate_{axis}_v_per_rad_s')
    ka = getattr(a, f'k_angle_{axis}_per_s')
    info = _angle_info(ax.gain_rad_s2_per_v, ax.time_constant_s, kw, ka, ax.damping_per_s)
    assert 0.23 <= info['RiseTime'] <= 0.28
    assert 10.0 <= info['Overshoot'] <= 14.0
    # the design's own prediction agrees with the independent measurement
    pred = d.roll_metrics if axis == 'roll' else d.pitch_metrics
    assert pred.rise_time_s == pytest.approx(info['RiseTime'], abs=2e-3)
    assert pred.overshoot_pct == pytest.approx(info['Overshoot'], abs=0.1)


def test_os4_plant_constants_match_spec(os4_design, os4):
    m = os4_design.models
    # the rate damping found by differencing the plant is the rotor heave damping (D^2/2) c_z / I
    assert m.roll_damping_per_s == pytest.approx(
        0.5 * os4.arm_length_m ** 2 * m.heave_damping_n_per_m_s / os4.inertia_xx_kg_m2, rel=0.02)
    assert m.horizontal_drag_per_s > 0.0
    assert m.k_roll_rad_s2_per_v == pytest.approx(44.17, rel=0.01)
    assert m.k_trq_nm_per_v == pytest.approx(0.2751, rel=0.01)
    assert m.motor_time_constant_s == pytest.approx(0.0697, rel=0.02)
    assert m.k_yaw_rad_s2_per_v == pytest.approx(3.55, rel=0.01)
    # the model identified on the nonlinear plant is close to the quasi-static linearisation
    assert m.roll.source == 'identified'
    assert m.roll.gain_rad_s2_per_v == pytest.approx(m.k_roll_rad_s2_per_v, rel=0.05)
    assert m.roll.damping_per_s == pytest.approx(m.roll_damping_per_s, rel=0.15)
    assert m.roll.time_constant_s == pytest.approx(m.motor_time_constant_s, rel=0.1)
    # yaw: the identified zero is the rotor-acceleration reaction 4 J_r dOmega/du / I_zz
    assert m.yaw.zero_gain_rad_s_per_v == pytest.approx(0.775, rel=0.02)
    assert m.yaw.gain_rad_s2_per_v == pytest.approx(m.k_yaw_rad_s2_per_v, rel=0.01)
    assert m.k_z_m_per_v_s == pytest.approx(2.125, rel=0.01)
    assert m.tau_z_s == pytest.approx(0.672, rel=0.01)


def test_os4_angle_gains_near_spec_table(os4):
    # on MODEL_SPEC's undamped model the solve must reproduce the 6.2 table: K_w 0.195, K_a 4.40
    # (0.252 s / 11.9 %) for 0.255 s / 12 %, and the yaw gains 1.25 / 2.125
    a = D.design_angle(D.linear_models(os4, rate_model='spec'), D.DesignTargets())
    assert a.k_rate_roll_v_per_rad_s == pytest.approx(0.195, rel=0.03)
    assert a.k_angle_roll_per_s == pytest.approx(4.40, rel=0.03)
    assert a.k_rate_yaw_v_per_rad_s == pytest.approx(1.25, rel=0.03)
    assert a.k_angle_yaw_per_s == pytest.approx(2.125, rel=0.03)


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
def test_yaw_loop(request, which):
    d = request.getfixturevalue(which)
    m, a = d.models, d.angle
    y = m.yaw
    info = _angle_info(y.gain_rad_s2_per_v, y.time_constant_s, a.k_rate_yaw_v_per_rad_s,
                       a.k_angle_yaw_per_s, y.damping_per_s, y.zero_gain_rad_s_per_v)
    assert info['RiseTime'] == pytest.approx(0.6, abs=0.02)
    assert info['Overshoot'] <= 5.0


def test_spec_gains_are_overdamped_on_the_damped_model(os4_design):
    # why the design keeps d_w: MODEL_SPEC's 0.195 / 4.40 lose the overshoot on the real plant
    m = os4_design.models
    info = _angle_info(m.roll.gain_rad_s2_per_v, m.roll.time_constant_s, 0.195, 4.40,
                       m.roll.damping_per_s)
    assert info['Overshoot'] < 5.0 and info['RiseTime'] > 0.3


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
def test_position_loop_overshoot(request, which):
    d = request.getfixturevalue(which)
    p = d.position
    a, b, c = D.position_closed_loop(d.models, (d.angle.k_rate_pitch_v_per_rad_s,
                                                d.angle.k_angle_pitch_per_s),
                                     p.k_p_rad_per_m, p.t_d_s, p.t_f_s)
    sys_ = control.ss(a, b.reshape(-1, 1), c.reshape(1, -1), 0.0)
    info = control.step_info(sys_, T=np.arange(0.0, 40.0, 1e-3))
    assert 8.0 <= info['Overshoot'] <= 12.0
    assert p.t_f_s == pytest.approx(0.1 * p.t_d_s)
    assert info['SettlingTime'] < 10.0  # the well-damped branch, not the slow-tail one
    # saturated 5 m step on the linear model (U7 bands, predicted)
    pp = d.position_prediction
    assert 5.0 <= pp.saturated_overshoot_pct <= 20.0
    assert pp.saturated_peak_speed_m_s <= 3.0


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
def test_position_d_on_error_would_overshoot_more(request, which):
    # MODEL_SPEC 6.6: with D on the error the PD zero gives >= 27 % for these gains (measured:
    # 40.4 % OS4, 35.5 % Hummingbird), against 10 % with D on the measurement
    d = request.getfixturevalue(which)
    p = d.position
    pm = d.models.pitch
    num_a, den_a = D.angle_closed_loop_tf(pm.gain_rad_s2_per_v, pm.time_constant_s,
                                          d.angle.k_rate_pitch_v_per_rad_s,
                                          d.angle.k_angle_pitch_per_s, pm.damping_per_s)
    g_a = control.tf(num_a, den_a)
    plant = (d.models.gravity_m_s2 * g_a
             * control.tf([1], [1, d.models.horizontal_drag_per_s, 0]))
    pdt1 = p.k_p_rad_per_m * control.tf([p.t_d_s, 1], [p.t_f_s, 1])
    cl = control.feedback(pdt1 * plant, 1)
    info = control.step_info(cl, T=np.arange(0.0, 40.0, 1e-3))
    assert info['Overshoot'] >= 27.0


def test_height_itae_gains_match_spec(os4_design):
    h = os4_design.height
    assert h.hover_voltage_v == pytest.approx(5.209, abs=0.01)
    assert h.k_p2_v_per_m == pytest.approx(6.12, rel=0.01)
    assert h.k_i2_v_per_m_s == pytest.approx(8.53, rel=0.01)
    assert h.k_d_v_per_m_s == pytest.approx(1.19, rel=0.01)
    assert h.k_p3_v_per_m == pytest.approx(1.26, rel=0.01)
    assert h.k_d3_v_per_m_s == pytest.approx(0.415, rel=0.01)
    assert h.k_p1_v_per_m == 20.0
    assert h.change_sat_v == pytest.approx(6.8, abs=0.02)
    assert h.k_dc_v_per_m_s == pytest.approx(3.0, abs=0.1)


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
def test_height_settle_poles_are_itae(request, which):
    # closed loop of SETTLE on z/u = K_z/(s (tau_z s + 1)) has the ITAE characteristic polynomial
    d = request.getfixturevalue(which)
    m, h = d.models, d.height
    kz, tz = m.k_z_m_per_v_s, m.tau_z_s
    # tau s^3 + (1 + K_z K_d) s^2 + K_z K_p s + K_z K_i
    poly = np.array([tz, 1 + kz * h.k_d_v_per_m_s, kz * h.k_p2_v_per_m,
                     kz * h.k_i2_v_per_m_s]) / tz
    w = d.targets.height_omega_settle_rad_s
    np.testing.assert_allclose(poly, [1.0, 1.75 * w, 2.15 * w ** 2, w ** 3], rtol=1e-9)
    poly2 = np.array([tz, 1 + kz * h.k_d3_v_per_m_s, kz * h.k_p3_v_per_m]) / tz
    w = d.targets.height_omega_hover_rad_s
    np.testing.assert_allclose(poly2, [1.0, 1.4 * w, w ** 2], rtol=1e-9)


def test_climb_prediction(os4_design):
    c = os4_design.climb_prediction
    assert c.state_sequence == ('IDLE', 'CHANGE', 'SETTLE', 'HOVER')
    assert c.time_to_settle_s < 5.0
    assert c.overshoot_m < 0.25
    assert c.peak_climb_rate_m_s == pytest.approx(2.0, abs=0.3)


def test_gains_follow_the_parameters(os4):
    # gains are derived: doubling the roll inertia halves K_A, so (undamped model) K_w doubles and
    # K_a is unchanged
    base = D.design_angle(D.linear_models(os4, rate_model='spec'), D.DesignTargets())
    heavy = replace(os4, inertia_xx_kg_m2=2.0 * os4.inertia_xx_kg_m2)
    g = D.design_angle(D.linear_models(heavy, rate_model='spec'), D.DesignTargets())
    assert g.k_rate_roll_v_per_rad_s == pytest.approx(2.0 * base.k_rate_roll_v_per_rad_s, rel=1e-3)
    assert g.k_angle_roll_per_s == pytest.approx(base.k_angle_roll_per_s, rel=1e-3)
    assert g.k_rate_pitch_v_per_rad_s == pytest.approx(base.k_rate_pitch_v_per_rad_s, rel=1e-6)


def test_design_cascade_rejects_impossible_target():
    with pytest.raises(RuntimeError):
        # 20 ms rise time behind a 70 ms motor lag is out of reach of a P-P cascade
        D.design_cascade(44.0, 0.07, 0.02, 12.0)


def test_identified_model_changes_with_the_plant(os4):
    # identification sees the parameters: doubling I_yy halves the pitch gain and its damping
    heavy = replace(os4, inertia_yy_kg_m2=2.0 * os4.inertia_yy_kg_m2)
    m0 = D.linear_models(os4)
    m1 = D.linear_models(heavy)
    assert m1.pitch.gain_rad_s2_per_v == pytest.approx(0.5 * m0.pitch.gain_rad_s2_per_v, rel=0.02)
    assert m1.pitch.damping_per_s == pytest.approx(0.5 * m0.pitch.damping_per_s, rel=0.05)
    assert m1.roll.gain_rad_s2_per_v == pytest.approx(m0.roll.gain_rad_s2_per_v, rel=1e-6)
    with pytest.raises(ValueError):
        D.linear_models(os4, rate_model='guess')


def test_third_vehicle_file_gets_its_own_design_and_hovers():
    """A new vehicle is a new file: the OS4 thesis variant (heavier) designs and flies."""
    from quad_control.core.batch import BatchRunner
    from quad_control.core.design_cache import cached_design
    from quad_plant.core.vehicle_file import load_vehicle
    from quad_plant.core.params import os4_params
    third = load_vehicle('os4_thesis').params
    d3, d0 = cached_design(third), cached_design(os4_params())
    assert d3.height.hover_voltage_v > d0.height.hover_voltage_v + 0.5   # 0.65 vs 0.53 kg
    assert d3.roll_metrics.rise_time_s == pytest.approx(0.255, abs=0.01)
    assert d3.roll_metrics.overshoot_pct == pytest.approx(12.0, abs=1.0)
    r = BatchRunner(third, design=d3, initial_position_m=(0.0, 0.0, 2.0))
    r.set_position_ref(1.0, 0.0, 2.5, 0.0)
    r.run(15.0)
    assert abs(r.state[0] - 1.0) < 0.05 and abs(r.state[2] - 2.5) < 0.1
