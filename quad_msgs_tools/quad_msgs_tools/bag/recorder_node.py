"""recorder: records the topics of a flight to a rosbag2 bag (rosbags; raw CDR bytes unchanged).

Run: ``python -m quad_msgs_tools.bag.recorder_node --ros-args -r __ns:=/quad``
(add ``-p use_sim_time:=true`` under sim time, ``-p storage:=sqlite3``, ``-p bag_path:=...``).

Subscribes:
    every topic in ``topics`` (default: the quad topics of topics.QUAD_TOPICS under the node
    namespace, plus /diagnostics and /joy, plus /clock if ``record_clock``), with the type taken
    from the graph. Topics are (re)discovered every ``discovery_period_s``, so late publishers are
    picked up. Subscriptions are ``raw=True``; their QoS follows the publishers (reliable unless a
    publisher is best effort; transient local if every publisher is, so latched values arrive).
Publishes:
    /diagnostics (diagnostic_msgs/DiagnosticArray): every ``diagnostics_period_s`` (wall clock),
        messages written per topic, total, dropped (publisher sequence gaps on single-publisher
        topics, plus write failures), messages waiting for the first /clock.
Services: none.
Parameters:
    bag_path (str, ''): bag folder to create; '' -> <bags dir>/<YYYYmmdd_HHMMSS> where the bags
        dir is $QUAD_BAG_DIR, else the repository's ros2_ws/bags, else ./bags.
    storage (str, 'mcap'): 'mcap' or 'sqlite3'.
    topics (str[], []): topics to record (relative names resolve under the namespace);
        [] -> the default set above.
    record_clock (bool, False): also record /clock with the default set.
    flush_period_s (float, 0.5): how often the bag is made durable (MCAP chunk close + fsync,
        sqlite3 commit) and the journal extended: a SIGKILL loses at most about this much.
    fsync (bool, True): fsync on every flush (power-cut safety; costs little at 2 Hz).
    discovery_period_s (float, 1.0): period of the graph re-check for new topics.
    queue_depth (int, 1000): subscription history depth (covers a ~0.5 s executor stall at the
        full quad traffic of ~1.5k msgs/s).
    poll_period_s (float, 0.005): the recording subscriptions are not executor callbacks: every
        poll (wall clock) takes all queued messages of every topic at once (a few per cent of a
        core instead of ~250 us of executor work per message).
    diagnostics_period_s (float, 1.0): period of the /diagnostics status.
    ready_topics (str[], ['odom', 'imu', 'mode']): once each of these is recorded (its
        subscription matched a publisher), the recorder says ``ready`` on /diagnostics (status
        ``<node>: ready``, at once and then with every periodic status): the graph runner
        starts sim time only after that.

Timestamps: the bag time of a message is the node clock (so sim time with use_sim_time:=true) at
the poll that took it: within one poll period (wall) of its arrival, and sim time itself moves in
/clock steps (5 ms). Under sim time, messages received before the first /clock are held (up to
10000) and written with the first valid clock time.

SIGINT and SIGTERM close the bag cleanly (metadata.yaml written, journal removed), exit code 0
(Python signal handlers, see process.StopOnSignal; exit 2 on a refused parameter).
A SIGKILL leaves a bag that ``quad-bag recover <bag>`` turns into a valid bag.
"""
from __future__ import annotations

import datetime
import time
from pathlib import Path

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)

from quad_msgs_tools import paths, topics as T
from quad_msgs_tools.bag.common import BagError
from quad_msgs_tools.bag.record import BagWriter
from quad_msgs_tools.diagnostics import DiagnosticsReporter, OK, WARN
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.process import run_node, STOP
from quad_msgs_tools.streams import take_queued

MAX_PENDING = 10000

