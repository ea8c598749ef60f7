"""Reading a bag: a rosbag2 folder -> ``Flight`` (numpy arrays per topic), its info, raw access.

Pure Python (rosbags + numpy), no rclpy: tests and experiment scripts use it directly::

    from quad_msgs_tools.bag.load import load_flight
    flight = load_flight('ros2_ws/bags/20260101_120000')
    flight.odom['pos'], flight.odom.t

- ``load_flight`` -> ``Flight`` (``Series`` per stream, String/Bool topics, waypoints, paths,
  /diagnostics energy values, the executive's transitions);
- ``bag_info``: topics, types, counts, QoS, duration, rates (``quad-bag info``);
- ``read_raw``: an opened reader for raw iteration (``quad-bag export``, fault_graph).

Time base: every array's ``t`` is in seconds since the bag start, on the bag clock (the
recorder's node clock: sim time for sim-time recordings). Samples sit at their bag (receive)
time, except the state/command streams of ``HEADER_TIME_ROLES``, which sit at their header
stamp when it is on the same clock (see there).

Topics are found by their relative name (``quad_msgs_tools.topics``) under the vehicle
namespace (the namespace of the nav_msgs/Odometry ``odom`` topic, else ``topics.NAMESPACE``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

from quad_msgs_tools.bag.common import BagError, check_bag_dir, Progress
from quad_msgs_tools.topics import (ATTITUDE_CMD, DIAGNOSTICS, GROUND_TRUTH_ODOM, MOTOR_CMD,
                                    NAMESPACE, ODOM, PLANNED_PATH, POSITION_REF, ROTOR_NAMES,
                                    ROTOR_STATE, THRUST_CMD, TRAJECTORY_REF, WAYPOINTS)
from quad_plant.core.rotation import euler_zyx_many, quat_rotate_many

# Streams whose header stamp is the sim time of the state they carry or were computed from
# (DESIGN.md): their samples are placed at the header stamp when it is in the bag's clock domain
# (median |stamp - bag time| below HEADER_MAX_OFFSET_S), else at the bag (receive) time. A
# loaded recorder receives in bursts; the stamps keep 500 Hz commands aligned with the state.
HEADER_TIME_ROLES = (ODOM, ROTOR_STATE, MOTOR_CMD, ATTITUDE_CMD, THRUST_CMD, TRAJECTORY_REF,
                     GROUND_TRUTH_ODOM)
HEADER_MAX_OFFSET_S = 1.0


@dataclass
class Series:
    """Samples of one topic: ``t`` (N,) [s since bag start] and named arrays with first axis N."""

    t: np.ndarray
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _empty(**shapes: int) -> Series:
    return Series(np.zeros(0), {k: np.zeros((0, n)) if n else np.zeros(0)
                                for k, n in shapes.items()})


@dataclass
class Flight:
    """A bag as numpy arrays.

    Attributes:
        odom: ``pos`` (N,3) world ENU [m], ``quat`` (N,4) [w,x,y,z] body->world, ``rpy`` (N,3)
            roll/pitch/yaw [rad] (ZYX), ``vel_b`` (N,3) body FLU [m/s], ``vel_w`` (N,3) [m/s],
            ``omega_b`` (N,3) body rates [rad/s]: what the controllers read (the plant's exact
            state, or with ``estimator: ekf`` the state estimator's estimate).
        ground_truth: the plant's exact state (``ground_truth/odom``, fields as ``odom``): only
            in flights on the state estimator (empty otherwise: odom is the truth).
        position_ref: ``pos`` (N,3) [m], ``yaw`` (N,) [rad].
        trajectory_ref: ``pos`` (N,3) [m], ``vel`` (N,3) world [m/s], ``yaw`` (N,) [rad]: the
            instantaneous reference layer 4 tracked (empty in bags recorded before it existed).
        attitude_cmd: ``rpy`` (N,3) [rad].
        motor_cmd: ``v`` (N,4) [V] rotors 1..4 (as commanded, not clamped).
        rotor_state: ``omega`` (N,4) [rad/s], ``current`` (N,4) [A].
        thrust_cmd: ``f`` (N,) [N].
        strings: String topics (mode, <layer>/state) -> list of (t [s], value).
        bools: Bool topics (<layer>/enable) -> list of (t [s], value).
        waypoints / planned_path: list of (t [s], (M,3) positions [m], (M,) yaw [rad]).
        diag_values: /diagnostics numeric values whose key mentions energy:
            {'<status name>: <key>': [(t, value), ...]}.
        executive_transitions: the executive's transition reports, (t [s of sim time, as the
            executive stamped them], 'SRC -> DST on EVENT (row)'), in order.
        topics: bag topic -> (type, message count).
        time_base: per stream, 'header' (samples at their header stamps) or 'bag'.
    """

    path: Path
    start_ns: int
    end_ns: int
    namespace: str
    topics: dict[str, tuple[str, int]]
    odom: Series = field(default_factory=lambda: _empty(pos=3, quat=4, rpy=3, vel_b=3, vel_w=3,
                                                        omega_b=3))
    ground_truth: Series = field(default_factory=lambda: _empty(pos=3, quat=4, rpy=3, vel_b=3,
                                                                vel_w=3, omega_b=3))
    position_ref: Series = field(default_factory=lambda: _empty(pos=3, yaw=0))
    trajectory_ref: Series = field(default_factory=lambda: _empty(pos=3, vel=3, yaw=0))
    attitude_cmd: Series = field(default_factory=lambda: _empty(rpy=3))
    motor_cmd: Series = field(default_factory=lambda: _empty(v=4))
    rotor_state: Series = field(default_factory=lambda: _empty(omega=4, current=4))
    thrust_cmd: Series = field(default_factory=lambda: _empty(f=0))
    strings: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    bools: dict[str, list[tuple[float, bool]]] = field(default_factory=dict)
    waypoints: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    planned_path: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    diag_values: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    executive_transitions: list[tuple[float, str]] = field(default_factory=list)
    time_base: dict[str, str] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return max(0.0, (self.end_ns - self.start_ns) * 1e-9)

    @property
    def vehicle(self) -> Series:
        """The vehicle's true state: ``ground_truth`` when the bag has it (a flight on the
        state estimator), else ``odom`` (which then is the plant's exact state)."""
        return self.ground_truth if len(self.ground_truth) else self.odom


# -- reading ------------------------------------------------------------------------------

def _open_reader(path: Path) -> AnyReader:
    check_bag_dir(path)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt bags raise many types
        raise BagError(f'{path}: cannot read bag: {_one_line(exc)}') from None
    return reader


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    line = f'{type(exc).__name__}: {text[0] if text else ""}'.rstrip(': ')
    if any(w in line.lower() for w in ('magic', 'footer', 'truncat', 'summary')):
        line += ' (truncated file? `quad-bag recover --force BAG` rebuilds what is readable)'
    return line


def read_raw(path: Path | str, topics: Sequence[str] = ()):
    """Open a bag for raw iteration: returns an opened AnyReader (caller closes it).

    Raises:
        BagError: not a readable bag.
    """
    reader = _open_reader(Path(path))
    if topics:
        missing = [t for t in topics if t not in {c.topic for c in reader.connections}]
        if missing:
            reader.close()
            raise BagError(f'{path}: no topic {missing[0]} in the bag')
    return reader


def bag_info(path: Path | str, verify: bool = True, progress: bool = False) -> dict[str, Any]:
    """Topics, types, counts, duration and rates of a bag.

    Args:
        verify: read every message (raw, not decoded) so a damaged storage file is reported
            even when its summary is intact; counts are then the ones actually read.

    Raises:
        BagError: not a readable bag.
    """
    path = Path(path)
    reader = _open_reader(path)
    try:
        r = reader.readers[0]
        if verify:
            n = 0
            prog = Progress(f'verifying {path.name}', reader.message_count, enabled=progress)
            for _ in reader.messages():
                n += 1
                if n % 20000 == 0:
                    prog.update(n)
            prog.done()
            if n != reader.message_count:
                raise BagError(f'{path}: {n} messages readable, metadata says '
                               f'{reader.message_count}')
        dur = max(0, reader.end_time - reader.start_time) if reader.message_count else 0
        topics = {}
        for c in reader.connections:
            info = topics.setdefault(c.topic, {'type': c.msgtype, 'count': 0, 'qos': ''})
            info['count'] += c.msgcount
            qos = getattr(c.ext, 'offered_qos_profiles', None) or []
            if qos:
                q = qos[0]
                info['qos'] = (f'{q.reliability.name.lower()}/{q.durability.name.lower()}')
        for info in topics.values():
            info['rate_hz'] = info['count'] / (dur * 1e-9) if dur > 0 else 0.0
        size = sum(p.stat().st_size for p in path.iterdir() if p.is_file())
        _ = r
        return {'path': str(path), 'storage': _storage_id(path),
                'messages': reader.message_count, 'start_ns': reader.start_time,
                'duration_s': dur * 1e-9, 'size_bytes': size,
                'topics': dict(sorted(topics.items()))}
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise BagError(f'{path}: cannot read bag: {_one_line(exc)}') from None
    finally:
        reader.close()


def _storage_id(path: Path) -> str:
    if any(path.glob('*.mcap')):
        return 'mcap'
    if any(path.glob('*.db3')):
        return 'sqlite3'
    return '?'


# -- loading ------------------------------------------------------------------------------

def _find_namespace(topics: dict[str, tuple[str, int]]) -> str:
    odoms = [t for t, (typ, _) in topics.items()
             if t.endswith('/' + ODOM) and not t.endswith('/' + GROUND_TRUTH_ODOM)
             and typ == 'nav_msgs/msg/Odometry']
    if odoms:
        ns = odoms[0][:-len(ODOM) - 1]
        return ns or '/'
    return NAMESPACE


def topic_name(rel: str, namespace: str = NAMESPACE) -> str:
    """The bag topic of a name of ``quad_msgs_tools.topics`` under ``namespace``: ``odom`` ->
    ``/quad/odom``; an absolute name (``/diagnostics``) is its own."""
    if rel.startswith('/'):
        return rel
    return (namespace.rstrip('/') + '/' + rel) if namespace != '/' else '/' + rel


def _stamp(t_ns: int, start_ns: int) -> float:
    return (t_ns - start_ns) * 1e-9


def load_flight(path: Path | str, progress: bool = False, namespace: str | None = None
                ) -> Flight:
    """Read the flight topics of a bag into numpy arrays (see ``Flight``).

    Args:
        path: the bag folder.
        progress: print progress lines on stderr for long bags.
        namespace: the vehicle namespace (default: found from the odom topic).

    Raises:
        BagError: not a readable bag (corrupt, truncated, not a bag).
    """
    path = Path(path)
    reader = _open_reader(path)
    try:
        return _load(reader, path, progress, namespace)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt data surfaces while decoding
        raise BagError(f'{path}: cannot read bag: {_one_line(exc)}') from None
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001
            pass


def _load(reader: AnyReader, path: Path, progress: bool, namespace: str | None) -> Flight:
    topics: dict[str, tuple[str, int]] = {}
    for c in reader.connections:
        typ, n = topics.get(c.topic, (c.msgtype, 0))
        topics[c.topic] = (typ, n + c.msgcount)
    ns = namespace or _find_namespace(topics)
    start = reader.start_time if reader.message_count else 0
    end = reader.end_time if reader.message_count else 0
    fl = Flight(path=path, start_ns=start, end_ns=end, namespace=ns, topics=topics)
    name = {rel: topic_name(rel, ns) for rel in
            (ODOM, ROTOR_STATE, MOTOR_CMD, THRUST_CMD, ATTITUDE_CMD, POSITION_REF, WAYPOINTS,
             PLANNED_PATH, DIAGNOSTICS, TRAJECTORY_REF, GROUND_TRUTH_ODOM)}
    role = {v: k for k, v in name.items()}
    prefix = ns.rstrip('/') + '/'
    wanted = []
    for c in reader.connections:
        if c.topic in role or (c.msgtype in ('std_msgs/msg/String', 'std_msgs/msg/Bool')
                               and (c.topic.startswith(prefix) or ns == '/')):
            wanted.append(c)
    buf: dict[str, dict[str, list]] = {}
    total = sum(c.msgcount for c in wanted)
    prog = Progress(f'reading {path.name}', total, enabled=progress)
    for k, (conn, t_ns, raw) in enumerate(reader.messages(connections=wanted)):
        if k % 2000 == 0:
            prog.update(k)
        t = _stamp(t_ns, start)
        msg = reader.deserialize(raw, conn.msgtype)
        r = role.get(conn.topic)
        if r is None:
            rel = conn.topic[len(prefix):] if conn.topic.startswith(prefix) else conn.topic
            if conn.msgtype == 'std_msgs/msg/String':
                fl.strings.setdefault(rel, []).append((t, str(msg.data)))
            else:
                fl.bools.setdefault(rel, []).append((t, bool(msg.data)))
            continue
        b = buf.setdefault(r, {'t': []})
        if r in HEADER_TIME_ROLES:
            st = msg.header.stamp
            b.setdefault('hs', []).append(
                (st.sec * 1_000_000_000 + st.nanosec - start) * 1e-9 if (st.sec or st.nanosec)
                else math.nan)
        if r in (ODOM, TRAJECTORY_REF, GROUND_TRUTH_ODOM):
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            v = msg.twist.twist.linear
            w = msg.twist.twist.angular
            b['t'].append(t)
            b.setdefault('pos', []).append((p.x, p.y, p.z))
            b.setdefault('quat', []).append((o.w, o.x, o.y, o.z))
            b.setdefault('vel_b', []).append((v.x, v.y, v.z))
            b.setdefault('omega_b', []).append((w.x, w.y, w.z))
        elif r == POSITION_REF:
            p, o = msg.pose.position, msg.pose.orientation
            b['t'].append(t)
            b.setdefault('pos', []).append((p.x, p.y, p.z))
            b.setdefault('quat', []).append((o.w, o.x, o.y, o.z))
        elif r == ATTITUDE_CMD:
            o = msg.quaternion
            b['t'].append(t)
            b.setdefault('quat', []).append((o.w, o.x, o.y, o.z))
        elif r in (MOTOR_CMD, ROTOR_STATE):
            names = list(msg.name)
            order = [names.index(n) if n in names else i for i, n in enumerate(ROTOR_NAMES)]
            eff = np.asarray(msg.effort, dtype=float)
            if eff.shape[0] < 4 or max(order) >= eff.shape[0]:
                continue
            b['t'].append(t)
            b.setdefault('effort', []).append(eff[order])
            if r == ROTOR_STATE:
                vel = np.asarray(msg.velocity, dtype=float)
                b.setdefault('velocity', []).append(
                    vel[order] if vel.shape[0] >= 4 else np.full(4, np.nan))
        elif r == THRUST_CMD:
            b['t'].append(t)
            b.setdefault('f', []).append(msg.wrench.force.z)
        elif r in (WAYPOINTS, PLANNED_PATH):
            pos = np.array([(ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)
                            for ps in msg.poses], dtype=float).reshape(-1, 3)
            quats = np.array([(ps.pose.orientation.w, ps.pose.orientation.x,
                               ps.pose.orientation.y, ps.pose.orientation.z)
                              for ps in msg.poses], dtype=float).reshape(-1, 4)
            yaw = euler_zyx_many(quats)[:, 2] if len(quats) else np.zeros(0)
            (fl.waypoints if r == WAYPOINTS else fl.planned_path).append((t, pos, yaw))
        elif r == DIAGNOSTICS:
            for st in msg.status:
                if st.name.endswith('executive: transition') and st.message.startswith(
                        'transition '):
                    vals = {kv.key: kv.value for kv in st.values}
                    try:
                        t_exe = float(vals['t_s'])
                    except (KeyError, ValueError):
                        t_exe = t
                    fl.executive_transitions.append((t_exe, st.message[len('transition '):]))
                for kv in st.values:
                    if 'energy' in kv.key.lower():
                        try:
                            val = float(kv.value)
                        except ValueError:
                            continue
                        fl.diag_values.setdefault(f'{st.name}: {kv.key}', []).append((t, val))
    prog.done()
    for r, b in buf.items():
        fl.time_base[r] = 'bag'
        if 'hs' not in b:
            continue
        hs = np.asarray(b.pop('hs'), dtype=float)
        n = min(len(hs), len(b['t']))
        hs, bt = hs[:n], np.asarray(b['t'][:n], dtype=float)
        ok = np.isfinite(hs)  # an unset (zero) stamp falls back to the bag time
        if (n and ok.mean() >= 0.99
                and np.median(np.abs(hs[ok] - bt[ok])) < HEADER_MAX_OFFSET_S):
            hs = np.where(ok, hs, bt)
            order = np.argsort(hs, kind='stable')
            for key, vals in b.items():
                if len(vals) == n:
                    b[key] = [vals[i] for i in order]
            b['t'] = list(hs[order])
            fl.time_base[r] = 'header'

    def arr(r: str, key: str, width: int) -> np.ndarray:
        vals = buf.get(r, {}).get(key, [])
        return np.asarray(vals, dtype=float).reshape(-1, width) if width else np.asarray(
            vals, dtype=float).reshape(-1)

    def times(r: str) -> np.ndarray:
        return np.asarray(buf.get(r, {}).get('t', []), dtype=float)

    def odometry(r: str) -> Series:
        q = arr(r, 'quat', 4)
        vb = arr(r, 'vel_b', 3)
        return Series(times(r), {'pos': arr(r, 'pos', 3), 'quat': q, 'rpy': euler_zyx_many(q),
                                 'vel_b': vb, 'vel_w': quat_rotate_many(q, vb),
                                 'omega_b': arr(r, 'omega_b', 3)})
    if ODOM in buf:
        fl.odom = odometry(ODOM)
    if GROUND_TRUTH_ODOM in buf:
        fl.ground_truth = odometry(GROUND_TRUTH_ODOM)
    if TRAJECTORY_REF in buf:    # world / world: the twist is the world velocity
        fl.trajectory_ref = Series(times(TRAJECTORY_REF), {
            'pos': arr(TRAJECTORY_REF, 'pos', 3), 'vel': arr(TRAJECTORY_REF, 'vel_b', 3),
            'yaw': euler_zyx_many(arr(TRAJECTORY_REF, 'quat', 4))[:, 2]})
    if POSITION_REF in buf:
        fl.position_ref = Series(times(POSITION_REF), {
            'pos': arr(POSITION_REF, 'pos', 3),
            'yaw': euler_zyx_many(arr(POSITION_REF, 'quat', 4))[:, 2]})
    if ATTITUDE_CMD in buf:
        fl.attitude_cmd = Series(times(ATTITUDE_CMD),
                                 {'rpy': euler_zyx_many(arr(ATTITUDE_CMD, 'quat', 4))})
    if MOTOR_CMD in buf:
        fl.motor_cmd = Series(times(MOTOR_CMD), {'v': arr(MOTOR_CMD, 'effort', 4)})
    if ROTOR_STATE in buf:
        fl.rotor_state = Series(times(ROTOR_STATE), {'omega': arr(ROTOR_STATE, 'velocity', 4),
                                                     'current': arr(ROTOR_STATE, 'effort', 4)})
    if THRUST_CMD in buf:
        fl.thrust_cmd = Series(times(THRUST_CMD), {'f': arr(THRUST_CMD, 'f', 0)})
    return fl


