"""Hover trim, static characteristic and linearisation: MODEL_SPEC 4.2 (U2)."""
import numpy as np
import pytest

from quad_plant.core.params import VehicleParams
from quad_plant.core.trim import (hover_trim, propulsion_linearization, static_characteristic,
                                  voltage_for_thrust)

TABLE_U = [2.0, 4.0, 5.21, 6.0, 8.0, 10.0, 12.0]
TABLE_OMEGA = [87.3, 162.0, 202.9, 228.2, 288.4, 344.0, 395.8]
TABLE_T = [0.241, 0.828, 1.299, 1.645, 2.627, 3.736, 4.946]


def test_u2_static_characteristic_table(os4):
    om, t = static_characteristic(os4, TABLE_U)
    np.testing.assert_allclose(om, TABLE_OMEGA, rtol=0.02)
    np.testing.assert_allclose(t, TABLE_T, rtol=0.02)
    assert 4 * t[-1] / os4.weight_n == pytest.approx(3.8, abs=0.05)


def test_u2_hover_trim(os4):
    trim = hover_trim(os4)
    assert trim.voltage_v == pytest.approx(5.21, abs=0.05)
    assert trim.voltage_v == pytest.approx(5.209, rel=0.02)
    assert trim.current_a == pytest.approx(1.649, rel=0.02)
    assert trim.omega_rad_s == pytest.approx(202.9, rel=0.02)
    assert 4 * trim.thrust_per_rotor_n == pytest.approx(os4.weight_n, rel=1e-12)


def test_linearization_matches_model_spec(os4):
    lin = propulsion_linearization(os4)
    assert lin.speed_gain_rad_s_per_v == pytest.approx(32.7, rel=0.02)
    assert lin.motor_time_constant_s == pytest.approx(0.070, rel=0.02)
    assert lin.thrust_gain_n_per_v == pytest.approx(0.419, rel=0.02)
    assert lin.drag_torque_gain_nm_per_v == pytest.approx(9.96e-3, rel=0.02)
    assert lin.heave_damping_n_per_m_s == pytest.approx(4 * 0.197, rel=0.02)
    assert lin.k_trq_nm_per_v == pytest.approx(4 * 0.232 / np.sqrt(2) * 0.419, rel=0.02)
    assert lin.hover_voltage_v == pytest.approx(5.209, rel=0.01)


def test_linearization_thrust_gain_is_slope_of_static_characteristic(os4):
    lin = propulsion_linearization(os4)
    u = lin.hover_voltage_v
    _, t = static_characteristic(os4, [u - 1e-3, u + 1e-3])
    assert (t[1] - t[0]) / 2e-3 == pytest.approx(lin.thrust_gain_n_per_v, rel=1e-4)


def test_plus_layout_torque_gain(os4):
    lin = propulsion_linearization(VehicleParams(configuration='+'))
    assert lin.k_trq_nm_per_v == pytest.approx(2 * 0.232 * lin.thrust_gain_n_per_v, rel=1e-12)


def test_voltage_for_thrust_inverts_static_characteristic(os4):
    u = np.array([3.0, 5.0, 7.5, 11.0])
    _, t = static_characteristic(os4, u)
    np.testing.assert_allclose(voltage_for_thrust(os4, t), u, rtol=1e-9)
    assert voltage_for_thrust(os4, 0.0) == 0.0
    assert voltage_for_thrust(os4, os4.weight_n / 4) == pytest.approx(hover_trim(os4).voltage_v,
                                                                     rel=1e-9)
