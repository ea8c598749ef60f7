"""Synthetic bags (no rclpy): build messages with the Jazzy typestore and write them with
``BagWriter``, for tests and for checking the analysis on flights with known answers.

    from quad_msgs_tools.bag.synth import SyntheticBag
    with SyntheticBag(tmp_path / 'bag') as bag:
        bag.odom(t_ns, (0.1, 0.0, 5.0))
        bag.string('/quad/mode', t_ns, 'POSITION')
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from rosbags.interfaces import (Nodetype, Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)

from quad_msgs_tools.bag.record import BagWriter, jazzy_typestore
from quad_plant.core.rotation import quat_from_euler

_INF = QosTime(9223372036, 854775807)
_NUMPY = {'float64': np.float64, 'float32': np.float32, 'int8': np.int8, 'uint8': np.uint8,
          'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32,
          'int64': np.int64, 'uint64': np.uint64}


def qos(latched: bool = False, best_effort: bool = False) -> Qos:
    """A recorded offered-QoS profile as rosbag2 writes it (history unknown, depth 0)."""
    return Qos(QosHistory.UNKNOWN, 0,
               QosReliability.BEST_EFFORT if best_effort else QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               _INF, _INF, QosLiveliness.AUTOMATIC, _INF, False)


def _default(ts, node: tuple) -> Any:
    kind, detail = node
    if kind == Nodetype.BASE:
        typ = detail[0]
        if typ == 'string':
            return ''
        if typ == 'bool':
            return False
        if typ in ('float64', 'float32'):
            return 0.0
        return 0
    if kind == Nodetype.NAME:
        return default_msg(ts, detail)
    sub, n = detail
    if kind == Nodetype.ARRAY:
        if sub[0] == Nodetype.BASE and sub[1][0] in _NUMPY:
            return np.zeros(n, dtype=_NUMPY[sub[1][0]])
        return [_default(ts, sub) for _ in range(n)]
    if sub[0] == Nodetype.BASE and sub[1][0] in _NUMPY:
        return np.zeros(0, dtype=_NUMPY[sub[1][0]])
    return []


def default_msg(ts, typename: str, **fields: Any):
    """A message of ``typename`` with every field zero/empty, except ``fields``."""
    _consts, defs = ts.fielddefs[typename]
    values = {name: (fields[name] if name in fields else _default(ts, node))
              for name, node in defs}
    return ts.types[typename](**values)


class SyntheticBag:
    """Writes typed messages of the topic contract into a bag (under ``namespace``)."""

    def __init__(self, path: Path | str, storage: str = 'mcap', namespace: str = '/quad',
                 fsync: bool = False) -> None:
        self.ts = jazzy_typestore()
        self.writer = BagWriter(path, storage=storage, fsync=fsync, typestore=self.ts)
        self.ns = namespace.rstrip('/')
        self._conns: dict[str, Any] = {}
        self.raw: dict[str, list[tuple[int, bytes]]] = {}

    def topic(self, rel: str) -> str:
        return rel if rel.startswith('/') else f'{self.ns}/{rel}'

    def write(self, rel: str, typename: str, t_ns: int, msg, latched: bool = False) -> bytes:
        """Serialize and write one message; returns the CDR bytes written."""
        topic = self.topic(rel)
        conn = self._conns.get(topic)
        if conn is None:
            conn = self.writer.add_connection(topic, typename, [qos(latched)])
            self._conns[topic] = conn
        data = bytes(self.ts.serialize_cdr(msg, typename))
        self.writer.write(conn, t_ns, data)
        self.raw.setdefault(topic, []).append((t_ns, data))
        return data

    def msg(self, typename: str, **fields):
        return default_msg(self.ts, typename, **fields)

    def header(self, t_ns: int, frame: str = 'world'):
        stamp = self.msg('builtin_interfaces/msg/Time', sec=int(t_ns // 1_000_000_000),
                         nanosec=int(t_ns % 1_000_000_000))
        return self.msg('std_msgs/msg/Header', stamp=stamp, frame_id=frame)

    def _pose(self, pos: Sequence[float], quat_wxyz: Sequence[float]):
        p = self.msg('geometry_msgs/msg/Point', x=float(pos[0]), y=float(pos[1]),
                     z=float(pos[2]))
        w, x, y, z = (float(v) for v in quat_wxyz)
        q = self.msg('geometry_msgs/msg/Quaternion', x=x, y=y, z=z, w=w)
        return self.msg('geometry_msgs/msg/Pose', position=p, orientation=q)

    def odom(self, t_ns: int, pos, rpy=(0.0, 0.0, 0.0), vel_b=(0.0, 0.0, 0.0),
             rel: str = 'odom', stamp_ns: int | None = None) -> bytes:
        """Odometry at bag time ``t_ns``, header stamp ``stamp_ns`` (default: ``t_ns``)."""
        return self._odometry(rel, t_ns, t_ns if stamp_ns is None else stamp_ns, 'base_link',
                              pos, quat_from_euler(*rpy), vel_b)

    def trajectory_ref(self, t_ns: int, pos, vel_w=(0.0, 0.0, 0.0), yaw: float = 0.0,
                       rel: str = 'trajectory_ref') -> bytes:
        """trajectory_ref as navigation publishes it: Odometry, frame and child frame world
        (the twist is the world velocity), stamped at ``t_ns``."""
        return self._odometry(rel, t_ns, t_ns, 'world', pos, quat_from_euler(0.0, 0.0, yaw),
                              vel_w)

    def _odometry(self, rel: str, t_ns: int, stamp_ns: int, child_frame_id: str, pos,
                  quat_wxyz, linear_m_s) -> bytes:
        pose = self.msg('geometry_msgs/msg/PoseWithCovariance', pose=self._pose(pos, quat_wxyz),
                        covariance=np.zeros(36))
        lin = self.msg('geometry_msgs/msg/Vector3', x=float(linear_m_s[0]),
                       y=float(linear_m_s[1]), z=float(linear_m_s[2]))
        tw = self.msg('geometry_msgs/msg/TwistWithCovariance',
                      twist=self.msg('geometry_msgs/msg/Twist', linear=lin),
                      covariance=np.zeros(36))
        m = self.msg('nav_msgs/msg/Odometry', header=self.header(stamp_ns),
                     child_frame_id=child_frame_id, pose=pose, twist=tw)
        return self.write(rel, 'nav_msgs/msg/Odometry', t_ns, m)

    def pose(self, rel: str, t_ns: int, pos, yaw: float = 0.0,
             stamp_ns: int | None = None) -> bytes:
        """PoseStamped at bag time ``t_ns``, header stamp ``stamp_ns`` (default: ``t_ns``)."""
        m = self.msg('geometry_msgs/msg/PoseStamped',
                     header=self.header(t_ns if stamp_ns is None else stamp_ns),
                     pose=self._pose(pos, quat_from_euler(0.0, 0.0, yaw)))
        return self.write(rel, 'geometry_msgs/msg/PoseStamped', t_ns, m)

    def attitude(self, t_ns: int, roll: float, pitch: float, yaw: float = 0.0,
                 rel: str = 'attitude_cmd') -> bytes:
        w, x, y, z = quat_from_euler(roll, pitch, yaw)
        q = self.msg('geometry_msgs/msg/Quaternion', x=x, y=y, z=z, w=w)
        m = self.msg('geometry_msgs/msg/QuaternionStamped', header=self.header(t_ns),
                     quaternion=q)
        return self.write(rel, 'geometry_msgs/msg/QuaternionStamped', t_ns, m)

    def joints(self, rel: str, t_ns: int, effort: Sequence[float],
               velocity: Sequence[float] = ()) -> bytes:
        m = self.msg('sensor_msgs/msg/JointState', header=self.header(t_ns, 'base_link'),
                     name=['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'],
                     position=np.zeros(0), velocity=np.asarray(velocity, dtype=float),
                     effort=np.asarray(effort, dtype=float))
        return self.write(rel, 'sensor_msgs/msg/JointState', t_ns, m)

    def thrust(self, t_ns: int, fz: float, rel: str = 'thrust_cmd') -> bytes:
        f = self.msg('geometry_msgs/msg/Vector3', z=float(fz))
        w = self.msg('geometry_msgs/msg/Wrench', force=f)
        m = self.msg('geometry_msgs/msg/WrenchStamped', header=self.header(t_ns, 'base_link'),
                     wrench=w)
        return self.write(rel, 'geometry_msgs/msg/WrenchStamped', t_ns, m)

    def string(self, rel: str, t_ns: int, value: str) -> bytes:
        return self.write(rel, 'std_msgs/msg/String', t_ns,
                          self.msg('std_msgs/msg/String', data=value), latched=True)

    def boolean(self, rel: str, t_ns: int, value: bool) -> bytes:
        return self.write(rel, 'std_msgs/msg/Bool', t_ns,
                          self.msg('std_msgs/msg/Bool', data=bool(value)), latched=True)

    def path(self, rel: str, t_ns: int, points: Sequence[Sequence[float]]) -> bytes:
        poses = [self.msg('geometry_msgs/msg/PoseStamped', header=self.header(t_ns),
                          pose=self._pose(p, (1.0, 0.0, 0.0, 0.0))) for p in points]
        m = self.msg('nav_msgs/msg/Path', header=self.header(t_ns), poses=poses)
        return self.write(rel, 'nav_msgs/msg/Path', t_ns, m)

    def diagnostics(self, t_ns: int, name: str, values: dict[str, Any]) -> bytes:
        kvs = [self.msg('diagnostic_msgs/msg/KeyValue', key=k, value=str(v))
               for k, v in values.items()]
        st = self.msg('diagnostic_msgs/msg/DiagnosticStatus', level=0, name=name,
                      message='ok', hardware_id='quad', values=kvs)
        m = self.msg('diagnostic_msgs/msg/DiagnosticArray', header=self.header(t_ns),
                     status=[st])
        return self.write('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', t_ns, m)

    def close(self) -> None:
        self.writer.close()

    def __enter__(self) -> 'SyntheticBag':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
