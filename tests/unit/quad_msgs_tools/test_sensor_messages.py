"""The sensor messages between plant_sim's sensor models and the state estimator (issue 11).

Every sample a sensor model makes reaches the filter unchanged through its message (the float64
fields carry it exactly, the stamp to the nanosecond), and what a broken or forged message can
carry is refused with a reason. Also the graph file's ``estimator: ekf``: the estimator node
goes in after the plant, the plant's sensor models are switched on, and both get one sensor
suite.
"""
from pathlib import Path

import numpy as np
import pytest

from quad_msgs_tools import convert, graph
from quad_plant.core.sensors import (PositionFix, SensorSuite, SensorSuiteConfig,
                                     sensor_suite_config)

REPO = Path(__file__).resolve().parents[3]


def _fixes(profile):
    suite = SensorSuite(sensor_suite_config(profile, 'baro', seed=3))
    out = []
    for k in range(600):
        t = 0.001 * k
        out += suite.position.update(t, [1.0 + 0.1 * t, -2.0, 3.0], 0.3)
    return out


@pytest.mark.parametrize('profile', ['mocap', 'gnss'])
def test_a_position_fix_survives_its_message(profile):
    fixes = _fixes(profile)
    assert len(fixes) >= 3
    for fix in fixes:
        msg = convert.position_fix_msg(fix)
        back = convert.parse_position_fix(msg, fix.available_s)
        assert back.t_s == pytest.approx(fix.t_s, abs=1e-9)
        assert back.available_s == fix.available_s
        np.testing.assert_array_equal(back.position_m, fix.position_m)
        np.testing.assert_array_equal(back.covariance_m2, fix.covariance_m2)
        if fix.yaw_rad is None:
            assert back.yaw_rad is None and back.yaw_variance_rad2 is None
        else:
            assert back.yaw_rad == pytest.approx(fix.yaw_rad, abs=1e-12)
            assert back.yaw_variance_rad2 == fix.yaw_variance_rad2
        # roll and pitch are not measured: a reader of the covariance sees so
        cov = np.asarray(msg.pose.covariance).reshape(6, 6)
        assert cov[3, 3] >= convert.UNMEASURED_VARIANCE and msg.header.frame_id == 'world'


def _fix_msg():
    fix = PositionFix(1.0, 1.005, np.array([1.0, 2.0, 3.0]), np.eye(3) * 1e-6, 0.1, 1e-4)
    return convert.position_fix_msg(fix)


@pytest.mark.parametrize('breakage, why', [
    (lambda m: setattr(m.header, 'frame_id', 'odom'), "frame_id 'odom'"),
    (lambda m: setattr(m.pose.pose.position, 'x', float('nan')), 'NaN or Inf'),
    (lambda m: m.pose.covariance.__setitem__(0, -1.0), 'positive definite'),
    (lambda m: m.pose.covariance.__setitem__(1, 0.5), 'symmetric'),
    (lambda m: m.pose.covariance.__setitem__(35, 0.0), 'heading variance'),
])
def test_a_broken_position_fix_is_refused_with_its_reason(breakage, why):
    msg = _fix_msg()
    breakage(msg)
    with pytest.raises(ValueError, match=why):
        convert.parse_position_fix(msg, 1.01)


def test_a_fix_stamped_after_its_arrival_is_refused():
    msg = _fix_msg()       # stamped 1.0 s
    assert convert.parse_position_fix(msg, 0.95, future_tolerance_s=0.1).t_s == 1.0
    with pytest.raises(ValueError, match='after its arrival'):
        convert.parse_position_fix(msg, 0.85, future_tolerance_s=0.1)


