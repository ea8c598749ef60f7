"""Scenario timetables without DDS: the shipped files, validation naming the entry, play order."""
import math
from pathlib import Path

import pytest

from quad_msgs_tools import topics
from quad_msgs_tools.operator.mission_io import InputError
from quad_msgs_tools.operator.scenario import load_scenario, parse_scenario, Timetable

SCENARIOS = Path(__file__).resolve().parents[3] / 'ros2_ws' / 'scenarios'


def test_table1_timetable_is_the_paper_e1():
    sc = load_scenario(SCENARIOS / 'table1_timetable.yaml')
    assert sc.time_offset_s == 20.0
    setup = [e for e in sc.entries if e.t_s < sc.time_offset_s]
    assert [e.request for e in setup] == ['takeoff', 'goal']
    assert (setup[1].goal.x, setup[1].goal.y, setup[1].goal.z, setup[1].goal.yaw_rad) == \
        (0.0, 0.0, 1.0, 0.0)
    table = [(e.t_s - sc.time_offset_s, e.request, e.goal) for e in sc.entries[2:]]
    expected = [(0.0, (0, 0, 5, 0)), (45.0, (0, 5, 5, math.pi / 2)),
                (70.0, (5, 0, 5.5, math.pi / 3)), (105.0, (0, 0, 5, 0))]
    for (t, req, g), (t_ref, ref) in zip(table, expected):
        assert req == 'goal' and t == t_ref
        assert (g.x, g.y, g.z, g.yaw_rad) == pytest.approx(ref)
    assert table[4][:2] == (130.0, 'flip')
    assert sc.entries[-1].service == topics.SRV_FLIP and sc.entries[-1].required
    assert sc.end_s == pytest.approx(20.0 + 130.0 + sc.end_after_s)


def test_search_pattern_is_the_paper_e2():
    sc = load_scenario(SCENARIOS / 'search_pattern.yaml')
    hover = [e for e in sc.entries if e.request == 'goal'][0]
    assert (hover.goal.x, hover.goal.y, hover.goal.z) == (0.0, 0.0, 5.0)
    mission = [e for e in sc.entries if e.request == 'mission'][0]
    assert [(p.x, p.y, p.z) for p in mission.points] == [(0, 0, 5), (5, 0, 5), (5, 5, 5),
                                                         (0, 5, 5)]
    assert mission.execute and mission.service == topics.SRV_EXECUTE_MISSION


def test_default_mission_is_short_and_complete():
    sc = load_scenario(SCENARIOS / 'default_mission.yaml')
    assert [e.request for e in sc.entries] == ['takeoff', 'goal', 'mission', 'land']
    mission = sc.entries[2]
    assert 3 <= len(mission.points) <= 4
    assert all(math.hypot(p.x, p.y) <= 4.0 for p in mission.points)
    assert sc.end_s < 60.0


def test_fbw_demo_plays_a_profile():
    sc = load_scenario(SCENARIOS / 'fbw_demo.yaml')
    prof = [e for e in sc.entries if e.request == 'joystick_profile'][0].profile
    assert prof is not None and prof.end == 'neutral'
    assert prof.sample(2.0)[0].axes == (0.0, 0.5, 0.0, 0.0)
    assert [e.service for e in sc.entries if e.request == 'mode'] == [
        topics.SRV_SET_MODE_FLY_BY_WIRE, topics.SRV_SET_MODE_POSITION]


GOOD = """\
name: tiny
end_after_s: 1.0
entries:
  - {t: 0.0, request: takeoff, required: true}
  - {t: 1.0, request: goal, x: 1, y: 0, z: 2}
  - {t: 1.0, request: mode, mode: position}
  - {t: 2.0, request: mission, points: [[0, 0, 2], [1, 1, 2]], execute: false}
"""


def test_timetable_order_and_end():
    sc = parse_scenario(GOOD, 'tiny.yaml', base_dir='.')
    tt = Timetable(sc)
    assert tt.due(-0.1) is None
    e = tt.due(0.0)
    assert e.request == 'takeoff' and e.label == 'tiny.yaml: entry 1 (line 4)'
    tt.done(e, True, 'ok')
    assert tt.due(0.5) is None
    tt.done(tt.due(1.0), True, '')
    assert tt.due(1.0).request == 'mode'
    tt.done(tt.due(1.0), False, 'already in POSITION')
    assert tt.due(2.0).service == ''           # execute: false -> no service call
    tt.done(tt.due(2.0), True, '')
    assert tt.finished and sc.end_s == 3.0
    assert tt.failed_required() == []


