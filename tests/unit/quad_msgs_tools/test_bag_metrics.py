"""quad-bag metrics on synthetic bags with known answers (bag/load, metrics, report; no ROS)."""
import csv
import json
import math

import numpy as np
import pytest

from quad_msgs_tools.bag.cli import run
from quad_msgs_tools.bag.load import load_flight
from quad_msgs_tools.bag.metrics import flight_metrics, hold_intervals, max_hold
from quad_msgs_tools.bag.report import format_metrics
from quad_msgs_tools.bag.synth import SyntheticBag

S = 1_000_000_000
DT = 10_000_000  # 100 Hz


@pytest.fixture(scope='module')
def flight_bag(tmp_path_factory):
    """10 s: POSITION for 5 s, then TRAJECTORY.

    - odom 0.1 m off the reference in x (then 0.1 m in z after 5 s): RMS = max = 0.1 m.
    - motor_cmd 6 V on all rotors, rotor 4 at 12 V (saturated) during [1, 2) s, and one
      command of 13 V / -1 V (clamped for energy) during [3, 4) s; rotor_state 2 A everywhere.
    - attitude_cmd roll 2 deg, pitch 8 deg (at the tilt limit) for 0..10 s.
    - height/state CHANGE -> SETTLE -> HOVER at 0, 2, 4 s.
    """
    path = tmp_path_factory.mktemp('m') / 'flight'
    with SyntheticBag(path) as b:
        b.string('mode', 0, 'POSITION')
        b.string('height/state', 0, 'CHANGE')
        b.string('height/state', 2 * S, 'SETTLE')
        b.string('height/state', 4 * S, 'HOVER')
        b.string('mode', 5 * S, 'TRAJECTORY')
        b.path('waypoints', 0, [(1.0, 0.0, 5.0), (4.0, 3.0, 5.0)])
        for k in range(1001):
            t = k * DT
            off = (0.1, 0.0, 0.0) if t < 5 * S else (0.0, 0.0, 0.1)
            ref = (1.0 + 0.003 * k, 0.0, 5.0)
            b.pose('position_ref', t, ref, yaw=0.0)
            b.odom(t, tuple(r + o for r, o in zip(ref, off)), vel_b=(0.3, 0.4, 0.0))
            v4 = 12.0 if S <= t < 2 * S else 6.0
            v = [6.0, 6.0, 6.0, v4]
            if 3 * S <= t < 4 * S:
                v = [13.0, -1.0, 6.0, 6.0]
            b.joints('motor_cmd', t, v)
            b.joints('rotor_state', t, [2.0] * 4, [300.0] * 4)
            b.attitude(t, math.radians(2.0), math.radians(8.0))
        b.diagnostics(9 * S, '/quad/plant_sim', {'energy_j': 480.25, 'other': 3})
    return path


@pytest.fixture(scope='module')
def metrics(flight_bag):
    return flight_metrics(load_flight(flight_bag))


def test_load_flight_arrays(flight_bag):
    f = load_flight(flight_bag)
    assert f.namespace == '/quad'
    assert len(f.odom) == 1001 and f.odom['pos'].shape == (1001, 3)
    assert f.motor_cmd['v'].shape == (1001, 4)
    np.testing.assert_allclose(f.odom.t[:3], [0.0, 0.01, 0.02], atol=1e-9)
    np.testing.assert_allclose(np.degrees(f.attitude_cmd['rpy'][0, :2]), [2.0, 8.0], atol=1e-9)
    np.testing.assert_allclose(f.odom['vel_w'][0], [0.3, 0.4, 0.0], atol=1e-12)


