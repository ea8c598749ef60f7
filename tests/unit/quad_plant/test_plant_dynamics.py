"""Rigid body, motor, energy and ground contact of the full plant (numba backend)."""
import numpy as np
import pytest

from quad_plant.core.params import Effects
from quad_plant.core.plant import Plant, simulate
from quad_plant.core.state import ENERGY, OMEGA_B, POS, QUAT, rotation_matrix, ROTOR_SPEED, VEL
from quad_plant.core.trim import propulsion_linearization

DT = 1e-3


def test_hover_trim_holds_altitude(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 5.0), rotors_at_hover=True)
    u = np.full(4, plant.trim.voltage_v)
    log = simulate(plant, x, lambda t, s: u, 1.0, DT)
    drift = np.abs(log.state[:, POS] - x[POS]).max()
    assert drift < 1e-3
    assert np.abs(log.state[:, OMEGA_B]).max() < 1e-9
    assert np.abs(log.state[-1, ROTOR_SPEED] - x[ROTOR_SPEED]).max() < 1e-3


def test_free_fall_at_g_with_motors_off(os4):
    plant = Plant(os4, Effects(body_drag=False))
    x0 = plant.initial_state((0.0, 0.0, 100.0))
    x = plant.step_n(x0, np.zeros(4), DT, 2000)
    assert x[2] == pytest.approx(100.0 - 0.5 * os4.gravity_m_s2 * 2.0 ** 2, abs=1e-9)
    assert x[5] == pytest.approx(-os4.gravity_m_s2 * 2.0, abs=1e-9)
    out = Plant(os4).outputs(x0, np.zeros(4))
    np.testing.assert_allclose(out.specific_force_b_m_s2, 0.0, atol=1e-15)
    np.testing.assert_allclose(out.acceleration_w_m_s2, [0, 0, -os4.gravity_m_s2], atol=1e-15)
    # with body drag the fall is slower than g but the drag stays small (OS4 C_D A_c)
    xd = Plant(os4).step_n(x0, np.zeros(4), DT, 2000)
    assert x[5] < xd[5] < 0.9 * x[5]


def test_torque_free_spin_conserves_angular_momentum(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 1000.0), omega_b_rad_s=(1.0, -2.0, 3.0))
    inertia = np.diag([os4.inertia_xx_kg_m2, os4.inertia_yy_kg_m2, os4.inertia_zz_kg_m2])

    def momentum(s):
        return rotation_matrix(s[QUAT]) @ inertia @ s[OMEGA_B]

    l0 = momentum(x)
    e0 = 0.5 * x[OMEGA_B] @ inertia @ x[OMEGA_B]
    worst = 0.0
    for _ in range(20):
        x = plant.step_n(x, np.zeros(4), DT, 100)
        worst = max(worst, np.linalg.norm(momentum(x) - l0) / np.linalg.norm(l0))
    assert worst < 1e-9
    assert 0.5 * x[OMEGA_B] @ inertia @ x[OMEGA_B] == pytest.approx(e0, rel=1e-9)
    assert np.abs(x[OMEGA_B] - (1.0, -2.0, 3.0)).max() > 0.1    # the rates did precess


def test_equal_voltages_zero_net_torque(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 3.0), rotors_at_hover=True)
    u = np.full(4, 6.0)
    np.testing.assert_allclose(plant.outputs(x, u).torque_b_nm, 0.0, atol=1e-15)
    x = plant.step_n(x, u, DT, 500)             # spin-up and climb
    np.testing.assert_allclose(plant.outputs(x, u).torque_b_nm, 0.0, atol=1e-15)
    np.testing.assert_allclose(x[OMEGA_B], 0.0, atol=1e-15)
    assert x[2] > 3.05


