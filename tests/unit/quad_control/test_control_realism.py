"""BatchRunner with wind (and sensors without an estimator) and the [PROP] outer integral of the
position PDT1: off by default and then exactly the paper's law; on, it integrates only a steady
offset."""
import dataclasses
import math

import numpy as np
import pytest

from quad_control.core.batch import BatchRunner
from quad_control.core.position import PositionGains, PositionPDT1
from quad_plant.core.sensors import SensorSuiteConfig
from quad_plant.core.wind import GustConfig, WindConfig


def test_calm_wind_path_is_bit_identical(os4, os4_design):
    def fly(**kw):
        r = BatchRunner(os4, design=os4_design, **kw)
        r.set_position_ref(1.0, -0.5, 1.5, 0.4)
        r.run(4.0)
        return r.log()
    plain, calm = fly(), fly(wind=WindConfig())
    np.testing.assert_array_equal(plain.state, calm.state)
    np.testing.assert_array_equal(plain.voltages_v, calm.voltages_v)
    assert plain.wind_w_m_s is None and np.all(calm.wind_w_m_s == 0.0)
    # sensors without an estimator: the layers still read the truth
    sens = fly(sensors=SensorSuiteConfig(seed=1))
    np.testing.assert_array_equal(plain.state, sens.state)


def test_gust_pushes_and_the_log_records_the_wind(os4, os4_design):
    gust = GustConfig(start_s=1.0, rise_s=0.5, hold_s=1.0, speed_m_s=3.0, direction_deg=90.0)
    r = BatchRunner(os4, design=os4_design, wind=WindConfig(gusts=(gust,)))
    r.run(6.0)
    log = r.log()
    assert log.wind_w_m_s[:, 0].min() == pytest.approx(-3.0, abs=1e-12)   # from the east
    i = np.argmin(log.position_m[:, 0])
    assert log.position_m[i, 0] < -0.1 and 1.5 < log.t_s[i] < 4.5        # blown towards -x
    assert np.abs(log.position_m[:, 1]).max() < 0.02
    assert np.all(log.wind_w_m_s[log.t_s < 1.0] == 0.0)
    with pytest.raises(TypeError, match='wind'):
        BatchRunner(os4, design=os4_design, wind=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='estimator'):
        BatchRunner(os4, design=os4_design, estimator=object())


def _pdt1(gains, **kw):
    return PositionPDT1(dataclasses.replace(gains, **kw), rate_hz=100.0)


def test_position_integral_off_is_the_paper_law(os4_design):
    g = os4_design.position
    assert g.k_i_rad_per_m_s == 0.0
    a, b = PositionPDT1(g), _pdt1(g, k_i_rad_per_m_s=0.0, integral_zone_m=9.0)
    rng = np.random.default_rng(0)
    for _ in range(500):
        x, y, yaw = rng.normal(size=3)
        assert a.update(x, y, yaw, 0.3, -0.2, 0.0) == b.update(x, y, yaw, 0.3, -0.2, 0.0)


def test_position_integral_acts_only_on_a_steady_offset(os4_design):
    g = os4_design.position
    pdt = _pdt1(g, k_i_rad_per_m_s=0.05)
    # at rest 0.4 m from a reference that has not moved: frozen for integral_hold_s, then ramps
    for k in range(400):
        out = pdt.update(0.0, 0.0, 0.0, 0.4, 0.0, 0.0)
        if k < 199:
            assert pdt.integral_rad == [0.0, 0.0]
    assert pdt.integral_rad[0] == pytest.approx(0.05 * 0.4 * 2.01, rel=0.02)
    assert out.pitch_ref_rad > g.k_p_rad_per_m * 0.4            # P part + integral
    # bounded
    for _ in range(5000):
        pdt.update(0.0, 0.0, 0.0, 0.4, 0.0, 0.0)
    assert pdt.integral_rad[0] == pytest.approx(g.integral_limit_rad)
    # not while moving (0.25 m/s through the zone), outside the zone, or with the output clamped
    cases = {'moving': (lambda k: -0.35 + 0.25 * k / 100.0, {}),
             'outside the zone': (lambda k: -1.5, {}),
             'clamped': (lambda k: -0.9, {'angle_limit_rad': 0.05})}
    for name, (x_of, kw) in cases.items():
        p = _pdt1(g, k_i_rad_per_m_s=0.05, **kw)
        for k in range(300):
            p.update(x_of(k), 0.0, 0.0, 0.0, 0.0, 0.0)
        assert p.integral_rad == [0.0, 0.0], name
    # and frozen for integral_hold_s after the reference moves
    for k in range(50):
        pdt.update(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    frozen = list(pdt.integral_rad)
    for k in range(100):
        pdt.update(0.0, 0.0, 0.0, -0.3, 0.0, 0.0)      # would unwind it, if it integrated
    assert pdt.integral_rad == frozen
    for k in range(150):
        pdt.update(0.0, 0.0, 0.0, -0.3, 0.0, 0.0)
    assert pdt.integral_rad[0] < frozen[0]
    pdt.reset(0.0, 0.0)
    assert pdt.integral_rad == [0.0, 0.0]
    with pytest.raises(ValueError, match='k_i'):
        PositionPDT1(dataclasses.replace(g, k_i_rad_per_m_s=-1.0))
    # the integral is in the world frame: a yawed vehicle gets the same world tilt
    q = _pdt1(g, k_i_rad_per_m_s=0.05)
    for _ in range(400):
        o = q.update(0.0, 0.0, math.pi / 2, 0.4, 0.0, 0.0)
    assert o.a_x_rad == pytest.approx(out.a_x_rad, rel=0.05) and abs(o.pitch_ref_rad) < 1e-12
    assert isinstance(g, PositionGains)
