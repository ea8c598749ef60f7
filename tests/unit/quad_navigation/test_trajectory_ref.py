"""Issue 14: the instantaneous reference (``trajectory_ref``) and missions that fly their z.

On the cores (no DDS):
- the reference NavigationController reports in TRAJECTORY is the plan itself (the timed
  Ho-Cook point for LQT, the straight-line ideal for LQT*: oracle = the planner's own
  evaluate()), C2 across the knots within the planner's tolerance (1e-6) and within the
  planner's limits from one 10 ms tick to the next; in FLY_BY_WIRE it is the integrated
  velocity reference (oracle: v t by hand);
- ``mission_z: hold`` answers a mission whose z differs from the held height with a WARN naming
  every ignored z; ``plan`` does not;
- the height automaton follows a ramp in SETTLE, not with CHANGE's saturated climb;
- a 3-D mission (z 3 -> 5 -> 4 m) on the batch twin reaches every waypoint within 0.25 m in x,
  y and z, no motor voltage at 0 or U_max, and a POSITION request after it is still sequenced
  z -> xy -> yaw;
- the bag metrics (quad-bag metrics) of that mission, recorded as the nodes publish it, equal the
  twin's own tracking error against trajectory_ref within 1 cm.
"""
import math

import numpy as np
import pytest

from quad_navigation.core import batch_mission as bm
from quad_navigation.core.executive_controller import VehicleSample
from quad_navigation.core.hocook import plan_hocook, straight_line_reference
from quad_navigation.core.mission import MissionVariant
from quad_navigation.core.navigation_controller import NavigationConfig, NavigationController

SQUARE = [(0.0, 0.0, 5.0), (5.0, 0.0, 5.0), (5.0, 5.0, 5.0), (0.0, 5.0, 5.0)]
WAYPOINTS_3D = np.array([[0.0, 0.0, 3.0], [4.0, 0.0, 5.0], [4.0, 4.0, 4.0]])
DT = 0.01


def _fly_reference(nav: NavigationController, t_end: float, mode: str = 'TRAJECTORY',
                   here=(0.0, 0.0, 5.0)):
    """Drive the controller at 100 Hz with the vehicle resting at ``here`` (the reference does
    not depend on the vehicle once the mission started); the ReferencePoints."""
    out = []
    for k in range(int(round(t_end / DT)) + 1):
        cmd = nav.update(mode, VehicleSample(k * DT, np.array(here, float), np.zeros(3), 0.0))
        out.append(cmd.reference)
    return out


def _diags(nav, level=None):
    return [e.value for e in nav.drain() if e.kind == 'diag'
            and (level is None or e.value[0] == level)]


def test_trajectory_reference_is_the_plan_and_c2():
    nav = NavigationController(NavigationConfig(handover=False))
    nav.set_reference(5.0, 0.0)
    plan = nav.plan_mission(SQUARE, (0.0, 0.0, 5.0))
    assert plan is not None
    refs = _fly_reference(nav, plan.duration_s - DT)
    assert {r.source for r in refs} == {'plan'}
    t = np.arange(len(refs)) * DT
    pos = np.array([r.position_m for r in refs])
    vel = np.array([r.velocity_m_s for r in refs])
    acc = np.array([r.accel_m_s2 for r in refs])
    # the oracle: the planner's own spline, planned independently
    traj = plan_hocook(np.array(SQUARE)[:, :2], v_nom=1.0, v_max=2.0, a_max=0.5)
    p, v, a = traj.evaluate(t)
    np.testing.assert_allclose(pos[:, :2], p, atol=1e-9)
    np.testing.assert_allclose(vel[:, :2], v, atol=1e-9)
    np.testing.assert_allclose(acc[:, :2], a, atol=1e-9)
    np.testing.assert_allclose(pos[:, 2], 5.0, atol=1e-12)
    # C2 across every knot, within the planner's tolerance
    for tk in traj.times_s[1:-1]:
        for arr in traj.evaluate(np.array([tk - 1e-9, tk + 1e-9])):
            assert np.max(np.abs(arr[1] - arr[0])) < 1e-6
    # tick to tick: within the planner's limits (speed 2 m/s, acceleration 0.5 m/s^2), and
    # at rest at both ends (the hold after the reference is the final point at rest)
    assert np.max(np.linalg.norm(np.diff(pos, axis=0), axis=1)) <= 2.0 * DT + 1e-9
    assert np.max(np.linalg.norm(np.diff(vel, axis=0), axis=1)) <= 0.5 * DT * 1.01
    assert np.linalg.norm(vel[0]) < 1e-9 and np.linalg.norm(vel[-1]) < 1e-9
    assert np.linalg.norm(acc[-1]) < 1e-9
    np.testing.assert_allclose(pos[-1, :2], SQUARE[-1][:2], atol=1e-9)