PARAMS = (
    Param('bag_path', '', 'bag folder to create; empty: <bags dir>/<timestamp>'),
    Param('storage', 'mcap', 'storage plugin', choices=('mcap', 'sqlite3'), read_only=True),
    Param('topics', [''], 'topics to record; empty: the quad topics + /diagnostics + /joy',
          read_only=True),
    Param('record_clock', False, 'also record /clock with the default topic set', read_only=True),
    Param('flush_period_s', 0.5, 'period of the durable flush (chunk close / commit, fsync)',
          min=0.05, max=10.0, read_only=True),
    Param('fsync', True, 'fsync storage and journal on every flush', read_only=True),
    Param('discovery_period_s', 1.0, 'period of the graph re-check for new topics',
          min=0.1, max=60.0, read_only=True),
    Param('queue_depth', 1000, 'subscription history depth', min=1, max=100000, read_only=True),
    Param('poll_period_s', 0.005, 'period of the take of every queued message [s, wall]',
          min=0.001, max=0.1, read_only=True),
    Param('diagnostics_period_s', 1.0, 'period of the /diagnostics status', min=0.1, max=60.0,
          read_only=True),
    Param('ready_topics', ['odom', 'imu', 'mode'],
          'say ready on /diagnostics once these are recorded', read_only=True),
)


def default_bags_dir() -> Path:
    """$QUAD_BAG_DIR, else the source tree's ros2_ws/bags, else ./bags (quad_msgs_tools.paths)."""
    return paths.bags_dir()


