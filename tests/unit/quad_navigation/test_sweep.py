"""Parameter sweeps (quad_navigation.core.sweep, quad-sweep): the run list, the table, and one
small sweep flown on both engines -- a process pool and a Dask LocalCluster of two worker
processes -- giving the same table, with a failing run reported in it.

The sweep: a 1 m x step (the executive's goal request, the position layer's PDT1 designed for
10 % overshoot, paper section 4.3) on OS4 and on OS4 with rotor 1 at 103 % thrust, each with a
valid mass and a refused one (-1 kg: the vehicle file's validation raises in the run).
"""
import math
import time

import numpy as np
import pytest

from quad_navigation.core import sweep as sw
from quad_navigation import sweep_cli

STEP = (('scenario.duration_s', 3.5), ('scenario.t_step_s', 0.2))
SPEC = sw.SweepSpec(scenario='step', fixed=STEP,
                    grid=(sw.Axis(('vehicle.mass_kg',), (0.53, -1.0)),
                          sw.Axis(('rotor_scale.1',), (1.0, 1.03))))


def test_grid_points_are_the_cartesian_product_first_axis_slowest():
    pts = SPEC.points()
    assert pts == [{'vehicle.mass_kg': 0.53, 'rotor_scale.1': 1.0},
                   {'vehicle.mass_kg': 0.53, 'rotor_scale.1': 1.03},
                   {'vehicle.mass_kg': -1.0, 'rotor_scale.1': 1.0},
                   {'vehicle.mass_kg': -1.0, 'rotor_scale.1': 1.03}]


def test_linspace_axis_hits_the_nominal_value_exactly_and_sets_names_together():
    ax = sweep_cli.parse_grid('rotor_scale.1,rotor_scale.2=0.85:1.15:31')
    assert ax.names == ('rotor_scale.1', 'rotor_scale.2') and len(ax.values) == 31
    assert ax.values[15] == 1.0 and ax.values[0] == 0.85 and ax.values[-1] == 1.15
    assert np.allclose(np.diff(ax.values), 0.01, atol=1e-12)
    p = sw.SweepSpec(grid=(ax,)).points()[3]
    assert p['rotor_scale.1'] == p['rotor_scale.2'] == 0.88


def test_monte_carlo_draws_are_seeded_and_in_run_order():
    draws = (sweep_cli.parse_draw('wind.speed_m_s=uniform:0:5'),
             sweep_cli.parse_draw('wind.seed=integers:0:1000'),
             sweep_cli.parse_draw('wind.turbulence=choice:light,moderate'))
    a = sw.SweepSpec(monte_carlo=draws, samples=50, seed=7).points()
    b = sw.SweepSpec(monte_carlo=draws, samples=50, seed=7).points()
    c = sw.SweepSpec(monte_carlo=draws, samples=50, seed=8).points()
    assert a == b and a != c and [p['sample'] for p in a] == list(range(50))
    v = np.array([p['wind.speed_m_s'] for p in a])
    assert v.min() >= 0.0 and v.max() < 5.0 and 1.5 < v.mean() < 3.5   # U(0, 5): mean 2.5
    assert {p['wind.turbulence'] for p in a} == {'light', 'moderate'}
    assert all(isinstance(p['wind.seed'], int) and 0 <= p['wind.seed'] < 1000 for p in a)


def test_unknown_names_are_refused_before_any_flight():
    with pytest.raises(ValueError, match='namespace'):
        sw.SweepSpec(grid=(sw.Axis(('mass_kg',), (1.0,)),))
    with pytest.raises(ValueError, match='no field'):
        sw.build_setup(sw.SweepSpec(fixed=(('wind.speeed_m_s', 1.0),)), {})
    with pytest.raises(ValueError, match='options'):
        sw.build_setup(sw.SweepSpec(fixed=(('scenario.nope', 1.0),)), {})
    assert sweep_cli.main(['--grid', 'vehicle.mass_kg', '--dry-run']) == 2


def test_csv_round_trip_is_exact(tmp_path):
    t = sw.SweepTable(['run', 'status', 'error', 'vehicle.mass_kg', 'crash', 'energy_j'],
                      [{'run': 0, 'status': 'ok', 'error': '', 'vehicle.mass_kg': 0.1 + 0.2,
                        'crash': False, 'energy_j': math.nan},
                       {'run': 1, 'status': 'error', 'error': 'ValueError: x, "y"',
                        'vehicle.mass_kg': -1.0, 'crash': True, 'energy_j': 1e-300}])
    t.to_csv(tmp_path / 't.csv')
    back = sw.SweepTable.from_csv(tmp_path / 't.csv')
    assert back.same_as(t) and back.rows[0]['vehicle.mass_kg'] == 0.30000000000000004


