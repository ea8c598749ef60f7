"""The Foxglove SDK side of the live view (no rclpy): server start, schemas, scene conversion.

- ``start_server(host, port)`` starts the SDK's WebSocket server (subprotocol
  ``foxglove.sdk.v1``, which current Foxglove and Lichtblick speak) with the ``time`` capability;
  a bad address or a busy port raises ``ServeError`` naming the parameter to fix.
- ``ros2msg_schema(msgtype)`` is the ``ros2msg`` schema of a standard ROS 2 type, the text a
  rosbag2 MCAP file carries (from the rosbags Jazzy typestore), so forwarded topics decode in
  Foxglove as they do from a bag.
- ``scene_update`` / ``frame_transforms`` convert the plain entities of
  ``quad_msgs_tools.core.live_scene`` to the SDK's protobuf messages.
"""
from __future__ import annotations

import errno
import ipaddress
import socket
from typing import Any, Iterable

import foxglove
from foxglove import Capability
from foxglove.messages import (ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive,
                               FrameTransform, FrameTransforms, LinePrimitive,
                               LinePrimitiveLineType, Point3, Pose, Quaternion, SceneEntity,
                               SceneEntityDeletion, SceneEntityDeletionType, SceneUpdate,
                               SpherePrimitive, TextPrimitive, Timestamp, Vector3)

from quad_msgs_tools.bag.record import jazzy_typestore


class ServeError(ValueError):
    """The WebSocket server cannot start; ``parameter`` names the parameter to change."""

    def __init__(self, parameter: str, message: str):
        super().__init__(message)
        self.parameter = parameter


