"""The node process: the Jazzy main() idiom for every node, the composed process and the tools.

``run_node`` inits rclpy without its signal handlers, makes and autostarts the node(s), spins
(``spin_until_stopped``: short slices that check the SIGINT/SIGTERM flag, with the
EventsExecutor watchdog) or hands the executor to the node's own loop, maps refusals to exit
codes (2 for a refused parameter) and destroys and shuts down in order; ``node_main`` makes a
node module's ``main``.
"""
import signal
import sys
import threading
import time
from typing import Any, Callable, Mapping, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from quad_msgs_tools.params import ConfigError

#: exit code of a node process whose parameter was refused (ConfigError)
EXIT_CONFIG = 2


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
