"""The ROS side of the executive's supervision: streams, lifecycle states, liveliness.

The executive node owns one :class:`NodeSupervisor`. It is glue, not law: what counts as lost
and what is done about it are in quad_navigation.core.supervision (StreamMonitor, the fault
table) and ExecutiveController.node_lost / node_back, which the batch twin runs too.

Watches
    odom                    the plant's (or the estimator's) stream, fed by the executive node
    motor_cmd               by its sender (header.frame_id): the looping node, else the angle
                            layer in command (a change of sender is reported: a standby took
                            command)
    thrust_cmd              the height layer (the executive's own commands are not counted)
    attitude_cmd            the layer that commands the attitude in the mode: navigation in
                            FLY_BY_WIRE / TRAJECTORY, else position
    (the three with QoS SUPERVISION: requested deadline 100 ms, liveliness lease 1 s; a
    publisher losing its liveliness is reported)
    <node>/transition_event and <node>/get_state (1 Hz, wall clock) of every watched node: a
                            lost node whose lifecycle answers 'active' to a request sent after
                            the loss is back; one that leaves a request unanswered for
                            UNRESPONSIVE_S is unresponsive (reported, and lost for the fault
                            table when its stream is not in use now)
Checks every 10 ms of wall time (and on each executive tick): the StreamMonitor (not right after
the executive itself stalled: a check later than SELF_STALL_S after the previous one only
notes it); no odom and no
sim-time advance for ``plant_wall_timeout_s`` of wall time: the simulator is reported lost. A
(re)started executive waits up to STARTUP_GRACE_S for the first sample of every expected stream
before it checks (its subscriptions need discovery to match).
"""
from __future__ import annotations

from collections import deque
import time
from typing import Callable, Dict, Iterable

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import QuaternionStamped, WrenchStamped
from lifecycle_msgs.msg import TransitionEvent
from lifecycle_msgs.srv import GetState
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from sensor_msgs.msg import JointState

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import stamp_to_ns
from quad_msgs_tools.lifecycle import STATE_LABELS
from quad_navigation.core.supervision import expected_streams, StreamMonitor, Supervised

#: a lifecycle get_state left unanswered this long (wall) makes the node unresponsive [s]
UNRESPONSIVE_S = 2.0
#: the wall-clock period of the stream check [s]
CHECK_PERIOD_S = 0.01
#: a check later than this after the previous one means the executive itself stalled [s]
SELF_STALL_S = 0.1
#: a (re)started executive checks no stream it has not heard yet for this long (wall) [s]
STARTUP_GRACE_S = 5.0
#: motor_cmd senders that are the looping node (header.frame_id; quad_msgs_tools.convert)
LOOPING_SENDERS = ('looping',)


