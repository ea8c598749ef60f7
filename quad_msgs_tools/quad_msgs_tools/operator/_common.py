"""Plumbing shared by the operator nodes: envelope parameters, CLI/ROS argument split, the
one-shot request tools' main (goal, waypoints)."""
import argparse
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from quad_msgs_tools import qos, topics
from quad_msgs_tools.params import declare_parameters, envelope_from_params, Param
from quad_msgs_tools.params import ENVELOPE_PARAMS as NODE_ENVELOPE_PARAMS
from quad_msgs_tools.process import run_node
from quad_msgs_tools.operator.mission_io import Envelope, InputError, Limits
from quad_msgs_tools.paths import scenarios_dir

# Exit codes of the operator tools.
EXIT_OK = 0
EXIT_INPUT = 1        # a refused file/argument (message names the bad entry) or a failed request
# 2: a refused parameter (process.EXIT_CONFIG, as every node)
EXIT_NO_PEER = 3      # nobody subscribed / no service within the bounded wait

SCENARIOS_DIR = scenarios_dir()


def resolve_operator_file(name: str) -> str:
    """A file name as given if it exists, else looked up under ros2_ws/scenarios/."""
    p = Path(name).expanduser()
    if p.is_absolute() or p.exists() or not (SCENARIOS_DIR / p).exists():
        return str(name)
    return str(SCENARIOS_DIR / p)


#: the operator tools' parameters: the graph's one flight envelope plus the mission limits
ENVELOPE_PARAMS = [
    *NODE_ENVELOPE_PARAMS,
    Param('max_points', 100, 'most waypoints one mission may have', 1, 100000),
    Param('min_spacing_m', 0.01, 'consecutive waypoints closer than this are refused [m]',
          0.0, 100.0),
]


def envelope_from(values: dict[str, Any]) -> tuple[Envelope, Limits]:
    """Envelope and limits from declared parameter values (ConfigError naming the parameter)."""
    return (envelope_from_params(values),
            Limits(int(values['max_points']), float(values['min_spacing_m'])))


def split_args(argv: Sequence[str] | None, parser: argparse.ArgumentParser
               ) -> tuple[argparse.Namespace, list[str]]:
    """Parse the tool's own options (before ``--ros-args``); return them and the full argv."""
    full = list(sys.argv if argv is None else argv)
    own = remove_ros_args(args=full)[1:]
    return parser.parse_args(own), full


#: the one-shot request tools' parameters (goal, waypoints): envelope, limits, the wait
REQUEST_PARAMS = ENVELOPE_PARAMS + [
    Param('wait_for_subscriber_s', 10.0, 'bounded wait for a subscriber [s, wall clock]',
          0.0, 3600.0),
    Param('frame_id', topics.WORLD_FRAME, 'frame of the published message'),
]

#: ``build(args, envelope, limits) -> (what, make_msg)``: validates the request (InputError
#: naming the bad entry) and returns its description and ``make_msg(stamp, frame_id)``
RequestBuilder = Callable[[argparse.Namespace, Envelope, Limits],
                          tuple[str, Callable[[Any, str], Any]]]


def run_request(name: str, argv: Sequence[str] | None, parser: argparse.ArgumentParser,
                build: RequestBuilder, msg_type: type, topic: str) -> int:
    """The operator's one-shot request tools: validate, publish once after a match, exit.

    ``--dry-run`` (the parser must have it) validates and prints without publishing. Exit codes:
    EXIT_OK, EXIT_INPUT (refused input, or interrupted), process.EXIT_CONFIG (2, a refused
    parameter), EXIT_NO_PEER.
    """
    args, full = split_args(argv, parser)

    def publish(node, executor) -> int:
        values = declare_parameters(node, REQUEST_PARAMS)
        envelope, limits = envelope_from(values)
        what, make_msg = build(args, envelope, limits)
        if args.dry_run:
            print(f'OK: {what}')
            return EXIT_OK
        pub = node.create_publisher(msg_type, topic, qos.COMMAND)
        wait_for_clock(node, executor, 2.0)
        msg = make_msg(node.get_clock().now().to_msg(), values['frame_id'])
        return publish_once(node, executor, pub, msg, values['wait_for_subscriber_s'], what)

    return run_node(lambda: Node(name), full, spin=publish, executor_kind='single',
                    refusals={InputError: EXIT_INPUT}, stop_code=EXIT_INPUT)


def wait_for_clock(node, executor, timeout_sec: float) -> None:
    """Under sim time, spin (bounded) until a /clock value arrived, so stamps are meaningful."""
    if not node.get_parameter('use_sim_time').value:
        return
    deadline = time.monotonic() + timeout_sec
    while node.get_clock().now().nanoseconds == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def publish_once(node, executor, publisher, msg, wait_sub_sec: float, what: str) -> int:
    """Wait (bounded) for a subscriber, publish ``msg`` once, wait for its acknowledgement."""
    deadline = time.monotonic() + wait_sub_sec
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    if publisher.get_subscription_count() < 1:
        print(f'ERROR: nobody subscribed to {publisher.topic_name} within {wait_sub_sec:g} s; '
              f'{what} not sent', file=sys.stderr)
        return EXIT_NO_PEER
    publisher.publish(msg)
    if not publisher.wait_for_all_acked(Duration(seconds=5.0)):
        node.get_logger().warning(f'{what}: not acknowledged by every subscriber within 5 s')
    node.get_logger().info(f'published {what} on {publisher.topic_name}')
    return EXIT_OK
