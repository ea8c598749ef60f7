"""scenario: play a timetable of operator requests against sim time, then exit.

Usage::

    python -m quad_msgs_tools.operator.scenario_node \\
        --file ros2_ws/scenarios/table1_timetable.yaml \\
        --ros-args -r __ns:=/quad --params-file ros2_ws/config/operator.yaml
    ... --check          validate the file (and every file it names) and exit

The file format is in ``quad_msgs_tools.operator.scenario`` and docs/operator.md. The timetable
starts at the first sim time the player sees (``/clock``); an entry is played when sim time since
start reaches its ``t``, and entries are played strictly in order (a request waiting for its
service delays the next one, and the log says by how much).

Publishes:
    goal_pose (geometry_msgs/PoseStamped, reliable, volatile): goal requests.
    waypoints (nav_msgs/Path, reliable, volatile): mission requests.
    /joy (sensor_msgs/Joy): only while a joystick_profile entry plays (do not run the joystick
        node at the same time).
    /diagnostics: a WARN for every refused or failed request (ERROR if the entry is required),
        and the player's progress.

Subscribes:
    planned_path (nav_msgs/Path, transient local): after publishing a mission the player waits
        (up to ``plan_timeout_s``) for a new plan before calling ``execute_mission``.

Calls (std_srvs/Trigger, names from topics.SRV_*): takeoff, land, flip, failsafe,
    execute_mission, set_mode_position, set_mode_fly_by_wire; each waits up to
    ``service_timeout_s`` for the service and ``response_timeout_s`` for the answer; the answer's
    success and message are logged. A ``wind`` entry calls ``<plant_node>/set_parameters``
    (rcl_interfaces/SetParameters: plant_sim's ``wind.update``) with the same waits.

Parameters:
    scenario_file (string): the timetable (``--file`` wins); a relative name that does not exist
        from the working directory is looked up under ros2_ws/scenarios/.
    service_timeout_s (10.0), response_timeout_s (10.0), topic_timeout_s (10.0: wait for a
        goal_pose/waypoints subscriber), plan_timeout_s (5.0), clock_timeout_s (30.0: sim time
        that stops moving for this long -> exit 1; before it first moves, graph_timeout_s
        applies): wall-clock seconds.
    tick_hz (double, 50.0): how often the timetable is checked (node clock), joy_rate_hz (50.0).
    wait_for_nodes (string[], none): managed nodes that must all be ``active`` (lifecycle
        ``get_state``) before the timetable starts; the player says so while it waits, then
        reports ``ready`` on /diagnostics (status ``scenario: ready``, with ``end_s``; again
        every second until sim time runs). The graph
        runner passes the graph's managed nodes and starts sim time after that report.
    graph_timeout_s (300.0): wall-clock limit of that wait (exit 1 naming the nodes not
        active).
    envelope_{x,y,z}_{min,max}, max_points, min_spacing_m: the validation of goals and missions.
    plant_node (string, plant_sim): the node a ``wind`` entry sets ``wind.update`` of.

Exit codes: 0 the timetable ran to its end (``end_after_s`` after the last entry) with every
``required: true`` entry successful; 1 a required entry failed, the file was refused (message
names the entry) or /clock never came; 2 a refused parameter.
"""
import argparse
import sys
import time
from typing import Generator, Sequence

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import Joy
from std_srvs.srv import Trigger

from quad_msgs_tools import diagnostics, qos, topics
from quad_msgs_tools.convert import pose_msg, stamp_to_ns
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.process import run_node, stop_requested
from quad_msgs_tools.operator._common import (ENVELOPE_PARAMS, envelope_from, EXIT_INPUT,
                                              EXIT_OK, resolve_operator_file,
                                              split_args)
from quad_msgs_tools.operator.mission_io import InputError
from quad_msgs_tools.operator.scenario import Entry, load_scenario, Scenario, Timetable
from quad_msgs_tools.operator.waypoints_node import path_msg

