"""replayer: plays a rosbag2 bag with its original timing and drives /clock from the bag.

Run: ``python -m quad_msgs_tools.bag.replayer_node --ros-args -r __ns:=/quad -p bag:=<bag>``
(or ``replayer <bag> --ros-args ...``: a first plain argument is taken as ``bag``).

Publishes:
    every selected bag topic, with its recorded type and the QoS its publisher offered when
        recorded (reliability, durability, depth; an unknown depth becomes 1 for transient local
        topics, 10 otherwise); the CDR bytes from the bag are published unchanged.
    /clock (rosgraph_msgs/Clock), if ``publish_clock``: the bag timeline (bag time = the
        recorder's receive time on its node clock, i.e. sim time for sim-time recordings),
        every 1/``clock_rate_hz`` wall seconds and right before each message, so sim-time nodes
        downstream run on recorded time. A /clock topic inside the bag is not replayed then.
        With ``loop`` the clock keeps increasing: each pass is shifted by the bag duration.
    /diagnostics: a status at the end (messages published, lateness percentiles).
Services: none.
Parameters:
    bag (str, ''): bag folder (required).
    rate (float, 1.0): playback speed factor (2.0 = twice as fast).
    start_offset_s (float, 0.0): skip this much bag time at the start.
    duration_s (float, 0.0): play this much bag time (0: to the end).
    loop (bool, False): start over at the end (until stopped).
    topics (str[], []): topics to replay (relative names match any namespace); []: all.
    exclude (str[], []): topics not to replay.
    redrive (bool, False): the open-loop re-drive preset of replay.REDRIVE_TOPICS: plant state
        (odom, imu, rotor_state), references and switches (position_ref, velocity_ref, mode,
        <layer>/enable, goal_pose, waypoints, /joy) are replayed; motor_cmd, thrust_cmd,
        attitude_cmd, <layer>/state, planned_path and /diagnostics are not, so the control nodes
        downstream recompute their commands from the recorded state (open loop, for analysis).
    order (str, 'auto'): the schedule; 'bag' plays every message at its bag (receive) time,
        'header' plays messages with a std_msgs/Header at their sender's header stamp
        (replay.py), 'auto' = 'header' with ``redrive``, else 'bag'.
    lockstep_on (str, ''): a replayed topic (e.g. ``odom``) after each message of which the
        replayer waits until every topic in ``lockstep_answers`` has published a message with
        the same header stamp (the re-driven layers stamp their commands with the state's
        stamp), at most ``lockstep_timeout_s`` of wall time: the layers are never handed a
        backlog, so a loaded machine cannot reorder state and references. '' = open loop.
    lockstep_answers (str[], []): the answer topics (e.g. thrust_cmd, attitude_cmd).
    lockstep_timeout_s (float, 0.5): the bounded wait per message [s, wall]; the misses are
        counted in the final report.
    skip_unanswered (bool, False): with ``lockstep_on``, do not replay a ``lockstep_on``
        message that the recorded layers did not answer on every ``lockstep_answers`` topic (a
        sample their depth-10 subscription skipped in flight): the re-driven layers then consume
        exactly the state samples the recorded ones did.
    publish_clock (bool, True): drive /clock from the bag timeline.
    clock_rate_hz (float, 100.0): /clock publication rate (wall clock).
    wait_for_subscribers_s (float, 5.0): before starting, wait (at most this long) until every
        publisher in ``wait_topics`` has a subscriber.
    wait_topics (str[], []): topics to wait for; []: every replayed topic and /clock.
    min_subscribers (int, 1): how many subscribers each waited topic needs (a re-drive into
        three control layers plus a recorder wants e.g. 3 on position_ref).
    keep_alive (bool, False): stay up after the end (latched topics stay available).

Exits 0 at the end of the bag (unless ``loop``/``keep_alive``), on SIGINT and SIGTERM; 2 when
the bag cannot be played (the message names it).
"""
from __future__ import annotations

import importlib
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosgraph_msgs.msg import Clock

from quad_msgs_tools import qos as Q
from quad_msgs_tools.bag.common import BagError
from quad_msgs_tools.bag.replay import matches, ReplayPlan
from quad_msgs_tools.diagnostics import DiagnosticsReporter, OK, WARN
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.process import run_node, stop_requested
from quad_msgs_tools.topics import CLOCK

