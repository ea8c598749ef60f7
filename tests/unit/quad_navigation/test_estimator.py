"""State estimator core: the numba kernel equals the numpy reference; the EKF on synthetic
trajectories (mocap and GNSS profiles, barometer and range); gating, health, delayed fixes."""
import math

import numpy as np
import pytest

from quad_navigation.core import eskf, eskf_kernel
from quad_navigation.core.estimator import EstimatorConfig, Health, StateEstimator
from quad_plant.core.sensors import (height_profile, ImuConfig, mean_specific_force,
                                     PositionFix, position_profile, SensorSuite,
                                     SensorSuiteConfig)
from quad_plant.core.state import quat_conjugate, quat_from_euler, quat_multiply

DEG = math.pi / 180.0
G = 9.806


def _random_case(seed):
    rng = np.random.default_rng(seed)
    xn = np.zeros(17)
    xn[0:6] = rng.normal(size=6)
    q = rng.normal(size=4)
    xn[6:10] = q / np.linalg.norm(q)
    xn[10:17] = 0.01 * rng.normal(size=7)
    a = rng.normal(size=(16, 16))
    p = a @ a.T * 1e-3 + np.eye(16) * 1e-6
    noise = np.abs(rng.normal(size=16)) * 1e-4
    noise[0:3] = 0.0
    return rng, xn, p, noise


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_kernel_matches_numpy_reference(seed):
    rng, xn, p, noise = _random_case(seed)
    gp, g, a = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) + [0, 0, G]
    x_ref, p_ref = eskf.predict(xn, p, gp, g, a, 0.002, noise, G)
    x_k, p_k = xn.copy(), p.copy()
    eskf_kernel.predict_inplace(x_k, p_k, gp, g, a, 0.002, noise, G)
    np.testing.assert_allclose(x_k, x_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(p_k, p_ref, rtol=1e-12, atol=1e-15 * np.abs(p_ref).max())
    h = np.zeros((4, 16))
    h[0:3, 0:3] = np.eye(3)
    h[3, 6:9] = eskf.yaw_jacobian(x_ref[6:10])
    y = 0.01 * rng.normal(size=4)
    r = np.diag([1e-4, 2e-4, 1e-4, 1e-3])
    x2, p2, nis2, ok2 = eskf.update(x_ref, p_ref, y, h, r, 1e9)
    x3, p3 = x_ref.copy(), p_ref.copy()
    nis3, ok3 = eskf_kernel.update_inplace(x3, p3, y, h, r, 1e9)
    assert ok2 and ok3 and nis3 == pytest.approx(nis2, rel=1e-12)
    np.testing.assert_allclose(x3, x2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(p3, p2, rtol=1e-10, atol=1e-14 * np.abs(p2).max())
    # a gated-out update leaves the state alone, in both
    x4, p4 = x_ref.copy(), p_ref.copy()
    nis4, ok4 = eskf_kernel.update_inplace(x4, p4, y, h, r, 0.1 * nis2)
    assert not ok4 and nis4 == pytest.approx(nis2)
    np.testing.assert_array_equal(x4, x_ref)
    np.testing.assert_array_equal(p4, p_ref)


def test_jacobians_match_finite_differences():
    _, xn, _, _ = _random_case(4)
    xn[2] = 1.7
    q = xn[6:10]
    eps = 1e-7
    yaw0 = eskf.yaw_of(q)
    rng0, jac = eskf.range_jacobian(xn)
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        qp = eskf.quat_mul(q, eskf.quat_exp(d))
        num = math.remainder(eskf.yaw_of(qp) - yaw0, 2 * math.pi) / eps
        assert eskf.yaw_jacobian(q)[i] == pytest.approx(num, abs=1e-6)
        xp = xn.copy()
        xp[6:10] = qp
        assert jac[6 + i] == pytest.approx((eskf.range_jacobian(xp)[0] - rng0) / eps, abs=1e-5)
    xp = xn.copy()
    xp[2] += eps
    assert jac[2] == pytest.approx((eskf.range_jacobian(xp)[0] - rng0) / eps, rel=1e-6)


# ------------------------------------------------------------------ synthetic trajectory
def _truth(t):
    """Position, velocity, attitude and body rate of the synthetic flight at times t (n,).

    Smooth 3-D figure with +-9 deg roll / +-7 deg pitch and a yaw ramp (so every bias is
    observable). Body rates from the ZYX Euler rates: p = phi' - psi' s_theta,
    q = theta' c_phi + psi' s_phi c_theta, r = -theta' s_phi + psi' c_phi c_theta.
    """
    t = np.asarray(t, dtype=float)
    p = np.stack([1.5 * np.sin(0.5 * t), np.sin(0.35 * t + 0.3), 1.5 + 0.4 * np.sin(0.6 * t)], 1)
    v = np.stack([0.75 * np.cos(0.5 * t), 0.35 * np.cos(0.35 * t + 0.3),
                  0.24 * np.cos(0.6 * t)], 1)
    ph, th = 0.15 * np.sin(0.9 * t), 0.12 * np.sin(0.7 * t + 1.0)
    ps = 0.4 * t + 0.3 * np.sin(0.2 * t)
    dph, dth = 0.135 * np.cos(0.9 * t), 0.084 * np.cos(0.7 * t + 1.0)
    dps = 0.4 + 0.06 * np.cos(0.2 * t)
    q = np.array([quat_from_euler(a, b, c) for a, b, c in zip(ph, th, ps)])
    w = np.stack([dph - dps * np.sin(th),
                  dth * np.cos(ph) + dps * np.sin(ph) * np.cos(th),
                  -dth * np.sin(ph) + dps * np.cos(ph) * np.cos(th)], 1)
    return p, v, q, w, ps


def _fly(sensors_cfg, t_end_s, **ekf):
    """Synthetic flight (500 Hz IMU): the error log (50 Hz rows) and the estimator."""
    s = SensorSuite(sensors_cfg)
    est = StateEstimator(EstimatorConfig.from_sensors(sensors_cfg, **ekf))
    dt = 1.0 / sensors_cfg.imu.rate_hz
    t_all = np.arange(int(round(t_end_s / dt)) + 1) * dt
    p_all, v_all, q_all, w_all, yaw_all = _truth(np.concatenate([[-dt], t_all]))
    rows = []
    for k, t in enumerate(t_all):
        j = k + 1
        p, v, q = p_all[j], v_all[j], q_all[j]
        fb = mean_specific_force(v_all[j - 1], v, q_all[j - 1], q, dt, G)
        est.predict(s.imu.sample(t, w_all[j], fb))
        for fix in s.position.update(t, p, yaw_all[j]):
            est.update_position(fix)
        if s.height is not None:
            h = s.height.update(t, p, q)
            if h is not None:
                est.update_height(h)
        if est.initialized and k % 10 == 0:
            dq = quat_multiply(quat_conjugate(q), est.quaternion)
            ang = 2.0 * math.asin(min(1.0, np.linalg.norm(dq[1:])))
            sd = np.sqrt(np.diag(est.p_cov))
            rows.append(np.concatenate([[t], est.position_m - p, est.velocity_m_s - v, [ang],
                                        est.xn[10:13] - s.imu.gyro_bias_rad_s,
                                        est.xn[13:16] - s.imu.accel_bias_m_s2, sd[0:6]]))
    return np.array(rows), est, s


def _imu(**kw):
    kw.setdefault('misalignment_rad', (0.0, 0.0, 0.0))
    kw.setdefault('gyro_bias_rad_s', (0.5 * DEG, -0.4 * DEG, 0.3 * DEG))
    kw.setdefault('accel_bias_m_s2', (0.05, -0.04, 0.03))
    return ImuConfig(**kw)


def _fly_30s(position: str, height: str, seed: int):
    """30 s of the synthetic flight with the biased IMU and these position and height sensor
    profiles: the error log, the estimator, the rows after 10 s (``late``) and their position
    rms per axis."""
    cfg = SensorSuiteConfig(imu=_imu(), position=position_profile(position),
                            height=height_profile(height), seed=seed)
    e, est, _ = _fly(cfg, 30.0)
    late = e[:, 0] > 10.0
    return e, est, late, np.sqrt((e[late, 1:4] ** 2).mean(0))


def test_ekf_synthetic_mocap_trajectory():
    e, est, late, pos_rms = _fly_30s('mocap', 'baro', seed=1)
    assert np.all(pos_rms < 0.5e-3)                     # below the 1 mm sensor noise
    assert math.degrees(np.sqrt((e[late, 7] ** 2).mean())) < 1.0
    assert math.degrees(e[late, 7].max()) < 0.2
    # the biases converge: final gyro error < 10 % of the bias, accel within 2 mg
    gb = np.array([0.5, -0.4, 0.3]) * DEG
    assert np.all(np.abs(e[-1, 8:11]) < 0.1 * np.abs(gb))
    assert np.all(np.abs(e[-1, 11:14]) < 2e-3 * G)
    # a real covariance: the errors are consistent with the reported sigmas
    z = e[late, 1:7] / e[late, 14:20]
    assert 0.5 < np.sqrt((z ** 2).mean()) < 2.0
    assert est.health is Health.OK
    c = est.counters
    assert c['position_accepted'] > 2900 and c['position_rejected'] <= 3   # gate 0.9999


def test_ekf_synthetic_gnss_trajectory_with_range_finder():
    e, est, late, pos_rms = _fly_30s('gnss', 'range', seed=2)
    assert np.all(pos_rms[0:2] < 0.10)                  # below the 0.1 m horizontal noise
    assert pos_rms[2] < 0.02                            # the range finder holds z (5-25 mm)
    assert math.degrees(np.sqrt((e[late, 7] ** 2).mean())) < 1.0
    assert np.all(np.abs(e[-1, 8:11]) < 0.3 * np.abs(np.array([0.5, -0.4, 0.3]) * DEG))
    assert est.health is Health.OK and est.counters['height_accepted'] > 1000


def test_misalignment_shows_as_an_attitude_offset():
    # the filter estimates the IMU frame: a 0.6 deg board misalignment is an attitude error of
    # the same size against the body frame (a calibration matter, not observable here)
    mis = (0.6 * DEG, 0.0, 0.0)
    cfg = SensorSuiteConfig(imu=_imu(misalignment_rad=mis), seed=3)
    e, _, _ = _fly(cfg, 12.0)
    late = e[:, 0] > 6.0
    assert math.degrees(np.sqrt((e[late, 7] ** 2).mean())) == pytest.approx(0.6, abs=0.1)


def _ready_estimator(**kw):
    cfg = SensorSuiteConfig(imu=ImuConfig.ideal(), position=position_profile('mocap'),
                            height=None)
    est = StateEstimator(EstimatorConfig.from_sensors(cfg, **kw))
    acc = np.array([0.0, 0.0, G])
    assert est.health is Health.INITIALIZING
    assert not est.update_position(PositionFix(0.0, 0.0, np.array([0, 0, 1.0]), np.eye(3) * 1e-6))
    est.predict_raw(0.0, np.zeros(3), acc)
    assert est.update_position(PositionFix(0.0, 0.0, np.array([0, 0, 1.0]), np.eye(3) * 1e-6,
                                           0.0, 1e-6))
    return est, acc


def _hover(est, acc, t0, t1, fix_every=5, offset=(0.0, 0.0, 0.0)):
    n0, n1 = int(round(t0 * 500)), int(round(t1 * 500))
    for k in range(n0 + 1, n1 + 1):
        t = k / 500.0
        est.predict_raw(t, np.zeros(3), acc)
        if fix_every and k % fix_every == 0:
            est.update_position(PositionFix(t, t, np.array([0.0, 0.0, 1.0]) + offset,
                                            np.eye(3) * 1e-6, 0.0, 1e-6))


def test_outliers_are_gated_and_counted():
    est, acc = _ready_estimator()
    _hover(est, acc, 0.0, 1.0)
    p_before = est.position_m.copy()
    bad = PositionFix(1.0, 1.0, np.array([0.5, 0.0, 1.0]), np.eye(3) * 1e-6, 0.0, 1e-6)
    assert not est.update_position(bad)
    assert est.counters['position_rejected'] == 1 and est.last_position_nis > 1e4
    np.testing.assert_array_equal(est.position_m, p_before)
    _hover(est, acc, 1.0, 1.5)
    assert est.counters['consecutive_rejections'] == 0 and est.health is Health.OK


def test_health_stale_then_ok_then_diverged_latched():
    est, acc = _ready_estimator(position_timeout_s=0.3, max_consecutive_rejections=10)
    _hover(est, acc, 0.0, 0.5)
    assert est.health is Health.OK and est.health_reason == ''
    _hover(est, acc, 0.5, 0.85, fix_every=0)              # the position stream stops
    assert est.health is Health.STALE and 'no position update' in est.health_reason
    _hover(est, acc, 0.85, 1.2)                           # it comes back
    assert est.health is Health.OK
    _hover(est, acc, 1.2, 1.3, offset=(2.0, 0.0, 0.0))    # 20 fixes 2 m off: all rejected
    assert est.health is Health.DIVERGED and 'rejected in a row' in est.health_reason
    _hover(est, acc, 1.3, 1.6)                            # good fixes do not clear it
    assert est.health is Health.DIVERGED
    est.reset()
    assert est.health is Health.INITIALIZING


def test_a_long_outage_is_stale_not_diverged_and_fixes_bring_it_back():
    # dead reckoning grows the position covariance past max_position_std_m: that is STALE (no
    # aiding), not a divergence; the fixes that come back are fused against it
    est, acc = _ready_estimator(max_position_std_m=0.05)
    _hover(est, acc, 0.0, 1.0)
    _hover(est, acc, 1.0, 21.0, fix_every=0)               # 20 s without a fix
    assert math.sqrt(est.p_cov[0, 0]) > 0.05               # beyond the bound
    assert est.health is Health.STALE, est.health_reason
    _hover(est, acc, 21.0, 23.0)                           # the fixes are back
    assert est.health is Health.OK
    np.testing.assert_allclose(est.position_m, [0.0, 0.0, 1.0], atol=2e-3)
    _hover(est, acc, 23.0, 23.1, fix_every=0)
    est.p_cov[0, 0] = 1.0                                  # aided and beyond: DIVERGED
    assert est.health is Health.DIVERGED and 'position covariance' in est.health_reason


def test_delayed_fix_is_compared_with_the_estimate_at_its_stamp():
    est, acc = _ready_estimator()
    acc_x = np.array([2.0, 0.0, G])                        # accelerate along x at 2 m/s^2
    for k in range(1, 251):
        est.predict_raw(k / 500.0, np.zeros(3), acc_x)     # 0.5 s
    x_then = est._hist_x[(est._hist_i - 25) % est._n_hist, 0]   # 50 ms ago
    assert est.position_m[0] - x_then > 0.04               # it moved since
    late = PositionFix(0.45, 0.5, np.array([x_then, 0.0, 1.0]), np.eye(3) * 1e-6, 0.0, 1e-6)
    assert est.update_position(late)
    assert est.last_position_nis < 1.0                     # consistent once delay-aligned
    too_old = PositionFix(-1.0, 0.5, np.array([0.0, 0.0, 1.0]), np.eye(3) * 1e-6)
    assert not est.update_position(too_old) and est.counters['too_old'] == 1


def test_odometry_covariances_are_symmetric_psd():
    est, acc = _ready_estimator()
    _hover(est, acc, 0.0, 0.5)
    pose, twist = est.odometry_covariances(gyro_noise_var_rad2_s2=np.full(3, 1e-5))
    for m in (pose, twist):
        np.testing.assert_allclose(m, m.T, atol=1e-18)
        assert np.linalg.eigvalsh(m).min() > -1e-15
    assert twist[3, 3] >= 1e-5
    e = est.estimate()
    assert e.health is Health.OK and e.covariance.shape == (16, 16)
    np.testing.assert_allclose(e.position_m, [0.0, 0.0, 1.0], atol=1e-3)


def test_config_validation():
    with pytest.raises(ValueError, match='gate_probability'):
        EstimatorConfig(gate_probability=1.0)
    with pytest.raises(ValueError, match='backend'):
        EstimatorConfig(backend='cuda')
    with pytest.raises(ValueError, match='position_timeout_s'):
        EstimatorConfig(position_timeout_s=0.0)


def test_a_fix_stamped_ahead_of_the_filter_waits_for_its_imu_samples():
    # a loaded node can get a fix before the IMU samples up to its stamp: fused at once it would
    # be compared with an older state (a climbing vehicle's fixes failed the gate 20 times in a
    # row); held until the prediction reaches its stamp it gives the in-order result exactly
    in_order, early = _ready_estimator()[0], _ready_estimator()[0]
    acc = np.array([0.0, 0.0, G + 0.5])                   # accelerating up at 0.5 m/s^2
    for est in (in_order, early):
        for k in range(1, 501):
            est.predict_raw(k / 500.0, np.zeros(3), acc)
            if k % 5 == 0:
                t = k / 500.0
                est.update_position(PositionFix(t, t, np.array([0.0, 0.0, 1.0 + 0.25 * t * t]),
                                                np.eye(3) * 1e-6, 0.0, 1e-6))
    fix_t = 1.02
    fix = PositionFix(fix_t, fix_t, np.array([0.0, 0.0, 1.0 + 0.25 * fix_t ** 2]),
                      np.eye(3) * 1e-6, 0.0, 1e-6)
    assert not early.update_position(fix)                 # 20 ms ahead: held, not judged
    assert early.counters['held'] == 1 and early.counters['position_rejected'] == 0
    for k in range(501, 512):
        t = k / 500.0
        for est in (in_order, early):
            est.predict_raw(t, np.zeros(3), acc)
        if k == 510:                                       # in order: right after its IMU
            assert in_order.update_position(fix)
    np.testing.assert_array_equal(early.xn, in_order.xn)
    np.testing.assert_array_equal(early.p_cov, in_order.p_cov)
    assert early.counters['position_accepted'] == in_order.counters['position_accepted']
    assert early.health is Health.OK and not early._held