PARAMS = ENVELOPE_PARAMS + [
    Param('scenario_file', '', 'the scenario timetable (YAML)'),
    Param('service_timeout_s', 10.0, 'wait for a service to appear [s, wall]', 0.0, 3600.0),
    Param('response_timeout_s', 10.0, 'wait for a service answer [s, wall]', 0.0, 3600.0),
    Param('topic_timeout_s', 10.0, 'wait for a goal_pose/waypoints subscriber [s, wall]',
          0.0, 3600.0),
    Param('plan_timeout_s', 5.0, 'wait for planned_path after a mission [s, wall]', 0.0, 3600.0),
    Param('clock_timeout_s', 30.0, 'no /clock progress for this long ends the player [s, wall]',
          0.5, 3600.0),
    Param('tick_hz', 50.0, 'timetable check rate [Hz, node clock]', 1.0, 1000.0),
    Param('joy_rate_hz', 50.0, 'Joy rate while a joystick profile plays [Hz, node clock]',
          1.0, 1000.0),
    Param('wait_for_nodes', [''], 'managed nodes that must be active before the timetable'),
    Param('graph_timeout_s', 300.0, 'wait for those nodes to be active [s, wall]', 1.0,
          86400.0),
    Param('plant_node', 'plant_sim', 'the plant node whose wind.update a wind entry sets'),
]

Op = Generator[None, None, tuple[bool, str]]


