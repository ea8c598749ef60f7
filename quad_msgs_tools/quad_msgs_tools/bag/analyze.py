"""Flight analysis: a bag -> numpy arrays per topic -> metrics (pure Python: rosbags + numpy).

No rclpy import: tests and experiment scripts use it directly::

    from quad_msgs_tools.bag.analyze import load_flight, flight_metrics
    flight = load_flight('ros2_ws/bags/20260101_120000')
    m = flight_metrics(flight)
    m['overall']['tracking']['rms_m']

Time base: every array's ``t`` is in seconds since the bag start, on the bag clock (the
recorder's node clock: sim time for sim-time recordings). Samples sit at their bag (receive)
time, except the state/command streams of ``HEADER_TIME_ROLES``, which sit at their header
stamp when it is on the same clock (see there). Signals are held
(zero-order hold) between samples; a hold never lasts longer than ``max_hold_s`` (a disabled
layer publishes nothing, and a gap must not count as a long constant command).

Topics are found by their relative name under the vehicle namespace (the namespace of the
nav_msgs/Odometry ``odom`` topic, else ``/quad``).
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
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG
from quad_plant.core.rotation import euler_zyx_many, quat_rotate_many

U_MAX_V = 12.0          # motor voltage limit (MODEL_SPEC 4.1)
SAT_EPS_V = 1e-3        # a voltage within this of 0 or U_max counts as saturated
TILT_EPS_DEG = 1e-3

ROTOR_NAMES = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')

# Relative topic names read by load_flight (kept here so analyze never imports rclpy).
ODOM, IMU, ROTOR_STATE, MOTOR_CMD = 'odom', 'imu', 'rotor_state', 'motor_cmd'
THRUST_CMD, ATTITUDE_CMD, POSITION_REF, MODE = 'thrust_cmd', 'attitude_cmd', 'position_ref', 'mode'
WAYPOINTS, PLANNED_PATH, DIAGNOSTICS = 'waypoints', 'planned_path', '/diagnostics'
TRAJECTORY_REF = 'trajectory_ref'

# What each segment tracks (issue 14): the modes in which layer 4 follows a moving reference
# are scored against ``trajectory_ref`` (the timed plan point, the integrated fly-by-wire
# velocity reference); every other mode against ``position_ref`` (the goal).
MOVING_REFERENCE_MODES = ('TRAJECTORY', 'FLY_BY_WIRE')

# Streams whose header stamp is the sim time of the state they carry or were computed from
# (DESIGN.md): their samples are placed at the header stamp when it is in the bag's clock domain
# (median |stamp - bag time| below HEADER_MAX_OFFSET_S), else at the bag (receive) time. A
# loaded recorder receives in bursts; the stamps keep 500 Hz commands aligned with the state.
HEADER_TIME_ROLES = (ODOM, ROTOR_STATE, MOTOR_CMD, ATTITUDE_CMD, THRUST_CMD, TRAJECTORY_REF)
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
            ``omega_b`` (N,3) body rates [rad/s].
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


# -- loading ------------------------------------------------------------------------------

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


def _find_namespace(topics: dict[str, tuple[str, int]]) -> str:
    odoms = [t for t, (typ, _) in topics.items()
             if t.endswith('/' + ODOM) and typ == 'nav_msgs/msg/Odometry']
    if odoms:
        ns = odoms[0][:-len(ODOM) - 1]
        return ns or '/'
    return '/quad'


def _resolve(ns: str, rel: str) -> str:
    if rel.startswith('/'):
        return rel
    return (ns.rstrip('/') + '/' + rel) if ns != '/' else '/' + rel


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
    name = {rel: _resolve(ns, rel) for rel in
            (ODOM, ROTOR_STATE, MOTOR_CMD, THRUST_CMD, ATTITUDE_CMD, POSITION_REF, WAYPOINTS,
             PLANNED_PATH, DIAGNOSTICS, TRAJECTORY_REF)}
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
        if r in (ODOM, TRAJECTORY_REF):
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

    if ODOM in buf:
        q = arr(ODOM, 'quat', 4)
        vb = arr(ODOM, 'vel_b', 3)
        fl.odom = Series(times(ODOM), {'pos': arr(ODOM, 'pos', 3), 'quat': q,
                                       'rpy': euler_zyx_many(q), 'vel_b': vb,
                                       'vel_w': quat_rotate_many(q, vb),
                                       'omega_b': arr(ODOM, 'omega_b', 3)})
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


# -- signal helpers -----------------------------------------------------------------------

def _median_dt(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.0


def max_hold(t: np.ndarray, factor: float = 5.0, floor_s: float = 0.05) -> float:
    """The longest zero-order hold of a sampled signal: ``factor`` x its median period."""
    return max(floor_s, factor * _median_dt(t))


def hold_intervals(t: np.ndarray, t0: float, t1: float, hold_s: float) -> np.ndarray:
    """(N,) duration [s] each sample holds inside [t0, t1) (zero-order hold, capped at hold_s)."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0)
    nxt = np.append(t[1:], np.inf)
    end = np.minimum(nxt, t + hold_s)
    lo = np.maximum(t, t0)
    hi = np.minimum(end, t1)
    return np.clip(hi - lo, 0.0, None)


