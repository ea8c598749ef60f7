"""position_controller: layer 3, PDT1 per world axis, outputs rotated by the current yaw.

Computes on every ``odom`` message (100 Hz) while enabled.

Subscribes
    odom              nav_msgs/Odometry               x, y and yaw
    position_ref      geometry_msgs/PoseStamped       x, y and yaw are this layer's reference
    position/enable   std_msgs/Bool (transient local) the executive's switch
Publishes
    attitude_cmd      geometry_msgs/QuaternionStamped roll/pitch references (clamped +-8 deg),
                                                      yaw reference passed through
    /diagnostics      refused references, stale odom, time saturated at the 8 deg clamp,
                      'receiving odom' (its first odom sample: once a second for 10 s)
Lifecycle: managed (quad_msgs_tools.lifecycle); configure loads the design (cache) and builds
the PDT1; active + enabled: it commands the attitude.
Parameters (ros2_ws/config/control.yaml)
    autostart, vehicle_file, enabled_at_start, state_timeout_s, reference_timeout_s, envelope.* (layer_node)

With no reference yet the layer holds the position and yaw it had when enabled. The derivative
filter restarts at the measured position on every enable (no derivative kick).
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, QuaternionStamped
from nav_msgs.msg import Odometry

from quad_control.layer_node import LayerNode
from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import euler_from_quat, quat_from_euler, quat_to_msg
from quad_msgs_tools.process import node_main
from quad_msgs_tools.streams import Freshness


class PositionControllerNode(LayerNode):
    LAYER = 'position'
    NODE_NAME = 'position_controller'

    def configure_layer(self) -> None:
        from quad_control.core.position import PositionPDT1
        self.progress('building the PDT1 position layer')
        self.pdt1 = PositionPDT1(self.design.position, rate_hz=100.0)
        self.ref: tuple[float, float, float] | None = None
        self.odom_fresh = Freshness('odom', self.cfg['state_timeout_s'])
        self.ticks = 0
        self.saturated_ticks = 0
        self.pub_att = self.pub(QuaternionStamped, topics.ATTITUDE_CMD, qos.SENSOR_PUB)
        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(PoseStamped, topics.POSITION_REF, self._on_ref, qos.COMMAND)
        self.timer(0.05, self._watchdog)
        self.timer(1.0, self._health)
        self._reset_filter = True

    def _on_ref(self, msg: PoseStamped) -> None:
        ref = self.position_ref_or_refuse(msg)
        if ref is not None:
            self.ref = (ref[0], ref[1], ref[3])

    def on_enable_changed(self, enabled: bool) -> None:
        self._reset_filter = True

    def _on_odom(self, msg: Odometry) -> None:
        sample = self.odom_sample(msg)
        if sample is None or not self.enabled:
            return
        q, (x, y, _), _ = sample
        _, _, yaw = euler_from_quat(q)
        if self.ref is None:
            self.ref = (x, y, yaw)
        if self._reset_filter:
            self.pdt1.reset(x, y)
            self._reset_filter = False
        out = self.pdt1.update(x, y, yaw, *self.ref)
        if not all(math.isfinite(v) for v in (out.roll_ref_rad, out.pitch_ref_rad,
                                              out.yaw_ref_rad)):
            self._reset_filter = True        # never published: the filter restarts from here
            self.refuse('attitude', 'the position law produced a non-finite attitude: reset')
            return
        self.ticks += 1
        self.saturated_ticks += bool(out.saturated)
        cmd = QuaternionStamped()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = topics.WORLD_FRAME
        cmd.quaternion = quat_to_msg(quat_from_euler(out.roll_ref_rad, out.pitch_ref_rad,
                                                     out.yaw_ref_rad))
        self.pub_att.publish(cmd)

    def _watchdog(self) -> None:
        if self.odom_fresh.check(self.now_s()) and self.enabled:
            self.diag.report(DiagnosticStatus.ERROR,
                             f'odom stale for {self.odom_fresh.timeout_s:g} s: no attitude_cmd '
                             '(the angle layer holds the last one)', name='odom')

    def _health(self) -> None:
        if self.ticks:
            self.diag.layer_health('pdt1', 'position layer', self.ticks, self.saturated_ticks,
                                   enabled=self.enabled)
            self.ticks = self.saturated_ticks = 0


NODE_CLASS = PositionControllerNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
