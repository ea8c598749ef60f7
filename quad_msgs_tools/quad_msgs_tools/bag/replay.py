"""Playback plan of a bag (no rclpy): topic selection, the re-drive preset, the message stream.

Topic patterns: an absolute name (``/quad/odom``) matches exactly; a relative one (``odom``,
``height/enable``) matches that name under any namespace (``/quad/odom``, ``/uav2/odom``).

Re-drive preset (``REDRIVE_TOPICS``): replay the plant's state and the executive's outputs, drop
every control-layer output, so the control nodes running downstream recompute their commands
from recorded state and references, open loop (their commands do not move the recorded vehicle).
Record the recomputed commands with a recorder and compare them with the original bag.

Schedule (``order``): a bag stamps every message with its *receive* time at the recorder, so a
reference that reached the recorder a few odom ticks late is replayed a few ticks late, and the
re-driven layers switch later than in flight. ``order='header'`` (the re-drive default) plays every
message that starts with a std_msgs/Header at its *sender's* header stamp instead (read from the
recorded CDR bytes, which the recorder keeps unchanged), and the others at their bag time: the
replayed state and references reach the layers in the order of their stamps. A stamp is trusted
only within ``HEADER_WINDOW_NS`` before its bag time (a zero or very old stamp falls back to
the bag time), which keeps the reordering a bounded, streaming one.
"""
from __future__ import annotations

from dataclasses import dataclass
import heapq
from pathlib import Path
from typing import Iterator, Sequence

from rosbags.interfaces import Qos
from rosbags.rosbag2 import Reader

from quad_msgs_tools import topics as T
from quad_msgs_tools.bag.common import BagError, check_bag_dir

# State (plant) + references/switches (executive) + operator inputs: what the controllers read.
REDRIVE_TOPICS = (
    T.ODOM, T.IMU, T.ROTOR_STATE, T.POSITION_REF, T.VELOCITY_REF, T.MODE, T.GOAL_POSE,
    T.WAYPOINTS, T.JOY, *(T.enable_topic(x) for x in T.LAYERS),
)
# What the control layers publish themselves: never replayed in re-drive.
REDRIVE_EXCLUDE = (
    T.MOTOR_CMD, T.THRUST_CMD, T.ATTITUDE_CMD, T.PLANNED_PATH, T.DIAGNOSTICS, T.CLOCK,
    T.TRAJECTORY_REF, T.TRAJECTORY_REF_ACCEL, *(T.state_topic(x) for x in T.LAYERS),
)


#: how far before its bag (receive) time a header stamp may lie and still be used [ns]
HEADER_WINDOW_NS = 2_000_000_000
ORDERS = ('bag', 'header')


def has_header(msgtype: str) -> bool:
    """Whether a message type's first field is a std_msgs/Header (Jazzy typestore)."""
    from rosbags.typesys import get_typestore, Stores
    try:
        fields = get_typestore(Stores.ROS2_JAZZY).fielddefs[msgtype][1]
    except KeyError:
        return False
    return bool(fields) and fields[0][1][1] == 'std_msgs/msg/Header'


def header_stamp_ns(data: bytes | memoryview) -> int:
    """The header stamp [ns] of a CDR-serialized message that starts with a std_msgs/Header.

    Layout: 4 bytes of encapsulation (byte 1: 0 big, 1 little endian), then stamp.sec (int32)
    and stamp.nanosec (uint32).
    """
    b = bytes(data[:12])
    if len(b) < 12:
        raise ValueError('message too short for a header')
    order = 'little' if b[1] & 1 else 'big'
    sec = int.from_bytes(b[4:8], order, signed=True)
    nsec = int.from_bytes(b[8:12], order, signed=False)
    return sec * 1_000_000_000 + nsec


def matches(topic: str, pattern: str) -> bool:
    """Whether a bag topic matches a pattern (absolute: exact; relative: any namespace)."""
    if not pattern:
        return False
    if pattern.startswith('/'):
        return topic == pattern
    return topic == '/' + pattern or topic.endswith('/' + pattern)


def select_topics(bag_topics: Sequence[str], topics: Sequence[str] = (),
                  exclude: Sequence[str] = (), redrive: bool = False) -> list[str]:
    """The bag topics to replay: ``topics`` (all if empty), minus ``exclude``.

    With ``redrive`` the preset list replaces an empty ``topics`` and its exclusions are added.
    """
    topics = [t for t in topics if t]
    exclude = [t for t in exclude if t]
    if redrive:
        topics = topics or list(REDRIVE_TOPICS)
        exclude = exclude + list(REDRIVE_EXCLUDE)
    out = []
    for t in bag_topics:
        if topics and not any(matches(t, p) for p in topics):
            continue
        if any(matches(t, p) for p in exclude):
            continue
        out.append(t)
    return out


