"""Shared plumbing of the three control-layer nodes (not a node itself).

- managed (lifecycle) nodes: the slow work (vehicle, design or its cache) in configure;
- the vehicle parameters (preset) and the controller design derived from them, once, in
  configure;
- the ``<layer>/enable`` switch (std_msgs/Bool, transient local): a disabled layer publishes
  nothing;
- reference validation against the configured envelope (refused with a /diagnostics reason,
  the last good reference is held);
- input staleness (streams.Freshness) on the node's (sim) clock, reported once per episode;
- graph integrity (quad_msgs_tools.integrity): the inputs' expected publishers
  (``integrity.*``); an unexpected one makes the topic untrusted, reported and ignored;
- every refused or ignored input is counted.
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
import numpy as np
from std_msgs.msg import Bool

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import parse_pose, quat_from_msg, stamp_to_ns
from quad_msgs_tools.integrity import PublisherGuard
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE
from quad_msgs_tools.params import envelope_from_params, ENVELOPE_PARAMS, Param
from quad_plant.core.envelope import check_stamp, check_state
from quad_plant.core.rotation import quat_rotate

COMMON_PARAMS = [
    VEHICLE_FILE,
    Param('enabled_at_start', False, 'Layer enabled before the executive says so',
          read_only=True),
    Param('state_timeout_s', 0.1, 'State input older than this (sim) is stale [s]', min=0.005,
          max=10.0),
    Param('reference_timeout_s', 1.0, 'Reference older than this (sim) is reported stale [s]',
          min=0.01, max=1e6),
    *ENVELOPE_PARAMS,    # references may also go down to the ground (landing)
    Param('integrity.enable', [''], 'Nodes allowed to publish <layer>/enable ([""]: not '
          'checked; the graph sets [executive])', read_only=True),
    Param('integrity.position_ref', [''], 'Nodes allowed to publish position_ref',
          read_only=True),
    Param('integrity.attitude_cmd', [''], 'Nodes allowed to publish attitude_cmd',
          read_only=True),
    Param('integrity.thrust_cmd', [''], 'Nodes allowed to publish thrust_cmd', read_only=True),
    Param('integrity.trajectory_ref', [''], 'Nodes allowed to publish trajectory_ref',
          read_only=True),
]


def load_design(params, progress=None):
    """The controller design of ``params`` from the one design cache (quad_control.core.
    design_cache: memory, then disk keyed by the full parameters and the design sources; derived
    once across processes when missing). ``progress(text)`` is told what happens."""
    from quad_control.core.design_cache import cached_design, is_cached
    if progress is not None:
        progress('loading the controller design from its cache' if is_cached(params)
                 else 'designing the controllers (python-control; cached after the first run)')
    return cached_design(params)


class LayerNode(ManagedNode):
    """Base of angle_controller, height_controller and position_controller.

    configure: vehicle, design (cache), the ``<layer>/enable`` subscription, then the
    subclass's ``configure_layer()``; the layer computes only while active *and* enabled.
    """
    INPUT_WATCHDOG_S = 2.0    # fed by odom or imu (process.spin_until_stopped)

    LAYER = ''
    EXTRA_PARAMS: list[Param] = []

    @classmethod
    def params_spec(cls) -> list[Param]:
        return COMMON_PARAMS + list(cls.EXTRA_PARAMS)

    def configure(self) -> None:
        self.vehicle = self.load_vehicle()
        self.design = load_design(self.vehicle, self.progress)
        self.envelope = envelope_from_params(self.cfg)
        self.enabled = bool(self.cfg['enabled_at_start'])
        c = self.cfg
        self.guard = PublisherGuard(self, {
            self.resolve_topic_name(topics.enable_topic(self.LAYER)):
                [n for n in c['integrity.enable'] if n],
            self.resolve_topic_name(topics.POSITION_REF):
                [n for n in c['integrity.position_ref'] if n],
            self.resolve_topic_name(topics.ATTITUDE_CMD):
                [n for n in c['integrity.attitude_cmd'] if n],
            self.resolve_topic_name(topics.THRUST_CMD):
                [n for n in c['integrity.thrust_cmd'] if n],
            self.resolve_topic_name(topics.TRAJECTORY_REF):
                [n for n in c['integrity.trajectory_ref'] if n]}, self.on_trust_changed)
        self.counts: dict[str, int] = {}
        self._receiving: str | None = None      # the state stream, once its first sample came
        self._receiving_said = 0
        self.guarded_sub(Bool, topics.enable_topic(self.LAYER), self._on_enable, qos.LATCHED)
        self.configure_layer()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.guard.expected:
            self.timer(0.5, self.guard.check, clock=steady)
        self.timer(1.0, self._say_receiving, clock=steady)
        self.get_logger().info(f'{self.LAYER} layer configured ({self.vehicle_info.name} '
                               f'design, {"enabled" if self.enabled else "disabled"})')

    def configure_layer(self) -> None:
        """Subclass set-up: controllers, publishers, subscriptions, timers."""

    # --- helpers ---------------------------------------------------------------------------
    def guarded_sub(self, msg_type, topic: str, callback, qos_profile):
        """A subscription whose messages are taken only while the topic is trusted (the
        integrity check of quad_msgs_tools.integrity; unchecked topics are always trusted)."""
        resolved = self.resolve_topic_name(topic)

        def cb(msg, _cb=callback, _t=resolved):
            if self.guard.trusted(_t):
                _cb(msg)
            else:
                self.count('ignored ' + _t)
        return self.sub(msg_type, topic, cb, qos_profile, event_callbacks=(
            SubscriptionEventCallbacks(matched=self.guard.matched_callback(resolved))
            if resolved in self.guard.expected else None))

    def on_trust_changed(self, topic: str, trusted: bool) -> None:
        """Hook: a topic became untrusted (an unexpected publisher) or trusted again."""

    def state_sample(self, fresh, recovered: str) -> None:
        """A sample of the layer's state stream (imu or odom) arrived: touch its freshness and
        say so on /diagnostics (status ``<node>: <stream>``) on the first sample since configure
        ('receiving <stream>': the layer can fly from here; a restarted layer's subscription
        may match the plant's stream seconds after it is active on a loaded machine) and on a
        recovery (``recovered``)."""
        first = fresh.last_s is None
        if fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, recovered, name=fresh.name)
        elif first:
            self._receiving = fresh.name
            self._say_receiving()

    #: how many times (once a second of wall time) a layer says it receives its state stream:
    #: /diagnostics is volatile, and a restarted node's publisher can match a listener seconds
    #: after its first sample (one report alone was lost in CI)
    RECEIVING_REPORTS = 10

    def _say_receiving(self) -> None:
        if self._receiving is None or self._receiving_said >= self.RECEIVING_REPORTS:
            return
        self._receiving_said += 1
        self.diag.report(DiagnosticStatus.OK, f'receiving {self._receiving}',
                         name=self._receiving)

    def count(self, what: str) -> None:
        """Count a refused or ignored input (published in the health status)."""
        self.counts[what] = self.counts.get(what, 0) + 1


    def _on_enable(self, msg: Bool) -> None:
        if bool(msg.data) == self.enabled:
            return
        self.enabled = bool(msg.data)
        self.get_logger().info(f'{self.LAYER} layer {"enabled" if self.enabled else "disabled"}')
        self.on_enable_changed(self.enabled)

    def on_enable_changed(self, enabled: bool) -> None:
        """Hook for subclasses (reset filters, forget references)."""

    def refuse(self, what: str, reason: str) -> None:
        self.count(f'refused {what}')
        self.diag.report_throttled(DiagnosticStatus.ERROR, f'{what} refused: {reason}',
                                   name=what, refused=self.counts[f'refused {what}'])
        self.get_logger().warning(f'{what} refused: {reason}',
                                  throttle_duration_sec=1.0)

    def validate_position_ref(self, msg: PoseStamped) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of a position reference inside the envelope.

        Raises:
            ValueError: NaN/Inf, a bad quaternion or a point outside the envelope.
        """
        x, y, z, yaw = parse_pose(msg)
        self.envelope.check(x, y, z, to_ground=True)
        if not math.isfinite(yaw):
            raise ValueError('yaw is not finite')
        return x, y, z, yaw

    def odom_sample(self, msg) -> tuple[np.ndarray, tuple[float, float, float], np.ndarray] | None:
        """(q_wxyz, position_m, world velocity_m_s) of a plausible, current odom message, which
        is then a sample of the layer's state stream (:meth:`state_sample`); None after
        refusing it on /diagnostics (NaN, a bad quaternion, out of bounds, a stale stamp)."""
        try:
            q = quat_from_msg(msg.pose.pose.orientation)
            p = msg.pose.pose.position
            position = (float(p.x), float(p.y), float(p.z))
            v = msg.twist.twist.linear
            v_w = quat_rotate(q, (v.x, v.y, v.z))      # the twist is in base_link
            check_state(position_m=position, velocity_m_s=v_w)
            check_stamp(stamp_to_ns(msg.header.stamp) * 1e-9, self.stamp_now_s())
        except ValueError as exc:
            self.refuse('odom', str(exc))
            return None
        self.state_sample(self.odom_fresh, 'odom fresh again')
        return q, position, v_w

    def position_ref_or_refuse(self, msg: PoseStamped
                               ) -> tuple[float, float, float, float] | None:
        """:meth:`validate_position_ref`, or None after refusing it on /diagnostics."""
        try:
            return self.validate_position_ref(msg)
        except ValueError as exc:
            self.refuse('position_ref', str(exc))
            return None
