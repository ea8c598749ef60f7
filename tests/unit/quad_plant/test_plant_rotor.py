"""Rotor aerodynamics: MODEL_SPEC 2.7 anchors (U1), descent sweep, ground effect."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from quad_plant.core import kernel
from quad_plant.core import layout as L
from quad_plant.core.params import Effects
from quad_plant.core.plant import Plant
from quad_plant.core.rotor import ground_effect_factor, rotor_loads, rotor_loads_pf

OMEGA_H = 202.87


@pytest.mark.parametrize('v_c, v_h, thrust_n', [
    (0.0, 0.0, 1.2993), (0.0, 1.0, 1.3383), (0.0, 2.0, 1.4438),
    (-1.0, 0.0, 1.4818), (-2.0, 0.0, 1.6375), (-4.0, 0.0, 1.9343)])
def test_u1_thrust_anchors(os4, v_c, v_h, thrust_n):
    assert rotor_loads(os4, OMEGA_H, v_c, v_h).thrust_n == pytest.approx(thrust_n, rel=0.01)


def test_u1_hover_and_forward_flight_anchors(os4):
    h = rotor_loads(os4, OMEGA_H)
    assert h.drag_torque_nm == pytest.approx(0.03087, rel=0.01)
    assert h.inflow_ratio == pytest.approx(0.08761, rel=0.01)
    assert h.thrust_n / OMEGA_H ** 2 == pytest.approx(3.157e-5, rel=0.01)
    assert h.drag_torque_nm / OMEGA_H ** 2 == pytest.approx(7.50e-7, rel=0.01)
    f1 = rotor_loads(os4, OMEGA_H, 0.0, 1.0)
    assert f1.hub_force_n == pytest.approx(0.01967, rel=0.01)
    assert f1.rolling_moment_nm == pytest.approx(0.01084, rel=0.01)
    assert f1.inflow_ratio == pytest.approx(0.0859, rel=0.01)
    assert rotor_loads(os4, OMEGA_H, 0.0, 2.0).hub_force_n == pytest.approx(0.0379, rel=0.01)
    d = 1e-4
    dt_dvc = (rotor_loads(os4, OMEGA_H, d).thrust_n
              - rotor_loads(os4, OMEGA_H, -d).thrust_n) / (2 * d)
    assert dt_dvc == pytest.approx(-0.197, rel=0.01)


def test_axial_descent_ratio_anchors(os4):
    # x = V_c / v_h0 quoted in MODEL_SPEC 2.7
    rho_a2 = 2 * os4.air_density_kg_m3 * os4.disk_area_m2
    for v_c, x in [(-1.0, -0.35), (-2.0, -0.67), (-4.0, -1.23)]:
        t = rotor_loads(os4, OMEGA_H, v_c).thrust_n
        assert v_c / math.sqrt(t / rho_a2) == pytest.approx(x, abs=0.01)


def test_rotor_guard_below_2_rad_s(os4):
    r = rotor_loads(os4, 1.9, -3.0, 2.0)
    assert (r.thrust_n, r.hub_force_n, r.drag_torque_nm, r.v_ind_m_s) == (0.0, 0.0, 0.0, 0.0)


def test_descent_sweep_fixed_speed_finite_and_continuous(os4):
    """Hover -> VRS -> WBS at Omega_H: V_c 0 .. -15 m/s every 0.02 m/s.

    Stated bound: |dT| < 2.5 % of the hover thrust between neighbours, and no isolated jump
    (each |dT| at most 3x its larger neighbour + 0.1 % T_H).
    """
    rho_a2 = 2 * os4.air_density_kg_m3 * os4.disk_area_m2
    t_h = os4.weight_n / 4
    for v_h in (0.0, 0.5, 2.0):
        v_c = np.arange(0.0, -15.0001, -0.02)
        t = np.array([rotor_loads(os4, OMEGA_H, c, v_h).thrust_n for c in v_c])
        assert np.all(np.isfinite(t)) and np.all(t > 0.0)
        dt = np.abs(np.diff(t))
        assert dt.max() < 0.025 * t_h, (v_h, dt.max() / t_h)
        larger_neighbour = np.maximum(np.r_[dt[1:], 0.0], np.r_[0.0, dt[:-1]])
        assert np.all(dt <= 3.0 * larger_neighbour + 1e-3 * t_h)
        if v_h == 0.0:
            x_min = (v_c / np.sqrt(t / rho_a2)).min()
            assert x_min < -2.0          # the sweep reaches the windmill-brake state


def test_descent_sweep_constant_thrust_follows_branches(os4):
    """Axial descent at the hover thrust (Omega re-trimmed): x = 0 .. -4.5.

    v_ind / v_h0 must equal f_N (x >= -1), Johnson's cubic (-2 < x < -1) and f_W (x <= -2);
    Omega stays finite with |dOmega| < 2.5 % Omega_H between points 0.05 m/s apart.
    """
    t_h = os4.weight_n / 4
    v_h0 = math.sqrt(t_h / (2 * os4.air_density_kg_m3 * os4.disk_area_m2))
    omegas = []
    for v_c in np.arange(0.0, -12.0001, -0.05):
        om = brentq(lambda w: rotor_loads(os4, w, v_c).thrust_n - t_h, 20.0, 400.0, xtol=1e-12)
        r = rotor_loads(os4, om, v_c)
        x = v_c / v_h0
        if x >= -1.0:
            f = -x / 2 + math.sqrt(x * x / 4 + 1)
        elif x > -2.0:
            f = x * (0.373 * x * x - 1.991)
        else:
            f = -x / 2 - math.sqrt(x * x / 4 - 1)
        assert r.v_ind_m_s / v_h0 == pytest.approx(f, rel=1e-6), v_c
        omegas.append(om)
    om = np.array(omegas)
    assert np.all(np.isfinite(om))
    assert np.abs(np.diff(om)).max() < 0.025 * OMEGA_H


def test_descent_effects_switch_changes_vrs_thrust(os4):
    pf = L.pack_parameters(os4)
    on = rotor_loads_pf(pf, OMEGA_H, -6.0, 0.0, 3.0, True, 500, 1e-13)[0]
    off = rotor_loads_pf(pf, OMEGA_H, -6.0, 0.0, 3.0, False, 500, 1e-13)[0]
    assert abs(on - off) > 0.01


def test_compiled_rotor_matches_reference(os4):
    pf = L.pack_parameters(os4)
    for om, v_c, v_h in [(OMEGA_H, 0.0, 0.0), (OMEGA_H, -4.0, 0.3), (80.0, -5.3, 0.0),
                         (300.0, 2.0, 3.0), (30.0, -1.5, 0.1)]:
        ref = rotor_loads_pf(pf, om, v_c, v_h, 2.0, True, 300, 1e-14)
        nb = kernel.rotor_loads_nb(pf, om, v_c, v_h, 2.0, True, 300, 1e-14, -1.0, 2)
        assert np.allclose(nb[:5], ref[:5], rtol=1e-10, atol=1e-13)


def test_per_step_inflow_converges_in_flight_envelope(os4):
    """The per-step inflow iteration (slope once, one chord update per RK4 stage) reaches the
    converged solution within 10 steps over V_c -3..+2 m/s, V_h 0..3 m/s, Omega 100..400 rad/s."""
    pf = L.pack_parameters(os4)
    for om in (100.0, 202.87, 400.0):
        for v_c in (-3.0, -1.5, 0.0, 2.0):
            for v_h in (0.0, 1.0, 3.0):
                ref = rotor_loads_pf(pf, om, v_c, v_h, 2.0, True, 500, 1e-14)[4]
                v = 2.0
                for _ in range(10):
                    _, _, _, _, v, s = kernel.rotor_loads_nb(pf, om, v_c, v_h, v, True, 1, 0.0,
                                                             -1.0, 1)
                    for _ in range(3):
                        _, _, _, _, v, _ = kernel.rotor_loads_nb(pf, om, v_c, v_h, v, True, 1,
                                                                 0.0, s, 0)
                assert v == pytest.approx(ref, rel=1e-8), (om, v_c, v_h)


@pytest.mark.parametrize('height_m', [0.08, 0.1, 0.15, 0.2, 0.3, 0.44])
def test_ground_effect_ratio_matches_formula(os4, height_m):
    plant = Plant(os4)
    r = os4.rotor_radius_m
    u = np.full(4, plant.trim.voltage_v)
    for v_x in (0.0, 1.0):
        near = plant.initial_state((0, 0, height_m), rotors_at_hover=True,
                                   velocity_m_s=(v_x, 0, 0))
        far = plant.initial_state((0, 0, 10.0), rotors_at_hover=True, velocity_m_s=(v_x, 0, 0))
        o_near, o_far = plant.outputs(near, u), plant.outputs(far, u)
        v_ind = o_far.v_ind_m_s[0]
        expected = 1.0 / (1.0 - (r / (4 * height_m)) ** 2 / (1.0 + (v_x / v_ind) ** 2))
        assert o_near.thrust_n / o_far.thrust_n == pytest.approx(np.full(4, expected), rel=1e-9)
        assert expected > 1.0 + 1e-4
    assert ground_effect_factor(height_m, r, 0.0, 2.7) == pytest.approx(
        1.0 / (1.0 - (r / (4 * height_m)) ** 2), rel=1e-12)


def test_ground_effect_clamp_and_far_field(os4):
    r = os4.rotor_radius_m
    assert ground_effect_factor(0.0, r, 0.0, 2.7) == pytest.approx(4.0 / 3.0)
    assert ground_effect_factor(0.01, r, 0.0, 2.7) == pytest.approx(4.0 / 3.0)
    assert ground_effect_factor(3.01 * r, r, 0.0, 2.7) == 1.0
    assert ground_effect_factor(1.0, r, 0.0, 2.7) == 1.0
    plant = Plant(os4)
    u = np.full(4, plant.trim.voltage_v)
    for z in (0.5, 1.0, 5.0):
        o = plant.outputs(plant.initial_state((0, 0, z), rotors_at_hover=True), u)
        assert np.all(o.ground_effect_factor == 1.0)
    off = Plant(os4, Effects(ground_effect=False))
    o = off.outputs(off.initial_state((0, 0, 0.1), rotors_at_hover=True), u)
    assert np.all(o.ground_effect_factor == 1.0)
