"""Mixer: X-layout signs, inverse static characteristic, attitude-priority desaturation."""
from dataclasses import replace

import numpy as np
import pytest

from quad_control.core.mixer import MIX_SIGNS, Mixer, StaticCharacteristic
from quad_plant.core.trim import static_characteristic, voltage_for_thrust


@pytest.fixture(scope='module')
def mixer(os4):
    return Mixer(os4)


def _torques(os4, mixer, res):
    """Body torques [N m] from the static thrusts (x layout geometry, MODEL_SPEC 1)."""
    a = os4.arm_length_m / np.sqrt(2.0)
    pos = np.array([[a, a], [a, -a], [-a, -a], [-a, a]])
    thrust = np.array([mixer.characteristic.thrust(v) for v in res.voltages_v])
    return pos[:, 1] @ thrust, -(pos[:, 0] @ thrust)


def test_table_matches_voltage_for_thrust(os4):
    ch = StaticCharacteristic(os4)
    for t in (0.3, 0.8, 1.2993, 2.0, 3.5, 4.8):
        assert abs(ch.check_against_inverse(t)) < 2e-3
    u = np.array([2.0, 5.21, 8.0, 11.5])
    _, t_ref = static_characteristic(os4, u)
    np.testing.assert_allclose([ch.thrust(v) for v in u], t_ref, rtol=1e-4)


def test_no_saturation_is_linear_and_signed(os4, mixer):
    f = os4.mass_kg * os4.gravity_m_s2
    res = mixer.mix(f, 0.1, -0.2, 0.3)
    uz = float(voltage_for_thrust(os4, f / 4.0))
    assert res.collective_v == pytest.approx(uz, abs=2e-3)
    np.testing.assert_allclose(res.voltages_v, res.collective_v + MIX_SIGNS @ [0.1, -0.2, 0.3],
                               atol=1e-12)
    assert not res.saturated
    assert (res.roll_pitch_scale, res.yaw_scale, res.collective_shift_v) == (1.0, 1.0, 0.0)
    # sign check: + roll command gives + roll torque, + pitch gives + pitch torque (nose down)
    tx, _ = _torques(os4, mixer, mixer.mix(f, 0.2, 0.0, 0.0))
    _, ty = _torques(os4, mixer, mixer.mix(f, 0.0, 0.2, 0.0))
    assert tx > 0.0 and ty > 0.0
    # + yaw raises the clockwise rotors 2 and 4
    v = mixer.mix(f, 0.0, 0.0, 0.5).voltages_v
    assert v[1] > v[0] and v[3] > v[2]


def test_roll_pitch_span_scaled_first(os4, mixer):
    f = os4.mass_kg * os4.gravity_m_s2
    res = mixer.mix(f, 4.0, 2.0, 0.0)  # span 2 (4 + 2) = 12 V: fits exactly
    assert res.roll_pitch_scale == 1.0
    res = mixer.mix(f, 5.0, 3.0, 0.0)  # span 16 V > 12 V
    assert res.roll_pitch_scale == pytest.approx(12.0 / 16.0)
    assert res.u_roll_v / res.u_pitch_v == pytest.approx(5.0 / 3.0)  # direction kept
    assert np.ptp(res.voltages_v) == pytest.approx(12.0)
    assert res.voltages_v.min() >= 0.0 and res.voltages_v.max() <= 12.0
    assert res.saturated
    # pure roll over the span, plus yaw: the roll keeps the whole span, yaw is given up entirely
    res = mixer.mix(f, 6.5, 0.0, 1.0)
    assert res.roll_pitch_scale == pytest.approx(12.0 / 13.0)
    assert res.yaw_scale == 0.0 and res.u_yaw_v == 0.0
    assert np.ptp(res.voltages_v) == pytest.approx(12.0)


def test_yaw_reduced_before_roll_pitch(os4, mixer):
    f = os4.mass_kg * os4.gravity_m_s2
    res = mixer.mix(f, 2.0, 1.0, 5.0)  # rp fits (6 V); rotors 4 vs 3: 4 + 10 lam <= 12
    assert res.roll_pitch_scale == 1.0
    assert res.yaw_scale == pytest.approx(0.8)
    assert res.u_roll_v == 2.0 and res.u_pitch_v == 1.0
    assert np.ptp(res.voltages_v) == pytest.approx(12.0)
    assert res.saturated
    res = mixer.mix(f, 2.0, 1.0, 3.0)  # fits: nothing given up
    assert res.yaw_scale == 1.0