def test_rotors_1_2_thrust_increase_pitches_without_roll(os4):
    # MODEL_SPEC 5.3: k_1 = k_2 = 1 + d -> pure (nose-up) pitch torque, x disturbed, not y
    d = 0.05
    plant = Plant(os4, rotor_scale=(1 + d, 1 + d, 1.0, 1.0))
    x = plant.initial_state((0.0, 0.0, 5.0), rotors_at_hover=True)
    u = np.full(4, plant.trim.voltage_v)
    tq = plant.outputs(x, u).torque_b_nm
    a = os4.arm_length_m / np.sqrt(2)
    assert tq[1] == pytest.approx(-2 * a * d * plant.trim.thrust_per_rotor_n, rel=1e-9)
    assert abs(tq[0]) < 1e-15 and abs(tq[2]) < 1e-15
    log = simulate(plant, x, lambda t, s: u, 0.5, DT)
    assert np.abs(log.state[:, 1]).max() < 1e-12      # no y motion
    assert log.state[-1, 0] < -1e-3                   # nose up -> moves toward -x
    # the same with a voltage increase on rotors 1 and 2
    plant = Plant(os4)
    uv = u + np.array([0.3, 0.3, 0.0, 0.0])
    x = plant.step_n(x, uv, DT, 100)
    tq = plant.outputs(x, uv).torque_b_nm
    assert tq[1] < -1e-3 and abs(tq[0]) < 1e-12 * abs(tq[1])


def test_rotors_2_3_increase_rolls(os4):
    plant = Plant(os4, rotor_scale=(1.0, 1.05, 1.05, 1.0))
    x = plant.initial_state((0.0, 0.0, 5.0), rotors_at_hover=True)
    tq = plant.outputs(x, np.full(4, plant.trim.voltage_v)).torque_b_nm
    assert tq[0] < -1e-3 and abs(tq[1]) < 1e-15       # right side up -> roll left (negative)


def test_motor_step_time_constant(os4):
    # vehicle held on the ground by extra mass, ground effect off: rotor sees hover air
    import dataclasses
    heavy = dataclasses.replace(os4, mass_kg=5.0)
    plant = Plant(heavy, Effects(ground_effect=False))
    lin = propulsion_linearization(os4)
    om_h = lin.hover_omega_rad_s
    x = plant.initial_state((0.0, 0.0, 0.0))
    x[ROTOR_SPEED] = om_h
    x[21:25] = Plant(os4).trim.v_ind_m_s
    du = 0.2
    u = np.full(4, lin.hover_voltage_v + du)
    log = simulate(plant, x, lambda t, s: u, 0.5, DT)
    om = log.state[:, 13]
    assert np.all(log.state[:, 2] == 0.0)
    final = om[-1]
    assert final - om_h == pytest.approx(lin.speed_gain_rad_s_per_v * du, rel=0.02)
    k = np.argmax(om - om_h >= (1 - np.exp(-1)) * (final - om_h))
    t63 = np.interp((1 - np.exp(-1)) * (final - om_h), om[k - 1:k + 1] - om_h,
                    log.t_s[k - 1:k + 1])
    assert t63 == pytest.approx(lin.motor_time_constant_s, rel=0.10)


def test_energy_integral_equals_sum_of_v_i_dt(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 3.0), rotors_at_hover=True)
    u_h = plant.trim.voltage_v

    def schedule(t):
        base = np.full(4, u_h)
        if t >= 0.1:
            base = base + np.array([0.3, -0.2, 0.1, 0.0])
        if t >= 0.3:
            base = base - 0.25
        return base

    e_sum = 0.0
    for k in range(500):
        u = schedule(k * DT)
        o0 = plant.outputs(x, u)
        x1 = plant.step(x, u, DT)
        o1 = plant.outputs(x1, u)
        p0 = np.maximum(o0.voltages_v * o0.current_a, 0.0)
        p1 = np.maximum(o1.voltages_v * o1.current_a, 0.0)
        e_sum = e_sum + 0.5 * (p0 + p1) * DT        # trapezoid of V I over each step
        x = x1
    np.testing.assert_allclose(x[ENERGY], e_sum, rtol=1e-6)
    assert np.all(x[ENERGY] > 1.0)


