"""A small /diagnostics helper: every node reports health the same way.

``DiagnosticsReporter.report(level, message, **values)`` publishes one DiagnosticStatus at once
(refusals, timeouts); ``set_status`` keeps a periodic status that ``publish_periodic`` sends
(e.g. loop latency percentiles, counters). ``report_throttled`` is ``report`` for inputs that
may come at any rate (a fuzzer, a broken device): at most one status per name and period of
wall time, carrying how many were folded into it.
"""
import re
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from quad_msgs_tools import qos
from quad_msgs_tools.topics import DIAGNOSTICS

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


class DiagnosticsReporter:
    """Publishes DiagnosticArray messages on /diagnostics for one node."""

    def __init__(self, node, hardware_id: str = 'quad') -> None:
        self._node = node
        self._name = node.get_fully_qualified_name()
        self._hw = hardware_id
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, qos.DIAGNOSTICS)
        self._periodic: dict[str, DiagnosticStatus] = {}
        self._throttle: dict[str, tuple[float, int, int]] = {}  # key -> (window start, sent, folded)

    def _status(self, level, message: str, name: str | None, values: dict) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(level) if not isinstance(level, bytes) else level[0]]),
            name=f'{self._name}' + (f': {name}' if name else ''),
            message=str(message), hardware_id=self._hw,
            values=[KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()])

    def report(self, level, message: str, name: str | None = None, **values) -> None:
        """Publish one status now (an event: a refusal, a timeout, a transition)."""
        arr = DiagnosticArray(status=[self._status(level, message, name, values)])
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)

    def report_throttled(self, level, message: str, name: str, period_s: float = 0.5,
                         key: str | None = None, burst: int = 5, **values) -> None:
        """``report``, at most ``burst`` times per ``period_s`` (wall) for ``key`` (default:
        ``name`` and the kind of message, i.e. the message with its numbers and bracketed parts
        stripped): a few bad messages are each reported, a flood of one kind is not; the
        reports folded in since the last one sent are counted in ``suppressed``."""
        now = time.monotonic()
        key = f'{name}:{message_kind(message)}' if key is None else key
        start, sent, folded = self._throttle.get(key, (-1e9, 0, 0))
        if now - start >= period_s:
            start, sent = now, 0
        if sent >= burst:
            self._throttle[key] = (start, sent, folded + 1)
            return
        if key not in self._throttle and len(self._throttle) >= 256:
            self._throttle.clear()          # bounded under a fuzz of distinct keys
        self._throttle[key] = (start, sent + 1, 0)
        self.report(level, message, name=name, suppressed=folded, **values)

    def set_status(self, key: str, level, message: str, **values) -> None:
        """Keep a status to be sent by publish_periodic (health summaries)."""
        self._periodic[key] = self._status(level, message, key, values)

    def layer_health(self, key: str, message: str, ticks: int, saturated_ticks: int,
                     **values) -> None:
        """A layer's periodic OK summary (its ticks and the fraction of them saturated since
        the last one), sent at once with the other kept statuses."""
        self.set_status(key, DiagnosticStatus.OK, message, ticks=ticks,
                        saturated_fraction=saturated_ticks / ticks if ticks else 0.0, **values)
        self.publish_periodic()

    def publish_periodic(self) -> None:
        """Send every kept status in one array."""
        if not self._periodic:
            return
        arr = DiagnosticArray(status=list(self._periodic.values()))
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)


def message_kind(message: str) -> str:
    """A message with its values stripped ('voltages [50.0] outside [-0.5, 15] V' ->
    'voltages '): the throttling key of one kind of report."""
    return _VALUES.sub('', message)[:48]


_VALUES = re.compile(r'[\[(].*|[-+]?\d[\d.e+-]*')


def _fmt(v) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    return str(v)