def test_lqt_star_reference_is_the_straight_line_ideal():
    nav = NavigationController(NavigationConfig(variant=MissionVariant.LQT_STAR))
    nav.set_reference(5.0, 0.0)
    plan = nav.plan_mission(SQUARE, (0.0, 0.0, 5.0))
    refs = _fly_reference(nav, 9.0)
    assert {r.source for r in refs} == {'line'}
    t = np.arange(len(refs)) * DT
    ideal = straight_line_reference(np.array(SQUARE)[:, :2], 2.0)
    p, _, _ = ideal.evaluate(t)
    np.testing.assert_allclose(np.array([r.position_m for r in refs])[:, :2], p, atol=1e-9)
    assert plan.reference_duration_s == pytest.approx(7.5)


def test_fly_by_wire_reference_integrates_the_velocity_reference():
    nav = NavigationController()
    nav.set_reference(2.5, math.pi / 2)
    refs = []
    for k in range(201):   # 2 s at 1 m/s forward (yaw-aligned), heading +y
        t = k * DT
        nav.set_velocity_ref(1.0, 0.0, t)
        cmd = nav.update('FLY_BY_WIRE:ACTIVE', VehicleSample(
            t, np.array([1.0, -1.0, 2.4]), np.zeros(3), math.pi / 2))
        refs.append(cmd.reference)
    assert {r.source for r in refs} == {'velocity'}
    np.testing.assert_allclose(refs[0].position_m, (1.0, -1.0, 2.5), atol=1e-12)
    np.testing.assert_allclose(refs[-1].position_m, (1.0, 1.0, 2.5), atol=1e-9)
    np.testing.assert_allclose(refs[-1].velocity_m_s, (0.0, 1.0, 0.0), atol=1e-12)
    # leaving FLY_BY_WIRE forgets it: the next entry starts at the vehicle again
    nav.update('POSITION:HOLD', VehicleSample(2.1, np.zeros(3), np.zeros(3), 0.0))
    cmd = nav.update('FLY_BY_WIRE:ACTIVE', VehicleSample(2.2, np.array([3.0, 3.0, 2.4]),
                                                         np.zeros(3), 0.0))
    np.testing.assert_allclose(cmd.reference.position_m[:2], (3.0, 3.0), atol=1e-12)


def test_mission_z_hold_warns_naming_the_ignored_z():
    pts = [(0.0, 0.0, 5.0), (5.0, 0.0, 3.0), (5.0, 5.0, 4.0)]
    nav = NavigationController(NavigationConfig(mission_z='hold'))
    nav.set_reference(3.0, 0.0)
    nav.drain()
    plan = nav.plan_mission(pts, (0.0, 0.0, 3.0))
    assert plan is not None and nav.state == 'PLANNED'
    warns = _diags(nav, 'WARN')
    assert len(warns) == 1, warns
    _, name, msg, values = warns[0]
    assert name == 'mission' and 'mission_z hold' in msg
    assert 'waypoint 0 z=5' in msg and 'waypoint 2 z=4' in msg and 'waypoint 1' not in msg
    assert values['held_z_m'] == 3.0
    refs = _fly_reference(nav, 3.0, here=(0.0, 0.0, 3.0))
    assert max(abs(r.position_m[2] - 3.0) for r in refs) < 1e-12     # flown flat
    # the same z as held: no warning; plan (the default): no warning, z planned
    nav = NavigationController(NavigationConfig(mission_z='hold'))
    nav.set_reference(3.0, 0.0)
    nav.drain()
    nav.plan_mission([(5.0, 0.0, 3.02), (5.0, 5.0, 3.0)], (0.0, 0.0, 3.0))
    assert not _diags(nav, 'WARN')
    nav = NavigationController()
    nav.set_reference(3.0, 0.0)
    nav.drain()
    plan = nav.plan_mission(pts, (0.0, 0.0, 3.0))
    assert not _diags(nav, 'WARN') and plan.is_3d
    with pytest.raises(ValueError, match='mission_z'):
        NavigationConfig(mission_z='ignore')