PARAMS = (
    Param('bag', '', 'bag folder to play', read_only=True),
    Param('rate', 1.0, 'playback speed factor', min=0.01, max=1000.0, read_only=True),
    Param('start_offset_s', 0.0, 'skip this much bag time at the start', min=0.0,
          read_only=True),
    Param('duration_s', 0.0, 'play this much bag time (0: to the end)', min=0.0,
          read_only=True),
    Param('loop', False, 'start over at the end', read_only=True),
    Param('topics', [''], 'topics to replay (relative names match any namespace); empty: all',
          read_only=True),
    Param('exclude', [''], 'topics not to replay', read_only=True),
    Param('redrive', False, 'open-loop re-drive preset (state + references, no commands)',
          read_only=True),
    Param('order', 'auto', "schedule: bag (receive) time, sender's header stamp, or auto "
          '(header with redrive)', choices=('auto', 'bag', 'header'), read_only=True),
    Param('lockstep_on', '', 'after each message of this topic wait for the answers',
          read_only=True),
    Param('lockstep_answers', [''], 'topics whose message with the same stamp is awaited',
          read_only=True),
    Param('lockstep_timeout_s', 0.5, 'bounded wait for the answers [s, wall]', min=0.001,
          max=60.0, read_only=True),
    Param('skip_unanswered', False, 'skip lockstep_on samples the recorded layers never '
          'answered', read_only=True),
    Param('publish_clock', True, 'drive /clock from the bag timeline', read_only=True),
    Param('clock_rate_hz', 100.0, '/clock publication rate (wall clock)', min=1.0, max=10000.0,
          read_only=True),
    Param('wait_for_subscribers_s', 5.0, 'bounded wait for subscribers before starting',
          min=0.0, max=600.0, read_only=True),
    Param('wait_topics', [''], 'topics to wait for; empty: all replayed topics and /clock',
          read_only=True),
    Param('min_subscribers', 1, 'subscribers each waited topic needs before starting', min=1,
          max=100, read_only=True),
    Param('keep_alive', False, 'stay up after the end of the bag', read_only=True),
)