def zoh_lookup(t_ref: np.ndarray, y_ref: np.ndarray, t: np.ndarray) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """The latest ``y_ref`` at or before each ``t`` -> (values (N,...), valid mask (N,))."""
    idx = np.searchsorted(t_ref, t, side='right') - 1
    valid = idx >= 0
    idx = np.clip(idx, 0, max(0, len(t_ref) - 1))
    if len(t_ref) == 0:
        return np.zeros((len(t),) + y_ref.shape[1:]), np.zeros(len(t), dtype=bool)
    return y_ref[idx], valid


def segments(flight: Flight, topic: str = MODE) -> list[tuple[str, float, float]]:
    """Flight segments from a String topic (default ``mode``): (value, t_start, t_end) [s].

    Time before the first message is the segment ``'(none)'`` (only if it lasts >= 0.1 s; the
    first segment otherwise starts at 0).
    Consecutive equal values are merged.
    """
    end = flight.duration_s
    msgs = flight.strings.get(topic, [])
    out: list[list] = []
    if not msgs:
        return [('(all)', 0.0, end)]
    if msgs[0][0] >= 0.1:  # shorter lead-ins are discovery noise, not a flight segment
        out.append(['(none)', 0.0, msgs[0][0]])
    for t, v in msgs:
        if out and out[-1][0] == v:
            continue
        if out:
            out[-1][2] = t
        out.append([v, t if out else 0.0, end])
    return [(v, a, b) for v, a, b in out if b > a or (b == a == end and len(out) == 1)]


def transitions(flight: Flight) -> list[dict[str, Any]]:
    """Every change of a String state topic (mode, <layer>/state), time ordered."""
    out = []
    for topic, msgs in flight.strings.items():
        prev = None
        for t, v in msgs:
            if v != prev:
                out.append({'t_s': t, 'topic': topic, 'from': prev, 'to': v})
                prev = v
    out.sort(key=lambda x: (x['t_s'], x['topic']))
    return out


# -- metrics ------------------------------------------------------------------------------

def _stats(err: np.ndarray) -> dict[str, float | int | None]:
    if err.size == 0:
        return {'rms_m': None, 'max_m': None, 'n': 0}
    return {'rms_m': float(np.sqrt(np.mean(err ** 2))), 'max_m': float(np.max(err)),
            'n': int(err.size)}


def segment_reference(mode: str) -> str:
    """The reference a segment of ``mode`` tracks: 'trajectory_ref' or 'position_ref'."""
    top = str(mode).split(':')[0].upper()
    return TRAJECTORY_REF if top in MOVING_REFERENCE_MODES else POSITION_REF


def _reference_at(r: Series, t: np.ndarray, moving: bool) -> tuple[np.ndarray, np.ndarray]:
    """The reference position at each instant: the latest sample at or before it (a moving
    reference: stamped like the odom it was computed on -- 1 ns of rounding allowed -- and
    valid only for ``max_hold``, it is never held over a gap)."""
    if not moving:
        return zoh_lookup(r.t, r['pos'], t)
    rt = r.t - 1e-9
    vals, valid = zoh_lookup(rt, r['pos'], t)
    idx = np.clip(np.searchsorted(rt, t, side='right') - 1, 0, max(0, len(r) - 1))
    if len(r):
        valid &= t - r.t[idx] <= max_hold(r.t)
    return vals, valid