class ScenarioNode(Node):
    """Plays one scenario; ``exit_code`` becomes non-None when it is over."""

    def __init__(self, scenario_file: str | None = None) -> None:
        super().__init__('scenario')
        v = declare_parameters(self, PARAMS)
        self._p = v
        envelope, limits = envelope_from(v)
        path = scenario_file or v['scenario_file']
        if not path:
            raise ConfigError("parameter 'scenario_file': no scenario given (or use --file)")
        path = resolve_operator_file(path)   # as given, else under ros2_ws/scenarios/
        self.scenario: Scenario = load_scenario(path, envelope, limits)   # InputError: caller
        self.exit_code: int | None = None
        self._table = Timetable(self.scenario)
        self._diag = diagnostics.DiagnosticsReporter(self)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._goal_pub = self.create_publisher(PoseStamped, topics.GOAL_POSE, qos.COMMAND)
        self._wp_pub = self.create_publisher(Path, topics.WAYPOINTS, qos.COMMAND)
        self._plans: list[tuple[float, Path]] = []
        self.create_subscription(Path, topics.PLANNED_PATH,
                                 lambda m: self._plans.append((time.monotonic(), m)), qos.LATCHED)
        self._trigger_clients = {name: self.create_client(Trigger, name)
                         for name in sorted(self.scenario.services())}
        self._wind_client = None
        if any(e.request == 'wind' for e in self.scenario.entries):
            self._wind_client = self.create_client(SetParameters,
                                                   f'{v["plant_node"]}/set_parameters')
        self._joy_pub = None
        if any(e.profile is not None for e in self.scenario.entries):
            self._joy_pub = self.create_publisher(Joy, topics.JOY, qos.COMMAND)
            self._joy_timer = self.create_timer(1.0 / v['joy_rate_hz'], self._tick_joy)
        self._profile = None
        self._profile_t0_s = 0.0
        self._start_ns: int | None = None
        self._op: Op | None = None
        self._op_entry: Entry | None = None
        self._op_started_s = 0.0
        self._last_clock_ns = -1
        self._last_clock_wall = time.monotonic()
        self._next_ready_s = float('inf')
        self._graph = GraphWait(self, [n for n in v['wait_for_nodes'] if n],
                                v['graph_timeout_s'])
        self.create_timer(1.0 / v['tick_hz'], self._tick)              # node clock (sim)
        self.create_timer(0.05, self._tick, clock=self._wall)          # wall: deadlines
        self.get_logger().info(
            f'scenario {self.scenario.name} ({self.scenario.source}): '
            f'{len(self.scenario.entries)} entries, ends at t={self.scenario.end_s:g} s')

    # ---------------------------------------------------------------- time
    def _now_s(self) -> float | None:
        """Sim seconds since the start (None before the clock runs)."""
        now = self.get_clock().now().nanoseconds
        if now != self._last_clock_ns:
            self._last_clock_ns = now
            self._last_clock_wall = time.monotonic()
        if self._start_ns is None:
            if now == 0 and self.get_parameter('use_sim_time').value:
                return None
            self._start_ns = now
            self.get_logger().info(f'timetable started at clock {now * 1e-9:.3f} s')
        return (now - self._start_ns) * 1e-9

    def _say_ready(self) -> None:
        self._diag.report(diagnostics.OK, 'ready', name='ready', scenario=self.scenario.name,
                          end_s=self.scenario.end_s)
        self._next_ready_s = time.monotonic() + 1.0

    def _finish(self, code: int, why: str) -> None:
        if self.exit_code is None:
            log = self.get_logger().info if code == EXIT_OK else self.get_logger().error
            log(why)
            self._diag.report(diagnostics.OK if code == EXIT_OK else diagnostics.ERROR, why,
                              name='scenario', scenario=self.scenario.name)
            self.exit_code = code

    # ---------------------------------------------------------------- the player
    def _tick(self) -> None:
        if self.exit_code is not None:
            return
        if not self._graph.done:
            ok, why = self._graph.poll()
            if not ok:
                self._finish(EXIT_INPUT, why)
                return
            if not self._graph.done:
                self._last_clock_wall = time.monotonic()
                return
            self._say_ready()
            self.get_logger().info(f'ready: the timetable starts with sim time '
                                   f'(ends at t={self.scenario.end_s:g} s)')
        if self._start_ns is None and time.monotonic() >= self._next_ready_s:
            self._say_ready()        # again until sim time runs: one report can be lost
        t = self._now_s()
        stalled = time.monotonic() - self._last_clock_wall
        # Before sim time first moves, the graph is still starting (its runner starts sim time
        # only when every ready-waited node, this one and the recorder, has said ready): the
        # start-up limit applies, not the stall limit of a running clock.
        limit = self._p['clock_timeout_s'] if t is not None else max(
            self._p['clock_timeout_s'], self._p['graph_timeout_s'])
        if stalled > limit:
            what = 'progress' if t is not None else 'start'
            self._finish(EXIT_INPUT, f'no /clock {what} for {stalled:.1f} s: scenario aborted')
            return
        if t is None:
            return
        if self._op is not None:
            try:
                next(self._op)
                return
            except StopIteration as stop:
                success, message = stop.value
                self._complete(self._op_entry, success, message, t)
                self._op = None
                if self.exit_code is not None:
                    return
        entry = self._table.due(t)
        while entry is not None and self._op is None:
            late = t - entry.t_s
            self.get_logger().info(
                f'[t={t:7.2f}] {entry.label}: {entry.describe()}'
                + (f' (late by {late:.2f} s)' if late > 0.5 else ''))
            self._op = self._start(entry)
            self._op_entry = entry
            try:
                next(self._op)
            except StopIteration as stop:
                success, message = stop.value
                self._op = None
                self._complete(entry, success, message, t)
                if self.exit_code is not None:
                    return
                entry = self._table.due(t)
        if self._table.finished and self._op is None and t >= self.scenario.end_s:
            self._finish(EXIT_OK, f'scenario {self.scenario.name} finished at t={t:.2f} s: '
                                  f'{len(self._table.results)} requests, '
                                  f'{sum(1 for r in self._table.results if not r[1])} refused')

    def _complete(self, entry: Entry, success: bool, message: str, t: float) -> None:
        self._table.done(entry, success, message)
        text = f'[t={t:7.2f}] {entry.label}: {entry.request} -> ' + \
            ('success' if success else 'REFUSED') + (f': {message}' if message else '')
        if success:
            self.get_logger().info(text)
            return
        level = diagnostics.ERROR if entry.required else diagnostics.WARN
        (self.get_logger().error if entry.required else self.get_logger().warning)(text)
        self._diag.report(level, f'{entry.request} refused: {message}', name='scenario',
                          entry=entry.label, request=entry.request, t_s=t,
                          required=entry.required)
        if entry.required:
            self._finish(EXIT_INPUT, f'required request failed: {entry.label}: {entry.request}: '
                                     f'{message}')

    def _start(self, entry: Entry) -> Op:
        if entry.request == 'goal':
            return self._op_goal(entry)
        if entry.request == 'mission':
            return self._op_mission(entry)
        if entry.request == 'joystick_profile':
            return self._op_profile(entry)
        if entry.request == 'wind':
            return self._op_wind(entry)
        return self._op_trigger(entry.service, entry.retry_for_s)

    # ---------------------------------------------------------------- operations (generators)
    def _wait(self, pred, timeout_s: float) -> Generator[None, None, bool]:
        deadline = time.monotonic() + timeout_s
        while not pred():
            if time.monotonic() > deadline:
                return False
            yield
        return True

    def _wait_subscriber(self, pub) -> Generator[None, None, str]:
        """Wait (topic_timeout_s) for a subscriber of ``pub``: '' once matched, else why not."""
        timeout_s = self._p['topic_timeout_s']
        ok = yield from self._wait(lambda: pub.get_subscription_count() > 0, timeout_s)
        return '' if ok else f'nobody subscribed to {pub.topic_name} within {timeout_s:g} s'

    def _op_goal(self, entry: Entry) -> Op:
        why = yield from self._wait_subscriber(self._goal_pub)
        if why:
            return False, why
        g = entry.goal
        self._goal_pub.publish(pose_msg(self.get_clock().now().to_msg(), topics.WORLD_FRAME,
                                        g.x, g.y, g.z, g.yaw_rad))
        return True, f'published on {self._goal_pub.topic_name}'

    def _op_mission(self, entry: Entry) -> Op:
        why = yield from self._wait_subscriber(self._wp_pub)
        if why:
            return False, why
        stamp = self.get_clock().now().to_msg()
        sent_wall = time.monotonic()
        self._wp_pub.publish(path_msg(stamp, topics.WORLD_FRAME, entry.points))
        self.get_logger().info(f'published {len(entry.points)} waypoints on '
                               f'{self._wp_pub.topic_name}')
        if not entry.execute:
            return True, 'waypoints published'
        sent_ns = stamp_to_ns(stamp)

        def new_plan() -> bool:
            return any(w >= sent_wall and stamp_to_ns(m.header.stamp) >= sent_ns - 500_000_000
                       for w, m in self._plans)
        got = yield from self._wait(new_plan, self._p['plan_timeout_s'])
        if got:
            self.get_logger().info('planned_path received')
        else:
            self.get_logger().warning(f'no new planned_path within {self._p["plan_timeout_s"]:g}'
                                      ' s; calling execute_mission anyway')
        result = yield from self._op_trigger(topics.SRV_EXECUTE_MISSION, entry.retry_for_s)
        return result

    def _op_trigger(self, service: str, retry_for_s: float = 0.0) -> Op:
        """Call a Trigger service; a refusal is retried every 0.5 s (sim) for retry_for_s."""
        t_first = self._now_s() or 0.0
        attempt = 1
        while True:
            success, message = yield from self._call_trigger(service)
            t = self._now_s() or 0.0
            if success or t - t_first + 0.5 > retry_for_s:
                if attempt > 1:
                    message = f'{message} (attempt {attempt})'
                return success, message
            self.get_logger().info(f'{service} refused ({message}); retrying in 0.5 s')
            t_retry = t + 0.5
            yield from self._wait(lambda: (self._now_s() or 0.0) >= t_retry, 3600.0)
            attempt += 1

    def _call(self, client, request) -> Generator[None, None, tuple[object, str]]:
        """Call a service with the player's waits: (response, '') or (None, why not)."""
        ok = yield from self._wait(client.service_is_ready, self._p['service_timeout_s'])
        if not ok:
            return None, (f'service {client.service_name} not available within '
                          f'{self._p["service_timeout_s"]:g} s')
        future = client.call_async(request)
        ok = yield from self._wait(future.done, self._p['response_timeout_s'])
        if not ok:
            client.remove_pending_request(future)
            return None, (f'no answer from {client.service_name} within '
                          f'{self._p["response_timeout_s"]:g} s')
        if future.exception() is not None:
            return None, f'{client.service_name} failed: {future.exception()}'
        return future.result(), ''

    def _call_trigger(self, service: str) -> Op:
        res, why = yield from self._call(self._trigger_clients[service], Trigger.Request())
        if res is None:
            return False, why
        return bool(res.success), str(res.message)

    def _op_wind(self, entry: Entry) -> Op:
        """Set plant_sim's ``wind.update`` (SetParameters): the plant applies the change from
        its next step, or refuses it with the reason."""
        client = self._wind_client
        res, why = yield from self._call(client, SetParameters.Request(parameters=[ParameterMsg(
            name='wind.update', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                     string_value=entry.wind_json))]))
        if res is None:
            return False, why
        r = res.results[0]
        return bool(r.successful), (str(r.reason) or f'{client.service_name}: wind.update')

    def _op_profile(self, entry: Entry) -> Op:
        self._profile = entry.profile
        self._profile_t0_s = self._now_s() or 0.0
        return True, f'playing {entry.profile.source} on {topics.JOY}'
        yield  # noqa: unreachable - makes this a generator

    def _tick_joy(self) -> None:
        if self._profile is None or self._joy_pub is None:
            return
        t = self._now_s()
        if t is None:
            return
        frame, over = self._profile.sample(t - self._profile_t0_s)
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'joy'
        msg.axes = [float(a) for a in frame.axes]
        msg.buttons = [int(b) for b in frame.buttons]
        self._joy_pub.publish(msg)
        if over and self._profile.end != 'hold':
            self.get_logger().info(f'joystick profile {self._profile.source} over')
            self._profile = None

    def flush(self, timeout_s: float = 2.0) -> None:
        """Let the last diagnostics/requests reach their subscribers before exiting."""
        for pub in (self._goal_pub, self._wp_pub, self._joy_pub):
            if pub is not None:
                pub.wait_for_all_acked(Duration(seconds=timeout_s))


