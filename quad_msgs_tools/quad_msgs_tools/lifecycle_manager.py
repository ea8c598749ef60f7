"""The graph's lifecycle manager: drives managed nodes through their standard lifecycle services.

Modelled on Nav2's lifecycle_manager: it configures every managed node at once (each in its own
process, so the slow work -- numba compile, controller design -- runs in parallel), activates
them one by one in dependency order, and shuts them down in reverse order. It learns what a node
is doing from the node's lifecycle reports on /diagnostics (``<node>: lifecycle``: the configure
phase, the reason of a refused configure) and sees standalone tools' ``<node>: ready`` reports.
It also follows the plant's health status (sim time, achieved real-time factor) and ``mode`` for
the progress line.

This module is the ROS side only (an rclpy node on a private context, stepped by the caller);
the sequence and the reporting live in quad_msgs_tools.graph.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import String

from quad_msgs_tools import qos, topics
from quad_msgs_tools.lifecycle import DIAG_NAME

#: Transitions by label (lifecycle_msgs/Transition ids; 'shutdown' works from every state).
TRANSITIONS = {'configure': Transition.TRANSITION_CONFIGURE,
               'activate': Transition.TRANSITION_ACTIVATE,
               'deactivate': Transition.TRANSITION_DEACTIVATE,
               'cleanup': Transition.TRANSITION_CLEANUP}


@dataclass
class NodeStatus:
    """What the manager knows of one managed node."""

    name: str
    state: str = 'not started'        # lifecycle label, or 'not started'
    phase: str = ''                   # last 'configuring: ...' phase
    error: str = ''                   # reason of the last refused transition
    t_configure_start: float | None = None
    configure_s: float | None = None
    pending: object = None            # the future of a transition in flight
    pending_label: str = ''
    history: list = field(default_factory=list)


class LifecycleManager:
    """Lifecycle service clients for the named nodes, plus the /diagnostics and mode feeds.

    Args:
        context: a private rclpy Context (already initialised).
        namespace: the nodes' namespace (e.g. '/quad').
        managed: managed node names, in activation order.
        standalone: standalone node names whose ``ready`` report the run waits for.
    """

    def __init__(self, context, namespace: str, managed: list[str],
                 standalone: list[str] = ()) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.ns = namespace.rstrip('/')
        self.node = rclpy.create_node('graph_lifecycle_manager', namespace=namespace,
                                      context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.nodes = {n: NodeStatus(n) for n in managed}
        self.order = list(managed)
        self.ready = {n: False for n in standalone}
        self.ready_values: dict[str, dict[str, str]] = {}
        self.sim_time_s: float | None = None
        self.achieved_rtf: float | None = None     # over the last ~5 s of wall time
        self._rtf_samples: list[tuple[float, float]] = []
        self.mode = ''
        self._change = {n: self.node.create_client(ChangeState, f'{n}/change_state')
                        for n in managed}
        self._get = {n: self.node.create_client(GetState, f'{n}/get_state') for n in managed}
        # created with the others, long before sim time is started through them: a client
        # made just before its first call can see the service ready before the server has
        # matched the client's response reader, and that first answer is lost
        self._params = {n: self.node.create_client(SetParameters, f'{n}/set_parameters')
                        for n in managed}
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag,
                                      qos.DIAGNOSTICS)
        self.node.create_subscription(String, topics.MODE, self._on_mode, qos.LATCHED)

    # --- feeds --------------------------------------------------------------------------
    def spin(self, timeout_s: float = 0.05) -> None:
        """Serve callbacks for about ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while True:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.02, end - time.monotonic())))
            if time.monotonic() >= end:
                break

    def _on_mode(self, msg: String) -> None:
        self.mode = msg.data

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            node, _, what = st.name.partition(': ')
            short = node.rsplit('/', 1)[-1]
            if not node.startswith(self.ns + '/') and node != short:
                continue
            values = {kv.key: kv.value for kv in st.values}
            if what == DIAG_NAME and short in self.nodes:
                ns = self.nodes[short]
                if st.message.startswith('configuring: '):
                    ns.phase = st.message[len('configuring: '):]
                elif st.message.startswith(('configure failed: ', 'activate failed: ')):
                    ns.error = st.message.split(': ', 1)[1]
                if 'configure_s' in values:
                    try:
                        ns.configure_s = float(values['configure_s'])
                    except ValueError:
                        pass
            elif what == 'ready' and short in self.ready:
                self.ready[short] = True
                self.ready_values[short] = values
            elif what == 'plant' and 'sim_time_s' in values:
                try:
                    sim = float(values['sim_time_s'])
                except ValueError:
                    continue
                now = time.monotonic()
                self.sim_time_s = sim
                self._rtf_samples.append((now, sim))
                while len(self._rtf_samples) > 2 and now - self._rtf_samples[0][0] > 5.0:
                    self._rtf_samples.pop(0)
                (w0, s0), (w1, s1) = self._rtf_samples[0], self._rtf_samples[-1]
                if w1 - w0 > 0.5:
                    self.achieved_rtf = (s1 - s0) / (w1 - w0)

    # --- services -----------------------------------------------------------------------
    def services_ready(self) -> list[str]:
        """Managed nodes whose lifecycle services are not reachable yet."""
        missing = []
        for n in self.order:
            ok = self._change[n].service_is_ready() and self._get[n].service_is_ready()
            if ok and self.nodes[n].state == 'not started':
                self.nodes[n].state = 'unconfigured'
            if not ok:
                missing.append(n)
        return missing

    def request(self, name: str, label: str) -> None:
        """Send a transition ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')."""
        req = ChangeState.Request()
        if label == 'shutdown':
            req.transition.label = 'shutdown'
        else:
            req.transition.id = TRANSITIONS[label]
        ns = self.nodes[name]
        ns.pending = self._change[name].call_async(req)
        ns.pending_label = label
        if label == 'configure':
            ns.t_configure_start = time.monotonic()
            ns.state = 'configuring'
            ns.error = ''

    def result(self, name: str) -> bool | None:
        """The answer of the pending transition: True/False, or None while waiting."""
        ns = self.nodes[name]
        fut = ns.pending
        if fut is None or not fut.done():
            return None
        ns.pending = None
        ok = fut.exception() is None and fut.result() is not None and bool(fut.result().success)
        label = ns.pending_label
        ns.history.append((label, ok))
        if label == 'configure':
            if ns.configure_s is None and ns.t_configure_start is not None:
                ns.configure_s = time.monotonic() - ns.t_configure_start
            ns.state = 'inactive' if ok else 'unconfigured'
        elif label == 'activate':
            ns.state = 'active' if ok else 'inactive'
        elif label == 'deactivate':
            ns.state = 'inactive' if ok else ns.state
        elif label == 'shutdown':
            ns.state = 'finalized' if ok else ns.state
        return ok

    def cancel(self, name: str) -> None:
        ns = self.nodes[name]
        if ns.pending is not None:
            try:
                self._change[name].remove_pending_request(ns.pending)
            except Exception:  # noqa: BLE001
                pass
            ns.pending = None

    def set_bool_parameter(self, node_name: str, param: str, value: bool):
        """Set a bool parameter of ``node_name`` (rcl_interfaces/SetParameters); a future."""
        cli = self._params.get(node_name)
        if cli is None:
            cli = self.node.create_client(SetParameters, f'{node_name}/set_parameters')
            self._params[node_name] = cli
        if not cli.service_is_ready():
            return None
        req = SetParameters.Request(parameters=[ParameterMsg(
            name=param, value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                             bool_value=bool(value)))])
        return cli.call_async(req)

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        except Exception:  # noqa: BLE001 - shutting down anyway
            pass