def check_host(host: str) -> str:
    """Validate a bind address: an IPv4/IPv6 literal or ``localhost`` (no name lookups).

    Returns:
        The address to bind (``localhost`` becomes ``127.0.0.1``).

    Raises:
        ServeError: anything else (parameter ``host``).
    """
    if host == 'localhost':
        return '127.0.0.1'
    try:
        return str(ipaddress.ip_address(host))
    except ValueError:
        raise ServeError('host', f"'{host}' is not an IP address (give e.g. 127.0.0.1, ::1, "
                                 f"0.0.0.0 or localhost)") from None


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost."""
    try:
        return ipaddress.ip_address(check_host(host)).is_loopback
    except ServeError:
        return False


def _probe_bind(host: str, port: int) -> None:
    """Bind (not listen) a TCP socket to find out, with an errno, whether the server could."""
    family = socket.AF_INET6 if ':' in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ServeError('port', f'{host}:{port} is already in use (another live_view '
                                         f'or program; choose another port)') from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise ServeError('host', f'{host} is not an address of this machine') from None
            if exc.errno == errno.EACCES:
                raise ServeError('port', f'port {port} needs privileges (use >= 1024)') from None
            raise ServeError('host', f'cannot bind {host}:{port}: {exc.strerror}') from None


def start_server(host: str, port: int, name: str = 'quad live_view'):
    """Start the Foxglove WebSocket server.

    Args:
        host: bind address (``check_host``).
        port: TCP port, 0 for any free one (the server's ``port`` says which).

    Returns:
        foxglove.websocket.WebSocketServer.

    Raises:
        ServeError: bad address, address not on this machine, port busy or privileged.
    """
    addr = check_host(host)
    if not 0 <= int(port) <= 65535:
        raise ServeError('port', f'{port} is not a TCP port (0..65535)')
    _probe_bind(addr, int(port))
    try:
        return foxglove.start_server(name=name, host=addr, port=int(port),
                                     capabilities=[Capability.Time])
    except RuntimeError as exc:
        text = str(exc)
        param = 'port' if 'in use' in text else 'host'
        raise ServeError(param, f'cannot serve on {addr}:{port}: {text}') from None


# -- forwarded ROS topics ----------------------------------------------------------------

_TYPESTORE = None


def _typestore():
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = jazzy_typestore()
    return _TYPESTORE


def ros2msg_schema(msgtype: str) -> foxglove.Schema:
    """The ``ros2msg`` schema of a standard type, e.g. ``nav_msgs/msg/Odometry``.

    Raises:
        KeyError: the type is not in the Jazzy typestore (not a standard message).
    """
    ts = _typestore()
    if msgtype not in ts.fielddefs:
        raise KeyError(f'{msgtype} is not a standard ROS 2 Jazzy message type')
    text, _md5 = ts.generate_msgdef(msgtype, ros_version=2)
    return foxglove.Schema(name=msgtype, encoding='ros2msg', data=text.encode())


def has_header(msgtype: str) -> bool:
    """True if the type's first field is a ``std_msgs/msg/Header``."""
    fields = _typestore().fielddefs[msgtype][1]
    return bool(fields) and fields[0][1][-1] == 'std_msgs/msg/Header'


def ros_channel(topic: str, msgtype: str) -> foxglove.Channel:
    """A channel that carries a ROS topic's CDR bytes under its own name."""
    return foxglove.Channel(topic, message_encoding='cdr', schema=ros2msg_schema(msgtype))


# -- scene conversion --------------------------------------------------------------------

def _ts(t_ns: int) -> Timestamp:
    t_ns = max(0, int(t_ns))
    return Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _vec(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(p: dict) -> Pose:
    q = p['orientation']
    return Pose(position=_vec(p['position']),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                       w=float(q[3])))


def _color(c) -> Color:
    return Color(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


_LINE_TYPES = {'line_strip': LinePrimitiveLineType.LineStrip,
               'line_loop': LinePrimitiveLineType.LineLoop,
               'line_list': LinePrimitiveLineType.LineList}


def _entity(e: dict[str, Any]) -> SceneEntity:
    return SceneEntity(
        timestamp=_ts(e['timestamp_ns']), frame_id=e['frame_id'], id=e['id'],
        frame_locked=bool(e.get('frame_locked', False)),
        cubes=[CubePrimitive(pose=_pose(c['pose']), size=_vec(c['size']),
                             color=_color(c['color'])) for c in e.get('cubes', [])],
        spheres=[SpherePrimitive(pose=_pose(c['pose']), size=_vec(c['size']),
                                 color=_color(c['color'])) for c in e.get('spheres', [])],
        cylinders=[CylinderPrimitive(pose=_pose(c['pose']), size=_vec(c['size']),
                                     bottom_scale=float(c.get('bottom_scale', 1.0)),
                                     top_scale=float(c.get('top_scale', 1.0)),
                                     color=_color(c['color'])) for c in e.get('cylinders', [])],
        arrows=[ArrowPrimitive(pose=_pose(a['pose']), shaft_length=float(a['shaft_length']),
                               shaft_diameter=float(a['shaft_diameter']),
                               head_length=float(a['head_length']),
                               head_diameter=float(a['head_diameter']),
                               color=_color(a['color'])) for a in e.get('arrows', [])],
        lines=[LinePrimitive(type=_LINE_TYPES[ln['type']], pose=_pose(ln['pose']),
                             thickness=float(ln['thickness']),
                             scale_invariant=bool(ln['scale_invariant']),
                             points=[Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                                     for p in ln['points']],
                             color=_color(ln['color'])) for ln in e.get('lines', [])],
        texts=[TextPrimitive(pose=_pose(t['pose']), billboard=bool(t['billboard']),
                             font_size=float(t['font_size']),
                             scale_invariant=bool(t['scale_invariant']),
                             color=_color(t['color']), text=str(t['text']))
               for t in e.get('texts', [])])


def scene_update(entities: Iterable[dict[str, Any]],
                 deleted_ids: Iterable[str] = (), t_ns: int = 0) -> SceneUpdate:
    """A foxglove.SceneUpdate adding/replacing ``entities`` and deleting ``deleted_ids``."""
    return SceneUpdate(
        entities=[_entity(e) for e in entities],
        deletions=[SceneEntityDeletion(timestamp=_ts(t_ns),
                                       type=SceneEntityDeletionType.MatchingId, id=i)
                   for i in deleted_ids])


def frame_transforms(transforms: Iterable[dict[str, Any]]) -> FrameTransforms:
    """A foxglove.FrameTransforms from ``live_scene.frame_transform`` dicts."""
    out = []
    for t in transforms:
        r = t['rotation']
        out.append(FrameTransform(
            timestamp=_ts(t['timestamp_ns']), parent_frame_id=t['parent_frame_id'],
            child_frame_id=t['child_frame_id'], translation=_vec(t['translation']),
            rotation=Quaternion(x=float(r[0]), y=float(r[1]), z=float(r[2]), w=float(r[3]))))
    return FrameTransforms(transforms=out)