def tracking_error(flight: Flight, t0: float, t1: float,
                   reference: str = POSITION_REF) -> dict[str, Any]:
    """RMS and max of |odom - reference| (3D, horizontal, vertical) over odom samples in
    [t0, t1) that have a reference: the latest ``position_ref`` at or before the sample, or
    for ``reference='trajectory_ref'`` the ``trajectory_ref`` sample of the same instant (the
    latest at or before it, at most ``max_hold`` old: it is published with the odom stamp)."""
    o = flight.odom
    r = flight.trajectory_ref if reference == TRAJECTORY_REF else flight.position_ref
    if len(o) == 0 or len(r) == 0:
        return {'rms_m': None, 'max_m': None, 'n': 0, 'xy': _stats(np.zeros(0)),
                'z': _stats(np.zeros(0)), 'reference': reference}
    sel = (o.t >= t0) & (o.t < t1)
    ref, valid = _reference_at(r, o.t[sel], reference == TRAJECTORY_REF)
    d = o['pos'][sel][valid] - ref[valid]
    out = _stats(np.linalg.norm(d, axis=1))
    out['xy'] = _stats(np.linalg.norm(d[:, :2], axis=1))
    out['z'] = _stats(np.abs(d[:, 2]))
    out['reference'] = reference
    return out


def tracking_by_segment(flight: Flight, windows: Sequence[tuple[str, float, float]]
                        ) -> dict[str, Any]:
    """tracking_error over several (mode, t0, t1) windows, each against its own reference
    (segment_reference), pooled."""
    errs, exy, ez = [], [], []
    o = flight.odom
    for mode, a, b in windows:
        ref = segment_reference(mode)
        r = flight.trajectory_ref if ref == TRAJECTORY_REF else flight.position_ref
        if len(o) == 0 or len(r) == 0:
            continue
        sel = (o.t >= a) & (o.t < b)
        vals, valid = _reference_at(r, o.t[sel], ref == TRAJECTORY_REF)
        d = o['pos'][sel][valid] - vals[valid]
        errs.append(np.linalg.norm(d, axis=1))
        exy.append(np.linalg.norm(d[:, :2], axis=1))
        ez.append(np.abs(d[:, 2]))
    cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0))
    out = _stats(cat(errs))
    out['xy'] = _stats(cat(exy))
    out['z'] = _stats(cat(ez))
    out['reference'] = 'per segment'
    return out


def electrical_energy(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V) -> (
        float | None):
    """∫ Σ_rotors max(V·I, 0) dt [J] over [t0, t1): V = motor_cmd effort clamped to [0, U_max]
    (held at each rotor_state sample), I = rotor_state effort [A]."""
    rs, mc = flight.rotor_state, flight.motor_cmd
    if len(rs) == 0 or len(mc) == 0:
        return None
    v, valid = zoh_lookup(mc.t, np.clip(mc['v'], 0.0, u_max_v), rs.t)
    p = np.clip(v * rs['current'], 0.0, None).sum(axis=1) * valid
    dt = hold_intervals(rs.t, t0, t1, max_hold(rs.t))
    return float(np.sum(p * dt))


def control_effort(flight: Flight, t0: float, t1: float,
                   tilt_limit_deg: float = TILT_LIMIT_DEG) -> dict[str, Any]:
    """E_u = ∫ (u_x² + u_y²) dt [deg²·s] from attitude_cmd (u_x = pitch, u_y = roll command
    in degrees) and the time with a tilt command at its limit (|roll| or |pitch| >= limit)."""
    a = flight.attitude_cmd
    if len(a) == 0:
        return {'e_u_deg2_s': None, 'tilt_saturated_s': None, 'tilt_saturated_frac': None,
                'covered_s': 0.0}
    deg = np.degrees(a['rpy'][:, :2])
    dt = hold_intervals(a.t, t0, t1, max_hold(a.t))
    covered = float(dt.sum())
    sat = np.max(np.abs(deg), axis=1) >= tilt_limit_deg - TILT_EPS_DEG
    sat_s = float(np.sum(dt * sat))
    return {'e_u_deg2_s': float(np.sum((deg ** 2).sum(axis=1) * dt)),
            'tilt_saturated_s': sat_s,
            'tilt_saturated_frac': sat_s / covered if covered > 0 else None,
            'covered_s': covered}