def test_metrics_known_answers(metrics):
    m = metrics
    assert m.duration_s == pytest.approx(10.0)
    tr = m.overall.tracking
    assert tr.rms_m == pytest.approx(0.1, abs=1e-9)
    assert tr.max_m == pytest.approx(0.1, abs=1e-9)
    assert [s.mode for s in m.segments] == ['POSITION', 'TRAJECTORY']
    pos, traj = m.segments
    assert pos.duration_s == pytest.approx(5.0)
    assert pos.tracking.xy.rms_m == pytest.approx(0.1, abs=1e-9)
    assert pos.tracking.z.max_m == pytest.approx(0.0, abs=1e-9)
    assert pos.tracking.reference == 'position_ref'
    # a bag recorded before trajectory_ref existed: TRAJECTORY has no tracking numbers (the
    # goal is not what it tracked), the overall pools the POSITION segment only
    assert traj.tracking.reference == 'trajectory_ref'
    assert traj.tracking.rms_m is None and traj.tracking.n == 0
    assert tr.n == 500
    # Energy: 4 rotors x 6 V x 2 A = 48 W; rotor 4 at 12 V for 1 s: +12 J; during [3,4) s
    # the rotors see 12 (13 clamped), 0 (-1 clamped), 6, 6 V: 48 W again. 10 s -> 492 J.
    assert m.overall.electrical_energy_j == pytest.approx(492.0, abs=0.01)
    assert pos.electrical_energy_j == pytest.approx(5 * 48 + 12, abs=0.01)
    # E_u = (2^2 + 8^2) deg^2 x 10 s
    assert m.overall.control_effort.e_u_deg2_s == pytest.approx(680.0, rel=1e-6)
    assert m.overall.control_effort.tilt_saturated_s == pytest.approx(10.0, abs=1e-6)
    sat = m.overall.motor_saturation
    assert sat.any_s == pytest.approx(2.0, abs=1e-6)  # [1,2) at 12 V, [3,4) at 13/-1 V
    assert sat.per_rotor_s == pytest.approx([1.0, 1.0, 0.0, 1.0], abs=1e-6)
    assert sat.any_frac == pytest.approx(0.2, abs=1e-6)
    assert m.overall.peak_speed_xy_m_s == pytest.approx(0.5)
    assert m.diagnostics_energy == {'/quad/plant_sim: energy_j': pytest.approx(480.25)}


def test_waypoint_reach(metrics):
    m = metrics
    (wp,) = m.waypoints
    p0, p1 = wp.points
    assert p0.min_dist_m == pytest.approx(0.1, abs=1e-9)  # x = 1.1 at t = 0
    assert p0.t_s == pytest.approx(0.0)
    # closest to (4, 3, 5): the path runs x = 1.1 .. 4.1 (z 5.1 after 5 s), y = 0
    assert p1.min_dist_xy_m == pytest.approx(3.0, abs=1e-6)


def test_transitions(metrics):
    m = metrics
    tr = [(round(x.t_s, 6), x.topic, x.from_state, x.to_state) for x in m.transitions]
    assert tr == [(0.0, 'height/state', None, 'CHANGE'), (0.0, 'mode', None, 'POSITION'),
                  (2.0, 'height/state', 'CHANGE', 'SETTLE'),
                  (4.0, 'height/state', 'SETTLE', 'HOVER'),
                  (5.0, 'mode', 'POSITION', 'TRAJECTORY')]


def test_hold_never_bridges_a_gap():
    t = np.array([0.0, 0.01, 0.02, 5.0, 5.01])
    dt = hold_intervals(t, 0.0, 10.0, max_hold(t))
    # median period 0.01 -> holds of at most 0.05 s; the 5 s gap is not counted
    assert dt.sum() == pytest.approx(0.01 + 0.01 + 0.05 + 0.01 + 0.05)


def test_cli_metrics_json_and_table(flight_bag, tmp_path, capsys):
    assert run(['-q', 'metrics', str(flight_bag), '--json', '-o', str(tmp_path / 'm.json')]) == 0
    m = json.loads((tmp_path / 'm.json').read_text())
    assert m['overall']['tracking']['rms_m'] == pytest.approx(0.1)
    typed = flight_metrics(load_flight(flight_bag))
    assert m == typed.as_dict()
    out = format_metrics(typed)
    assert 'POSITION' in out and 'TRAJECTORY' in out and 'height/state' in out


