"""The paper's Table 1 flight (E1) through the README's main command, and its batch twin.

One flight of ``fly.sh --scenario table1_timetable.yaml`` (the whole node graph, lockstepped,
recorded to a bag) serves three requirements:

- ``fly.sh --scenario`` flies the Table 1 file (issue 8);
- the section 9 acceptance criteria of E1 (the legs and the flip) hold on the node graph, scored
  by the experiment's own metric code on the recorded bag (experiments.bag_flight.BagFlight),
  not only on the batch twin (issue 15);
- the batch twin (quad_navigation.core.batch_mission.MissionRunner, the same executive,
  navigation and looping cores) flies the same timetable to the same mode sequence, identical,
  and the same trajectory (issue 9). The twin sends each request at the sim time the graph's
  executive accepted it (the scenario player on a loaded machine is up to a few tenths of a
  second late; the executive stamps its transitions); what remains is the graph's DDS hop of the
  100 Hz outer loops and the jitter of those stamps (a node's clock is the last /clock it
  received). Tolerance: per-leg RMS distance <= 5 cm on every leg before the flip (measured
  1.4-3.7 cm on a loaded 2-core machine), max <= 0.25 m (measured up to 0.18 m, on the fast
  diagonal leg: 0.05 s of timing at 2.4 m/s); after the open-loop flip, the most
  timing-sensitive part, RMS <= 0.1 m (measured 0.05 m).
"""

import numpy as np
import pytest

from tests_common import alive, graph_twin, pids_started, REPO, run_script

SCENARIO = REPO / 'ros2_ws' / 'scenarios' / 'table1_timetable.yaml'
T_OFFSET_S = 20.0      # the scenario's time_offset_s: Table 1's t = 0
LEGS_AND_FLIP = ['GOAL'] * 4 + ['FLIP']


@pytest.fixture(scope='module')
def graph_flight(tmp_path_factory):
    import os
    run_dir = tmp_path_factory.mktemp('table1') / 'run'
    res = run_script(['bash', str(REPO / 'ros2_ws' / 'scripts' / 'fly.sh'), '--scenario',
                          str(SCENARIO), '--run-dir', str(run_dir)],
                         env=dict(os.environ), timeout=1800)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-5000:]
    assert not [n for n, p in pids_started(out).items() if alive(p)], out
    from quad_msgs_tools.bag.load import load_flight
    return load_flight(run_dir / 'bag'), out + (run_dir / 'scenario.log').read_text()


@pytest.fixture(scope='module')
def twin(graph_flight):
    return graph_twin(SCENARIO, graph_flight[0])


def test_fly_sh_flies_the_table1_scenario(graph_flight):
    fl, out = graph_flight
    assert 'scenario table1_timetable' in out      # the player played that file
    assert 'summary:' in out and 'INCOMPLETE' not in out
    modes = [v for _, v in fl.strings['mode']]
    assert modes[0] == 'LANDED' and 'TAKE_OFF' in modes
    assert any(m.startswith('LOOPING:SPIN') for m in modes)
    assert modes[-1] == 'POSITION:DONE'


def test_e1_acceptance_on_the_node_graph(graph_flight):
    """Every section 9 criterion of E1, measured on the graph's bag by E1's own code."""
    from experiments import e1_timetable as e1
    from experiments.bag_flight import BagFlight
    fl, _ = graph_flight
    bf = BagFlight(fl, t_offset_s=T_OFFSET_S)
    bf.request_times_s = bf.accepted_times(LEGS_AND_FLIP)
    res = e1.run(bf)
    names = sorted(c.name for c in res.checks)
    assert len(names) == 13, names
    failed = [f'{c.name}: {c.criterion}; measured {c.measured}' for c in res.checks
              if not c.passed]
    assert not failed, failed


def test_twin_flies_the_same_mode_sequence(graph_flight, twin):
    from experiments.bag_flight import BagFlight
    fl, _ = graph_flight
    graph = [v for _, v in BagFlight(fl).mode_labels]
    graph = [v for i, v in enumerate(graph) if i == 0 or graph[i - 1] != v]
    assert graph == [v for _, v in twin.mode_labels]


def test_twin_flies_the_same_trajectory(graph_flight, twin):
    from experiments.bag_flight import BagFlight
    fl, _ = graph_flight
    g = BagFlight(fl).runner.log()
    b = twin.runner.log()
    pb = np.column_stack([np.interp(g.t_s, b.t_s, b.position_m[:, k]) for k in range(3)])
    d = np.linalg.norm(g.position_m - pb, axis=1)
    starts = BagFlight(fl, T_OFFSET_S).accepted_times(LEGS_AND_FLIP)
    edges = [0.0] + [T_OFFSET_S + t for t in starts] + [float(g.t_s[-1]) + 1e-6]
    report = []
    for k, (t0, t1) in enumerate(zip(edges[:-1], edges[1:])):
        j = (g.t_s >= t0) & (g.t_s < t1)
        rms, mx = float(np.sqrt(np.mean(d[j] ** 2))), float(np.max(d[j]))
        report.append((round(t0, 2), round(rms, 3), round(mx, 3)))
        if k < len(edges) - 2:       # the set-up and the four legs
            assert rms <= 0.05 and mx <= 0.25, report
        else:                        # the flip and its recovery
            assert rms <= 0.10, report
    print('graph vs twin (leg start, RMS, max) [s, m, m]:', report)