def motor_saturation(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V
                     ) -> dict[str, Any]:
    """Time with any motor voltage command at 0 or U_max (or beyond), and per rotor [s]."""
    m = flight.motor_cmd
    if len(m) == 0:
        return {'any_s': None, 'any_frac': None, 'per_rotor_s': None, 'covered_s': 0.0}
    v = m['v']
    sat = (v <= SAT_EPS_V) | (v >= u_max_v - SAT_EPS_V)
    dt = hold_intervals(m.t, t0, t1, max_hold(m.t))
    covered = float(dt.sum())
    any_s = float(np.sum(dt * sat.any(axis=1)))
    return {'any_s': any_s, 'any_frac': any_s / covered if covered > 0 else None,
            'per_rotor_s': [float(x) for x in (sat * dt[:, None]).sum(axis=0)],
            'covered_s': covered}


def waypoint_reach(flight: Flight) -> list[dict[str, Any]]:
    """For each waypoints message: per waypoint, the closest approach of odom after it was sent
    (until the next waypoints message): 3D and horizontal distance [m] and its time [s]."""
    out = []
    o = flight.odom
    for k, (tw, pos, _yaw) in enumerate(flight.waypoints):
        t_end = flight.waypoints[k + 1][0] if k + 1 < len(flight.waypoints) else math.inf
        sel = (o.t >= tw) & (o.t < t_end)
        pts = []
        for i, wp in enumerate(pos):
            if not sel.any():
                pts.append({'index': i, 'waypoint': wp.tolist(), 'min_dist_m': None,
                            'min_dist_xy_m': None, 't_s': None})
                continue
            d = np.linalg.norm(o['pos'][sel] - wp, axis=1)
            dxy = np.linalg.norm(o['pos'][sel][:, :2] - wp[:2], axis=1)
            j = int(np.argmin(d))
            pts.append({'index': i, 'waypoint': wp.tolist(), 'min_dist_m': float(d[j]),
                        'min_dist_xy_m': float(np.min(dxy)), 't_s': float(o.t[sel][j])})
        out.append({'t_s': tw, 'n': int(len(pos)), 'points': pts})
    return out


def diag_energy_series(flight: Flight) -> tuple[str, np.ndarray, np.ndarray] | None:
    """The plant's cumulative electrical energy from /diagnostics, if it reports one: a key
    ending in ``energy_j_total`` (else the only energy key) -> (name, t (N,), J (N,))."""
    keys = [k for k in flight.diag_values if k.endswith('energy_j_total')]
    if not keys and len(flight.diag_values) == 1:
        keys = list(flight.diag_values)
    if not keys:
        return None
    t, v = zip(*flight.diag_values[keys[0]])
    return keys[0], np.asarray(t, dtype=float), np.asarray(v, dtype=float)


def diag_energy(flight: Flight, t0: float, t1: float) -> float | None:
    """Energy [J] the plant's own counter (/diagnostics) grew by over [t0, t1) (interpolated);
    None without a counter or when the window lies outside its samples."""
    series = diag_energy_series(flight)
    if series is None:
        return None
    _, t, v = series
    if t1 < t[0] or t0 > t[-1]:
        return None
    return float(np.interp(min(t1, t[-1]), t, v) - np.interp(max(t0, t[0]), t, v))


def _polyline_distance(p: np.ndarray, poly: np.ndarray, block: int = 512) -> np.ndarray:
    """(N,) distance of points (N,3) to a polyline (M,3) [m]."""
    if len(poly) == 1:
        return np.linalg.norm(p - poly[0], axis=1)
    a, b = poly[:-1], poly[1:]
    ab = b - a
    den = np.maximum((ab ** 2).sum(axis=1), 1e-12)
    out = np.empty(len(p))
    for i in range(0, len(p), block):
        q = p[i:i + block, None, :]
        u = np.clip(((q - a) * ab).sum(axis=2) / den, 0.0, 1.0)
        d = np.linalg.norm(q - (a + u[..., None] * ab), axis=2)
        out[i:i + block] = d.min(axis=1)
    return out


