"""Sensor models: data-sheet defaults, IMU noise and bias-walk statistics, misalignment, the mean
specific force against the plant, position-sensor rate/latency/noise, barometer and range."""
import math

import numpy as np
import pytest

from quad_plant.core.params import VehicleParams
from quad_plant.core.plant import Plant
from quad_plant.core.sensors import (altitude_from_pressure, height_profile, HeightSensor,
                                     ImuConfig, ImuModel, mean_specific_force,
                                     position_profile, PositionSensor, pressure_from_altitude,
                                     SensorSuite, SensorSuiteConfig, STANDARD_GRAVITY_M_S2)

DEG = math.pi / 180.0
G0 = STANDARD_GRAVITY_M_S2


def test_imu_defaults_are_the_bmi088_data_sheet_numbers():
    c = ImuConfig()
    assert c.gyro_noise_density_rad_s_rt_hz == pytest.approx((0.014 * DEG,) * 3)   # Table 5
    assert c.accel_noise_density_m_s2_rt_hz == pytest.approx(
        (160e-6 * G0, 160e-6 * G0, 190e-6 * G0))                                     # Table 4
    # bias instability 2 deg/h as the Allan minimum at 100 s of a random walk: K sqrt(100/3)
    assert c.gyro_bias_walk_rad_s_rt_s * math.sqrt(100.0 / 3.0) == pytest.approx(
        2.0 / 3600.0 * DEG)
    assert c.gyro_turn_on_bias_std_rad_s == pytest.approx(0.15 * DEG)  # TCO 0.015 deg/s/K x 10 K
    assert c.accel_turn_on_bias_std_m_s2 == pytest.approx(2e-3 * G0)   # TCO 0.2 mg/K x 10 K
    assert c.misalignment_std_rad == pytest.approx(0.5 * DEG)          # alignment error 0.5 deg
    assert c.gyro_noise_std_rad_s == pytest.approx(np.full(3, 0.014 * DEG * math.sqrt(500.0)))
    with pytest.raises(ValueError, match='rate_hz'):
        ImuConfig(rate_hz=0.0)
    with pytest.raises(ValueError, match='misalignment_rad'):
        ImuConfig(misalignment_rad=(0.0, 0.1))


def test_imu_white_noise_statistics():
    c = ImuConfig(gyro_bias_walk_rad_s_rt_s=0.0, accel_bias_walk_m_s2_rt_s=0.0,
                  gyro_bias_rad_s=(0.01, -0.02, 0.005), accel_bias_m_s2=(0.1, 0.0, -0.05),
                  misalignment_rad=(0.0, 0.0, 0.0))
    imu = ImuModel(c, np.random.default_rng(1))
    n = 20_000
    g = np.empty((n, 3))
    a = np.empty((n, 3))
    for k in range(n):
        s = imu.sample(k * c.dt_s, (0.0, 0.0, 0.0), (0.0, 0.0, G0))
        g[k], a[k] = s.gyro_rad_s, s.accel_m_s2
    sg, sa = c.gyro_noise_std_rad_s, c.accel_noise_std_m_s2
    # mean = bias (within 4 sigma / sqrt(n)), std = N sqrt(f_s) within 2 % (sigma of the
    # sample std is 0.5 % at n = 20k)
    np.testing.assert_allclose(g.mean(0), c.gyro_bias_rad_s, atol=4 * sg.max() / math.sqrt(n))
    np.testing.assert_allclose(a.mean(0), np.array(c.accel_bias_m_s2) + [0, 0, G0],
                               atol=4 * sa.max() / math.sqrt(n))
    np.testing.assert_allclose(g.std(0), sg, rtol=0.02)
    np.testing.assert_allclose(a.std(0), sa, rtol=0.02)
    np.testing.assert_allclose(s.gyro_covariance, np.diag(sg ** 2))
    # white: the lag-1 autocorrelation is ~0
    r1 = np.corrcoef(g[:-1, 0], g[1:, 0])[0, 1]
    assert abs(r1) < 4 / math.sqrt(n)


def test_imu_bias_random_walk_statistics():
    k_g, k_a = 1e-3, 2e-3
    c = ImuConfig(gyro_noise_density_rad_s_rt_hz=0.0, accel_noise_density_m_s2_rt_hz=0.0,
                  gyro_bias_walk_rad_s_rt_s=k_g, accel_bias_walk_m_s2_rt_s=k_a,
                  gyro_turn_on_bias_std_rad_s=0.0, accel_turn_on_bias_std_m_s2=0.0,
                  misalignment_rad=(0.0, 0.0, 0.0))
    imu = ImuModel(c, np.random.default_rng(2))
    n = 30_000
    out = [imu.sample(k * c.dt_s, (0, 0, 0), (0, 0, 0)) for k in range(n)]
    g = np.array([o.gyro_rad_s for o in out])
    a = np.array([o.accel_m_s2 for o in out])
    for x, k_walk in ((g, k_g), (a, k_a)):
        steps = np.diff(x, axis=0)                # with no white noise: the bias increments
        np.testing.assert_allclose(steps.std(0), k_walk * math.sqrt(c.dt_s), rtol=0.03)
        assert np.abs(steps.mean(0)).max() < 4 * k_walk * math.sqrt(c.dt_s) / math.sqrt(n)
        # a random walk: the variance of 100-sample increments is 100 x that of one
        d100 = x[100::100] - x[:-100:100]
        assert d100.var() / steps.var() == pytest.approx(100.0, rel=0.15)
    assert g[0] == pytest.approx(np.zeros(3))       # turn-on bias 0 here
    np.testing.assert_allclose(imu.gyro_bias_rad_s - g[-1], 0.0, atol=5 * k_g * math.sqrt(c.dt_s))


