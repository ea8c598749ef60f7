"""Graph integrity: who may publish a node's command and enable inputs.

A flight node names, per input topic, the nodes expected to publish it (parameters
``integrity.<topic>``, e.g. the angle layer: attitude_cmd from position_controller, navigation,
executive; angle/enable from executive). :class:`PublisherGuard` compares that list with the
graph (``get_publishers_info_by_topic``) every ``period_s`` of wall time and at once when a
subscription matches a new publisher. While a publisher that is not expected is present, the
topic is *untrusted*: the node reports it on /diagnostics at ERROR, naming it, and ignores every
message on that topic (rclpy 7.1.6 gives no publisher identity per message, so it cannot tell
the impostor's messages from the expected ones): it keeps its last trusted value (an enable
state, a held or a level reference). When the foreign publisher is gone the topic is trusted
again (reported).

Protection: the PyPI FastDDS build has no DDS-Security plugins, so this check, a private
ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST are what keeps other processes out
(docs/architecture.md says how SROS2 enclaves would add authentication and encryption on a
system ROS install).
"""
from __future__ import annotations

import time
from typing import Callable, Dict, List, Sequence

from quad_msgs_tools.diagnostics import ERROR, OK

__all__ = ['PublisherGuard']

#: the name rmw gives a publisher whose node is not discovered yet
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
#: how long a publisher may stay unnamed before it counts as foreign [s]
UNKNOWN_GRACE_S = 2.0


class PublisherGuard:
    """Trust bookkeeping of a node's input topics (see the module docstring).

    Args:
        node: the rclpy node.
        expected: resolved topic name -> the node names allowed to publish it ([] = not checked).
        on_change: called with (topic, trusted) when a topic's trust changes.
        period_s: wall-clock period of the graph check.
        enforce: ignore an untrusted topic's messages (False: report the foreign publisher
            only -- the plant's motor_cmd: ignoring every command would stop the motors, a
            worse outcome than validating each message).
    """

    def __init__(self, node, expected: Dict[str, Sequence[str]],
                 on_change: Callable[[str, bool], None] | None = None,
                 period_s: float = 0.5, enforce: bool = True) -> None:
        self.node = node
        self.enforce = enforce
        self.expected = {t: set(v) for t, v in expected.items() if v}
        self.untrusted: Dict[str, List[str]] = {}
        self.ignored: Dict[str, int] = {t: 0 for t in self.expected}
        self.on_change = on_change
        self.period_s = period_s
        self._next = 0.0
        self.pending: Dict[str, float] = {}    # topic -> wall time its new match settles
        self.unknown_since: Dict[str, float] = {}  # topic -> when an unnamed publisher showed

    def trusted(self, topic: str) -> bool:
        """Accept a message on ``topic`` now? (counts the ignored ones)."""
        if not self.enforce:
            self.check()
            return True
        if topic in self.pending:
            # a publisher matched a moment ago: the graph may not list it yet, so nothing on
            # this topic is taken until the match has settled and been checked
            if time.monotonic() < self.pending[topic]:
                self.ignored[topic] = self.ignored.get(topic, 0) + 1
                return False
            del self.pending[topic]
            self.check(force=True)
        if topic in self.untrusted:
            self.ignored[topic] = self.ignored.get(topic, 0) + 1
            return False
        return True

    def check(self, force: bool = False) -> None:
        """Compare the graph's publishers with the expected ones (rate-limited unless forced)."""
        now = time.monotonic()
        if not force and now < self._next:
            return
        self._next = now + self.period_s
        for topic, allowed in self.expected.items():
            try:
                infos = self.node.get_publishers_info_by_topic(topic)
            except Exception:  # noqa: BLE001 - the graph is being torn down
                continue
            # a publisher whose node the graph does not know yet (discovery in progress:
            # rmw reports _NODE_NAME_UNKNOWN_ for a moment) is given UNKNOWN_GRACE_S to be
            # named; its topic's messages wait meanwhile; one that stays unnamed (a bare DDS
            # writer) is foreign
            unknown = any(i.node_name == UNKNOWN_NODE for i in infos)
            if unknown:
                first = self.unknown_since.setdefault(topic, now)
                if now - first < UNKNOWN_GRACE_S:
                    self.pending[topic] = now + self.period_s
                    continue
            else:
                self.unknown_since.pop(topic, None)
            foreign = sorted({f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                              for i in infos if i.node_name not in allowed})
            was = topic in self.untrusted
            if foreign and not was:
                self.untrusted[topic] = foreign
                msg = (f'{topic}: unexpected publisher(s) {", ".join(foreign)} (expected '
                       f'{", ".join(sorted(allowed))}): ' +
                       ('its messages are ignored until it is gone' if self.enforce else
                        'reported only: every message is still validated and taken'))
                self.node.get_logger().error(msg)
                self.node.diag.report(ERROR, msg, name='integrity', topic=topic,
                                      foreign=','.join(foreign))
                if self.on_change:
                    self.on_change(topic, False)
            elif not foreign and was:
                del self.untrusted[topic]
                msg = f'{topic}: only expected publishers again; trusted'
                self.node.get_logger().info(msg)
                self.node.diag.report(OK, msg, name='integrity', topic=topic,
                                      ignored=self.ignored.get(topic, 0))
                if self.on_change:
                    self.on_change(topic, True)

    def matched_callback(self, topic: str, settle_s: float = 0.25) -> Callable:
        """The ``matched`` event callback of ``topic``'s subscription: the graph is checked at
        once; when it does not list every matched publisher yet (discovery still going on),
        the topic's messages wait up to ``settle_s`` (wall) until it does."""
        def cb(event) -> None:
            if topic not in self.expected:
                return
            self.check(force=True)
            listed = self._listed(topic)
            if getattr(event, 'current_count_change', 1) > 0 and \
                    listed < getattr(event, 'current_count', 0):
                self.pending[topic] = time.monotonic() + settle_s
        return cb

    def _listed(self, topic: str) -> int:
        try:
            return sum(1 for i in self.node.get_publishers_info_by_topic(topic)
                       if i.node_name != UNKNOWN_NODE)
        except Exception:  # noqa: BLE001
            return 0