@dataclass(frozen=True)
class TopicSpec:
    """A replayed topic: its type and the QoS profiles its publishers offered when recorded."""

    topic: str
    msgtype: str
    qos: tuple[Qos, ...]
    count: int


class ReplayPlan:
    """An opened bag and the selection to replay.

    Args:
        bag: bag folder.
        topics, exclude, redrive: see ``select_topics``.
        start_offset_s: skip this much of the bag's start.
        duration_s: play at most this much bag time after the offset (0: to the end).

    Raises:
        BagError: the bag cannot be opened, or nothing is selected.
    """

    def __init__(self, bag: Path | str, topics: Sequence[str] = (), exclude: Sequence[str] = (),
                 redrive: bool = False, start_offset_s: float = 0.0,
                 duration_s: float = 0.0) -> None:
        self.bag = Path(bag)
        check_bag_dir(self.bag)
        try:
            self._reader = Reader(self.bag)
            self._reader.open()
        except Exception as exc:  # noqa: BLE001 - one line for the user
            raise BagError(f'{self.bag}: cannot open bag: {exc}') from None
        r = self._reader
        by_topic: dict[str, TopicSpec] = {}
        for c in r.connections:
            qos = tuple(getattr(c.ext, 'offered_qos_profiles', ()) or ())
            old = by_topic.get(c.topic)
            by_topic[c.topic] = TopicSpec(c.topic, c.msgtype, qos or (old.qos if old else ()),
                                          c.msgcount + (old.count if old else 0))
        chosen = select_topics(sorted(by_topic), topics, exclude, redrive)
        if not chosen:
            self.close()
            raise BagError(f'{self.bag}: no topic selected for replay')
        self.specs = {t: by_topic[t] for t in chosen}
        self.bag_start_ns = r.start_time
        self.bag_end_ns = r.end_time
        self.start_ns = self.bag_start_ns + int(round(start_offset_s * 1e9))
        self.end_ns = (self.start_ns + int(round(duration_s * 1e9)) if duration_s > 0
                       else self.bag_end_ns)
        self.end_ns = min(self.end_ns, self.bag_end_ns)
        if self.start_ns > self.bag_end_ns:
            self.close()
            raise BagError(f'{self.bag}: start offset {start_offset_s} s is past the end of the '
                           f'bag ({(self.bag_end_ns - self.bag_start_ns) * 1e-9:.3f} s)')

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    def messages(self, order: str = 'bag') -> Iterator[tuple[int, str, bytes]]:
        """(t_ns, topic, CDR bytes) of the selection within [start, end], in schedule order.

        Args:
            order: ``'bag'``: t_ns is the bag (receive) time; ``'header'``: t_ns is the sender's
                header stamp for messages with a std_msgs/Header (within HEADER_WINDOW_NS before
                the bag time, else the bag time), the bag time for the others; t_ns never
                decreases (ties keep the bag order).
        """
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        conns = [c for c in self._reader.connections if c.topic in self.specs]
        stream = self._reader.messages(connections=conns, start=self.start_ns,
                                       stop=self.end_ns + 1)
        if order == 'bag':
            for conn, t_ns, data in stream:
                yield t_ns, conn.topic, data
            return
        headered = {t: has_header(spec.msgtype) for t, spec in self.specs.items()}
        heap: list[tuple[int, int, str, bytes]] = []
        for seq, (conn, t_ns, data) in enumerate(stream):
            sched = t_ns
            if headered[conn.topic]:
                try:
                    stamp = header_stamp_ns(data)
                except ValueError:
                    stamp = t_ns
                if t_ns - HEADER_WINDOW_NS <= stamp <= t_ns:
                    sched = stamp
            heapq.heappush(heap, (sched, seq, conn.topic, data))
            # nothing later in the bag can be scheduled before t_ns - window
            while heap and heap[0][0] <= t_ns - HEADER_WINDOW_NS:
                s_ns, _, topic, d = heapq.heappop(heap)
                yield s_ns, topic, d
        while heap:
            s_ns, _, topic, d = heapq.heappop(heap)
            yield s_ns, topic, d

    def topic_types(self) -> dict[str, str]:
        """Every bag topic (replayed or not) and its message type."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    def recorded_stamps(self, patterns: Sequence[str]) -> dict[str, set[int]]:
        """Header stamps [ns] of every bag topic matching one of ``patterns`` (replayed or not),
        e.g. the commands the recorded layers answered with (a re-drive skips the state samples
        they never answered, see replayer ``skip_unanswered``)."""
        conns = [c for c in self._reader.connections
                 if any(matches(c.topic, p) for p in patterns if p) and has_header(c.msgtype)]
        out: dict[str, set[int]] = {c.topic: set() for c in conns}
        for conn, _t, data in self._reader.messages(connections=conns):
            try:
                out[conn.topic].add(header_stamp_ns(data))
            except ValueError:
                continue
        return out

    def close(self) -> None:
        try:
            self._reader.close()
        except Exception:  # noqa: BLE001
            pass