def test_turn_on_bias_and_misalignment_are_drawn_once():
    ideal = dict(gyro_noise_density_rad_s_rt_hz=0.0, accel_noise_density_m_s2_rt_hz=0.0,
                 gyro_bias_walk_rad_s_rt_s=0.0, accel_bias_walk_m_s2_rt_s=0.0)
    m = ImuModel(ImuConfig(**ideal, gyro_turn_on_bias_std_rad_s=0.0,
                           accel_turn_on_bias_std_m_s2=0.0, misalignment_rad=(0.0, 0.0, 0.01)),
                 np.random.default_rng(0))
    s = m.sample(0.0, (1.0, 0.0, 0.0), (0.0, 0.0, G0))
    # sensor frame yawed +0.01 rad in the body: a body x rate reads (cos, -sin, 0)
    np.testing.assert_allclose(s.gyro_rad_s, [math.cos(0.01), -math.sin(0.01), 0.0], atol=1e-15)
    np.testing.assert_allclose(m.misalignment @ m.misalignment.T, np.eye(3), atol=1e-15)
    # drawn: the angles over many seeds have the configured sigma, biases too
    mis = np.array([ImuModel(ImuConfig(), np.random.default_rng(k)).misalignment_rad
                    for k in range(400)])
    bias = np.array([ImuModel(ImuConfig(), np.random.default_rng(k)).gyro_bias_rad_s
                     for k in range(400)])
    assert mis.std() == pytest.approx(0.5 * DEG, rel=0.1)
    assert bias.std() == pytest.approx(0.15 * DEG, rel=0.1)
    # clipping at the range
    big = m.sample(0.0, (100.0, 0.0, 0.0), (0.0, 0.0, 1000.0))
    assert big.gyro_rad_s[0] == pytest.approx(2000 * DEG) and big.accel_m_s2[2] == 24 * G0


