"""Shared node plumbing: typed parameters with descriptors, the Jazzy main() idiom, discovery waits.

Nodes stay thin: they declare their parameters through ``declare_parameters`` (a typed default,
a description, a range, read-only where it must be), copy them once into a core config, and run
through ``run_node`` so SIGINT and SIGTERM both end the process with exit code 0.
"""
from dataclasses import dataclass
import math
import signal
import sys
import threading
import time
from typing import Any, Callable, Mapping, Sequence

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from quad_msgs_tools.core.flight_envelope import Envelope, PARAM_PREFIX as ENVELOPE_PREFIX


#: exit code of a node process whose parameter was refused (ConfigError)
EXIT_CONFIG = 2


class ConfigError(ValueError):
    """A parameter value was refused at start; the message names the parameter."""


@dataclass(frozen=True)
class Param:
    """A node parameter: name, typed default, description and optional range/choices."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    choices: Sequence[str] | None = None


def declare_parameters(node: Node, specs: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter with a descriptor and return their values, validated.

    Ranges are put in the descriptor (so rclpy refuses a bad runtime set) and checked again on
    the start-up values (a params-file override). A later set that violates a range, a choice or
    finiteness is refused with a reason.

    Raises:
        ConfigError: a value is of the wrong type, out of range, not finite or not a choice.
    """
    values: dict[str, Any] = {}
    by_name = {p.name: p for p in specs}
    for p in specs:
        desc = ParameterDescriptor(description=p.description, read_only=p.read_only)
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, float) and (p.min is not None or p.max is not None):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(p.min if p.min is not None else -1e308),
                to_value=float(p.max if p.max is not None else 1e308), step=0.0)]
        elif isinstance(p.default, int) and (p.min is not None or p.max is not None):
            desc.integer_range = [IntegerRange(
                from_value=int(p.min if p.min is not None else -(2 ** 62)),
                to_value=int(p.max if p.max is not None else 2 ** 62), step=0)]
        try:
            value = node.declare_parameter(p.name, p.default, desc).value
        except Exception as exc:  # rclpy raises several types: name the parameter in every case
            raise ConfigError(f"parameter '{p.name}': {type(exc).__name__}: {exc}") from None
        reason = _check(p, value)
        if reason:
            raise ConfigError(f"parameter '{p.name}': {reason}")
        values[p.name] = value

    def on_set(params) -> SetParametersResult:
        for prm in params:
            spec = by_name.get(prm.name)
            if spec is None:
                continue
            reason = _check(spec, prm.value)
            if reason:
                return SetParametersResult(successful=False,
                                           reason=f"parameter '{prm.name}': {reason}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def _check(p: Param, value: Any) -> str:
    vals = value if isinstance(value, (list, tuple)) else [value]
    for v in vals:
        if isinstance(v, float) and not math.isfinite(v):
            return f'{v} is not a finite number'
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if p.min is not None and v < p.min:
                return f'{v} is below the minimum {p.min}'
            if p.max is not None and v > p.max:
                return f'{v} is above the maximum {p.max}'
    if p.choices is not None and value not in p.choices:
        return f"'{value}' is not one of {list(p.choices)}"
    return ''


class StopOnSignal:
    """Sets ``event`` on SIGINT or SIGTERM; ``signum`` tells which one arrived.

    With rclpy's own signal handlers a stop was occasionally lost under load (1 in ~25 stops
    left a node spinning until a second signal), or surfaced as an RCLError from a context shut
    down under a callback. Nodes therefore init rclpy with ``SignalHandlerOptions.NO`` and spin
    in short ``spin_once`` slices that check this event: a stop takes at most ~0.1 s, and the
    node is destroyed and rclpy shut down in order.
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None

    def install(self) -> 'StopOnSignal':
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, self._handler)
        return self

    def _handler(self, signum, _frame) -> None:
        self.signum = signum
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()


STOP = StopOnSignal()


def stop_requested() -> bool:
    """True once this process got SIGINT or SIGTERM (after ``run_node`` installed the handler)."""
    return STOP.is_set()


def spin_until_stopped(executor, slice_sec: float = 0.1,
                       until: Callable[[], bool] | None = None, node: Any = None) -> None:
    """Spin ``executor`` in short slices until SIGINT/SIGTERM (or ``until()`` is true).

    With ``node`` (a managed node with ``INPUT_WATCHDOG_S``) on rclpy's EventsExecutor: if the
    node is active and no subscription message has arrived for that long of wall time, the
    process moves the node to the SingleThreadedExecutor and says so. Seen on rclpy 7.1.6 (a
    restarted or stalled node on a loaded 2-core machine): the EventsExecutor stopped
    delivering every subscription and service event for good while the process stayed alive;
    the wait-set executor takes the queued messages again (slower per message, never stuck).
    """
    from rclpy.executors import SingleThreadedExecutor
    watch = getattr(node, 'INPUT_WATCHDOG_S', None) if node is not None else None
    if isinstance(executor, SingleThreadedExecutor):
        watch = None                     # the wait-set executor is what a stuck one becomes
    while not STOP.is_set() and not (until is not None and until()):
        executor.spin_once(timeout_sec=slice_sec)
        if watch and node.active and time.monotonic() - node.last_input_wall > watch:
            executor = _fall_back_to_wait_set(executor, node, watch)
            watch = None


def _fall_back_to_wait_set(executor, node, silent_s: float):
    from rclpy.executors import SingleThreadedExecutor
    from quad_msgs_tools.diagnostics import WARN
    why = (f'no input for {silent_s:g} s on the EventsExecutor: this process continues on the '
           f'SingleThreadedExecutor')
    node.get_logger().warning(why)
    try:
        node.diag.report(WARN, why, name='executor')
    except Exception:  # noqa: BLE001 - the report must not stop the switch
        pass
    try:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.5)
    except Exception:  # noqa: BLE001 - a stuck executor is what is being left
        pass
    single = SingleThreadedExecutor()
    single.add_node(node)
    node.last_input_wall = time.monotonic()
    return single


def run_node(make_node: Callable[[], Node | Sequence[Node]], args: Sequence[str] | None = None,
             spin: Callable[[Any, Any], int | None] | None = None, executor_kind: str = '',
             refusals: Mapping[type, int] | None = None, stop_code: int = 0) -> int:
    """The one main() of every node process: init, spin, shut down, exit code.

    ``make_node()`` returns the node, or a list of nodes that share one executor (compose).
    A managed node (quad_msgs_tools.lifecycle.ManagedNode) with ``autostart`` true (a node
    started by hand) is configured and activated here; with ``autostart:=false`` it waits for
    the graph's lifecycle manager. By default the process spins until SIGINT/SIGTERM or until
    every managed node is shut down (finalized). ``spin(node, executor)`` replaces that loop for
    nodes that run their own (the plant paces its integration, the replayer plays its bag, a
    one-shot tool publishes once); what it returns (an int) is the exit code.
    ``executor_kind`` 'events' (the default) spins with rclpy's EventsExecutor: a callback costs
    ~30 us instead of ~190 us with the SingleThreadedExecutor, which matters for every node on
    the 500/100 Hz streams on two cores; 'single' takes the SingleThreadedExecutor (the
    recorder needs it: the EventsExecutor cannot take raw subscriptions in rclpy 7.1.6). A node
    whose ``executor_kind()`` names one gets that one (the standby angle layer: 'single').
    ``QUAD_EXECUTOR`` in the environment overrides all of them.

    Exit codes: 0 (or ``stop_code``) after SIGINT/SIGTERM; 2 for a refused parameter
    (ConfigError); ``refusals`` maps further exception types to their codes (the operator
    tools' refused input: 1). Each refusal prints ``ERROR: <reason>`` on stderr.
    """
    from quad_msgs_tools.lifecycle import all_finalized, autostart_all, make_executor
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    STOP.install()
    nodes: list[Node] = []
    codes = {ConfigError: EXIT_CONFIG, **(refusals or {})}
    code = 0
    try:
        made = make_node()
        single = isinstance(made, Node)
        nodes = [made] if single else list(made)
        autostart_all(nodes)
        # a node may name its own executor (the hot standby: see ManagedNode.executor_kind)
        own = getattr(nodes[0], 'executor_kind', None) if single else None
        executor = make_executor((own() if callable(own) else '') or executor_kind)
        for n in nodes:
            executor.add_node(n)
        if spin is None:
            spin_until_stopped(executor, until=lambda: all_finalized(nodes),
                               node=nodes[0] if single else None)
        else:
            code = spin(made, executor) or 0
        if STOP.is_set():
            code = code or stop_code
    except tuple(codes) as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        code = next(c for t, c in codes.items() if isinstance(exc, t))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = stop_code
    except Exception:
        # A signal that arrives while the node is still starting shuts the context down under
        # it; what then fails is a consequence of the requested stop, not an error.
        if rclpy.ok():
            raise
        code = stop_code
    finally:
        for n in nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001 - shutting down anyway
                pass
        rclpy.try_shutdown()
    return code


def node_main(make_node: Callable[[], Node], **run_kwargs: Any
              ) -> Callable[[Sequence[str] | None], int]:
    """The ``main(args=None) -> exit code`` of a node module: :func:`run_node` of ``make_node``
    with ``run_kwargs`` (executor_kind, spin, ...)."""
    def main(args: Sequence[str] | None = None) -> int:
        return run_node(make_node, args, **run_kwargs)
    return main


def take_queued(sub, raw: bool, limit: int):
    """Yield ``(message, info)`` for every message queued in subscription ``sub`` (at most
    ``limit``): the take of a subscription no executor serves (the recorder's raw readers,
    lifecycle.ManagedNode.polled_sub)."""
    for _ in range(max(0, limit)):
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, raw)
        if taken is None:
            return
        yield taken


def wait_for_subscribers(publisher, timeout_sec: float, count: int = 1) -> bool:
    """Wait (bounded) until ``publisher`` has at least ``count`` matched subscriptions."""
    deadline = time.monotonic() + timeout_sec
    while time.monotonic() < deadline:
        if publisher.get_subscription_count() >= count:
            return True
        time.sleep(0.02)
    return publisher.get_subscription_count() >= count


class Freshness:
    """The age of one input on the node's clock; says once when it goes stale."""

    def __init__(self, name: str, timeout_s: float) -> None:
        self.name = name
        self.timeout_s = float(timeout_s)
        self.last_s: float | None = None
        self.stale = False

    def touch(self, now_s: float) -> bool:
        """Record a fresh sample; True if the input had been stale (a recovery)."""
        self.last_s = now_s
        was = self.stale
        self.stale = False
        return was

    def fresh(self, now_s: float) -> bool:
        """A sample came within the timeout."""
        return self.last_s is not None and now_s - self.last_s <= self.timeout_s

    def check(self, now_s: float) -> bool:
        """True exactly when the input has just gone stale (it had been seen before)."""
        if self.last_s is None or self.stale:
            return False
        if now_s - self.last_s > self.timeout_s:
            self.stale = True
            return True
        return False


_ENVELOPE_TEXT = {'x_min_m': 'lowest x', 'x_max_m': 'highest x', 'y_min_m': 'lowest y',
                  'y_max_m': 'highest y', 'z_min_m': 'lowest z (above ground)',
                  'z_max_m': 'highest z'}

#: the flight envelope as node parameters (quad_msgs_tools.core.flight_envelope: the definition)
ENVELOPE_PARAMS = tuple(
    Param(ENVELOPE_PREFIX + name, float(getattr(Envelope(), name)),
          f'flight envelope: {_ENVELOPE_TEXT[name]} of a position request [m] (world)',
          min=0.0 if name.startswith('z') else -1e4, max=1e4, read_only=True)
    for name in Envelope.names())


def envelope_from_params(values: dict[str, Any]) -> Envelope:
    """The envelope of declared ``envelope.*`` parameter values.

    Raises:
        ConfigError: bounds that do not make a box (the message names the parameters).
    """
    try:
        return Envelope.from_values(values)
    except ValueError as exc:
        raise ConfigError(f"parameters 'envelope.*': {exc}") from None