def test_height_automaton_follows_a_ramp_in_settle():
    from quad_control.core.height import HeightAutomaton, HeightState
    from quad_control.core.design import cached_design
    from quad_control.core.mixer import StaticCharacteristic
    from quad_plant.core.params import os4_params
    params = os4_params()
    d = cached_design(params)
    h = HeightAutomaton(d.height, StaticCharacteristic(params))
    z = 3.0
    h.update(0.0, z, z, 0.0)                 # first reference: SETTLE (small error)
    states = set()
    for k in range(1, 300):                  # the reference climbs at 0.5 m/s, 0.2 m ahead
        zr = 3.0 + 0.005 * k
        out = h.update(k * DT, zr, zr - 0.2 if k > 10 else z, 0.5, vz_ref_m_s=0.5)
        states.add(out.state)
    assert HeightState.CHANGE not in states and HeightState.SETTLE in states
    # a step (no rate) of 1 m is still a CHANGE
    h.update(4.0, 5.0, 3.5, 0.0)
    assert h.state is HeightState.CHANGE


@pytest.fixture(scope='module')
def mission_3d():
    """Hover at (0, 0, 3); the mission (0,0,3) -> (4,0,5) -> (4,4,4); then the POSITION goal
    (1, 1, 3, 90 deg)."""
    from quad_plant.core.params import os4_params
    goal = bm.goal(40.0, 1.0, 1.0, 3.0, math.radians(90.0))
    m = bm.MissionRunner(os4_params(), [bm.mission(1.0, WAYPOINTS_3D), goal],
                         initial_position_m=(0.0, 0.0, 3.0))
    m.run_until(70.0)
    return m


def test_3d_mission_reaches_every_waypoint_without_motor_saturation(mission_3d):
    m = mission_3d
    b, log = m.runner.log(), m.log()
    (t0, plan), = m.missions
    assert plan.is_3d
    done = [e[0] for e in m.events if e[2] == 'MISSION_DONE' and e[3]]
    assert done and done[0] < 40.0
    j = (b.t_s >= t0) & (b.t_s <= done[0])
    p = b.state[j, 0:3]
    for w in WAYPOINTS_3D:
        d = np.max(np.abs(p - w), axis=1)        # the worst axis, at the closest instant
        assert d.min() < 0.25, (w, d.min())
    v = b.voltages_v[j]
    assert v.min() > 0.5 and v.max() < m.params.u_max_v - 0.5, (v.min(), v.max())
    assert not b.mix_saturated[j].any()
    # the height layer followed the planned z (no CHANGE climb) and the hold after the mission
    # is at the final z
    assert 1 not in set(b.height_state[j].tolist())
    assert abs(b.state[np.searchsorted(b.t_s, 39.9), 2] - 4.0) < 0.05
    # the twin's trajectory_ref: the plan point, C0 tick to tick
    tr = log.trajectory_ref
    k = np.array([mm.startswith('TRAJECTORY') for mm in log.mode])
    assert np.all(np.isfinite(tr[k]))
    assert np.max(np.linalg.norm(np.diff(tr[k, :3], axis=0), axis=1)) <= 2.0 * DT + 1e-6


