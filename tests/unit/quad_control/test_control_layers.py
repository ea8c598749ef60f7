"""Angle, height and position layer classes on synthetic inputs (no plant)."""
import math

import numpy as np
import pytest

from quad_control.core.angle import AngleController, safe_descent_voltages, wrap_angle
from quad_control.core.height import HeightAutomaton, HeightState
from quad_control.core.mixer import Mixer
from quad_control.core.position import PositionPDT1, rotate_world_command

DEG = math.pi / 180.0


@pytest.fixture
def angle(os4, os4_design):
    return AngleController(os4_design.angle, Mixer(os4))


@pytest.fixture
def height(os4, os4_design):
    return HeightAutomaton(os4_design.height, Mixer(os4).characteristic, tilt_compensation=False)


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-0.2 - 4 * math.pi) == pytest.approx(-0.2)


def test_angle_refs_clamped(angle, os4_design):
    g = os4_design.angle
    angle.torque_commands(0, 0, 0, (0, 0, 0), 20 * DEG, -20 * DEG, 0.0)
    assert angle.ref_clamped
    assert angle.last_refs_rad[:2] == pytest.approx((8 * DEG, -8 * DEG))
    u_phi, u_theta, _ = angle.torque_commands(0, 0, 0, (0, 0, 0), 5 * DEG, 0.0, 0.0)
    assert u_phi == pytest.approx(g.k_rate_roll_v_per_rad_s * g.k_angle_roll_per_s * 5 * DEG)
    assert u_theta == 0.0 and not angle.ref_clamped


def test_yaw_error_wrapped_and_limited(angle, os4_design):
    g = os4_design.angle
    # reference just across +-pi: the short way is -0.2 rad
    _, _, u = angle.torque_commands(0, 0, -math.pi + 0.1, (0, 0, 0), 0, 0, math.pi - 0.1)
    assert u == pytest.approx(g.k_rate_yaw_v_per_rad_s * g.k_angle_yaw_per_s * -0.2)
    _, _, u = angle.torque_commands(0, 0, 0.0, (0, 0, 0), 0, 0, 3.0)  # rate ref limited to 1
    assert u == pytest.approx(min(2.0, g.k_rate_yaw_v_per_rad_s * 1.0))
    _, _, u = angle.torque_commands(0, 0, 0.0, (0, 0, -5.0), 0, 0, 3.0)
    assert u == pytest.approx(2.0)


def test_safe_descent(os4, angle):
    mg = os4.mass_kg * os4.gravity_m_s2
    v = safe_descent_voltages(angle.mixer, mg, 0.9)
    assert np.ptp(v) == 0.0
    assert 4 * angle.mixer.characteristic.thrust(v[0]) == pytest.approx(0.9 * mg, rel=1e-3)
    res = angle.level_descent(0.1, -0.05, 0.3, (0, 0, 0), mg)
    assert angle.last_refs_rad == (0.0, 0.0, 0.3)
    assert res.u_roll_v < 0.0 and res.u_pitch_v > 0.0  # back to level
    with pytest.raises(ValueError):
        safe_descent_voltages(angle.mixer, mg, 1.5)


def test_height_first_reference_is_a_change(height):
    out = height.update(0.0, 2.0, 1.0, 0.0)
    assert out.state is HeightState.CHANGE
    assert height.transitions[0][1:3] == ('IDLE', 'CHANGE')
    # P saturated: u_z = u_H + sat, the motors at the limit
    assert out.voltage_v == pytest.approx(height.gains.u_max_v, abs=0.02)


def test_height_transitions_and_integrator(height):
    g = height.gains
    height.update(0.0, 2.0, 1.0, 0.0)
    height.update(0.01, 2.0, 1.5, 1.0)
    assert height.state is HeightState.CHANGE and height.integrator_v == 0.0  # frozen
    height.update(0.02, 2.0, 1.8, 1.0)          # |e| = 0.2 < e1
    assert height.state is HeightState.SETTLE
    i0 = height.integrator_v
    height.update(0.03, 2.0, 1.8, 0.5)
    assert height.integrator_v > i0            # integrates in SETTLE
    t = 0.04
    n = 0
    while height.state is HeightState.SETTLE:  # inside the band, still: dwell 0.5 s
        height.update(t, 2.0, 1.97, 0.0)
        t += 0.01
        n += 1
    assert height.state is HeightState.HOVER
    assert n == pytest.approx(g.hover_dwell_s / 0.01, abs=1)
    i_h = height.integrator_v
    height.update(t, 2.0, 1.9, 0.0)            # |e| 0.1: hysteresis keeps HOVER, I frozen
    assert height.state is HeightState.HOVER and height.integrator_v == i_h
    height.update(t + 0.01, 2.0, 1.8, 0.0)     # |e| 0.2 > 0.15: disturbance
    assert height.state is HeightState.SETTLE
    height.update(t + 0.02, 2.01, 1.8, 0.0)    # 1 cm reference move is not a change
    assert height.state is HeightState.SETTLE
    i_s = height.integrator_v
    height.update(t + 0.03, 3.0, 1.8, 0.0)     # new reference: CHANGE, I kept (never reset)
    assert height.state is HeightState.CHANGE and height.integrator_v == i_s != 0.0
    names = [tr[2] for tr in height.transitions]
    assert names == ['CHANGE', 'SETTLE', 'HOVER', 'SETTLE', 'CHANGE']


