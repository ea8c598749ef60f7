"""looping: the six-state open-loop flip (quad_navigation.core.looping.LoopingAutomaton).

A thin wrapper around quad_navigation.core.looping.LoopingController (the request on enable, the
automaton steps, the looping/state strings, the handover command), the same object the batch
twin drives. Lifecycle: managed (quad_msgs_tools.lifecycle).

Subscribes to ``imu`` (500 Hz) only while enabled: the subscription is created on enable and
destroyed on disable, because a 500 Hz subscriber costs ~16 % of a core (TOOLCHAIN.md).

Subscribes
    odom               nav_msgs/Odometry               always: position/yaw for the request, the
                                                   world vertical speed (extrapolated to each imu
                                                   frame with the imu's specific force)
    height/state       std_msgs/String (transient local)  the hovering guard
    looping/enable     std_msgs/Bool (transient local)  the executive's switch
    imu                sensor_msgs/Imu                 only while enabled: omega_y, attitude
Publishes
    motor_cmd          sensor_msgs/JointState          effort = voltages [V] in LIFT_OFF, SPIN,
                                                   SPINNING, COUNTER_SPIN; header.stamp = the imu
                                                   stamp. One torque-free hover-voltage command
                                                   on entering CONTROL_ACTIVATION (handover)
    looping/state      std_msgs/String (transient local)  DORMANT, LIFT_OFF, SPIN, SPINNING,
                                                   COUNTER_SPIN, CONTROL_ACTIVATION, DONE, ABORTED
                                                   (control activation after an abort),
                                                   RECOVERED, REFUSED: <reason>
    /diagnostics       request result, every state change, abort, the loop summary
Parameters (ros2_ws/config/navigation.yaml)
    vehicle_file, flip_rate_rad_s, thrust_max_n, tau1_lag_factor, tau1_s (0 = computed),
    safe_altitude_m, trigger_climb_rate_m_s, lift_off_timeout_s, rotation_timeout_s,
    level_tilt_deg, level_rate_rad_s

tau_1 = Omega_flip I_yy / (sqrt(2) D T_max) + lag_factor tau_m (MODEL_SPEC 6.9, the [PROP]
motor-lag correction), from the vehicle of ``vehicle_file``.
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
import numpy as np
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, String

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import motor_cmd_msg, quat_from_msg, stamp_to_ns
from quad_plant.core.envelope import check_stamp, check_state
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE
from quad_msgs_tools.params import Param
from quad_msgs_tools.process import node_main
from quad_navigation.core.looping import LoopingConfig, LoopingController, tau1_with_lag
from quad_navigation.node_common import (apply_core_events, OdomSample, parse_odom,
                                         publish_state)
from quad_plant.core.rotation import rotation_matrix

_PARAMS = [
    VEHICLE_FILE,
    Param('flip_rate_rad_s', 4.0 * math.pi, 'Target flip rate Omega_flip [rad/s]', min=1.0,
          max=50.0),
    Param('thrust_max_n', 3.95, 'Rotor thrust at U_max climbing at 2.6 m/s [N] (MODEL_SPEC 5)',
          min=0.1, max=100.0),
    Param('tau1_lag_factor', 0.5, 'tau_1 motor-lag correction: + factor x tau_m (0 = the '
          'analytic tau_1)', min=0.0, max=3.0),
    Param('tau1_s', 0.0, 'Spin / counter-spin time [s] (0 = computed from the vehicle)',
          min=0.0, max=1.0),
    Param('safe_altitude_m', 3.0, 'Flips refused below this height [m]', min=0.5, max=50.0),
    Param('trigger_climb_rate_m_s', 2.6, 'LIFT_OFF ends at this climb rate [m/s]', min=0.5,
          max=10.0),
    Param('lift_off_timeout_s', 2.0, 'Abort when LIFT_OFF lasts longer [s]', min=0.1,
          max=10.0),
    Param('rotation_timeout_s', 1.5, 'Abort when 2 pi is not reached this long after SPIN '
          'started [s]', min=0.1, max=10.0),
    Param('level_tilt_deg', 5.0, 'CONTROL_ACTIVATION ends below this tilt [deg]', min=0.5,
          max=45.0),
    Param('level_rate_rad_s', 0.5, '... and below this |omega_y| [rad/s]', min=0.05,
          max=10.0),
]


class LoopingNode(ManagedNode):
    """Thin wrapper: enable -> request, imu -> update -> motor_cmd, state -> looping/state."""

    NODE_NAME = 'looping'
    PARAMS = _PARAMS

    def configure(self) -> None:
        c = self.cfg
        from quad_plant.core.trim import hover_trim, propulsion_linearization
        v = self.load_vehicle()
        tau_m = propulsion_linearization(v).motor_time_constant_s
        self.hover_v = hover_trim(v).voltage_v
        tau1 = c['tau1_s'] or tau1_with_lag(c['flip_rate_rad_s'], v.inertia_yy_kg_m2,
                                             v.arm_length_m, c['thrust_max_n'], tau_m,
                                             lag_factor=c['tau1_lag_factor'])
        self.loop_cfg = LoopingConfig(
            u_max_v=v.u_max_v, trigger_climb_rate_m_s=c['trigger_climb_rate_m_s'],
            tau1_s=tau1, safe_altitude_m=c['safe_altitude_m'],
            level_tilt_rad=math.radians(c['level_tilt_deg']),
            level_rate_rad_s=c['level_rate_rad_s'], lift_off_timeout_s=c['lift_off_timeout_s'],
            rotation_timeout_s=c['rotation_timeout_s'])
        self.g = v.gravity_m_s2
        self.loop = LoopingController(self.loop_cfg, self.hover_v)
        self.loop.drain()
        self.odom: OdomSample | None = None
        self.height_state = ''
        self.imu_sub = None
        self.pub_motor = self.pub(JointState, topics.MOTOR_CMD, qos.SENSOR_PUB)
        self.pub_state = self.pub(String, topics.state_topic('looping'), qos.LATCHED)
        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(String, topics.state_topic('height'), self._on_height, qos.LATCHED)
        self.sub(Bool, topics.enable_topic('looping'), self._on_enable, qos.LATCHED)
        self.get_logger().info(f'looping configured: tau_1 = {tau1 * 1e3:.1f} ms '
                               f'(tau_m {tau_m * 1e3:.0f} ms), U_max {v.u_max_v:g} V')

    def activate(self) -> None:
        publish_state(self, 'looping', self.loop.state)
        if self.loop.enabled and self.imu_sub is None:
            self._subscribe_imu()

    def deactivate(self) -> None:
        self._drop_imu()

    def _subscribe_imu(self) -> None:
        self.imu_sub = self.create_subscription(Imu, topics.IMU, self._on_imu, qos.SENSOR)

    def _drop_imu(self) -> None:
        if self.imu_sub is not None:
            self.destroy_subscription(self.imu_sub)
            self.imu_sub = None

    def _apply(self) -> None:
        apply_core_events(self, self.loop.drain(), 'looping', 'loop_state')

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self.odom = parse_odom(msg, self.stamp_now_s())
        except ValueError as exc:
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'odom refused: {exc}',
                                       name='odom')

    def _on_height(self, msg: String) -> None:
        self.height_state = msg.data

    def _on_enable(self, msg: Bool) -> None:
        on = bool(msg.data)
        if on == self.loop.enabled:
            return
        self.loop.set_enabled(on, self.now_s())
        if on and self.active:
            self._subscribe_imu()
            self.get_logger().info('looping enabled: imu subscribed')
        elif not on:
            self._drop_imu()
            self.get_logger().info('looping disabled: imu unsubscribed')
        self._apply()

    def _vz(self, t_s: float, q, accel_b) -> float:
        """World vertical speed at t_s: odom's, extrapolated with the imu specific force."""
        o = self.odom
        a_z = float((rotation_matrix(q) @ accel_b)[2]) - self.g
        dt = min(max(t_s - o.t_s, 0.0), 0.02)
        return float(o.velocity_m_s[2]) + a_z * dt

    def _on_imu(self, msg: Imu) -> None:
        if not self.loop.enabled or self.odom is None or not self.active:
            return
        t = stamp_to_ns(msg.header.stamp) * 1e-9
        try:
            q = quat_from_msg(msg.orientation)
            w = msg.angular_velocity
            check_state(rate_rad_s=(w.x, w.y, w.z))
            check_stamp(t, self.stamp_now_s())
        except ValueError as exc:
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'imu refused: {exc}',
                                       name='imu')
            return
        a = msg.linear_acceleration
        accel_b = np.array([a.x, a.y, a.z], dtype=float)
        vz = self._vz(t, q, accel_b) if np.all(np.isfinite(accel_b)) else \
            float(self.odom.velocity_m_s[2])
        u = self.loop.step(t, self.odom.position_m, self.odom.yaw_rad,
                           self.height_state == 'HOVER', vz, float(w.y), q)
        if u is not None:
            self.pub_motor.publish(motor_cmd_msg(msg.header.stamp, u, self.get_name()))
        self._apply()


NODE_CLASS = LoopingNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