def path_deviation(flight: Flight, windows: Sequence[tuple[float, float]]) -> dict[str, Any]:
    """Spatial deviation [m] of odom from the planned_path polyline (the latest one sent before
    each sample) over the odom samples inside ``windows``: RMS, max, n."""
    o = flight.odom
    if len(o) == 0 or not flight.planned_path:
        return _stats(np.zeros(0))
    sel = np.zeros(len(o), dtype=bool)
    for a, b in windows:
        sel |= (o.t >= a) & (o.t < b)
    dists = []
    for k, (tp, pos, _yaw) in enumerate(flight.planned_path):
        t_next = flight.planned_path[k + 1][0] if k + 1 < len(flight.planned_path) else math.inf
        m = sel & (o.t >= tp) & (o.t < t_next)
        if m.any() and len(pos):
            dists.append(_polyline_distance(o['pos'][m], pos))
    return _stats(np.concatenate(dists) if dists else np.zeros(0))


def window_metrics(flight: Flight, t0: float, t1: float, u_max_v: float = U_MAX_V,
                   tilt_limit_deg: float = TILT_LIMIT_DEG, reference: str = POSITION_REF
                   ) -> dict[str, Any]:
    """Tracking error (against ``reference``), electrical energy, E_u, saturation and peak
    speed over [t0, t1)."""
    o = flight.odom
    sel = (o.t >= t0) & (o.t < t1) if len(o) else np.zeros(0, dtype=bool)
    speed = (float(np.max(np.linalg.norm(o['vel_w'][sel][:, :2], axis=1)))
             if len(o) and sel.any() else None)
    return {'t_start_s': t0, 't_end_s': t1, 'duration_s': t1 - t0,
            'tracking': tracking_error(flight, t0, t1, reference),
            'electrical_energy_j': electrical_energy(flight, t0, t1, u_max_v),
            'electrical_energy_diag_j': diag_energy(flight, t0, t1),
            'control_effort': control_effort(flight, t0, t1, tilt_limit_deg),
            'motor_saturation': motor_saturation(flight, t0, t1, u_max_v),
            'peak_speed_xy_m_s': speed}


def flight_metrics(flight: Flight, u_max_v: float = U_MAX_V,
                   tilt_limit_deg: float = TILT_LIMIT_DEG, segment_topic: str = MODE
                   ) -> dict[str, Any]:
    """All metrics of a flight: overall, per segment of ``mode``, waypoints, transitions.

    Returns:
        a JSON-serialisable dict: ``bag``, ``duration_s``, ``start_ns``, ``time_base``,
        ``overall`` and each ``segments[i]`` (``mode`` + window_metrics against the segment's
        reference, ``tracking.reference`` naming it: ``trajectory_ref`` in TRAJECTORY and
        FLY_BY_WIRE, ``position_ref`` (the goal) elsewhere; a bag without trajectory_ref has
        no tracking numbers (None) for those segments; + ``path_deviation`` for TRAJECTORY
        segments: odom vs the planned_path polyline; overall: each segment against its own
        reference, pooled), ``waypoints``
        (waypoint_reach), ``transitions``, ``diagnostics_energy`` ({name: last value}).
    """
    end = flight.duration_s + 1e-9
    segs = []
    traj = []
    windows = []
    for mode, a, b in segments(flight, segment_topic):
        b = b if b < flight.duration_s else end
        m = window_metrics(flight, a, b, u_max_v, tilt_limit_deg,
                           segment_reference(mode) if segment_topic == MODE else POSITION_REF)
        windows.append((mode if segment_topic == MODE else '', a, b))
        m['mode'] = mode
        m['path_deviation'] = None
        if 'TRAJECTORY' in str(mode).upper():
            m['path_deviation'] = path_deviation(flight, [(a, b)])
            traj.append((a, b))
        segs.append(m)
    overall = window_metrics(flight, 0.0, end, u_max_v, tilt_limit_deg)
    overall['tracking'] = tracking_by_segment(flight, windows)
    overall['path_deviation'] = path_deviation(flight, traj) if traj else None
    series = diag_energy_series(flight)
    return _clean({
        'bag': str(flight.path), 'duration_s': flight.duration_s, 'start_ns': flight.start_ns,
        'namespace': flight.namespace, 'time_base': dict(flight.time_base),
        'diagnostics_energy_key': series[0] if series else None,
        'overall': overall,
        'segments': segs,
        'waypoints': waypoint_reach(flight),
        'transitions': transitions(flight),
        'diagnostics_energy': {k: v[-1][1] for k, v in flight.diag_values.items()},
    })


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