@pytest.fixture(scope='module')
def two_engines():
    """The same sweep on a 2-process pool and on a Dask LocalCluster of 2 worker processes."""
    from distributed import Client, LocalCluster
    t0 = time.monotonic()
    local = sw.run_sweep(SPEC, engine='local', workers=2, progress=False)
    t1 = time.monotonic()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        dask = sw.run_sweep(SPEC, engine='dask', scheduler=client, progress=False)
    t2 = time.monotonic()
    return local, dask, (t1 - t0, t2 - t1)


def test_both_engines_give_the_same_table(two_engines, tmp_path):
    local, dask, walls = two_engines
    assert local.engine == 'local' and dask.engine == 'dask' and dask.workers == 2
    assert local.table.columns == dask.table.columns
    assert [r['run'] for r in dask.table.rows] == [0, 1, 2, 3]
    assert local.table.same_as(dask.table), (local.table.rows, dask.table.rows)
    local.table.to_csv(tmp_path / 'a.csv')
    dask.table.to_csv(tmp_path / 'b.csv')
    assert (tmp_path / 'a.csv').read_bytes() == (tmp_path / 'b.csv').read_bytes()
    # (no bound on the wall times: a core-lane run under SCHED_IDLE beside the graph tests took
    # 480 s here; the engines' speed is benchmarks/bench_sweep.py's)
    print(f'local pool {walls[0]:.1f} s, dask cluster {walls[1]:.1f} s (wall)')


def test_a_failed_run_is_a_row_of_the_table_not_the_end_of_the_sweep(two_engines):
    local, _, _ = two_engines
    rows = local.table.rows
    bad = [r for r in rows if r['status'] == 'error']
    assert [r['run'] for r in bad] == [2, 3]
    for r in bad:
        assert 'mass_kg' in r['error'] and 'VehicleFileError' in r['error']
        assert all(math.isnan(r[m]) for m in sw.METRICS if m != 'crash')
    ok = [r for r in rows if r['status'] == 'ok']
    assert len(ok) == 2 and all(r['error'] == '' for r in ok)


def test_metrics_of_the_step_are_physical(two_engines):
    ok = [r for r in two_engines[0].table.rows if r['status'] == 'ok']
    nominal, imbalanced = ok
    # the PDT1 is designed for 10 % overshoot on a 1 m step (paper 4.3; 12.7 % when saturated)
    assert 5.0 < nominal['overshoot_pct'] < 15.0, nominal
    assert not nominal['crash'] and math.isnan(nominal['crash_t_s'])
    # hover power of OS4 is roughly 25-35 W per the plant's motor model: over 3.3 s
    assert 50.0 < nominal['energy_j'] < 150.0, nominal
    assert 0.0 < nominal['E_u_deg2_s'] and nominal['max_tilt_deg'] < 8.5
    # rotor 1 at 103 %: a constant torque the layers must hold against -- a different flight
    assert imbalanced['tracking_rms_m'] != nominal['tracking_rms_m']
    assert abs(imbalanced['energy_j'] - nominal['energy_j']) < 0.1 * nominal['energy_j']


def test_plot_marks_the_failed_runs(two_engines, tmp_path):
    fig = sw.plot_sweep(two_engines[0].table, tmp_path / 'p.png')
    assert (tmp_path / 'p.png').stat().st_size > 10_000
    labels = [t.get_text() for ax in fig.axes for t in (ax.get_legend().get_texts()
                                                        if ax.get_legend() else [])]
    assert 'failed run' in labels


def test_plot_takes_a_categorical_parameter(tmp_path):
    """A string parameter (a turbulence class) is plotted by category, not refused."""
    rows = [dict(run=i, status='ok', error='', **{'wind.turbulence': c}, tracking_rms_m=0.1 * i,
                 overshoot_m=0.0, energy_j=1.0, E_u_deg2_s=2.0, crash=False)
            for i, c in enumerate(['severe', 'light', 'moderate'])]
    t = sw.SweepTable(['run', 'status', 'error', 'wind.turbulence', 'tracking_rms_m',
                       'overshoot_m', 'energy_j', 'E_u_deg2_s', 'crash'], rows)
    fig = sw.plot_sweep(t, tmp_path / 'c.png')
    ticks = [x.get_text() for x in fig.axes[-1].get_xticklabels()]
    assert ticks == ['light', 'moderate', 'severe']
    line = fig.axes[0].get_lines()[0]
    assert list(line.get_xdata()) == [0.0, 1.0, 2.0]
    assert list(line.get_ydata()) == pytest.approx([0.1, 0.2, 0.0])