def test_position_request_after_a_3d_mission_still_sequences_z_xy_yaw(mission_3d):
    m = mission_3d
    log, b = m.log(), m.runner.log()
    sel = log.t_s >= 40.0
    seq = [s for mo, s in zip(log.mode[sel], log.substate[sel]) if mo == 'POSITION']
    order = []
    for s in seq:
        if s in ('HEIGHT', 'XY', 'YAW', 'DONE') and (not order or order[-1] != s):
            order.append(s)
    assert order == ['HEIGHT', 'XY', 'YAW', 'DONE'], order
    n = min(len(log.t_s), len(b.t_s))
    height = sel[:n] & (log.substate[:n] == 'HEIGHT')
    xy0 = b.state[np.argmax(height), 0:2]
    assert np.max(np.linalg.norm(b.state[:n][height, 0:2] - xy0, axis=1)) < 0.15
    end = b.state[-1]
    assert abs(end[0] - 1.0) < 0.1 and abs(end[1] - 1.0) < 0.1 and abs(end[2] - 3.0) < 0.1


def _twin_bag(m, path):
    """The twin's flight as the node graph records it: odom (100 Hz, body velocity), mode,
    position_ref (the executive's), trajectory_ref (navigation's, stamped with odom)."""
    from quad_msgs_tools.bag.synth import SyntheticBag
    from quad_plant.core.rotation import rotation_matrix
    b, log = m.runner.log(), m.log()
    n = min(len(b.t_s), len(log.t_s))
    labels = list(m.mode_labels)
    with SyntheticBag(path) as bag:
        li = 0
        last_ref = None
        for k in range(n):
            t = float(log.t_s[k])
            t_ns = int(round(t * 1e9))
            while li < len(labels) and labels[li][0] <= t + 1e-9:
                bag.string('mode', t_ns, labels[li][1])
                li += 1
            s = b.state[k]
            q = s[6:10]
            v_b = rotation_matrix(q).T @ s[3:6]
            bag.odom(t_ns, s[0:3], rpy=tuple(b.euler_rad[k]), vel_b=v_b)
            ref = tuple(b.position_ref[k])
            if ref != last_ref:
                bag.pose('position_ref', t_ns, ref[:3], yaw=ref[3])
                last_ref = ref
            tr = log.trajectory_ref[k]
            if np.all(np.isfinite(tr)):
                bag.trajectory_ref(t_ns, tr[:3], tr[3:])
    return n


def test_bag_metrics_against_trajectory_ref_equal_the_twin(mission_3d, tmp_path):
    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag.metrics import flight_metrics
    from quad_msgs_tools.bag.report import format_metrics
    m = mission_3d
    n = _twin_bag(m, tmp_path / 'bag')
    met = flight_metrics(load_flight(tmp_path / 'bag'))
    traj = [s for s in met.segments if s.mode.startswith('TRAJECTORY')]
    assert len(traj) == 1
    tr = traj[0].tracking
    assert tr.reference == 'trajectory_ref'
    # the twin's own numbers: |p - trajectory_ref| over its TRAJECTORY ticks
    b, log = m.runner.log(), m.log()
    k = np.array([mm.startswith('TRAJECTORY') for mm in log.mode[:n]])
    e = np.linalg.norm(b.state[:n][k, 0:3] - log.trajectory_ref[:n][k, :3], axis=1)
    assert tr.rms_m == pytest.approx(float(np.sqrt(np.mean(e ** 2))), abs=0.01)
    assert tr.max_m == pytest.approx(float(e.max()), abs=0.01)
    assert tr.n == pytest.approx(int(k.sum()), abs=2)
    # and not the goal: against position_ref the same segment would be metres off
    assert tr.max_m < 0.5
    text = format_metrics(met)
    row = [ln for ln in text.splitlines() if ln.startswith('TRAJECTORY')][0]
    assert ' traj ' in row, row


def test_a_3d_mission_cancelled_midway_holds_the_height_it_is_at():
    from quad_plant.core.params import os4_params
    m = bm.MissionRunner(os4_params(), [bm.mission(1.0, WAYPOINTS_3D),
                                        bm.request(9.0, 'set_position')],
                         initial_position_m=(0.0, 0.0, 3.0))
    m.run_until(9.0)
    z_cancel = float(m.runner.state[2])
    assert 3.5 < z_cancel < 5.0          # climbing towards (4, 0, 5)
    m.run_until(16.0)
    b = m.runner.log()
    assert m.mode.value == 'POSITION'
    late = b.state[b.t_s >= 12.0, 2]
    assert np.max(np.abs(late - z_cancel)) < 0.15, (z_cancel, late.min(), late.max())
