"""The scenario player as a process against a fake executive (a RosProbe) at a 5x /clock.

The fake clock is gated: it holds at each entry's time (+ one 25 ms tick) until the fake
executive has seen that entry's request and the player has logged its answer. Each request must
then arrive within one tick of its sim time, and never before it: exact sim-time bounds that a
loaded machine cannot move (an ungated 5x clock ran 0.3 s of sim time per 60 ms of wall delay).
"""
import math
import re
import subprocess

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy
from std_srvs.srv import Trigger

from quad_msgs_tools import qos
from quad_msgs_tools.convert import parse_pose, stamp_to_ns
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe

MODULE = 'quad_msgs_tools.operator.scenario_node'
PARAMS_FILE = CONFIG_DIR / 'operator.yaml'
START_NS = 100_000_000_000           # the fake plant's clock starts at 100 s

TINY = """\
name: tiny
end_after_s: 1.0
entries:
  - {t: 0.5, request: takeoff, required: true, retry_for_s: 2.0}
  - {t: 2.0, request: goal, x: 1.0, y: 2.0, z: 3.0, yaw_deg: 90}
  - {t: 3.0, request: mission, points: [[0, 0, 2], [1, 0, 2], [1, 1, 2.5]]}
  - {t: 4.0, request: flip, required: %s}
  - {t: 4.5, request: joystick_profile, end: neutral,
     rows: [{t: 0.0, axes: [0, 0.5, 0, 0]}, {t: 0.5, axes: [0, 0, 0, 0]}]}
"""


class FakeExecutive:
    """Trigger services, goal/waypoint subscribers, a planner that answers with planned_path, and
    /clock at 5x real time (25 ms of sim every 5 ms)."""

    def __init__(self, probe: RosProbe):
        n = probe.node
        self.sim_ns = START_NS
        self.calls: list[tuple[str, float]] = []
        self.goals = probe.collect(PoseStamped, '/quad/goal_pose', qos.COMMAND)
        self.joys = probe.collect(Joy, '/joy', qos.COMMAND)
        self.diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.waypoints: list[tuple[float, Path]] = []
        self.plan_pub = n.create_publisher(Path, '/quad/planned_path', qos.LATCHED)
        n.create_subscription(Path, '/quad/waypoints', self._on_waypoints, qos.COMMAND)
        self._srv = [self._service(n, 'takeoff', True, 'taking off', refuse_first=True),
                     self._service(n, 'execute_mission', True, 'mission started'),
                     self._service(n, 'flip', False, 'refused: not hovering')]
        self.clock_pub = n.create_publisher(Clock, '/clock', qos.CLOCK)
        self.timer = None
        self.probe = probe
        self.output = lambda: ''     # the player's log (set once it runs)
        self.gates: list[tuple[float, object]] = []   # (sim s, predicate): hold there until
        self.held_s: list[float] = []

    def sim_s(self) -> float:
        return (self.sim_ns - START_NS) * 1e-9

    def _service(self, node, name, success, message, refuse_first=False):
        def cb(request, response):
            self.calls.append((name, self.sim_s()))
            first = sum(1 for c in self.calls if c[0] == name) == 1
            response.success = success and not (refuse_first and first)
            response.message = 'state not fresh' if refuse_first and first else message
            return response
        return node.create_service(Trigger, f'/quad/{name}', cb)

    def _on_waypoints(self, msg: Path):
        self.waypoints.append((self.sim_s(), msg))
        self.plan_pub.publish(msg)      # "planned": the same path, stamped like the request

    def holding(self) -> bool:
        for t_gate, pred in self.gates:
            if self.sim_s() >= t_gate - 1e-9 and not pred():
                if not self.held_s or self.held_s[-1] != t_gate:
                    self.held_s.append(t_gate)
                return True
        return False

    def start_clock(self):
        def tick():
            if not self.holding():
                self.sim_ns += 25_000_000
            self.clock_pub.publish(Clock(clock=Time(sec=self.sim_ns // 10**9,
                                                    nanosec=self.sim_ns % 10**9)))
        self.timer = self.probe.node.create_timer(0.005, tick)

    def n_calls(self, name: str) -> int:
        return sum(1 for c in self.calls if c[0] == name)

    def pushed_joy(self) -> list:
        return [m for m in self.joys if tuple(m.axes) == (0.0, 0.5, 0.0, 0.0)]


TICK_S = 0.025


def _gates(fake: FakeExecutive) -> list:
    """Hold the clock at each entry time + one tick until its request (and the answer) is in."""
    log = fake.output
    return [
        (0.0, lambda: 'timetable started at clock' in log()),      # t0 = START exactly
        (0.5 + TICK_S, lambda: fake.n_calls('takeoff') >= 1 and 'retrying in 0.5 s' in log()),
        (1.025 + TICK_S, lambda: fake.n_calls('takeoff') >= 2
         and 'takeoff -> success' in log()),
        (2.0 + TICK_S, lambda: len(fake.goals) >= 1),
        (3.0 + TICK_S, lambda: fake.waypoints and fake.n_calls('execute_mission') >= 1
         and 'mission -> success' in log()),
        (4.0 + TICK_S, lambda: fake.n_calls('flip') >= 1 and 'flip -> REFUSED' in log()),
        (4.5 + TICK_S, lambda: bool(fake.pushed_joy())),
        # the profile (0.5 s from its start at 4.525) ends neutral
        (5.025 + TICK_S, lambda: bool(fake.pushed_joy())
         and tuple(fake.joys[-1].axes) == (0.0,) * 4),
    ]