@pytest.mark.parametrize('text, match', [
    ('entries:\n  - {t: 0, request: takeoff}\n  - {t: 1, request: fly}\n',
     r"^s.yaml: entry 2 \(line 3\): request 'fly' is not one of"),
    ('entries:\n  - {t: 5, request: land}\n  - {t: 1, request: land}\n',
     r'entry 2 \(line 3\): t=1 is before the previous entry'),
    ('entries:\n  - {t: -1, request: land}\n', r'entry 1 \(line 2\): t=-1 is negative'),
    ('entries:\n  - {request: land}\n', r'entry 1 \(line 2\): missing t'),
    ('entries:\n  - {t: 0, request: goal, x: 0, y: 0, z: 20}\n',
     r'entry 1 \(line 2\): z=20 is above the envelope maximum 10'),
    ('entries:\n  - {t: 0, request: goal, x: 0, y: 0}\n', r'goal is missing z'),
    ('entries:\n  - {t: 0, request: goal, x: .nan, y: 0, z: 1}\n', r'x=nan is not a finite'),
    ('entries:\n  - {t: 0, request: flip, x: 1}\n',
     r"entry 1 \(line 2\): unknown key\(s\) \['x'\] for request 'flip'"),
    ('entries:\n  - {t: 0, request: mode, mode: acro}\n', r"mode 'acro' is not one of"),
    ('entries:\n  - {t: 0, request: land, required: maybe}\n', r"required='maybe'"),
    ('entries:\n  - {t: 0, request: mission, points: [[0, 0, 1], [0, 0, -3]]}\n',
     r'entry 1 \(line 2\): point 2: z=-3 is below'),
    ('entries:\n  - {t: 0, request: mission}\n', r'exactly one of points or file'),
    ('entries:\n  - {t: 0, request: mission, file: nowhere.yaml}\n',
     r'file nowhere.yaml not found'),
    ('entries:\n  - {t: 0, request: joystick_profile, rows: [{t: 0, axes: [2]}]}\n',
     r'axes\[0\]=2 \(roll\) is outside'),
    ('time_offset_s: 5\nsetup:\n  - {t: 6, request: takeoff}\n'
     'entries:\n  - {t: 0, request: land}\n',
     r'setup 1 \(line 3\): t=6 is not before time_offset_s=5'),
    ('entries: []\n', r'no entries'),
    ('entry:\n  - {t: 0, request: land}\n', r"unknown top-level key\(s\) \['entry'\]"),
    ('entries:\n  - {t: 0, request: land\n', r'line \d+: malformed YAML'),
    ('end_after_s: -2\nentries:\n  - {t: 0, request: land}\n', r'end_after_s=-2 is negative'),
    ('entries:\n  - {t: 0, request: land, retry_for_s: -1}\n', r'retry_for_s=-1 is negative'),
    ('entries:\n  - {t: 0, request: goal, x: 0, y: 0, z: 1, retry_for_s: 1}\n',
     r"unknown key\(s\) \['retry_for_s'\] for request 'goal'"),
    ('entries:\n  - [0, land]\n', r'entry 1 \(line 2\): .* is not a mapping'),
    ('entries:\n  - {t: 0, request: wind}\n', r'a wind entry needs at least one of'),
    ('entries:\n  - {t: 0, request: wind, turbulence: strong}\n',
     r"entry 1 \(line 2\): wind.turbulence: must be one of"),
    ('entries:\n  - {t: 0, request: wind, speed_m_s: .nan}\n', r'wind.speed_m_s'),
    ('entries:\n  - {t: 0, request: wind, update_rate_hz: 50}\n',
     r"unknown key\(s\) \['update_rate_hz'\] for request 'wind'"),
    ('entries:\n  - {t: 0, request: wind, gust: {start_s: 1, sped: 2}}\n',
     r"wind.gust: unknown key\(s\) \['sped'\]"),
])
def test_scenario_refusals_name_the_entry(text, match):
    with pytest.raises(InputError, match=match):
        parse_scenario(text, 's.yaml', base_dir='.')


