"""Parameter sets and their validation."""
import dataclasses
import math

import pytest

from quad_plant.core.params import Effects, hummingbird_params, os4_params, VehicleParams
from quad_plant.core.trim import hover_trim, propulsion_linearization


def test_os4_values_match_model_spec():
    p = os4_params()
    assert p.mass_kg == 0.53 and p.arm_length_m == 0.232 and p.configuration == 'x'
    assert p.solidity == pytest.approx(0.1672, rel=1e-3)
    assert p.rotor_inertia_kg_m2 == 6.64e-5 and p.u_max_v == 12.0 and p.gravity_m_s2 == 9.806


@pytest.mark.parametrize('field, value', [
    ('mass_kg', 0.0), ('mass_kg', -1.0), ('mass_kg', float('nan')), ('arm_length_m', float('inf')),
    ('inertia_zz_kg_m2', 0.0), ('rotor_radius_m', -0.1), ('rotor_radius_m', 0.2),
    ('motor_resistance_ohm', 0.0), ('gear_efficiency', 1.2), ('gear_efficiency', 0.0),
    ('u_max_v', 0.0), ('theta0_rad', 0.0), ('theta_tw_rad', 0.3), ('profile_drag_coeff', -0.01),
    ('n_blades', 0), ('n_blades', 2.5), ('configuration', 'h'), ('gravity_m_s2', 'g'),
    ('rotor_height_m', -0.01), ('body_area_m2', -1.0),
])
def test_validation_refuses_bad_value_and_names_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(os4_params(), **{field: value})


def test_effects_refuse_non_bool():
    with pytest.raises(ValueError, match='body_drag'):
        Effects(body_drag='False')
    assert not any(dataclasses.astuple(Effects.none()))
    assert all(dataclasses.astuple(Effects()))


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        os4_params().mass_kg = 1.0  # type: ignore[misc]


def test_plus_configuration_accepted():
    assert VehicleParams(configuration='+').configuration == '+'


def test_hummingbird_back_solved_theta0_gives_rotorpy_k_t_at_hover():
    p = hummingbird_params()
    trim = hover_trim(p)
    k_t = trim.thrust_per_rotor_n / trim.omega_rad_s ** 2
    assert k_t == pytest.approx(5.57e-6, rel=1e-3)
    assert trim.omega_rad_s == pytest.approx(math.sqrt(p.weight_n / 4 / 5.57e-6), rel=1e-3)
    # [PROP] motor: hover voltage well inside U_max, fast motor (RotorPy tau_m = 5 ms)
    assert 4.0 < trim.voltage_v < 0.6 * p.u_max_v
    tau = propulsion_linearization(p).motor_time_constant_s
    assert 0.003 < tau < 0.008