class NodeSupervisor:
    """Feeds the StreamMonitor from the graph and reports losses and returns.

    Args:
        node: the executive node (a quad_msgs_tools.lifecycle.ManagedNode).
        supervised: Supervised -> the graph's node name ({} = no supervision).
        watched: every node whose lifecycle state is followed (take-off needs them too).
        plant_wall_timeout_s: see the module docstring.
        on_lost: called with (node, why) when a supervised node is lost.
        on_back: called with (node, why) when it is back.
        is_lost: tells whether a supervised node is lost now (the controller's view).
        running: tells whether the executive runs (active and started).
    """

    def __init__(self, node, supervised: Dict[Supervised, str], watched: Iterable[str],
                 plant_wall_timeout_s: float, on_lost: Callable[[Supervised, str], None],
                 on_back: Callable[[Supervised, str], None],
                 is_lost: Callable[[Supervised], bool], running: Callable[[], bool]) -> None:
        self.node = node
        self.supervised = dict(supervised)
        self.plant_wall_timeout_s = plant_wall_timeout_s
        self.on_lost, self.on_back, self.is_lost, self.running = \
            on_lost, on_back, is_lost, running
        self.monitor = StreamMonitor()
        self.lost_wall: Dict[Supervised, float] = {}
        self.own_cmds: deque = deque(maxlen=64)     # (topic, stamp ns) the executive sent
        self.motor_sender = ''
        self.sender_changes = 0
        self.mode = ''
        self.last_odom_wall = time.monotonic()
        self.last_sim_seen = (node.now_s(), time.monotonic())
        self.plant_reported = False
        self.started_wall = None
        self.last_check_wall = None
        self.self_stalls = 0
        watched = list(dict.fromkeys(watched))
        self.node_states: Dict[str, str] = {n: 'unknown' for n in watched}
        self._pending: Dict[str, tuple] = {}     # node -> (wall time asked, future)
        self._clients = {n: node.client(GetState, f'{n}/get_state') for n in watched}
        for n in watched:
            node.sub(TransitionEvent, f'{n}/transition_event',
                     lambda m, n=n: self._on_node_state(n, STATE_LABELS.get(
                         m.goal_state.id, m.goal_state.label), time.monotonic()), 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.timer(1.0, self.poll, clock=steady)
        if not self.supervised:
            return

        def events(topic):
            return SubscriptionEventCallbacks(
                deadline=lambda ev, t=topic: self._on_deadline(t, ev),
                liveliness=lambda ev, t=topic: self._on_liveliness(t, ev))
        node.sub(JointState, topics.MOTOR_CMD, self._on_motor, qos.SUPERVISION,
                 event_callbacks=events(topics.MOTOR_CMD))
        node.sub(WrenchStamped, topics.THRUST_CMD, self._on_thrust, qos.SUPERVISION,
                 event_callbacks=events(topics.THRUST_CMD))
        node.sub(QuaternionStamped, topics.ATTITUDE_CMD, self._on_attitude, qos.SUPERVISION,
                 event_callbacks=events(topics.ATTITUDE_CMD))
        node.timer(CHECK_PERIOD_S, self.check, clock=steady)

    # --- what the executive tells it ---------------------------------------------------------
    def expect(self, enables: Dict[str, bool], label: str) -> None:
        """The mode's outputs changed (or not): which streams must flow now."""
        self.mode = label
        if self.supervised:
            self.monitor.expect(expected_streams(enables, label), self.node.now_s(),
                                time.monotonic())

    def sent(self, topic: str, stamp) -> None:
        """The executive published a command on ``topic`` with this stamp (not a layer's)."""
        self.own_cmds.append((topic, stamp_to_ns(stamp)))

    def odom(self) -> None:
        """An odom sample arrived."""
        self.last_odom_wall = time.monotonic()
        if self.plant_reported:
            self.plant_reported = False
            self.node.diag.report(DiagnosticStatus.OK, 'odom flows again', name='supervision')
        self._sample(Supervised.PLANT)

    # --- streams -----------------------------------------------------------------------------
    def _sample(self, node: Supervised) -> None:
        if node not in self.supervised or not self.running():
            return
        if self.monitor.sample(node, self.node.now_s(), time.monotonic()):
            self.on_back(node, 'its stream resumed')

    def _own(self, topic: str, stamp) -> bool:
        return (topic, stamp_to_ns(stamp)) in self.own_cmds

    def _on_motor(self, msg: JointState) -> None:
        sender = msg.header.frame_id
        if not sender:
            return               # not a flight node's (they name themselves): no evidence
        if sender in LOOPING_SENDERS:
            self._sample(Supervised.LOOPING)
            return
        if sender != self.motor_sender:
            if self.motor_sender:
                self.sender_changes += 1
                self.node.diag.report_throttled(
                    DiagnosticStatus.WARN, f'motor_cmd now from {sender} (was '
                    f'{self.motor_sender}): another angle instance took command',
                    name='supervision', key='motor_cmd sender', period_s=1.0, sender=sender,
                    changes=self.sender_changes)
                self.node.get_logger().warning(f'motor_cmd now from {sender}',
                                               throttle_duration_sec=1.0)
            self.motor_sender = sender
        self._sample(Supervised.ANGLE)

    def _on_thrust(self, msg: WrenchStamped) -> None:
        if not self._own(topics.THRUST_CMD, msg.header.stamp):
            self._sample(Supervised.HEIGHT)

    def _on_attitude(self, msg: QuaternionStamped) -> None:
        if self._own(topics.ATTITUDE_CMD, msg.header.stamp):
            return
        mode = self.mode.split(':', 1)[0]
        self._sample(Supervised.NAVIGATION if mode in ('FLY_BY_WIRE', 'TRAJECTORY')
                     else Supervised.POSITION)

    def _on_deadline(self, topic: str, ev) -> None:
        # informative: the layers stop publishing when disabled, so a missed deadline is only
        # news while the stream is expected (the StreamMonitor decides)
        self.node.get_logger().debug(f'{topic}: requested deadline missed ({ev.total_count})')

    def _on_liveliness(self, topic: str, ev) -> None:
        if ev.not_alive_count_change > 0:
            self.node.diag.report(DiagnosticStatus.WARN, f'{topic}: a publisher lost its '
                                  f'liveliness (alive {ev.alive_count}, not alive '
                                  f'{ev.not_alive_count})', name='liveliness', topic=topic,
                                  alive=ev.alive_count, not_alive=ev.not_alive_count)

    def check(self) -> None:
        """The StreamMonitor's check (every 20 ms of wall time and every executive tick)."""
        if not self.supervised or not self.running():
            return
        now_sim, now_wall = self.node.now_s(), time.monotonic()
        if self.started_wall is None:
            self.started_wall = now_wall
        last, self.last_check_wall = self.last_check_wall, now_wall
        if last is not None and now_wall - last > SELF_STALL_S:
            # the executive itself did not run (a loaded machine): the gaps it sees now are
            # its own; the samples waiting in its queues are taken before the next check
            self.self_stalls += 1
            self.last_sim_seen = (now_sim, now_wall)
            return
        if now_wall - self.started_wall < STARTUP_GRACE_S and any(
                st.expected and st.samples == 0 for st in self.monitor.streams.values()):
            # a (re)started executive: its subscriptions match the publishers within a few
            # seconds of discovery; a stream it has not heard yet is not a lost one
            return
        # a stopped simulator stops sim time itself: said on wall time (nothing else moves)
        if now_sim != self.last_sim_seen[0]:
            self.last_sim_seen = (now_sim, now_wall)
        quiet = now_wall - max(self.last_odom_wall, self.last_sim_seen[1])
        if quiet > self.plant_wall_timeout_s and not self.plant_reported:
            self.plant_reported = True
            why = (f'no odom and sim time stopped for {quiet:.1f} s of wall time: the '
                   'simulator (or the state estimator) is lost')
            self.node.diag.report(DiagnosticStatus.ERROR, why, name='supervision',
                                  node='plant')
            self.node.get_logger().error(why)
        for sup, why in self.monitor.check(now_sim, now_wall):
            if sup in self.supervised:
                self.lost_wall[sup] = now_wall
                self.on_lost(sup, f'{self.supervised[sup]}: {why}')

    # --- lifecycle states ----------------------------------------------------------------------
    def _on_node_state(self, node: str, label: str, asked_wall: float) -> None:
        """A node's lifecycle state (a transition event, or a get_state answer to a request
        sent at ``asked_wall``): a lost node that is active again (asked after the loss) is
        back."""
        self.node_states[node] = label
        self._drop_pending(node)         # it answered (or announced itself): ask afresh
        if label != 'active' or not self.running():
            return
        for sup, name in self.supervised.items():
            # a lost layer is disabled, so only its lifecycle can say it is back; the plant's
            # odom is always expected: it is back when odom flows (a stream sample)
            if sup is not Supervised.PLANT and name == node and self.is_lost(sup) and \
                    asked_wall > self.lost_wall.get(sup, 0.0):
                self.on_back(sup, f'{node} is active again (lifecycle)')

    def poll(self) -> None:
        """Ask every watched node for its lifecycle state; flag the ones that do not answer."""
        now = time.monotonic()
        for n, cli in self._clients.items():
            if n in self._pending:
                asked, _ = self._pending[n]
                if now - asked <= UNRESPONSIVE_S:
                    continue
                # no answer: unresponsive (once per episode); the request is dropped and a
                # fresh one sent, so that a restarted process is asked, not the dead one
                if self.node_states.get(n) != 'unresponsive':
                    self._unresponsive(n, now - asked)
                self._drop_pending(n)
            if not cli.service_is_ready():
                if self.node_states.get(n) != 'unresponsive':
                    self.node_states[n] = 'unknown'
                continue
            fut = cli.call_async(GetState.Request())
            self._pending[n] = (now, fut)

            def done(f, n=n, asked=now):
                if self._pending.get(n, (None, None))[1] is f:
                    self._pending.pop(n, None)
                if f.cancelled() or f.exception() is not None or f.result() is None:
                    return
                self._on_node_state(n, f.result().current_state.label, asked)
            fut.add_done_callback(done)

    def _drop_pending(self, node: str) -> None:
        asked_fut = self._pending.pop(node, None)
        if asked_fut is not None and not asked_fut[1].done():
            self._clients[node].remove_pending_request(asked_fut[1])
            asked_fut[1].cancel()

    def _unresponsive(self, node: str, waited_s: float) -> None:
        self.node_states[node] = 'unresponsive'
        why = f'{node} has not answered get_state for {waited_s:.1f} s (dead or frozen)'
        self.node.diag.report(DiagnosticStatus.ERROR, why, name='supervision', node=node)
        self.node.get_logger().error(why)
        if not self.running():
            return
        for sup, name in self.supervised.items():
            if name == node and sup is not Supervised.PLANT and \
                    not self.monitor.streams[sup].expected and not self.is_lost(sup):
                self.lost_wall[sup] = time.monotonic()
                self.on_lost(sup, why)
