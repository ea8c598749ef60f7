"""Fly-by-wire: stick mapping, deadband, P velocity law, throttle gate, release -> hold."""

import math

import numpy as np
import pytest

from quad_navigation.core.fly_by_wire import (
    FbwPhase, FlyByWire, FlyByWireConfig, StickInput, apply_deadband, map_sticks,
    velocity_controller, world_to_yaw_frame)

CFG = FlyByWireConfig()
LIM = math.radians(8.0)


@pytest.mark.parametrize('raw,expected', [
    (0.0, 0.0), (0.04, 0.0), (-0.05, 0.0), (1.0, 1.0), (-1.0, -1.0), (1.7, 1.0),
    (0.525, 0.5), (-0.525, -0.5)])
def test_deadband_continuous_and_rescaled(raw, expected):
    assert apply_deadband(raw, 0.05) == pytest.approx(expected, abs=1e-12)


def test_stick_mapping_scale_sign_and_limit():
    cfg = FlyByWireConfig(scale_y=-1.0, v_max_m_s=2.0, deadband=0.1)
    v, thr = map_sticks(StickInput(x=1.0, y=0.55, throttle=0.05), cfg)
    np.testing.assert_allclose(v, [2.0 / math.hypot(1.0, 0.5), -1.0 / math.hypot(1.0, 0.5)])
    assert np.hypot(*v) == pytest.approx(2.0)   # diagonal clipped to v_max
    assert thr == 0.0                            # inside the deadband
    v, _ = map_sticks(StickInput(x=0.55), cfg)
    np.testing.assert_allclose(v, [1.0, 0.0])


def test_velocity_law_gain_sign_and_clamp():
    # K_v e plus the drag feed-forward atan(d v_ref / g), d = 0.1505 1/s (OS4), g = 9.806
    roll, pitch, sat = velocity_controller([0.5, 0.0], [0.0, 0.0], CFG)
    assert pitch == pytest.approx(0.15 * 0.5 + math.atan(0.1505 * 0.5 / 9.806)) and roll == 0.0
    assert not sat
    roll, pitch, sat = velocity_controller([0.0, 0.4], [0.0, 0.0], CFG)
    assert roll == pytest.approx(-(0.15 * 0.4 + math.atan(0.1505 * 0.4 / 9.806)))
    assert pitch == 0.0                                   # +y (left) -> roll right-down < 0
    # at the reference the feed-forward alone holds the drag tilt; with it off, the pure P law
    roll, pitch, _ = velocity_controller([1.0, 0.0], [1.0, 0.0], CFG)
    assert pitch == pytest.approx(math.atan(0.1505 / 9.806))
    roll, pitch, _ = velocity_controller([0.5, 0.0], [0.1, 0.0], FlyByWireConfig(drag_per_s=0.0))
    assert pitch == pytest.approx(0.15 * 0.4)
    roll, pitch, sat = velocity_controller([2.0, -2.0], [0.0, 0.0], CFG)
    assert sat and pitch == pytest.approx(LIM) and roll == pytest.approx(LIM)


def test_yaw_aligned_frame():
    np.testing.assert_allclose(world_to_yaw_frame([0.0, 1.0], math.pi / 2), [1.0, 0.0],
                               atol=1e-12)
    np.testing.assert_allclose(world_to_yaw_frame([1.0, 0.0], math.pi / 2), [0.0, -1.0],
                               atol=1e-12)


def test_update_uses_body_frame_velocity():
    fbw = FlyByWire(FlyByWireConfig(deadband=0.0))
    fbw.reset(5.0)
    # yaw 90 deg, flying north at 1 m/s = forward in body; stick 0.6 -> 1.2 m/s forward
    cmd = fbw.update(0.0, StickInput(x=0.6), [0, 0, 5], [0.0, 1.0], math.pi / 2)
    assert cmd.pitch_ref_rad == pytest.approx(0.15 * 0.2 + math.atan(0.1505 * 1.2 / 9.806))
    assert cmd.roll_ref_rad == pytest.approx(0.0, abs=1e-12)
    assert cmd.phase is FbwPhase.ACTIVE


def test_throttle_ignored_while_sticks_move_applied_at_rest():
    fbw = FlyByWire(FlyByWireConfig(throttle_rate_m_s=0.5))
    fbw.reset(5.0)
    t = 0.0
    # sticks deflected: throttle must not change z_ref
    for _ in range(100):
        t += 0.01
        cmd = fbw.update(t, StickInput(x=0.5, throttle=1.0), [0, 0, 5], [0.5, 0.0], 0.0)
        assert not cmd.throttle_applied
    assert cmd.z_ref_m == 5.0
    # sticks centred but vehicle still moving at 0.5 m/s: still ignored
    for _ in range(50):
        t += 0.01
        cmd = fbw.update(t, StickInput(throttle=1.0), [0, 0, 5], [0.5, 0.0], 0.0)
        assert not cmd.throttle_applied
    assert cmd.z_ref_m == 5.0
    # at rest: 1 s of full throttle raises z_ref by 0.5 m
    for _ in range(100):
        t += 0.01
        cmd = fbw.update(t, StickInput(throttle=1.0), [0, 0, 5], [0.1, 0.0], 0.0)
        assert cmd.throttle_applied
    assert cmd.z_ref_m == pytest.approx(5.5, abs=1e-9)


def test_release_brakes_then_requests_hold_once():
    fbw = FlyByWire()
    fbw.reset(4.0)
    cmd = fbw.update(0.0, StickInput(x=1.0), [1.0, 2.0, 4.0], [1.5, 0.0], 0.3)
    assert cmd.hold_request is None and cmd.phase is FbwPhase.ACTIVE
    cmd = fbw.update(0.01, StickInput(), [1.1, 2.0, 4.0], [1.5, 0.0], 0.3)
    assert cmd.phase is FbwPhase.BRAKING and cmd.hold_request is None
    assert cmd.v_ref_body_m_s == (0.0, 0.0)
    assert cmd.pitch_ref_rad < 0.0      # braking: nose up (vehicle moving forward-ish)
    cmd = fbw.update(0.02, StickInput(), [3.0, 2.5, 4.0], [0.1, 0.05], 0.3)
    assert cmd.hold_request is not None
    assert cmd.hold_request.position_m == (3.0, 2.5, 4.0)
    assert cmd.hold_request.yaw_rad == 0.3
    assert cmd.phase is FbwPhase.HOLD
    cmd = fbw.update(0.03, StickInput(), [3.0, 2.5, 4.0], [0.0, 0.0], 0.3)
    assert cmd.hold_request is None     # issued once


def test_config_validation():
    with pytest.raises(ValueError):
        FlyByWireConfig(deadband=1.0)
    with pytest.raises(ValueError):
        FlyByWireConfig(k_v_rad_per_m_s=0.0)
    with pytest.raises(ValueError):
        FlyByWireConfig(drag_per_s=-0.1)
