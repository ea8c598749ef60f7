"""The batch twin with wind, sensors and the state estimator: the layers fly on the estimate.

What holds and is asserted here: a calm hover on the estimator meets U6's 5 cm with an aligned
IMU; a data-sheet IMU misalignment leaves the paper's PDT1 a steady offset that the [PROP] outer
integral removes; the estimate stays accurate while turbulence pushes the vehicle; a lost
position stream turns the estimator STALE; the PDT1 leaves the steady offset a side wind
predicts (it has no integral action, MODEL_SPEC 6.6), and the outer integral removes it within
10 s; runs are seeded.
What does not hold (issue 11: 30 s hover in MIL-F-8785C *moderate* turbulence within 0.3 m) is
measured and reported in docs/estimation.md, not asserted.
"""
import dataclasses
import math

import numpy as np
import pytest

from experiments.common import os4
from quad_control.core.batch import BatchRunner
from quad_navigation.core.estimator import EstimatorConfig, Health, StateEstimator
from quad_plant.core.sensors import ImuConfig, SensorSuiteConfig
from quad_plant.core.wind import WindConfig

K_I_PROP = 0.05      # rad/(m s): the [PROP] outer integral (T_I = K_P / K_I = 2.3 s)


def _runner(wind=None, seed=0, k_i=0.0, estimator=True, imu=None, **kw):
    params, design = os4()
    if k_i:
        design = dataclasses.replace(design, position=dataclasses.replace(
            design.position, k_i_rad_per_m_s=k_i))
    sensors = (SensorSuiteConfig(imu=imu or ImuConfig(), seed=seed) if estimator else None)
    est = StateEstimator(EstimatorConfig.from_sensors(sensors)) if estimator else None
    return BatchRunner(params, design=design, wind=wind, sensors=sensors, estimator=est, **kw)


def test_calm_hover_on_the_estimator():
    # an aligned IMU (no board misalignment, no accelerometer offset): U6's 5 cm holds on sensors
    aligned = ImuConfig(misalignment_rad=(0.0, 0.0, 0.0), accel_turn_on_bias_std_m_s2=0.0)
    r = _runner(seed=1, imu=aligned)
    r.run(30.0)
    log = r.log()
    assert np.linalg.norm(log.position_m - [0.0, 0.0, 1.0], axis=1).max() < 0.05
    err = np.linalg.norm(log.nav_state[:, 0:3] - log.position_m, axis=1)
    assert err.max() < 3e-3
    assert set(log.estimator_health) == {'OK'}
    assert r.estimator.counters['predictions'] == 15000 - 1


def test_imu_misalignment_offsets_the_paper_pdt1_and_the_integral_removes_it():
    # the filter levels the IMU frame; a 0.5 deg misalignment tilts the body by as much, and the
    # PDT1 (no integral) holds it with a steady offset of tilt / K_P ~ 0.1 m -- steady, no drift
    devs = []
    for k_i in (0.0, K_I_PROP):
        r = _runner(seed=1, k_i=k_i)
        r.run(30.0)
        log = r.log()
        devs.append(np.linalg.norm(log.position_m[log.t_s >= 10.0] - [0.0, 0.0, 1.0], axis=1))
    paper, with_integral = devs
    assert paper.min() > 0.05 and np.ptp(paper) < 0.01
    assert with_integral.max() < 0.02


def test_estimate_stays_accurate_in_turbulence_and_a_lost_stream_is_stale():
    r = _runner(wind=WindConfig(turbulence='light', seed=4), seed=4)
    r.run(12.0)
    log = r.log()
    assert np.abs(log.wind_w_m_s).max() > 1.0                   # it is windy
    moved = np.linalg.norm(log.position_m - [0.0, 0.0, 1.0], axis=1).max()
    assert moved > 0.1
    e = log.nav_state[:, 0:3] - log.position_m
    assert np.sqrt((e ** 2).mean()) < 2e-3                      # mocap-aided: mm-level
    q_t, q_e = log.state[:, 6:10], log.nav_state[:, 6:10]
    ang = 2.0 * np.arccos(np.clip(np.abs(np.sum(q_t * q_e, axis=1)), 0.0, 1.0))
    assert math.degrees(np.sqrt((ang ** 2).mean())) < 1.0      # incl. the 0.5 deg misalignment
    r.sensors.position.enabled = False                          # the position stream is lost
    r.run(0.6)
    assert r.estimator.health is Health.STALE
    r.sensors.position.enabled = True
    r.run(0.2)
    assert r.estimator.health is Health.OK


