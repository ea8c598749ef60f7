"""Reading a few fields straight from CDR bytes (no deserialisation), for the live view's hot path.

A forwarded message keeps its bytes; the view needs only its header stamp (the log time) and,
for every odom sample of the trail, the position. Full deserialisation of a nav_msgs/Odometry
(two 36-double covariances) for each of 100-300 samples a second would cost more than the rest
of the view; these readers cost a few microseconds. CDR (XCDR1, the ROS 2 default): a 4-byte
encapsulation header (byte 1 odd = little endian), then the fields, each aligned to its own
size relative to the end of that header; a string is a uint32 length (with the NUL) + bytes.
"""
from __future__ import annotations

import struct


def _endian(cdr: bytes) -> str:
    return '<' if cdr[1] & 1 else '>'


def header_stamp_ns(cdr: bytes) -> int:
    """The header stamp [ns] of a message whose first field is a std_msgs/Header (0 if short)."""
    if len(cdr) < 12:
        return 0
    sec, nsec = struct.unpack_from(_endian(cdr) + 'iI', cdr, 4)
    return sec * 1_000_000_000 + nsec


def _skip_string(cdr: bytes, off: int, e: str) -> int:
    off += (-(off - 4)) % 4
    (n,) = struct.unpack_from(e + 'I', cdr, off)
    return off + 4 + n


def _odometry_offset(cdr: bytes) -> tuple[str, int, int]:
    e = _endian(cdr)
    sec, nsec = struct.unpack_from(e + 'iI', cdr, 4)
    off = _skip_string(cdr, 12, e)           # header.frame_id
    off = _skip_string(cdr, off, e)          # child_frame_id
    off += (-(off - 4)) % 8                  # pose.pose.position: float64, 8-aligned
    return e, sec * 1_000_000_000 + nsec, off


def odometry_stamp_position(cdr: bytes) -> tuple[int, float, float, float]:
    """(header stamp [ns], x, y, z [m]) of a nav_msgs/msg/Odometry in CDR.

    Layout: Header (stamp: int32 sec, uint32 nanosec; string frame_id), string child_frame_id,
    PoseWithCovariance (Pose (Point position: 3 float64, Quaternion orientation: x, y, z, w),
    float64[36] covariance), TwistWithCovariance (Twist (linear: 3, angular: 3), float64[36]).

    Raises:
        ValueError: the bytes are too short for an Odometry.
    """
    try:
        e, t_ns, off = _odometry_offset(cdr)
        x, y, z = struct.unpack_from(e + 'ddd', cdr, off)
    except (struct.error, IndexError):
        raise ValueError('odometry message is too short') from None
    return t_ns, x, y, z


def odometry_pose_twist(cdr: bytes) -> tuple[int, tuple, tuple, tuple]:
    """(header stamp [ns], position (3,) [m], orientation (x, y, z, w), twist.linear (3,)
    [m/s, child frame]) of a nav_msgs/msg/Odometry in CDR (layout: odometry_stamp_position).

    Raises:
        ValueError: the bytes are too short for an Odometry.
    """
    try:
        e, t_ns, off = _odometry_offset(cdr)
        v = struct.unpack_from(e + '7d', cdr, off)
        lin = struct.unpack_from(e + '3d', cdr, off + 8 * (7 + 36))
    except (struct.error, IndexError):
        raise ValueError('odometry message is too short') from None
    return t_ns, v[:3], v[3:7], lin