def test_collective_clamped_high_keeps_attitude(os4, mixer):
    res = mixer.mix(100.0, 0.5, -0.3, 0.2)
    assert res.voltages_v.max() == pytest.approx(12.0)
    assert res.collective_shift_v < 0.0
    d = res.voltages_v - res.collective_v
    np.testing.assert_allclose(d, MIX_SIGNS @ [0.5, -0.3, 0.2], atol=1e-12)
    assert (res.roll_pitch_scale, res.yaw_scale) == (1.0, 1.0)


def test_collective_beyond_range_is_reported(mixer):
    res = mixer.mix(1000.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(res.voltages_v, 12.0)
    assert res.saturated and res.collective_shift_v == 0.0


def test_collective_clamped_low_keeps_attitude(os4, mixer):
    res = mixer.mix(0.0, -0.4, 0.2, 0.1)
    assert res.voltages_v.min() == pytest.approx(0.0, abs=1e-12)
    assert res.collective_shift_v > 0.0
    np.testing.assert_allclose(res.voltages_v - res.collective_v, MIX_SIGNS @ [-0.4, 0.2, 0.1],
                               atol=1e-12)


def test_per_motor_clipping_would_lose_attitude(os4, mixer):
    # counter-example: per-rotor clipping of the same command changes the roll differential
    raw = 11.5 + MIX_SIGNS @ [1.0, 0.0, 0.0]
    clipped = np.clip(raw, 0.0, 12.0)
    res = mixer.mix(4 * mixer.characteristic.thrust(11.5), 1.0, 0.0, 0.0)
    roll_of = (lambda v: (v[0] - v[1] - v[2] + v[3]) / 4.0)  # noqa: E731
    assert roll_of(res.voltages_v) == pytest.approx(1.0)
    assert roll_of(clipped) < 0.8


def test_rotor_scale_compensation(os4):
    k = (0.9, 0.9, 1.0, 1.0)
    comp = Mixer(os4, rotor_scale_compensation=k)
    plain = Mixer(os4)
    f = os4.mass_kg * os4.gravity_m_s2
    a, b = comp.mix(f, 0.1, 0.05, 0.0), plain.mix(f, 0.1, 0.05, 0.0)
    ch = plain.characteristic
    got = np.array([k[i] * ch.thrust(a.voltages_v[i]) for i in range(4)])
    want = np.array([ch.thrust(v) for v in b.voltages_v])
    np.testing.assert_allclose(got, want, rtol=1e-3)
    assert a.voltages_v[0] > b.voltages_v[0] and a.voltages_v[3] == pytest.approx(b.voltages_v[3])


def test_bad_configuration_and_scale(os4):
    # the plant supports '+', the controllers do not: a clear refusal naming the parameter
    # (a node turns it into a configure refusal), never a silently wrong mix
    with pytest.raises(ValueError, match=r"vehicle\.configuration: '\+' is not supported.*'x'"):
        Mixer(replace(os4, configuration='+'))
    with pytest.raises(ValueError):
        Mixer(os4, rotor_scale_compensation=(1.0, 0.0, 1.0, 1.0))


def test_the_table_is_persisted_by_content_and_equals_a_fresh_build(os4, tmp_path, monkeypatch):
    """The 481-point table comes from the design cache on disk (keyed by the full parameters):
    bit-equal to a fresh root-solve build, reused by an equal parameter set (another object),
    and computed again for a changed field."""
    from quad_control.core import design_cache, mixer as mx
    monkeypatch.setenv('QUAD_CACHE_DIR', str(tmp_path))
    monkeypatch.setattr(design_cache, '_MEMORY', {})
    fresh = StaticCharacteristic(os4, cache=False)
    first = StaticCharacteristic(os4)
    assert len(list(tmp_path.glob('characteristic_*.pkl'))) == 1
    np.testing.assert_array_equal(first.thrust_grid_n, fresh.thrust_grid_n)
    calls = []
    real = mx._thrust_table
    monkeypatch.setattr(mx, '_thrust_table', lambda p, u: calls.append(1) or real(p, u))
    monkeypatch.setattr(design_cache, '_MEMORY', {})         # a new process: disk only
    again = StaticCharacteristic(replace(os4))               # equal, not the same object
    assert calls == [] and again.voltage(1.3) == fresh.voltage(1.3)
    lower = StaticCharacteristic(replace(os4, u_max_v=os4.u_max_v - 1.0))
    assert calls == [1] and lower.thrust_max_n < fresh.thrust_max_n
    assert len(list(tmp_path.glob('characteristic_*.pkl'))) == 2