def test_the_json_form_keeps_its_keys(metrics):
    """as_dict() is what `quad-bag metrics --json` prints: its keys, in order, are a contract
    (fly.py's summary, the system tests and saved metrics.json files read them)."""
    d = metrics.as_dict()
    assert list(d) == ['bag', 'duration_s', 'start_ns', 'namespace', 'time_base',
                       'diagnostics_energy_key', 'overall', 'segments', 'waypoints',
                       'transitions', 'diagnostics_energy']
    window = ['t_start_s', 't_end_s', 'duration_s', 'tracking', 'electrical_energy_j',
              'electrical_energy_diag_j', 'control_effort', 'motor_saturation',
              'peak_speed_xy_m_s']
    assert list(d['overall']) == window + ['path_deviation', 'estimation']
    assert [list(s) for s in d['segments']] == [window + ['mode', 'path_deviation',
                                                          'estimation']] * 2
    assert d['overall']['estimation'] is None       # no ground_truth/odom: odom is the truth
    assert list(d['overall']['tracking']) == ['rms_m', 'max_m', 'n', 'xy', 'z', 'reference']
    assert list(d['overall']['tracking']['xy']) == ['rms_m', 'max_m', 'n']
    assert list(d['overall']['control_effort']) == ['e_u_deg2_s', 'tilt_saturated_s',
                                                    'tilt_saturated_frac', 'covered_s']
    assert list(d['overall']['motor_saturation']) == ['any_s', 'any_frac', 'per_rotor_s',
                                                      'covered_s']
    assert list(d['waypoints'][0]) == ['t_s', 'n', 'points']
    assert list(d['waypoints'][0]['points'][0]) == ['index', 'waypoint', 'min_dist_m',
                                                    'min_dist_xy_m', 't_s']
    assert d['transitions'][0] == {'t_s': 0.0, 'topic': 'height/state', 'from': None,
                                   'to': 'CHANGE'}
    assert json.loads(json.dumps(d)) == d


