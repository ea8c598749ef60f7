"""goal: publish one validated position request (geometry_msgs/PoseStamped) and exit.

Usage::

    python -m quad_msgs_tools.operator.goal_node --x 1 --y 2 --z 3 --yaw-deg 90 \\
        --ros-args -r __ns:=/quad --params-file ros2_ws/config/operator.yaml
    python -m quad_msgs_tools.operator.goal_node --file goal.yaml --ros-args ...
        (goal.yaml: {x: 1.0, y: 2.0, z: 3.0, yaw_deg: 90})
    ... --dry-run        validate and print, publish nothing

Publishes:
    goal_pose (geometry_msgs/PoseStamped, reliable, volatile, depth 10): x, y, z [m] in ``world``
        and the yaw as a pure-yaw orientation. Sent once after a subscriber (the executive) has
        matched, within ``wait_for_subscriber_s``.

Parameters:
    envelope_{x,y,z}_{min,max} (double, m): the flight envelope the goal must lie in.
    wait_for_subscriber_s (double, 10.0): bounded wait (wall clock) for a subscriber.
    frame_id (string, 'world').
    (max_points, min_spacing_m are declared for a shared params file and unused here.)

Exit codes: 0 published; 1 refused input; 2 refused parameter; 3 nobody subscribed.
"""
import argparse
import math
import sys
from typing import Sequence

from geometry_msgs.msg import PoseStamped

from quad_msgs_tools import topics
from quad_msgs_tools.convert import pose_msg
from quad_msgs_tools.operator._common import REQUEST_PARAMS as PARAMS, run_request
from quad_msgs_tools.operator.mission_io import InputError, load_goal, validate_goal

__all__ = ['PARAMS', 'main']


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='goal', description='Publish one goal pose.')
    p.add_argument('--file', help='goal file (YAML {x, y, z, yaw_deg})')
    p.add_argument('--x', type=float, help='x [m] (world, east)')
    p.add_argument('--y', type=float, help='y [m] (world, north)')
    p.add_argument('--z', type=float, help='z [m] (world, up)')
    yaw = p.add_mutually_exclusive_group()
    yaw.add_argument('--yaw-deg', type=float, help='yaw [deg] (default 0)')
    yaw.add_argument('--yaw', type=float, help='yaw [rad]')
    p.add_argument('--dry-run', action='store_true', help='validate and print, publish nothing')
    return p


def _build(args, envelope, _limits):
    """The goal from --file or --x/--y/--z/--yaw(-deg), validated in the envelope."""
    if args.file:
        if any(v is not None for v in (args.x, args.y, args.z, args.yaw, args.yaw_deg)):
            raise InputError('give --file or --x/--y/--z/--yaw-deg, not both')
        goal = load_goal(args.file, envelope)
    else:
        missing = [k for k in ('x', 'y', 'z') if getattr(args, k) is None]
        if missing:
            raise InputError('missing ' + ', '.join(f'--{k}' for k in missing))
        yaw = (args.yaw if args.yaw is not None
               else math.radians(args.yaw_deg if args.yaw_deg is not None else 0.0))
        goal = validate_goal(args.x, args.y, args.z, yaw, envelope, 'goal')
    what = f'goal ({goal.x:g}, {goal.y:g}, {goal.z:g}) yaw {math.degrees(goal.yaw_rad):.1f} deg'
    return what, lambda stamp, frame_id: pose_msg(stamp, frame_id, goal.x, goal.y, goal.z,
                                                  goal.yaw_rad)


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_request('goal', args, _parser(), _build, PoseStamped, topics.GOAL_POSE))


if __name__ == '__main__':
    main()
