"""Plumbing shared by the operator nodes: envelope parameters, CLI/ROS argument split."""
import argparse
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from quad_msgs_tools.node_utils import (ConfigError, ENVELOPE_PARAMS as NODE_ENVELOPE_PARAMS,
                                       envelope_from_params, Param)
from quad_msgs_tools.operator.mission_io import Envelope, Limits
from quad_msgs_tools.paths import scenarios_dir

# Exit codes of the operator tools.
EXIT_OK = 0
EXIT_INPUT = 1        # a refused file/argument (message names the bad entry) or a failed request
EXIT_CONFIG = 2       # a refused parameter (as node_utils.run_node)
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


def wait_for_clock(node, timeout_sec: float) -> None:
    """Under sim time, spin (bounded) until a /clock value arrived, so stamps are meaningful."""
    if not node.get_parameter('use_sim_time').value:
        return
    deadline = time.monotonic() + timeout_sec
    while node.get_clock().now().nanoseconds == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)


def publish_once(node, publisher, msg, wait_sub_sec: float, what: str) -> int:
    """Wait (bounded) for a subscriber, publish ``msg`` once, wait for its acknowledgement."""
    deadline = time.monotonic() + wait_sub_sec
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    if publisher.get_subscription_count() < 1:
        print(f'ERROR: nobody subscribed to {publisher.topic_name} within {wait_sub_sec:g} s; '
              f'{what} not sent', file=sys.stderr)
        return EXIT_NO_PEER
    publisher.publish(msg)
    if not publisher.wait_for_all_acked(Duration(seconds=5.0)):
        node.get_logger().warning(f'{what}: not acknowledged by every subscriber within 5 s')
    node.get_logger().info(f'published {what} on {publisher.topic_name}')
    return EXIT_OK


def run_one_shot(body: Callable[[Sequence[str]], int], argv: Sequence[str] | None) -> int:
    """rclpy init/shutdown around a one-shot tool; SIGINT/SIGTERM end it with its own code."""
    full = list(sys.argv if argv is None else argv)
    rclpy.init(args=full)
    try:
        return body(full)
    except ConfigError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        return EXIT_INPUT
    finally:
        rclpy.try_shutdown()