def _side_wind_offset(params, speed_m_s, design):
    """Predicted steady offset of the PDT1: a = F_wind / m balanced by K_P g e (level hover)."""
    from quad_plant.core.plant import Plant  # noqa: PLC0415
    plant = Plant(params, wind_w_m_s=(0.0, -speed_m_s, 0.0))
    x = plant.initial_state((0.0, 0.0, 1.0), rotors_at_hover=True)
    f_y = plant.outputs(x, np.full(4, plant.trim.voltage_v)).force_b_n[1]
    return f_y / (params.mass_kg * params.gravity_m_s2 * design.position.k_p_rad_per_m)


def test_paper_pdt1_leaves_the_side_wind_offset_the_model_predicts():
    params, design = os4()
    r = _runner(wind=WindConfig(speed_m_s=3.0, direction_deg=0.0), estimator=False)
    r.run(20.0)
    y_end = r.log().position_m[-1, 1]
    predicted = _side_wind_offset(params, 3.0, design)
    assert predicted == pytest.approx(-0.40, abs=0.05)
    assert y_end == pytest.approx(predicted, rel=0.15)          # 0.4 m: not within 0.2 m


def test_side_wind_rejected_by_the_outer_integral_on_the_estimator():
    r = _runner(wind=WindConfig(speed_m_s=3.0, direction_deg=0.0), seed=2, k_i=K_I_PROP)
    r.run(20.0)
    log = r.log()
    dev = np.linalg.norm(log.position_m - [0.0, 0.0, 1.0], axis=1)
    assert dev.max() > 0.25                                     # the gust of the onset
    assert dev[log.t_s >= 10.0].max() < 0.2                     # held within 0.2 m after 10 s
    assert abs(r.position.integral_rad[1]) > 0.01               # the integral carries the wind


def test_realism_runs_are_seeded():
    def run(wind_seed):
        r = _runner(wind=WindConfig(speed_m_s=1.0, turbulence='light', seed=wind_seed), seed=3)
        r.set_position_ref(0.5, 0.0, 1.2, 0.3)
        r.run(3.0)
        return r.log()
    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.nav_state, b.nav_state)
    assert np.abs(a.wind_w_m_s - c.wind_w_m_s).max() > 0.1


def test_a_wind_entry_in_flight_pushes_the_twin_downwind():
    # a scenario's wind entry in the batch twin (MissionRunner -> BatchRunner.change_wind, the
    # law plant_sim applies for its wind.update): calm hover until 3 s, then 3 m/s from the east
    # (90 deg): the wind blows to -x, and the paper's PDT1 (no integral) settles downwind by
    # what the side-wind test predicts (0.3-0.5 m); before the entry nothing moves
    from quad_navigation.core import batch_mission as bm
    params, design = os4()
    m = bm.MissionRunner(params, [bm.wind(3.0, {'speed_m_s': 3.0, 'direction_deg': 90.0})],
                         design=design, initial_position_m=(0.0, 0.0, 1.0))
    m.run_until(15.0)
    log = m.runner.log()
    before = log.t_s < 3.0
    assert np.abs(log.position_m[before, 0]).max() < 1e-3
    np.testing.assert_allclose(log.wind_w_m_s[before], 0.0)
    after = log.wind_w_m_s[log.t_s >= 3.02]
    np.testing.assert_allclose(after, np.tile([-3.0, 0.0, 0.0], (len(after), 1)), atol=1e-9)
    late = log.t_s >= 13.0
    assert -0.6 < log.position_m[late, 0].mean() < -0.25, log.position_m[late, 0].mean()
    assert np.abs(log.position_m[late, 1]).max() < 0.05
    assert [e[2] for e in m.events if e[1] == 'plant'] == ['WIND']
