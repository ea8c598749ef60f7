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
from rclpy.node import Node

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import pose_msg
from quad_msgs_tools.node_utils import declare_parameters, Param
from quad_msgs_tools.operator._common import (ENVELOPE_PARAMS, envelope_from, EXIT_INPUT,
                                              EXIT_OK, publish_once, run_one_shot, split_args,
                                              wait_for_clock)
from quad_msgs_tools.operator.mission_io import (format_points, InputError, load_waypoints,
                                                 parse_points_arg, Waypoint)

PARAMS = ENVELOPE_PARAMS + [
    Param('wait_for_subscriber_s', 10.0, 'bounded wait for a subscriber [s, wall clock]',
          0.0, 3600.0),
    Param('frame_id', topics.WORLD_FRAME, 'frame of the published path'),
]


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


def _body(argv: Sequence[str]) -> int:
    args, _ = split_args(argv, _parser())
    node = Node('waypoints')
    try:
        values = declare_parameters(node, PARAMS)
        envelope, limits = envelope_from(values)
        try:
            points = (load_waypoints(args.file, envelope, limits) if args.file
                      else parse_points_arg(args.points, envelope, limits))
        except InputError as exc:
            print(f'ERROR: {exc}', file=sys.stderr)
            return EXIT_INPUT
        what = f'{len(points)} waypoints {format_points(points)}'
        if args.dry_run:
            print(f'OK: {what}')
            return EXIT_OK
        pub = node.create_publisher(Path, topics.WAYPOINTS, qos.COMMAND)
        wait_for_clock(node, 2.0)
        msg = path_msg(node.get_clock().now().to_msg(), values['frame_id'], points)
        return publish_once(node, pub, msg, values['wait_for_subscriber_s'], what)
    finally:
        node.destroy_node()


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_one_shot(_body, args))


if __name__ == '__main__':
    main()