class GraphWait:
    """Waits (bounded, wall clock) until every named managed node reports ``active``.

    A get_state asked and not answered within ``ANSWER_TIMEOUT_S`` is abandoned and asked again:
    a response can be lost (FastDDS 'failed to send response (timeout)' while the client's reply
    reader was not matched yet; seen in a clean-clone CI run, the scenario then waited 300 s on
    a plant that had been active all along).
    """

    #: a get_state answer not back within this (wall) is given up and asked again [s]
    ANSWER_TIMEOUT_S = 2.0

    def __init__(self, node, names: list[str], timeout_s: float) -> None:
        from lifecycle_msgs.srv import GetState
        self._node = node
        self._req = GetState.Request
        self._clients = {n: node.create_client(GetState, f'{n}/get_state') for n in names}
        self.states = {n: 'not started' for n in names}
        self._pending: dict[str, object] = {}
        self._deadline = time.monotonic() + timeout_s
        self._timeout_s = timeout_s
        self._next_poll = 0.0
        self._next_say = time.monotonic() + 5.0
        self.done = not names
        if names:
            node.get_logger().info(f'waiting for the graph: {", ".join(names)} must be active')

    def poll(self) -> tuple[bool, str]:
        """Advance the wait; (False, reason) when it timed out."""
        now = time.monotonic()
        for n, (asked, fut) in list(self._pending.items()):
            if fut.done():
                del self._pending[n]
                if fut.exception() is None and fut.result() is not None:
                    self.states[n] = fut.result().current_state.label
            elif now - asked > self.ANSWER_TIMEOUT_S:
                del self._pending[n]             # lost: the next poll asks again
                try:
                    self._clients[n].remove_pending_request(fut)
                except Exception:  # noqa: BLE001 - only bookkeeping of a lost answer
                    pass
        if all(s == 'active' for s in self.states.values()):
            self.done = True
            self._node.get_logger().info('graph active: every node it needs is active')
            # the clients are not needed any more: every entity left in the wait set costs
            # the SingleThreadedExecutor time on each of the flight's /clock messages
            for cli in self._clients.values():
                self._node.destroy_client(cli)
            self._clients = {}
            return True, ''
        if now > self._deadline:
            missing = [f'{n} ({s})' for n, s in self.states.items() if s != 'active']
            return False, (f'the graph did not become active within {self._timeout_s:g} s: '
                           f'{", ".join(missing)}')
        if now >= self._next_poll:
            self._next_poll = now + 0.5
            for n, cli in self._clients.items():
                if n not in self._pending and cli.service_is_ready():
                    self._pending[n] = (now, cli.call_async(self._req()))
        if now >= self._next_say:
            self._next_say = now + 5.0
            active = sum(1 for s in self.states.values() if s == 'active')
            rest = ', '.join(f'{n}: {s}' for n, s in self.states.items() if s != 'active')
            self._node.get_logger().info(f'waiting for the graph: {active}/{len(self.states)} '
                                         f'active ({rest})')
        return True, ''


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='scenario', description='Play a scenario timetable.')
    p.add_argument('--file', help='scenario file (YAML); else the scenario_file parameter')
    p.add_argument('--check', action='store_true', help='validate the file and exit')
    return p


def run(argv: Sequence[str] | None = None) -> int:
    args, full = split_args(argv, _parser())

    def play(node: ScenarioNode, executor) -> int:
        if args.check:
            sc = node.scenario
            print(f'OK: {sc.source}: {len(sc.entries)} entries, ends at t={sc.end_s:g} s')
            for e in sc.entries:
                print(f'  t={e.t_s:8.2f}  {e.describe()}' + ('  [required]' if e.required else ''))
            return EXIT_OK
        while node.exit_code is None and not stop_requested():
            executor.spin_once(timeout_sec=0.1)
        if node.exit_code is None:
            node.get_logger().warning('scenario interrupted')
            return EXIT_OK
        end = time.monotonic() + 0.3    # let the final /diagnostics out
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        node.flush()
        return node.exit_code

    return run_node(lambda: ScenarioNode(args.file), full, spin=play, executor_kind='single',
                    refusals={InputError: EXIT_INPUT})


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run(args))


if __name__ == '__main__':
    main()