def test_height_small_change_goes_to_settle(height):
    height.update(0.0, 1.0, 0.9, 0.0)
    assert height.state is HeightState.SETTLE


def test_height_tilt_compensation(os4, os4_design):
    ch = Mixer(os4).characteristic
    a = HeightAutomaton(os4_design.height, ch, tilt_compensation=True)
    b = HeightAutomaton(os4_design.height, ch, tilt_compensation=False)
    ta = a.update(0.0, 1.0, 1.0, 0.0, 8 * DEG, 0.0).thrust_n
    tb = b.update(0.0, 1.0, 1.0, 0.0, 8 * DEG, 0.0).thrust_n
    assert ta == pytest.approx(tb / math.cos(8 * DEG))
    assert tb == pytest.approx(os4.mass_kg * os4.gravity_m_s2, rel=2e-3)  # feed-forward u_H


def test_position_d_on_measurement_and_clamp(os4_design):
    g = os4_design.position
    p = PositionPDT1(g)
    out = p.update(0.0, 0.0, 0.0, 0.5, 0.0, 0.3)
    assert out.pitch_ref_rad == pytest.approx(g.k_p_rad_per_m * 0.5)  # no derivative kick
    assert out.roll_ref_rad == 0.0 and out.yaw_ref_rad == 0.3
    out = p.update(0.0, 0.0, 0.0, 10.0, -10.0, 0.0)
    assert out.pitch_ref_rad == pytest.approx(8 * DEG)
    assert out.roll_ref_rad == pytest.approx(8 * DEG)
    assert out.saturated


def test_position_derivative_acts_on_motion(os4_design):
    g = os4_design.position
    p = PositionPDT1(g)
    v = 0.5
    for k in range(1000):  # constant speed: the filter settles to x - T_F v
        out = p.update(v * k * 0.01, 0.0, 0.0, 100.0, 0.0, 0.0)
    x = v * 999 * 0.01
    # ramp-invariant filter: exactly the continuous K_P (r - x - (T_D - T_F) xdot) on a ramp
    want = g.k_p_rad_per_m * (100.0 - x - (g.t_d_s - g.t_f_s) * v)
    assert out.a_x_rad == pytest.approx(want, rel=1e-6)


def test_position_outputs_rotated_by_yaw(os4_design):
    g = os4_design.position
    p = PositionPDT1(g)
    out = p.update(0.0, 0.0, math.pi / 2, 0.5, 0.0, math.pi / 2)
    # yaw 90 deg: world +x is body -y; +roll accelerates towards -y_B
    assert out.pitch_ref_rad == pytest.approx(0.0, abs=1e-12)
    assert out.roll_ref_rad == pytest.approx(g.k_p_rad_per_m * 0.5)


@pytest.mark.parametrize('yaw', [0.0, 0.7, math.pi / 2, -2.5])
def test_rotate_world_command_inverts_small_angle_dynamics(yaw):
    # xddot_w = g (c theta + s phi), yddot_w = g (s theta - c phi) at small angles: the rotated
    # refs must produce the commanded world acceleration direction
    ax, ay = 0.05, -0.03
    phi, theta, sat = rotate_world_command(ax, ay, yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    assert c * theta + s * phi == pytest.approx(ax)
    assert s * theta - c * phi == pytest.approx(ay)
    assert not sat
    assert rotate_world_command(1.0, 0.0, yaw)[2]


def test_height_change_law_pure_p_drops_only_the_speed_feedback(os4, os4_design):
    """ChangeLaw.PURE_P (the paper's saturating P) = the default CHANGE law without -K_dc zdot;
    the other states are unchanged."""
    from quad_control.core.height import ChangeLaw
    ch = Mixer(os4).characteristic
    g = os4_design.height
    ours = HeightAutomaton(g, ch, tilt_compensation=False)
    paper = HeightAutomaton(g, ch, tilt_compensation=False, change_law=ChangeLaw.PURE_P)
    assert ours.change_law is ChangeLaw.SPEED_FEEDBACK
    # climbing at 1.5 m/s with 0.5 m to go: CHANGE in both
    a = ours.update(0.0, 5.5, 5.0, 1.5)
    b = paper.update(0.0, 5.5, 5.0, 1.5)
    assert a.state is b.state is HeightState.CHANGE
    sat_p = min(g.k_p1_v_per_m * 0.5, g.change_sat_v)
    assert b.voltage_v == pytest.approx(min(g.hover_voltage_v + sat_p, g.u_max_v), abs=1e-12)
    assert a.voltage_v == pytest.approx(g.hover_voltage_v + sat_p - g.k_dc_v_per_m_s * 1.5,
                                        abs=1e-12)
    assert b.voltage_v - a.voltage_v > 4.0       # the speed feedback takes the motors off
    # SETTLE is the same law in both
    a = ours.update(0.01, 5.5, 5.3, 1.0)
    b = paper.update(0.01, 5.5, 5.3, 1.0)
    assert a.state is b.state is HeightState.SETTLE
    assert a.voltage_v == pytest.approx(b.voltage_v, abs=1e-12)
    with pytest.raises(ValueError):
        HeightAutomaton(g, ch, change_law='bang')
