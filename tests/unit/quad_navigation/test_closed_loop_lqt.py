"""LQT / LQT* on the nonlinear plant (batch runner, MissionRunner): issue 4 "LQT" closed loop.

Hover at (0, 0, 5); the height layer holds z; LQT attitude references at 100 Hz with the 8 deg
clamp; position layer off. Shares the E2 flights (experiments/e2_search_pattern.py).

Tolerances: every waypoint within 0.25 m (MODEL_SPEC 9.3 C3); |z - 5| <= 0.25 m while the
mission runs; LQT* misses a corner by > 0.5 m.
"""
import math

import numpy as np
import pytest

from experiments import e2_search_pattern as e2
from experiments.common import SQUARE, tilt_cmd_deg, window

pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def fl():
    return e2.flights()


def _run(fl, v):
    m, t0, t1 = fl[v]
    b = m.runner.log()
    n = m.log()
    return m, t0, t1, b, n


def test_lqt_mode_switching(fl):
    m, t0, t1, b, n = _run(fl, 'LQT+plan')
    plan = m.missions[0][1]
    # TRAJECTORY until the tracker hands over (the start of the gain fade, inside the hold),
    # then POSITION holding the final waypoint for the rest of the horizon
    t_h = t0 + plan.handover_s
    assert plan.reference_duration_s < plan.handover_s < plan.duration_s
    j = window(n.t_s, t0 + 0.05, t_h - 0.05)
    assert set(n.mode[j]) == {'TRAJECTORY'}
    assert set(n.mode[window(n.t_s, t_h + 0.05, t1)]) == {'POSITION'}
    assert np.allclose(b.position_ref[window(b.t_s, t_h + 0.05, t1), :2], SQUARE[-1])
    jb = window(b.t_s, t0 + 0.05, t_h - 0.05)
    # position layer off, height on: the attitude reference is the LQT's
    assert np.all(b.height_state[jb] >= 1)
    # (the yaw rotation preserves the norm of the tilt command)
    assert np.allclose(np.linalg.norm(np.degrees(b.attitude_ref_rad[jb, :2]), axis=1),
                       np.linalg.norm(n.u_deg[j], axis=1), atol=1e-6)
    assert any(e[2] == 'MISSION_DONE' and e[3] for e in m.events)
    assert m.mode.value == 'POSITION'


def test_lqt_plan_reaches_every_waypoint_without_saturation(fl):
    m, t0, t1, b, n = _run(fl, 'LQT+plan')
    j = window(b.t_s, t0, t1)
    p = b.position_m[j, :2]
    for w in SQUARE:
        d = np.min(np.linalg.norm(p - w, axis=1))
        assert d <= 0.25, f'waypoint {w} missed by {d:.3f} m'
    jn = window(n.t_s, t0, t1)
    assert not n.nav_saturated[jn].any()
    assert np.max(np.abs(tilt_cmd_deg(b)[j])) < 8.0
    assert np.max(np.abs(b.position_m[j, 2] - 5.0)) <= 0.25
    assert not b.mix_saturated[j].any()


def test_lqt_star_tighter_on_legs_but_misses_a_corner(fl):
    _, s0, s1, bs, _ = _run(fl, 'LQT*')
    _, l0, l1, bl, _ = _run(fl, 'LQT+plan')
    ms = e2.metrics(*fl['LQT*'])
    ml = e2.metrics(*fl['LQT+plan'])
    # straight legs: RMS against the timed ideal (2 m/s polyline) while it moves, and overall
    assert ms['rms_ideal_legs'] < ml['rms_ideal_legs']
    assert ms['rms_ideal'] < ml['rms_ideal']
    assert max(ms['d50'], ms['d55']) > 0.5
    assert ms['x_max'] < 5.0
    # LQT* saturates only at the start (first 2 s)
    assert 0.0 < ms['sat_last_s'] <= 2.0


def test_pos_variant_visits_waypoints_in_order(fl):
    m, t0, t1, b, n = _run(fl, 'POS')
    goals = [e for e in m.events if e[2] == 'GOAL' and e[3]]
    assert len(goals) == 3  # (5,0), (5,5), (0,5); (0,0) is reached at once
    j = window(b.t_s, t0, t1)
    p = b.position_m[j, :2]
    t = b.t_s[j]
    times = [t[np.argmin(np.linalg.norm(p - w, axis=1))] for w in SQUARE[1:]]
    assert times == sorted(times)
    assert np.linalg.norm(p[-1] - SQUARE[-1]) < 0.1
    assert math.isfinite(t1) and t1 < 60.0