def _play(tmp_path, node_logs, ros_env, flip_required: bool):
    sc = tmp_path / 'tiny.yaml'
    sc.write_text(TINY % ('true' if flip_required else 'false'))
    argv = node_argv(MODULE, params_files=[PARAMS_FILE], use_sim_time=True,
                     params={'service_timeout_s': 10.0, 'plan_timeout_s': 5.0},
                     extra=['--file', str(sc)])
    with RosProbe('fake_executive') as probe:
        fake = FakeExecutive(probe)
        proc = NodeProcess(argv, node_logs / 'scenario.log', env=ros_env).start()
        fake.output = proc.output
        fake.gates = _gates(fake)
        try:
            # the clock starts once the player listens (the first /clock must not be lost)
            assert probe.spin_until(lambda: fake.clock_pub.get_subscription_count() > 0
                                    or not proc.alive(), 15.0), proc.output()
            fake.start_clock()
            assert probe.spin_until(lambda: not proc.alive(), 60.0), \
                (proc.output(), fake.held_s, fake.calls)
            probe.spin_for(0.2)
        finally:
            code = proc.stop()
    return code, fake, proc.output()


def test_tiny_scenario_against_a_fake_executive(tmp_path, node_logs, ros_env):
    code, fake, out = _play(tmp_path, node_logs, ros_env, flip_required=False)
    assert code == 0, out
    # requests in order, each at (or just after) its sim time, never before
    names = [c[0] for c in fake.calls]
    assert names == ['takeoff', 'takeoff', 'execute_mission', 'flip'], out
    # the player's timetable starts at the first /clock value it sees (it logs it): the
    # gated clock held at START until then
    assert f'timetable started at clock {START_NS * 1e-9:.3f} s' in out, out
    times = {name: t for name, t in fake.calls}    # the last call of each name
    first_takeoff = fake.calls[0][1]
    # each request within one tick of its entry's time, never before it
    assert 0.5 <= first_takeoff <= 0.5 + TICK_S + 1e-9, fake.calls
    # the refusal (answered within a tick of the call) is retried 0.5 s of sim time after the
    # answer: within two ticks of 0.5 s after the call, never sooner
    assert 0.5 - 1e-9 <= times['takeoff'] - first_takeoff <= 0.5 + 2 * TICK_S + 1e-9, \
        fake.calls
    assert 'takeoff -> success: taking off (attempt 2)' in out
    assert 3.0 <= times['execute_mission'] <= 3.0 + TICK_S + 1e-9, fake.calls
    assert 4.0 <= times['flip'] <= 4.0 + TICK_S + 1e-9, fake.calls
    # the goal pose and the mission reached the executive with the right content
    assert len(fake.goals) == 1
    goal = fake.goals[0]
    assert parse_pose(goal) == pytest.approx((1.0, 2.0, 3.0, math.pi / 2))
    t_goal = (stamp_to_ns(goal.header.stamp) - START_NS) * 1e-9
    assert 2.0 <= t_goal <= 2.0 + TICK_S + 1e-9, t_goal
    assert len(fake.waypoints) == 1
    t_wp, path = fake.waypoints[0]
    assert 3.0 <= t_wp <= 3.0 + TICK_S + 1e-9, t_wp
    assert [parse_pose(p)[:3] for p in path.poses] == [(0, 0, 2), (1, 0, 2), (1, 1, 2.5)]
    # the refused flip: logged with its answer and a /diagnostics WARN naming the entry
    assert 'refused: not hovering' in out
    warns = [s for a in fake.diags for s in a.status if s.level == DiagnosticStatus.WARN]
    assert any('flip refused: refused: not hovering' in s.message and
               any(kv.key == 'entry' and 'entry 4 (line 7)' in kv.value for kv in s.values)
               for s in warns), [s.message for s in warns]
    # the joystick profile entry played on /joy at its sim time, then neutral
    joy_t = [(stamp_to_ns(m.header.stamp) - START_NS) * 1e-9 for m in fake.joys]
    pushed = [t for t, m in zip(joy_t, fake.joys) if tuple(m.axes) == (0.0, 0.5, 0.0, 0.0)]
    # played from its entry's tick for the profile's 0.5 s of sim time, then neutral
    assert pushed and 4.5 <= min(pushed) <= 4.5 + TICK_S + 1e-9, joy_t
    assert max(pushed) < min(pushed) + 0.5 + 1e-9, joy_t
    assert tuple(fake.joys[-1].axes) == (0.0,) * 4
    assert 'finished' in out


def test_required_refusal_exits_non_zero(tmp_path, node_logs, ros_env):
    code, fake, out = _play(tmp_path, node_logs, ros_env, flip_required=True)
    assert code == 1, out
    assert 'required request failed' in out and 'entry 4 (line 7)' in out
    errors = [s for a in fake.diags for s in a.status if s.level == DiagnosticStatus.ERROR]
    assert errors, out


def test_invalid_scenario_is_refused_naming_the_entry(tmp_path, ros_env):
    sc = tmp_path / 'bad.yaml'
    sc.write_text('entries:\n  - {t: 0, request: takeoff}\n  - {t: 1, request: goal, x: 0, '
                  'y: 0, z: 25}\n')
    argv = node_argv(MODULE, params_files=[PARAMS_FILE], extra=['--file', str(sc)])
    r = subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=30,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 1
    assert f'{sc}: entry 2 (line 3): z=25 is above the envelope maximum 10' in r.stderr


def test_shipped_scenarios_pass_the_check(ros_env):
    for name in ('table1_timetable', 'search_pattern', 'default_mission', 'fbw_demo'):
        f = CONFIG_DIR.parent / 'scenarios' / f'{name}.yaml'
        argv = node_argv(MODULE, params_files=[PARAMS_FILE], extra=['--file', str(f), '--check'])
        r = subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=30,
                           stdin=subprocess.DEVNULL)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith('OK:')