def test_mission_file_and_profile_file_resolve_next_to_the_scenario(tmp_path):
    (tmp_path / 'm.csv').write_text('0,0,2\n1,0,2\n1,0,-2\n')
    (tmp_path / 's.yaml').write_text('entries:\n  - {t: 0, request: mission, file: m.csv}\n')
    with pytest.raises(InputError, match=r'm.csv: point 3 \(line 3\): z=-2 is below'):
        load_scenario(tmp_path / 's.yaml')


class _Future:
    def __init__(self, label=None):
        self._label = label

    def done(self):
        return self._label is not None

    def exception(self):
        return None

    def result(self):
        from types import SimpleNamespace
        return SimpleNamespace(current_state=SimpleNamespace(label=self._label))


class _Client:
    """get_state of a node: its first answer is lost (never comes), the second says 'active'."""

    def __init__(self):
        self.asked, self.removed = 0, []

    def service_is_ready(self):
        return True

    def call_async(self, _req):
        self.asked += 1
        return _Future(None if self.asked == 1 else 'active')

    def remove_pending_request(self, fut):
        self.removed.append(fut)


class _Node:
    def __init__(self):
        from types import SimpleNamespace
        self.clients = {}
        self.logger = SimpleNamespace(info=lambda *_a, **_k: None)

    def create_client(self, _type, name):
        self.clients[name] = _Client()
        return self.clients[name]

    def destroy_client(self, _cli):
        pass

    def get_logger(self):
        return self.logger


def test_graph_wait_asks_again_when_an_answer_is_lost(monkeypatch):
    """A lost get_state response (FastDDS 'failed to send response (timeout)', seen in CI) is
    given up after ANSWER_TIMEOUT_S and asked again; before, the scenario waited out its 300 s
    on a node that had been active all along."""
    import quad_msgs_tools.operator.scenario_node as sn
    clock = {'t': 100.0}
    monkeypatch.setattr(sn.time, 'monotonic', lambda: clock['t'])
    node = _Node()
    wait = sn.GraphWait(node, ['plant_sim'], timeout_s=300.0)
    cli = node.clients['plant_sim/get_state']
    ok, _ = wait.poll()
    assert ok and not wait.done and cli.asked == 1
    for _ in range(3):                 # 1.5 s: the answer may still come, not asked again
        clock['t'] += 0.5
        assert wait.poll()[0] and cli.asked == 1 and not wait.done
    clock['t'] += 1.0                  # 2.5 s: given up ...
    wait.poll()
    assert len(cli.removed) == 1
    clock['t'] += 0.5                  # ... and asked again at the next poll
    wait.poll()
    assert cli.asked == 2
    ok, _ = wait.poll()
    assert ok and wait.done and wait.states == {'plant_sim': 'active'}


def test_a_wind_entry_keeps_its_keys_for_both_harnesses():
    sc = parse_scenario('entries:\n  - {t: 2.0, request: wind, speed_m_s: 3, direction_deg: 90,'
                        ' gust: {start_s: 1.0, rise_s: 0.5, speed_m_s: 2.0}}\n'
                        '  - {t: 4.0, request: wind, turbulence: light, seed: 4}\n',
                        's.yaml', base_dir='.')
    first, second = sc.entries
    assert first.request == 'wind' and first.service == '' and first.t_s == 2.0
    assert first.wind_block == {'speed_m_s': 3, 'direction_deg': 90,
                                'gust': {'start_s': 1.0, 'rise_s': 0.5, 'speed_m_s': 2.0}}
    assert second.wind_block == {'turbulence': 'light', 'seed': 4}
    assert first.describe().startswith('wind {')
    # the batch twin's timetable carries the same mapping
    from quad_navigation.core.batch_mission import timetable_from_scenario
    tt, _ = timetable_from_scenario(sc)
    assert [(e.t_s, e.kind, e.data['block']) for e in tt] == \
        [(2.0, 'wind', first.wind_block), (4.0, 'wind', second.wind_block)]