# -- human output -------------------------------------------------------------------------

_REF_SHORT = {POSITION_REF: 'goal', TRAJECTORY_REF: 'traj', 'per segment': 'seg'}


def _f(v, fmt: str = '.3f', unit: str = '') -> str:
    return '-' if v is None else f'{v:{fmt}}{unit}'


def format_metrics(m: dict[str, Any]) -> str:
    """A human-readable table of ``flight_metrics`` output."""
    lines = [f'bag: {m["bag"]}', f'duration: {m["duration_s"]:.3f} s   namespace: '
             f'{m["namespace"]}', '']
    head = (f'{"segment":<22} {"t0 [s]":>8} {"dur [s]":>8} {"ref":<5} {"rms [m]":>8} '
            f'{"max [m]":>8} {"path dev":>8} {"E_el [J]":>9} {"E_diag":>9} {"E_u":>9} {"tilt sat":>8} '
            f'{"mot sat":>8} {"v_xy max":>8}')
    lines += [head, '-' * len(head)]
    for s in [dict(m['overall'], mode='(overall)')] + m['segments']:
        ce, ms, tr = s['control_effort'], s['motor_saturation'], s['tracking']
        pd = (s.get('path_deviation') or {}).get('max_m')
        ref = _REF_SHORT.get(tr.get('reference') or POSITION_REF, '?')
        lines.append(
            f'{str(s["mode"])[:22]:<22} {s["t_start_s"]:>8.2f} {s["duration_s"]:>8.2f} '
            f'{ref:<5} {_f(tr["rms_m"]):>8} {_f(tr["max_m"]):>8} {_f(pd):>8} '
            f'{_f(s["electrical_energy_j"], ".1f"):>9} '
            f'{_f(s.get("electrical_energy_diag_j"), ".1f"):>9} '
            f'{_f(ce["e_u_deg2_s"], ".1f"):>9} {_f(ce["tilt_saturated_s"], ".2f", "s"):>8} '
            f'{_f(ms["any_s"], ".2f", "s"):>8} {_f(s["peak_speed_xy_m_s"], ".2f"):>8}')
    lines.append('')
    lines.append('rms/max: |odom - the segment\'s reference| (ref: goal = position_ref, '
                 'traj = trajectory_ref, the reference tracked in TRAJECTORY and FLY_BY_WIRE;')
    lines.append('  "-" where the bag has no trajectory_ref: recorded before it was published); '
                 'path dev: max distance from planned_path (TRAJECTORY);')
    lines.append('E_el: ∫max(V·I,0)dt from motor_cmd x rotor_state;')
    lines.append('E_diag: the plant\'s own energy counter (/diagnostics); E_u: ∫(u_x²+u_y²)dt '
                 '[deg²·s]; tilt sat: time at the tilt limit; mot sat: a voltage at 0 or U_max')
    if m['diagnostics_energy']:
        lines.append('')
        lines += [f'diagnostics {k}: {v:.3f}' for k, v in m['diagnostics_energy'].items()]
    for k, wp in enumerate(m['waypoints']):
        lines += ['', f'waypoints #{k} (sent at {wp["t_s"]:.2f} s, {wp["n"]} points):']
        for p in wp['points']:
            w = ', '.join(f'{x:.2f}' for x in p['waypoint'])
            lines.append(f'  {p["index"]:>3} ({w}): min dist {_f(p["min_dist_m"])} m, '
                         f'xy {_f(p["min_dist_xy_m"])} m at {_f(p["t_s"], ".2f")} s')
    if m['transitions']:
        lines += ['', 'transitions:']
        for tr in m['transitions']:
            lines.append(f'  {tr["t_s"]:>9.3f} s  {tr["topic"]:<18} {tr["from"]} -> {tr["to"]}')
    return '\n'.join(lines)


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