def test_energy_not_counted_when_regenerating(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 3.0), rotors_at_hover=True)
    x = plant.step_n(x, np.zeros(4), DT, 100)        # u = 0: back-EMF braking, no energy drawn
    np.testing.assert_array_equal(x[ENERGY], 0.0)
    assert np.all(x[ROTOR_SPEED] < 0.6 * plant.trim.omega_rad_s)
    assert np.all(x[ROTOR_SPEED] >= 0.0)


def test_ground_contact_rest_drop_takeoff(os4):
    plant = Plant(os4)
    # rests: motors off on the ground
    x = plant.initial_state((0.0, 0.0, 0.0))
    x = plant.step_n(x, np.zeros(4), DT, 2000)
    assert x[2] == 0.0 and x[5] == 0.0
    np.testing.assert_allclose(plant.outputs(x, np.zeros(4)).specific_force_b_m_s2,
                               [0, 0, os4.gravity_m_s2], atol=1e-12)
    # dropped from 0.5 m: never below the ground, ends at rest
    log = simulate(plant, plant.initial_state((0.0, 0.0, 0.5), velocity_m_s=(1.0, 0, 0)),
                   lambda t, s: np.zeros(4), 1.5, DT)
    assert log.state[:, 2].min() == 0.0
    assert log.state[-1, 2] == 0.0 and log.state[-1, 5] == 0.0
    # too little voltage: stays on the ground; enough: takes off
    low = plant.step_n(plant.initial_state(), np.full(4, 3.0), DT, 2000)
    assert low[2] == 0.0
    log = simulate(plant, plant.initial_state(), lambda t, s: np.full(4, 7.0), 2.0, DT)
    assert log.state[-1, 2] > 0.5 and log.state[-1, 5] > 0.0
    assert log.status == 'ok'


def test_voltages_clamped_and_nan_is_motor_off(os4):
    plant = Plant(os4)
    x = plant.initial_state((0.0, 0.0, 5.0), rotors_at_hover=True)
    a = plant.step(x, np.array([20.0, -3.0, np.nan, 5.0]), DT)
    b = plant.step(x, np.array([os4.u_max_v, 0.0, 0.0, 5.0]), DT)
    np.testing.assert_array_equal(a, b)
    o = plant.outputs(x, [20.0, -3.0, np.nan, 5.0])
    np.testing.assert_array_equal(o.voltages_v, [os4.u_max_v, 0.0, 0.0, 5.0])


def test_wind_gives_relative_airspeed(os4):
    calm = Plant(os4)
    windy = Plant(os4, wind_w_m_s=(-2.0, 0.0, 0.0))
    moving = calm.initial_state((0, 0, 5.0), rotors_at_hover=True, velocity_m_s=(2.0, 0, 0))
    still = calm.initial_state((0, 0, 5.0), rotors_at_hover=True)
    u = np.full(4, calm.trim.voltage_v)
    # a -2 m/s wind on a vehicle at rest = the vehicle flying at +2 m/s in calm air
    np.testing.assert_allclose(windy.outputs(still, u).force_b_n,
                               calm.outputs(moving, u).force_b_n, rtol=1e-12)
    assert calm.outputs(moving, u).force_b_n[0] < -0.05      # hub forces + drag oppose motion
    assert windy.outputs(still, u).hub_force_n[0] > 0.03


def test_quaternion_stays_unit_through_a_loop(os4):
    plant = Plant(os4)
    x = plant.initial_state((0, 0, 500.0), omega_b_rad_s=(0.0, 2 * np.pi, 0.0))
    x = plant.step_n(x, np.zeros(4), DT, 1000)
    assert np.linalg.norm(x[QUAT]) == pytest.approx(1.0, abs=1e-15)
    # one full turn about y: back to level
    np.testing.assert_allclose(rotation_matrix(x[QUAT]), np.eye(3), atol=1e-8)
    assert np.isfinite(x[VEL]).all()
