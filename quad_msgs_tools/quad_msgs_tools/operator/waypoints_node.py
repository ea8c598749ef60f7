"""waypoints: publish one validated waypoint mission (nav_msgs/Path) and exit.

Usage::

    python -m quad_msgs_tools.operator.waypoints_node --file mission.yaml \\
        --ros-args -r __ns:=/quad --params-file ros2_ws/config/operator.yaml
    python -m quad_msgs_tools.operator.waypoints_node --points "0,0,5;5,0,5;5,5,5,90" \\
        --ros-args ...
    ... --dry-run        validate and print, publish nothing

Publishes:
    waypoints (nav_msgs/Path, reliable, volatile, depth 10): the mission, frame ``world``; each
        pose's orientation carries the waypoint's yaw. Sent once, after a subscriber (the
        navigation node) has matched, within ``wait_for_subscriber_s``.

Parameters:
    envelope_{x,y,z}_{min,max} (double, m): the flight envelope every point must lie in
        (defaults |x|, |y| <= 10, 0.3 <= z <= 10).
    max_points (int, 100): the most points one mission may have.
    min_spacing_m (double, 0.01): consecutive points closer than this are refused.
    wait_for_subscriber_s (double, 10.0): bounded wait (wall clock) for a subscriber.
    frame_id (string, 'world').

Exit codes: 0 published; 1 refused input (the message names the file, point and line);
2 refused parameter; 3 nobody subscribed within the wait.
"""
import argparse
import sys
from typing import Sequence

from nav_msgs.msg import Path

from quad_msgs_tools import topics
from quad_msgs_tools.convert import pose_msg
from quad_msgs_tools.operator._common import REQUEST_PARAMS as PARAMS, run_request
from quad_msgs_tools.operator.mission_io import (format_points, load_waypoints,
                                                 parse_points_arg, Waypoint)

__all__ = ['PARAMS', 'main', 'path_msg']


def path_msg(stamp, frame_id: str, points: Sequence[Waypoint]) -> Path:
    """A nav_msgs/Path of waypoints (each pose stamped like the path)."""
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.poses = [pose_msg(stamp, frame_id, p.x, p.y, p.z, p.yaw_rad) for p in points]
    return msg


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='waypoints', description='Publish one waypoint mission.')
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument('--file', help='waypoints file (.yaml/.yml or .csv)')
    src.add_argument('--points', help='"x,y,z[,yaw_deg];x,y,z[,yaw_deg];..." in metres/degrees')
    p.add_argument('--dry-run', action='store_true', help='validate and print, publish nothing')
    return p


def _build(args, envelope, limits):
    """The mission from --file or --points, validated in the envelope and the limits."""
    points = (load_waypoints(args.file, envelope, limits) if args.file
              else parse_points_arg(args.points, envelope, limits))
    return (f'{len(points)} waypoints {format_points(points)}',
            lambda stamp, frame_id: path_msg(stamp, frame_id, points))


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_request('waypoints', args, _parser(), _build, Path, topics.WAYPOINTS))


if __name__ == '__main__':
    main()