def test_a_raw_imu_sample_survives_its_message_and_says_it_has_no_orientation():
    suite = SensorSuite(SensorSuiteConfig(seed=5))
    gyro, accel = suite.imu.sample_arrays([0.1, -0.2, 0.3], [0.0, 0.2, 9.8])
    c = suite.config.imu
    msg = convert.raw_imu_msg(convert.ns_to_stamp(1_234_000_000), gyro, accel,
                              c.gyro_noise_std_rad_s ** 2, c.accel_noise_std_m_s2 ** 2)
    assert msg.orientation_covariance[0] == -1.0          # REP 145: no orientation
    t_ns, g, a = convert.parse_raw_imu(msg)
    assert t_ns == 1_234_000_000
    np.testing.assert_array_equal(g, gyro)
    np.testing.assert_array_equal(a, accel)
    assert msg.angular_velocity_covariance[4] == pytest.approx(c.gyro_noise_std_rad_s[1] ** 2)
    msg.linear_acceleration.z = float('inf')
    with pytest.raises(ValueError, match='NaN or Inf'):
        convert.parse_raw_imu(msg)


def test_a_barometer_sample_survives_its_message():
    suite = SensorSuite(sensor_suite_config('mocap', 'baro', seed=1))
    samples = [s for s in (suite.height.update(0.02 * k, [0.0, 0.0, 2.5], [1.0, 0, 0, 0])
                           for k in range(20)) if s is not None]
    assert samples
    for s in samples:
        back = convert.parse_height(convert.height_msg(s))
        assert back.t_s == pytest.approx(s.t_s, abs=1e-9) and back.kind == 'baro'
        assert back.value_m == pytest.approx(s.value_m, abs=1e-6)      # through the ISA
        assert back.variance_m2 == pytest.approx(s.variance_m2, rel=0.02)
        assert back.pressure_pa == s.pressure_pa


@pytest.mark.parametrize('pressure, variance, why', [
    (float('nan'), 1.0, 'NaN or Inf'), (30e3, 1.0, 'outside'), (101e3, 0.0, 'variance')])
def test_a_broken_pressure_sample_is_refused(pressure, variance, why):
    from sensor_msgs.msg import FluidPressure
    with pytest.raises(ValueError, match=why):
        convert.parse_height(FluidPressure(fluid_pressure=pressure, variance=variance))


def _spec():
    spec = graph.load_graph(REPO / 'ros2_ws' / 'config' / 'graph.yaml')
    return spec


def test_the_default_graph_flies_on_the_truth():
    spec = _spec()
    names = [n['name'] for n in spec['nodes']]
    graph.add_estimator(spec)
    assert [n['name'] for n in spec['nodes']] == names and 'state_estimator' not in names
    plant = next(n for n in spec['nodes'] if n['name'] == 'plant_sim')
    assert 'sensors.enabled' not in plant.get('set', {})


def test_estimator_ekf_puts_the_filter_after_the_plant_with_one_sensor_suite():
    spec = _spec()
    spec['estimator'] = 'ekf'
    spec['sensors'] = {'position': 'gnss', 'seed': 7}
    graph.add_estimator(spec)
    names = [n['name'] for n in spec['nodes']]
    assert names[names.index('plant_sim') + 1] == 'state_estimator'
    sets = {n['name']: n.get('set', {}) for n in spec['nodes']}
    assert sets['plant_sim']['sensors.enabled'] is True
    assert (sets['plant_sim']['sensors.position'], sets['plant_sim']['sensors.height'],
            sets['plant_sim']['sensors.seed']) == ('gnss', 'baro', 7)
    assert sets['state_estimator'] == {'sensors.position': 'gnss', 'sensors.height': 'baro'}
    graph.prepare(spec, {})       # a managed node, configured with the others
    assert '_managed_set' in next(n for n in spec['nodes'] if n['name'] == 'state_estimator')


@pytest.mark.parametrize('entry, why', [
    ({'estimator': 'kalman'}, 'estimator: must be one of truth, ekf'),
    ({'estimator': 'ekf', 'sensors': {'position': 'lidar'}}, 'sensors.position'),
    ({'estimator': 'ekf', 'sensors': {'rate': 5}}, 'sensors: a mapping of'),
    ({'estimator': 'ekf', 'sensors': {'seed': -1}}, 'sensors.seed'),
])
def test_a_bad_estimator_entry_is_refused_by_name(entry, why):
    spec = {**_spec(), **entry}
    with pytest.raises(graph.GraphError, match=why):
        graph.add_estimator(spec, 'graph.yaml')
