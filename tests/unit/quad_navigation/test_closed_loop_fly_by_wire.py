"""Fly-by-wire on the nonlinear plant (MissionRunner + BatchRunner): issue 4 "Fly-by-wire".

Scripted joystick (hover at (0, 0, 5), yaw 0):
  2-10 s  stick x = 0.5 (v_ref 0.947 m/s after the deadband); throttle = 1 from 4 s (ignored)
  10-16 s released -> brake -> hold
  16-24 s stick y = -1 (v_ref -2 m/s, the Table 2 maximum)
  24-32 s released -> hold
  32-36 s throttle = 1 at rest (z_ref +0.5 m/s -> +2 m)

Tolerances: steady velocity (last 3 s of each stick segment) within 10 % of v_ref (P loop:
the drag leaves a steady error, ~9.5 % here); z_ref unchanged while the sticks move; z_ref +2 m
+- 0.02 m for the throttle at rest; hold: |p - p_hold| <= 0.1 m after the hold request and
<= 0.02 m 4 s later.
"""
import numpy as np
import pytest

from experiments.common import os4, window

pytestmark = pytest.mark.slow


def _profile(t):
    from quad_navigation.core.fly_by_wire import StickInput
    if 2.0 <= t < 10.0:
        return StickInput(x=0.5, throttle=1.0 if t >= 4.0 else 0.0)
    if 16.0 <= t < 24.0:
        return StickInput(y=-1.0)
    if 32.0 <= t < 36.0:
        return StickInput(throttle=1.0)
    return StickInput()


@pytest.fixture(scope='module')
def run():
    from quad_navigation.core import batch_mission as bm
    params, design = os4()
    m = bm.MissionRunner(params, [], joystick=_profile, design=design,
                         initial_position_m=(0.0, 0.0, 5.0))
    m.run_until(44.0)
    return m, m.runner.log(), m.log()


def test_velocities_within_10_percent(run):
    from quad_navigation.core.fly_by_wire import FlyByWireConfig, StickInput, map_sticks
    m, b, n = run
    cfg = FlyByWireConfig()
    for (t0, t1), stick, axis in (((7.0, 10.0), StickInput(x=0.5), 0),
                                  ((21.0, 24.0), StickInput(y=-1.0), 1)):
        v_ref = map_sticks(stick, cfg)[0]
        j = window(b.t_s, t0, t1 - 0.01)
        v = b.velocity_m_s[j, :2]
        assert np.all(np.abs(v[:, axis] - v_ref[axis]) <= 0.10 * abs(v_ref[axis]))
        # the drag feed-forward removes the P loop's steady error (9.3 % without it; 0.3 % with)
        assert np.all(np.abs(v[:, axis] - v_ref[axis]) <= 0.02 * abs(v_ref[axis]))
        assert np.all(np.abs(v[:, 1 - axis]) < 0.02)
        assert set(n.mode[window(n.t_s, t0, t1 - 0.01)]) == {'FLY_BY_WIRE'}
    assert abs(map_sticks(StickInput(y=-1.0), cfg)[0][1]) == pytest.approx(2.0)


def test_throttle_ignored_while_sticks_move(run):
    m, b, n = run
    j = window(b.t_s, 4.0, 10.0)
    assert np.all(b.position_ref[j, 2] == 5.0)
    assert not n.throttle_applied[window(n.t_s, 4.0, 10.0)].any()
    assert np.max(np.abs(b.position_m[j, 2] - 5.0)) < 0.1


def test_throttle_applied_at_rest(run):
    m, b, n = run
    z_before = b.position_ref[np.argmin(np.abs(b.t_s - 31.9)), 2]
    z_after = b.position_ref[np.argmin(np.abs(b.t_s - 37.0)), 2]
    assert z_after - z_before == pytest.approx(2.0, abs=0.02)
    assert n.throttle_applied[window(n.t_s, 32.05, 35.95)].all()
    assert abs(b.position_m[-1, 2] - z_after) < 0.1   # the height layer followed


def test_release_holds_position(run):
    m, b, n = run
    holds = [e[0] for e in m.events if e[2] == 'SET_POSITION' and e[3]]
    assert len(holds) == 2
    for t_hold, t_next in zip(holds, (16.0, 32.0)):
        i = np.argmin(np.abs(b.t_s - t_hold))
        p_hold = b.position_ref[i + 1, :2]
        j = window(b.t_s, t_hold, t_next - 0.01)
        d = np.linalg.norm(b.position_m[j, :2] - p_hold, axis=1)
        assert d.max() <= 0.1
        late = window(b.t_s, t_hold + 4.0, t_next - 0.01)
        assert np.linalg.norm(b.position_m[late, :2] - p_hold, axis=1).max() <= 0.02
        assert set(n.mode[window(n.t_s, t_hold + 0.02, t_next - 0.01)]) == {'POSITION'}
    # the brake phase precedes the hold (no hold commanded while still moving fast)
    i = np.argmin(np.abs(b.t_s - holds[0]))
    assert np.linalg.norm(b.velocity_m_s[i, :2]) < 0.2