def test_mean_specific_force_is_the_plants_over_the_interval():
    plant = Plant(VehicleParams())
    x = plant.initial_state((0.0, 0.0, 2.0), rotors_at_hover=True, roll_rad=0.1,
                            velocity_m_s=(1.0, 0.5, -0.3), omega_b_rad_s=(0.3, -0.2, 0.1))
    u = plant.trim.voltage_v + np.array([0.8, -0.3, 0.5, 0.1])
    x1 = plant.step_n(x, u, 1e-4, 20)                 # 2 ms in fine steps
    f = mean_specific_force(x[3:6], x1[3:6], x[6:10], x1[6:10], 2e-3, 9.806)
    xm = plant.step_n(x, u, 1e-4, 10)                 # the interval's midpoint
    f_mid = plant.outputs(xm, u).specific_force_b_m_s2
    np.testing.assert_allclose(f, f_mid, atol=2e-3 * np.linalg.norm(f_mid))
    # hovering / at rest: +g up; free fall: 0
    q = np.array([1.0, 0.0, 0.0, 0.0])
    assert mean_specific_force((0, 0, 0), (0, 0, 0), q, q, 0.002, 9.806) == \
        pytest.approx((0.0, 0.0, 9.806))
    assert mean_specific_force((0, 0, 0), (0, 0, -9.806 * 0.002), q, q, 0.002, 9.806) == \
        pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_compiled_sample_from_states_equals_the_reference():
    plant = Plant(VehicleParams())
    x = plant.initial_state((0.0, 0.0, 2.0), rotors_at_hover=True, roll_rad=0.2, yaw_rad=2.0,
                            velocity_m_s=(1.0, 0.5, -0.3), omega_b_rad_s=(0.3, -0.2, 0.1))
    u = plant.trim.voltage_v + np.array([0.8, -0.3, 0.5, 0.1])
    a, b = (ImuModel(ImuConfig(), np.random.default_rng(8)) for _ in range(2))
    for _ in range(600):                       # more than one block of random numbers
        x1 = plant.step_n(x, u, 1e-3, 2)
        g_ref, a_ref = a.sample_arrays(x1[10:13], mean_specific_force(
            x[3:6].tolist(), x1[3:6].tolist(), x[6:10].tolist(), x1[6:10].tolist(), 2e-3, 9.806))
        g_k, a_k = b.sample_from_states(x, x1, 2e-3, 9.806)
        np.testing.assert_allclose(g_k, g_ref, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(a_k, a_ref, rtol=1e-13, atol=1e-13)
        x = x1


@pytest.mark.parametrize('profile, rate, latency, sigma', [('mocap', 100.0, 0.005, 0.001),
                                                           ('gnss', 10.0, 0.05, 0.1)])
def test_position_sensor_rate_latency_noise(profile, rate, latency, sigma):
    cfg = position_profile(profile)
    assert (cfg.rate_hz, cfg.latency_s, cfg.noise_std_m[0]) == (rate, latency, sigma)
    s = PositionSensor(cfg, np.random.default_rng(3))
    fixes = []
    for k in range(2001):                             # 2 s at 1 kHz
        t = k * 1e-3
        for f in s.update(t, (1.0, 2.0, 3.0), 0.5):
            assert f.available_s <= t + 1e-9 < f.available_s + 1e-3   # delivered on time
            fixes.append(f)
    assert len(fixes) == pytest.approx(2 * rate, abs=1)
    assert all(abs(f.available_s - f.t_s - latency) < 1e-12 for f in fixes)
    np.testing.assert_allclose(np.diff([f.t_s for f in fixes]), 1.0 / rate, atol=1e-9)
    many = np.array([s.measure(0.0, (0.0, 0.0, 0.0), 0.0).position_m for _ in range(20000)])
    np.testing.assert_allclose(many.std(0), cfg.noise_std_m, rtol=0.03)
    np.testing.assert_allclose(fixes[0].covariance_m2, np.diag(np.square(cfg.noise_std_m)))
    yaws = np.array([s.measure(0.0, (0, 0, 0), math.pi - 1e-3).yaw_rad for _ in range(5000)])
    assert np.all(np.abs(yaws) <= math.pi)            # wrapped
    s.enabled = False
    assert s.update(3.0, (0, 0, 0), 0.0) == [] and s.pending == 0


def test_barometer_noise_walk_and_pressure():
    assert pressure_from_altitude(0.0) == pytest.approx(101325.0)
    assert pressure_from_altitude(1000.0) == pytest.approx(89874.6, abs=1.0)   # ISA table
    assert altitude_from_pressure(pressure_from_altitude(123.4)) == pytest.approx(123.4)
    cfg = height_profile('baro', bias_walk_m_rt_s=0.05)
    assert height_profile('baro').noise_std_m == pytest.approx(0.10)   # MS5611 0.012 mbar
    b = HeightSensor(cfg, np.random.default_rng(4))
    q = (1.0, 0.0, 0.0, 0.0)
    samples, biases = [], []
    for k in range(20000):
        biases.append(b.bias_m)
        h = b.update(k / cfg.rate_hz, (0.0, 0.0, 2.0), q)
        samples.append(h.value_m)
    err = np.array(samples) - 2.0 - np.array(biases)
    assert err.std() == pytest.approx(cfg.noise_std_m, rel=0.02)
    assert np.diff(biases).std() == pytest.approx(0.05 * math.sqrt(1.0 / cfg.rate_hz), rel=0.02)
    assert h.pressure_pa == pytest.approx(float(pressure_from_altitude(h.value_m)))
    assert h.pressure_variance_pa2 == pytest.approx((0.10 * 12.0) ** 2, rel=0.01)
    assert b.update(19999 / cfg.rate_hz, (0, 0, 2), q) is None        # no new tick yet


def test_range_finder_geometry_and_limits():
    cfg = height_profile('range', noise_std_m=0.0, noise_fraction=0.0)
    r = HeightSensor(cfg, np.random.default_rng(5))
    c = math.cos(0.2)
    q_roll = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)          # 0.2 rad roll
    h = r.update(0.0, (0.0, 0.0, 1.5), q_roll)
    assert h.kind == 'range' and h.value_m == pytest.approx(1.5 / c)
    assert r.update(0.02, (0.0, 0.0, 5.0), (1, 0, 0, 0)) is None       # beyond 4 m
    q_steep = (math.cos(0.3), math.sin(0.3), 0.0, 0.0)            # 34 deg > 30 deg
    assert r.update(0.04, (0.0, 0.0, 1.0), q_steep) is None
    noisy = HeightSensor(height_profile('range'), np.random.default_rng(6))
    vals = [noisy.update(k / 50.0, (0, 0, 2.0), (1, 0, 0, 0)).value_m for k in range(4000)]
    assert np.std(vals) == pytest.approx(0.005 + 0.01 * 2.0, rel=0.05)


def test_suite_streams_are_seeded_and_independent():
    a = SensorSuite(SensorSuiteConfig(seed=9))
    b = SensorSuite(SensorSuiteConfig(seed=9, height=None))
    ga = [a.imu.sample(k * 2e-3, (0, 0, 0), (0, 0, G0)).gyro_rad_s for k in range(600)]
    gb = [b.imu.sample(k * 2e-3, (0, 0, 0), (0, 0, G0)).gyro_rad_s for k in range(600)]
    np.testing.assert_array_equal(ga, gb)          # the height sensor does not shift the IMU
    c = SensorSuite(SensorSuiteConfig(seed=10))
    gc = [c.imu.sample(k * 2e-3, (0, 0, 0), (0, 0, G0)).gyro_rad_s for k in range(600)]
    assert np.abs(np.array(gc) - ga).max() > 1e-4
    with pytest.raises(ValueError, match='seed'):
        SensorSuiteConfig(seed=-1)