def _qos_time(d) -> QosTime:
    ns = int(d.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def qos_from_rclpy(q: QoSProfile) -> Qos:
    """An rclpy QoS profile (from the graph) as rosbags' Qos (rmw enum values are shared)."""
    def enum(cls, v, unknown):
        try:
            return cls(int(v))
        except ValueError:
            return unknown
    return Qos(history=enum(QosHistory, q.history, QosHistory.UNKNOWN), depth=int(q.depth),
               reliability=enum(QosReliability, q.reliability, QosReliability.UNKNOWN),
               durability=enum(QosDurability, q.durability, QosDurability.UNKNOWN),
               deadline=_qos_time(q.deadline), lifespan=_qos_time(q.lifespan),
               liveliness=enum(QosLiveliness, q.liveliness, QosLiveliness.UNKNOWN),
               liveliness_lease_duration=_qos_time(q.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """A subscription QoS compatible with every offered profile (as rosbag2's adaptive QoS)."""
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered) and offered
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered) and offered
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class RecorderNode(Node):
    """Records topics to a crash-safe bag; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('recorder')
        p = declare_parameters(self, PARAMS)
        self._depth = int(p['queue_depth'])
        wanted = [t for t in p['topics'] if t]
        if not wanted:
            wanted = list(T.QUAD_TOPICS) + [T.DIAGNOSTICS, T.JOY]
            if p['record_clock']:
                wanted.append(T.CLOCK)
        self._wanted = sorted({self.resolve_topic_name(t) for t in wanted})
        path = p['bag_path'] or str(
            default_bags_dir() / datetime.datetime.now().strftime('%Y%m%d_%H%M%S'))
        try:
            self._bag = BagWriter(path, storage=p['storage'], fsync=bool(p['fsync']))
        except BagError as exc:
            raise ConfigError(f"parameter 'bag_path': {exc}") from None
        self.bag_path = self._bag.path
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._subs: dict[str, object] = {}
        self._conns: dict[str, object] = {}
        self._pending: list[tuple[str, bytes]] = []
        self._last_seq: dict[str, int] = {}
        self._single_pub: dict[str, bool] = {}
        self.dropped: dict[str, int] = {}
        self.write_errors = 0
        self.received = 0              # messages taken (the drain on stop watches it)
        self._closed = False
        self._ready_topics = sorted({self.resolve_topic_name(t) for t in p['ready_topics']
                                     if t} & set(self._wanted))
        self.ready = False
        self._next_not_ready_say = time.monotonic() + 5.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag = DiagnosticsReporter(self)
        # The recording subscriptions live on a second node that no executor spins: the poll
        # timer takes every queued message of every topic in one pass (TOOLCHAIN: one executor
        # pass per message costs ~250 us; the take ~10 us). At ~1.5k msgs/s of flight traffic
        # that is the difference between a third of a core and a few per cent.
        self._reader = rclpy.create_node(
            f'{self.get_name()}_reader', namespace=self.get_namespace(), context=self.context,
            use_global_arguments=False, start_parameter_services=False, enable_rosout=False)
        self.create_timer(float(p['poll_period_s']), self.poll, clock=steady)
        self.create_timer(float(p['flush_period_s']), self._flush, clock=steady)
        self.create_timer(float(p['discovery_period_s']), self._discover, clock=steady)
        self.create_timer(0.1, self._check_ready, clock=steady)
        self.create_timer(float(p['diagnostics_period_s']), self._publish_diag, clock=steady)
        self.get_logger().info(f'recording to {self.bag_path} ({p["storage"]}), '
                               f'{len(self._wanted)} topics wanted')
        self._discover()

    # -- discovery ----------------------------------------------------------------------

    def _discover(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        for topic in self._wanted:
            types = graph.get(topic)
            if not types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if topic in self._subs:
                self._single_pub[topic] = len(infos) == 1
                continue
            if not infos:
                continue  # only subscribers so far: wait for a publisher (its QoS matters)
            msgtype = types[0]
            if len(types) > 1:
                self.get_logger().warning(f'{topic} has several types {types}; recording '
                                          f'{msgtype}')
            offered = [i.qos_profile for i in infos]
            try:
                conn = self._bag.add_connection(topic, msgtype,
                                                [qos_from_rclpy(q) for q in offered])
            except BagError as exc:
                self.get_logger().error(f'not recording: {exc}')
                self._subs[topic] = None
                continue
            cls = _import_type(msgtype)
            self._conns[topic] = conn
            self._single_pub[topic] = len(infos) == 1
            self.dropped[topic] = 0
            self._subs[topic] = self._reader.create_subscription(
                cls, topic, _never_called, subscription_qos(offered, self._depth), raw=True)
            self.get_logger().info(f'recording {topic} [{msgtype}]')

    def _check_ready(self) -> None:
        if self.ready:
            return
        subs = [self._subs.get(t) for t in self._ready_topics]
        if not all(s is not None and s.get_publisher_count() > 0 for s in subs):
            now = time.monotonic()
            if now >= self._next_not_ready_say:
                # a start-up that waits on the recorder must be able to tell what it waits for
                self._next_not_ready_say = now + 5.0
                missing = [t for t, s in zip(self._ready_topics, subs)
                           if s is None or s.get_publisher_count() == 0]
                self.get_logger().info(
                    'not ready yet: no matched publisher of ' + ', '.join(
                        f'{t} ({"not discovered" if self._subs.get(t) is None else "subscribed"})'
                        for t in missing))
            return
        self.ready = True
        self._diag.report(OK, 'ready', name='ready', bag=str(self.bag_path),
                          topics=len(self._subs))
        # ... and again with every periodic status: a start-up waits on it, and one report can
        # be lost in the burst of /diagnostics while eight nodes activate (KEEP_LAST queues)
        self._diag.set_status('ready', OK, 'ready', bag=str(self.bag_path))
        self.get_logger().info(f'ready: recording {", ".join(self._ready_topics)}')

    # -- recording ----------------------------------------------------------------------

    def poll(self, limit: int = 20000) -> int:
        """Take and record every message queued in the readers (at most ``limit``); the
        number taken."""
        n = 0
        for topic, sub in list(self._subs.items()):
            if sub is None:
                continue
            for data, info in take_queued(sub, True, limit - n):
                n += 1
                self._on_msg(topic, data, info)
        return n

    def _on_msg(self, topic: str, data: bytes, info: dict) -> None:
        if self._closed:
            return
        self.received += 1
        seq = info.get('publication_sequence_number') if isinstance(info, dict) else None
        if seq is not None and self._single_pub.get(topic):
            last = self._last_seq.get(topic)
            if last is not None and seq > last + 1:
                self.dropped[topic] += seq - last - 1
            self._last_seq[topic] = seq
        t_ns = self.get_clock().now().nanoseconds
        if self._sim_time and t_ns == 0:
            if len(self._pending) < MAX_PENDING:
                self._pending.append((topic, data))
            else:
                self.dropped[topic] += 1
            return
        if self._pending:
            pending, self._pending = self._pending, []
            for tp, d in pending:
                self._write(tp, t_ns, d)
        self._write(topic, t_ns, data)

    def _write(self, topic: str, t_ns: int, data: bytes) -> None:
        try:
            self._bag.write(self._conns[topic], t_ns, data)
        except Exception as exc:  # noqa: BLE001 - a full disk must not kill the recorder
            self.write_errors += 1
            self.dropped[topic] += 1
            self.get_logger().error(f'write failed on {topic}: {exc}',
                                    throttle_duration_sec=5.0)

    def _flush(self) -> None:
        if self._closed:
            return
        try:
            self._bag.flush()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'flush failed: {exc}', throttle_duration_sec=5.0)

    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {t: self._bag.counts[c.id] for t, c in self._conns.items()}

    def _publish_diag(self) -> None:
        dropped = sum(self.dropped.values())
        values = {'bag': str(self.bag_path), 'messages': self._bag.total, 'dropped': dropped,
                  'write_errors': self.write_errors, 'waiting_for_clock': len(self._pending)}
        for t, n in sorted(self.counts().items()):
            values[f'count {t}'] = n
        for t, n in sorted(self.dropped.items()):
            if n:
                values[f'dropped {t}'] = n
        level = WARN if dropped or self.write_errors else OK
        self._diag.set_status('recorder', level,
                              'recording' if level == OK else 'recording, messages dropped',
                              **values)
        self._diag.publish_periodic()

    def close_bag(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._bag.close()
            self.get_logger().info(f'closed {self.bag_path}: {self._bag.total} messages, '
                                   f'dropped {sum(self.dropped.values())}')
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'closing {self.bag_path} failed: {exc}; '
                                    f'run quad-bag recover')

    def destroy_node(self) -> None:
        self.close_bag()
        try:
            self._reader.destroy_node()
        except Exception:  # noqa: BLE001 - shutting down anyway
            pass
        super().destroy_node()


def _never_called(_data) -> None:
    """The readers' callback: their node is never spun; RecorderNode.poll takes the data."""


def _import_type(msgtype: str):
    import importlib
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def drain(node, executor, quiet_s: float = 0.05, limit_s: float = 2.0) -> None:
    """Record what is already queued before the bag closes: the graph stops its nodes
    before the recorder, so the last samples they published (a backlog of a fraction of a
    second on a loaded machine) are waiting in the readers. Spins until nothing arrives for
    ``quiet_s`` (bounded by ``limit_s`` of wall time, for a publisher that never stops)."""
    t_end = time.monotonic() + limit_s
    last_n, t_quiet = node.received, time.monotonic() + quiet_s
    while time.monotonic() < min(t_end, t_quiet):
        try:
            executor.spin_once(timeout_sec=0.01)   # /clock: the time the backlog is written at
            node.poll()
        except Exception:  # noqa: BLE001 - a context already going down: close what we have
            return
        if node.received != last_n:
            last_n, t_quiet = node.received, time.monotonic() + quiet_s


def _spin(node: RecorderNode, executor) -> None:
    """Until SIGINT/SIGTERM: serve the timers (the poll takes the messages); then drain."""
    while not STOP.is_set() and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
    drain(node, executor)


def main(args=None) -> None:
    """Spin until SIGINT/SIGTERM, then close the bag: exit 0 (2 on a refused parameter).

    process.run_node destroys the node (which closes the bag) before rclpy shuts down, so
    the closing log line still reaches rosout. The SingleThreadedExecutor serves only timers
    and /clock here: the recording readers are polled, never executor callbacks."""
    import sys
    sys.exit(run_node(RecorderNode, args, spin=_spin, executor_kind='single'))


if __name__ == '__main__':
    main()