def qos_to_rclpy(offered) -> QoSProfile:
    """The publisher QoS of a replayed topic from its recorded offered profiles."""
    if not offered:
        return Q.SENSOR
    q = offered[0]
    latched = q.durability == QosDurability.TRANSIENT_LOCAL
    depth = int(q.depth) if q.history == QosHistory.KEEP_LAST and q.depth > 0 else (
        1 if latched else 10)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if q.reliability == QosReliability.BEST_EFFORT
                     else ReliabilityPolicy.RELIABLE),
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _import_type(msgtype: str):
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class ReplayerNode(Node):
    """Plays a bag; ``play()`` runs the schedule in the calling thread."""

    def __init__(self, bag_arg: str = '') -> None:
        super().__init__('replayer')
        p = declare_parameters(self, PARAMS)
        self.p = p
        bag = p['bag'] or bag_arg
        if not bag:
            raise ConfigError("parameter 'bag': no bag given")
        try:
            self.plan = ReplayPlan(bag, topics=p['topics'], exclude=p['exclude'],
                                   redrive=bool(p['redrive']),
                                   start_offset_s=float(p['start_offset_s']),
                                   duration_s=float(p['duration_s']))
        except BagError as exc:
            raise ConfigError(f"parameter 'bag': {exc}") from None
        if p['publish_clock']:
            for t in [t for t in self.plan.specs if t == CLOCK]:
                del self.plan.specs[t]
        self.pubs = {}
        for topic, spec in self.plan.specs.items():
            try:
                cls = _import_type(spec.msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'{topic}: type {spec.msgtype} not importable, skipped')
                continue
            self.pubs[topic] = self.create_publisher(cls, topic, qos_to_rclpy(spec.qos))
        self.clock_pub = (self.create_publisher(Clock, CLOCK, Q.CLOCK)
                          if p['publish_clock'] else None)
        self.order = (p['order'] if p['order'] != 'auto'
                      else ('header' if p['redrive'] else 'bag'))
        self.diag = DiagnosticsReporter(self)
        self._setup_lockstep()
        self.published = 0
        self._last_clock_ns = 0
        self.lateness_s: list[float] = []
        self.get_logger().info(
            f'replaying {self.plan.bag}: {len(self.pubs)} topics, '
            f'{self.plan.duration_ns * 1e-9:.3f} s at rate {p["rate"]}, {self.order} order')

    def _setup_lockstep(self) -> None:
        from quad_msgs_tools.bag.replay import has_header
        self.lock_topic: str | None = None
        self._recorded: dict[str, set[int]] | None = None
        self.skipped = 0
        self.lock_misses = 0
        self.lock_waits = 0
        self._answers: dict[str, set[int]] = {}
        self._answer_cv = threading.Condition()
        on = self.p['lockstep_on']
        if not on:
            return
        hits = [t for t in self.pubs if matches(t, on)]
        if len(hits) != 1 or not has_header(self.plan.specs[hits[0]].msgtype):
            raise ConfigError(f"parameter 'lockstep_on': {on!r} is not one replayed topic with "
                              f'a header (replayed: {sorted(self.pubs)})')
        answers = [a for a in self.p['lockstep_answers'] if a]
        if not answers:
            raise ConfigError("parameter 'lockstep_answers': lockstep_on needs answer topics")
        self.lock_topic = hits[0]
        if self.p['skip_unanswered']:
            rec = self.plan.recorded_stamps(answers)
            if len(rec) != len(answers):
                raise ConfigError(f"parameter 'skip_unanswered': the bag has no recorded "
                                  f'{sorted(set(answers))} to check against ({sorted(rec)})')
            self._recorded = rec
        in_bag = self.plan.topic_types()
        for a in answers:
            name = self.resolve_topic_name(a)
            if name in self.pubs:
                raise ConfigError(f"parameter 'lockstep_answers': {name} is replayed itself")
            msgtype = next((t for topic, t in in_bag.items() if matches(topic, a)), None)
            if msgtype is None or not has_header(msgtype):
                raise ConfigError(f"parameter 'lockstep_answers': {a!r} is not a recorded "
                                  'topic with a header (its type comes from the bag)')
            self._answers[name] = set()
            self.create_subscription(
                _import_type(msgtype), name,
                lambda data, n=name: self._on_answer(n, data), Q.COMMAND, raw=True)

    def _on_answer(self, topic: str, data: bytes) -> None:
        from quad_msgs_tools.bag.replay import header_stamp_ns
        with self._answer_cv:
            self._answers[topic].add(header_stamp_ns(data))
            self._answer_cv.notify_all()

    def _await_answers(self, stamp_ns: int, ok) -> None:
        deadline = time.monotonic() + float(self.p['lockstep_timeout_s'])
        self.lock_waits += 1
        with self._answer_cv:
            while not all(stamp_ns in got for got in self._answers.values()):
                left = deadline - time.monotonic()
                if left <= 0.0 or not ok():
                    self.lock_misses += 1
                    return
                self._answer_cv.wait(timeout=min(left, 0.05))
            for got in self._answers.values():      # keep the sets small
                got.difference_update([s for s in got if s <= stamp_ns])

    def wait_for_subscribers(self, ok) -> None:
        wanted = [t for t in self.p['wait_topics'] if t]
        pubs = [(t, pub) for t, pub in self.pubs.items()
                if not wanted or any(matches(t, w) for w in wanted)]
        if self.clock_pub is not None and (not wanted or CLOCK in wanted):
            pubs.append((CLOCK, self.clock_pub))
        need = int(self.p['min_subscribers'])
        deadline = time.monotonic() + float(self.p['wait_for_subscribers_s'])
        while ok() and time.monotonic() < deadline:
            if all(pub.get_subscription_count() >= need for _, pub in pubs):
                return
            time.sleep(0.02)
        missing = [t for t, pub in pubs if pub.get_subscription_count() < need]
        if missing:
            self.get_logger().warning(f'starting without subscribers on {missing}')

    def play(self, ok) -> None:
        """Play the bag (loop if asked) while ``ok()``; returns at the end or when stopped."""
        rate = float(self.p['rate'])
        clock_dt = 1.0 / float(self.p['clock_rate_hz'])
        shift_ns = 0
        span_ns = self.plan.duration_ns + int(clock_dt * 1e9)
        while ok():
            wall0 = time.monotonic()
            t0 = self.plan.start_ns
            next_clock = wall0
            for t_ns, topic, data in self.plan.messages(self.order):
                pub = self.pubs.get(topic)
                if pub is None:
                    continue
                if topic == self.lock_topic and self._recorded is not None:
                    from quad_msgs_tools.bag.replay import header_stamp_ns
                    stamp = header_stamp_ns(data)
                    if not all(stamp in got for got in self._recorded.values()):
                        self.skipped += 1
                        continue
                due = wall0 + (t_ns - t0) * 1e-9 / rate
                while True:
                    now = time.monotonic()
                    if self.clock_pub is not None and next_clock <= min(due, now):
                        bag_now = t0 + int((next_clock - wall0) * rate * 1e9)
                        self._publish_clock(shift_ns + min(bag_now, t_ns))
                        next_clock += clock_dt
                        continue
                    if now >= due:
                        break
                    nxt = min(due, next_clock) if self.clock_pub is not None else due
                    time.sleep(max(0.0, min(nxt - now, 0.05)))
                    if not ok():
                        return
                if self.clock_pub is not None:
                    self._publish_clock(shift_ns + t_ns)
                pub.publish(data)
                self.published += 1
                self.lateness_s.append(time.monotonic() - due)
                if topic == self.lock_topic:
                    from quad_msgs_tools.bag.replay import header_stamp_ns
                    self._await_answers(header_stamp_ns(data), ok)
                    # the schedule stays absolute but never runs ahead of the layers
                    wall0 = max(wall0, time.monotonic() - (t_ns - t0) * 1e-9 / rate)
            if not self.p['loop']:
                return
            shift_ns += span_ns

    def _publish_clock(self, t_ns: int) -> None:
        t_ns = max(t_ns, self._last_clock_ns)
        self._last_clock_ns = t_ns
        msg = Clock()
        msg.clock.sec = t_ns // 1_000_000_000
        msg.clock.nanosec = t_ns % 1_000_000_000
        self.clock_pub.publish(msg)

    def report(self) -> str:
        late = sorted(self.lateness_s)
        if late:
            pct = {k: late[min(len(late) - 1, int(k / 100 * len(late)))] * 1e3
                   for k in (50, 99)}
            text = (f'published {self.published} messages; lateness p50 {pct[50]:.3f} ms, '
                    f'p99 {pct[99]:.3f} ms, max {late[-1] * 1e3:.3f} ms')
            if self.lock_topic is not None:
                text += (f'; lockstep on {self.lock_topic}: {self.lock_waits} waits, '
                         f'{self.lock_misses} timed out, {self.skipped} unanswered in the '
                         f'recording skipped')
            level = OK if late[-1] < 0.05 else WARN
        else:
            text, level = 'published 0 messages', WARN
        self.diag.report(level, text, name='replay', published=self.published)
        return text

    def destroy_node(self) -> None:
        self.plan.close()
        super().destroy_node()


def main(args=None) -> None:
    argv = sys.argv if args is None else args
    plain = remove_ros_args(argv)[1:]
    sys.exit(run_node(lambda: ReplayerNode(plain[0] if plain else ''), argv, spin=_play,
                      executor_kind='single'))


def _play(node: ReplayerNode, executor) -> None:
    """Play the bag on this thread while a second one serves the executor (lockstep answers)."""
    done = threading.Event()
    spinner = threading.Thread(target=_serve, args=(executor, done), daemon=True)
    spinner.start()

    def ok() -> bool:
        return not stop_requested() and rclpy.ok()
    try:
        node.wait_for_subscribers(ok)
        node.play(ok)
        if ok():
            node.get_logger().info(node.report())
            time.sleep(0.2)  # let the last reliable messages go out
        while ok() and node.p['keep_alive']:
            time.sleep(0.1)
    finally:
        done.set()
        spinner.join(timeout=2.0)


def _serve(executor, done: threading.Event) -> None:
    try:
        while not done.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - the context went down under us
        pass


if __name__ == '__main__':
    main()