def test_cli_info_plot_export(flight_bag, tmp_path, capsys):
    assert run(['-q', 'info', str(flight_bag), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['topics']['/quad/odom']['count'] == 1001
    assert info['topics']['/quad/odom']['rate_hz'] == pytest.approx(100.1, rel=1e-3)
    assert run(['-q', 'plot', str(flight_bag), '-o', str(tmp_path / 'p')]) == 0
    for name in ('path3d.png', 'states.png', 'controls.png'):
        assert (tmp_path / 'p' / name).stat().st_size > 10_000
    assert run(['-q', 'plot', str(flight_bag), str(flight_bag), '--xy-compare',
                '-o', str(tmp_path / 'c')]) == 0
    assert (tmp_path / 'c' / 'xy_compare.png').exists()
    assert run(['-q', 'export', str(flight_bag), '-o', str(tmp_path / 'csv')]) == 0
    with open(tmp_path / 'csv' / 'quad_motor_cmd.csv', newline='') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1001
    assert list(rows[0])[:2] == ['t_ns', 't_s'] and 'effort.3' in rows[0]
    assert float(rows[149]['effort.3']) == 12.0 and float(rows[150]['t_s']) == 1.5
    assert json.loads(rows[0]['name']) == ['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4']


def test_analysis_modules_import_no_ros():
    """load/metrics/report/recover/export/plot/cli are usable without rclpy or message
    packages."""
    import subprocess
    import sys
    code = ('import sys\n'
            'import quad_msgs_tools.bag.load, quad_msgs_tools.bag.metrics\n'
            'import quad_msgs_tools.bag.report, quad_msgs_tools.bag.recover\n'
            'import quad_msgs_tools.bag.export, quad_msgs_tools.bag.plot\n'
            'import quad_msgs_tools.bag.cli\n'
            'bad = [m for m in sys.modules if m.split(".")[0] == "rclpy"'
            ' or m.split(".")[0].endswith("_msgs")]\n'
            'assert not bad, bad\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


def test_path_deviation_diag_energy_and_header_time(tmp_path):
    """TRAJECTORY segment: odom 0.2 m beside the planned path; the plant's cumulative energy
    counter at 1 Hz (48 W); odom received in bursts (bag times) but stamped regularly."""
    path = tmp_path / 'traj'
    with SyntheticBag(path) as b:
        b.string('mode', 0, 'POSITION')
        b.string('mode', 2 * S, 'TRAJECTORY')
        b.path('planned_path', 2 * S, [(0.0, 0.0, 5.0), (10.0, 0.0, 5.0)])
        for k in range(1001):
            stamp = k * DT + 1_000_000  # (a zero stamp means "unset")
            received = (k // 10) * 10 * DT + 5 * DT  # bursts of 10 every 0.1 s
            b.odom(max(received, stamp), (0.01 * k, 0.2, 5.0), stamp_ns=stamp)
        for s in range(11):
            b.diagnostics(s * S, '/quad/plant_sim: plant', {'energy_j_total': 48.0 * s})
    f = load_flight(path)
    assert f.time_base['odom'] == 'header'
    np.testing.assert_allclose(f.odom.t, np.arange(1001) * 0.01 + 0.001, atol=1e-9)
    m = flight_metrics(f)
    pos, traj = m.segments
    assert pos.path_deviation is None
    assert traj.path_deviation.rms_m == pytest.approx(0.2, abs=1e-9)
    assert traj.path_deviation.max_m == pytest.approx(0.2, abs=1e-9)
    assert m.overall.path_deviation.n == traj.path_deviation.n == 801
    assert traj.electrical_energy_diag_j == pytest.approx(48.0 * 8, abs=1e-6)
    assert m.overall.electrical_energy_diag_j == pytest.approx(480.0, abs=1e-6)


@pytest.fixture(scope='module')
def traj_bag(tmp_path_factory):
    """Issue 14's first-user flight, shortened: POSITION holds the goal x = 2 m for 2 s, then
    TRAJECTORY flies a planned line back to x = 0 (trajectory_ref moves at 0.5 m/s, odom 0.1 m
    behind it in y), then FLY_BY_WIRE (the integrated velocity reference, odom 0.2 m off in z).
    position_ref stays at the goal x = 2 m throughout, as the executive publishes it."""
    path = tmp_path_factory.mktemp('t') / 'flight'
    with SyntheticBag(path) as b:
        b.string('mode', 0, 'POSITION:HOLD')
        b.pose('position_ref', 0, (2.0, 0.0, 3.0))
        b.string('mode', 2 * S, 'TRAJECTORY')
        b.string('mode', 6 * S, 'FLY_BY_WIRE:ACTIVE')
        for k in range(801):
            t = k * DT
            if t < 2 * S:
                ref, off = None, (0.05, 0.0, 0.0)
                pos = (2.05, 0.0, 3.0)
            elif t < 6 * S:
                ref = (2.0 - 0.5 * (t - 2 * S) / S, 0.0, 3.0)
                off = (0.0, 0.1, 0.0)
            else:
                ref = (0.0, 0.3 * (t - 6 * S) / S, 3.0)
                off = (0.0, 0.0, 0.2)
            if ref is not None:
                b.trajectory_ref(t, ref, (-0.5, 0.0, 0.0))
                pos = tuple(r + o for r, o in zip(ref, off))
            b.odom(t, pos)
    return path


def test_each_segment_is_scored_against_the_reference_it_tracks(traj_bag):
    m = flight_metrics(load_flight(traj_bag))
    pos, traj, fbw = m.segments
    assert pos.tracking.reference == 'position_ref'
    assert pos.tracking.rms_m == pytest.approx(0.05, abs=1e-9)
    # TRAJECTORY: 0.1 m from trajectory_ref, although the goal (x = 2) is up to 2 m away
    assert traj.tracking.reference == 'trajectory_ref'
    assert traj.tracking.rms_m == pytest.approx(0.1, abs=1e-9)
    assert traj.tracking.max_m == pytest.approx(0.1, abs=1e-9)
    assert traj.tracking.n == 400
    assert fbw.tracking.reference == 'trajectory_ref'
    assert fbw.tracking.z.rms_m == pytest.approx(0.2, abs=1e-9)
    overall = m.overall.tracking
    assert overall.reference == 'per segment' and overall.n == 801
    assert overall.max_m == pytest.approx(0.2, abs=1e-9)
    f = load_flight(traj_bag)
    np.testing.assert_allclose(f.trajectory_ref['vel'][0], (-0.5, 0.0, 0.0), atol=1e-12)
    text = format_metrics(m)
    rows = {ln.split()[0]: ln for ln in text.splitlines()
            if ln.startswith(('POSITION', 'TRAJECTORY', 'FLY_BY_WIRE'))}
    assert ' goal ' in rows['POSITION:HOLD'] and ' traj ' in rows['TRAJECTORY']
    assert '0.100' in rows['TRAJECTORY'] and '2.0' not in rows['TRAJECTORY'].split('traj')[1][:20]


def test_an_older_bag_shows_dashes_for_the_tracking_of_trajectory(flight_bag):
    text = format_metrics(flight_metrics(load_flight(flight_bag)))
    row = [ln for ln in text.splitlines() if ln.startswith('TRAJECTORY')][0]
    cells = row.split()
    i = cells.index('traj')
    assert cells[i + 1] == '-' and cells[i + 2] == '-', row


def test_states_plot_draws_trajectory_ref_and_the_goal_only_where_tracked(traj_bag, tmp_path,
                                                                          monkeypatch):
    from quad_msgs_tools.bag import plot
    seen = {}

    def keep(fig):
        seen.setdefault('figs', []).append(fig)
    monkeypatch.setattr(plot.plt, 'close', keep)
    flight = load_flight(traj_bag)
    plot.plot_states(flight, tmp_path / 'states.png')
    plot.plot_path3d(flight, tmp_path / 'path3d.png')
    states, path3d = seen['figs']
    ax_x = [a for a in states.axes if a.get_ylabel() == 'x [m]'][0]
    lines = {ln.get_label(): ln for ln in ax_x.get_lines()}
    tr = lines['trajectory_ref']
    assert tr.get_xdata()[0] == pytest.approx(2.0) and tr.get_ydata()[-1] == pytest.approx(0.0)
    goal = lines['goal (position_ref)']
    gx, gy = np.asarray(goal.get_xdata()), np.asarray(goal.get_ydata(), dtype=float)
    assert np.all(np.isfinite(gy[(gx > 0.1) & (gx < 1.9)]))     # POSITION: the goal, a step
    assert np.all(np.isnan(gy[(gx > 2.1) & (gx < 7.9)]))        # not where it is not tracked
    labels = [ln.get_label() for ln in path3d.axes[0].get_lines()]
    assert 'trajectory_ref' in labels and 'position_ref (goal)' in labels


def test_a_flight_on_the_estimator_scores_the_truth_and_the_estimate_apart(tmp_path):
    """ground_truth/odom (the plant) 0.2 m from the goal in x; odom (the estimate) 5 mm from the
    truth in y and 2 deg off in roll, 0.1 m/s off in vz. Tracking is the truth's (0.2 m, not the
    estimate's), the estimation numbers are the estimate's against the truth; the namespace
    is not taken from ground_truth/odom; the plots gain estimation.png."""
    path = tmp_path / 'est'
    with SyntheticBag(path) as b:
        b.string('mode', 0, 'POSITION')
        for k in range(501):
            t = k * DT
            b.pose('position_ref', t, (1.0, 0.0, 2.0))
            b.odom(t, (1.2, 0.0, 2.0), rel='ground_truth/odom')
            b.odom(t, (1.2, 0.005, 2.0), rpy=(math.radians(2.0), 0.0, 0.0),
                   vel_b=(0.0, 0.0, 0.1))
    f = load_flight(path)
    assert f.namespace == '/quad' and len(f.ground_truth) == 501
    m = flight_metrics(f)
    tr, e = m.overall.tracking, m.overall.estimation
    assert tr.rms_m == pytest.approx(0.2, abs=1e-9) and tr.max_m == pytest.approx(0.2, abs=1e-9)
    assert e.n == 501
    assert e.position.rms_m == pytest.approx(0.005, abs=1e-9)
    assert e.xy.max_m == pytest.approx(0.005, abs=1e-9) and e.z.max_m == pytest.approx(0.0)
    assert e.attitude_rms_deg == pytest.approx(2.0, abs=1e-6)
    # the 0.1 m/s body vz of a 2 deg rolled estimate, in the world: 0.1 m/s of error
    assert e.velocity_rms_m_s == pytest.approx(0.1, abs=1e-9)
    assert m.segments[0].estimation.n == 501
    text = format_metrics(m)
    assert 'estimate against the truth' in text and '0.0050' in text
    from quad_msgs_tools.bag.plot import plot_flight
    names = [p.name for p in plot_flight(f, tmp_path / 'plots')]
    assert names == ['path3d.png', 'states.png', 'controls.png', 'estimation.png']
