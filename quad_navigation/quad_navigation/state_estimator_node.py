"""state_estimator: the error-state EKF between the plant's sensors and the controllers (issue 11).

A thin wrapper around quad_navigation.core.estimator.StateEstimator (the filter the batch twin
flies on): every raw IMU sample is a prediction, every position fix and barometer sample an
update; the estimate replaces the plant's exact imu and odom for every controller. It is in the
graph with ``estimator: ekf`` (the graph file, or fly.sh --estimator ekf); the plant then runs
its sensor models (``sensors.enabled``) and publishes the truth on ``ground_truth/odom`` only.
Lifecycle: managed (quad_msgs_tools.lifecycle); configure builds the filter from the sensor
suite (the graph's ``sensors:`` block, the plant's own) and compiles its kernel.

Subscribes (all three on the node's poll thread, QoS INTEGRATOR; each poll's messages are
fused in the order of their stamps, so a fix never waits behind an executor)
    sensors/imu        sensor_msgs/Imu               raw gyro + accelerometer (500 Hz)
    sensors/position   geometry_msgs/PoseWithCovarianceStamped  the position sensor's fixes,
                                                     stamped at the measurement (delayed fixes
                                                     are fused against the estimate at their
                                                     stamp)
    sensors/height     sensor_msgs/FluidPressure     the barometer
Publishes
    imu                sensor_msgs/Imu               every IMU sample once initialised: the
                                                     estimated attitude and bias-corrected body
                                                     rates (the angle layer's input), the raw
                                                     specific force; the estimate's covariances
    odom               nav_msgs/Odometry             at ``odom_rate_hz`` of the IMU stamps
                                                     (100 Hz): pose in ``world``, twist in
                                                     ``base_link``, the filter's covariances
    estimator/state    std_msgs/String (latched)     INITIALIZING, OK, STALE (no position fix
                                                     accepted within the timeout), DIVERGED
                                                     (latched): the executive's input
    /diagnostics       health with its reason, refused messages, fixes accepted / rejected by
                       the chi-square gate / too old, height accepted / rejected (every second)
Parameters (ros2_ws/config/navigation.yaml)
    vehicle_file              the run's vehicle (gravity; checked against the plant's)
    sensors.position, sensors.height   the sensor suite the filter is tuned to
                              (quad_plant.core.sensors.sensor_suite_config; the graph passes the
                              plant's)
    odom_rate_hz              odometry rate on the IMU stamps [Hz]
    diagnostics_period_s      counters period (sim) [s]

DIVERGED stops the estimate (no imu, no odom: a wrong state is worse than none; the executive's
supervision then has no state, its last resort). STALE keeps publishing (the IMU still holds the
attitude; the position drifts), and the executive answers with its degraded mode.
"""
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import FluidPressure, Imu
from std_msgs.msg import String

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import (parse_height, parse_position_fix,
                                     parse_raw_imu, quat_to_msg, stamp_to_ns)
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE
from quad_msgs_tools.params import ConfigError, Param
from quad_msgs_tools.process import node_main
from quad_navigation.core.estimator import EstimatorConfig, Health, StateEstimator
from quad_plant.core.rotation import rotation_matrix

#: a fix stamped later than this after the node's clock is refused (a forged or broken stamp)
FUTURE_STAMP_TOLERANCE_S = 0.1

_PARAMS = [
    VEHICLE_FILE,
    Param('sensors.position', 'mocap', 'Position sensor profile the filter is tuned to',
          choices=('mocap', 'gnss'), read_only=True),
    Param('sensors.height', 'baro', 'Height sensor', choices=('baro', 'none'), read_only=True),
    Param('odom_rate_hz', 100.0, 'odom rate on the IMU stamps [Hz]', min=1.0, max=500.0,
          read_only=True),
    Param('diagnostics_period_s', 1.0, 'Counters period, sim time [s]', min=0.05, max=60.0),
]


class StateEstimatorNode(ManagedNode):
    """Thin wrapper: sensor messages -> StateEstimator calls; the estimate -> imu and odom."""

    NODE_NAME = 'state_estimator'
    PARAMS = _PARAMS
    INPUT_WATCHDOG_S = 2.0    # fed by the 500 Hz sensors/imu

    def configure(self) -> None:
        from quad_plant.core.sensors import sensor_suite_config
        c = self.cfg
        params = self.load_vehicle()
        try:
            self.suite = sensor_suite_config(str(c['sensors.position']), str(c['sensors.height']))
        except ValueError as exc:
            raise ConfigError(f"parameter '{exc}") from None
        self.est_config = EstimatorConfig.from_sensors(self.suite,
                                                       gravity_m_s2=params.gravity_m_s2)
        self.progress('compiling the filter kernel (numba; loaded from its cache after the '
                      'first run)')
        self._warm_up()
        self.est = StateEstimator(self.est_config)
        self.odom_period_ns = round(1e9 / float(c['odom_rate_hz']))
        self.diag_period_s = float(c['diagnostics_period_s'])
        self.gyro_var = self.suite.imu.gyro_noise_std_rad_s ** 2
        self.accel_var = self.suite.imu.accel_noise_std_m_s2 ** 2
        self.health = None
        self.refused = 0
        self.next_diag_s = 0.0
        self.published = {'imu': 0, 'odom': 0}
        self.pub_imu = self.pub(Imu, topics.IMU, qos.SENSOR_PUB)
        self.pub_odom = self.pub(Odometry, topics.ODOM, qos.SENSOR_PUB)
        self.pub_state = self.pub(String, topics.ESTIMATOR_STATE, qos.LATCHED)
        # the sensors on the poll thread (ManagedNode.polled_sub): each poll's messages are
        # queued and fused in stamp order by after_poll (a fix served by the executor could
        # wait behind it for tens of ms on a loaded machine, and a fix fused that late right
        # after initialisation kicks the velocity; a graph run went DIVERGED that way)
        self.inbox: list = []
        for order, (typ, topic, fn) in enumerate((
                (Imu, topics.SENSOR_IMU, self._on_imu),
                (PoseWithCovarianceStamped, topics.SENSOR_POSITION, self._on_fix),
                (FluidPressure, topics.SENSOR_HEIGHT, self._on_height))):
            self.polled_sub(typ, topic, lambda m, o=order, f=fn: self.inbox.append(
                (stamp_to_ns(m.header.stamp), o, f, m)), qos.INTEGRATOR)
        self.get_logger().info(
            f'state estimator configured: position {self.suite.position.name} '
            f'({self.suite.position.rate_hz:g} Hz), height '
            f'{self.suite.height.kind if self.suite.height else "none"}, gate '
            f'{self.est_config.gate_probability:g}, position timeout '
            f'{self.est_config.position_timeout_s:g} s')

    def _warm_up(self) -> None:
        """Compile (or load) the kernels on a scratch filter: predict and update once."""
        from quad_plant.core.sensors import PositionFix
        est = StateEstimator(self.est_config)
        g = self.est_config.gravity_m_s2
        est.predict_raw(0.0, np.zeros(3), np.array([0.0, 0.0, g]))
        est.update_position(PositionFix(0.0, 0.0, np.zeros(3), np.eye(3) * 1e-6, 0.0, 1e-4))
        est.predict_raw(0.002, np.zeros(3), np.array([0.0, 0.0, g]))
        est.update_position(PositionFix(0.002, 0.002, np.zeros(3), np.eye(3) * 1e-6, 0.0, 1e-4))

    def activate(self) -> None:
        self._set_health(self.est.health)

    def after_poll(self) -> None:
        """The poll's messages in stamp order (an IMU sample before a fix of the same stamp)."""
        if not self.inbox:
            return
        batch, self.inbox = self.inbox, []
        batch.sort(key=lambda item: (item[0], item[1]))
        for _, _, fn, msg in batch:
            fn(msg)

    # --- inputs ----------------------------------------------------------------------------
    def _refuse(self, what: str, exc: Exception) -> None:
        self.refused += 1
        self.diag.report_throttled(DiagnosticStatus.ERROR, f'{what} refused: {exc}', name=what,
                                   refused=self.refused)

    def _on_imu(self, msg: Imu) -> None:
        try:
            t_ns, gyro, accel = parse_raw_imu(msg)
        except ValueError as exc:
            self._refuse('sensors/imu', exc)
            return
        est = self.est
        est.predict_raw(t_ns * 1e-9, gyro, accel)
        health = est.health
        if health is not self.health:
            self._set_health(health)
        if est.initialized and health is not Health.DIVERGED:
            stamp = msg.header.stamp
            self._publish_imu(stamp, accel)
            if t_ns % self.odom_period_ns == 0:
                self._publish_odom(stamp)
        t_s = t_ns * 1e-9
        if t_s >= self.next_diag_s:
            self.next_diag_s = t_s + self.diag_period_s
            self._report_counters()

    def _on_fix(self, msg: PoseWithCovarianceStamped) -> None:
        try:
            fix = parse_position_fix(msg, max(self.now_s(), self.est.t_s, 0.0),
                                     FUTURE_STAMP_TOLERANCE_S)
        except ValueError as exc:
            self._refuse('sensors/position', exc)
            return
        was = self.est.initialized
        self.est.update_position(fix)
        if self.est.initialized and not was:
            self.get_logger().info(f'initialised at {fix.t_s:.3f} s from the first fix at '
                                   f'{np.round(fix.position_m, 3).tolist()} m')

    def _on_height(self, msg: FluidPressure) -> None:
        try:
            sample = parse_height(msg)
        except ValueError as exc:
            self._refuse('sensors/height', exc)
            return
        self.est.update_height(sample)

    # --- outputs ---------------------------------------------------------------------------
    def _set_health(self, health: Health) -> None:
        self.health = health
        self.pub_state.publish(String(data=health.value))
        reason = self.est.health_reason
        level = {Health.OK: DiagnosticStatus.OK, Health.INITIALIZING: DiagnosticStatus.OK,
                 Health.STALE: DiagnosticStatus.WARN,
                 Health.DIVERGED: DiagnosticStatus.ERROR}[health]
        text = f'estimator {health.value}' + (f': {reason}' if reason else '')
        self.diag.report(level, text, name='estimator', health=health.value)
        if level == DiagnosticStatus.OK:    # (rclpy: one severity per call site)
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _report_counters(self) -> None:
        c = self.est.counters
        self.diag.report(DiagnosticStatus.OK, 'estimator counters', name='estimator_counters',
                         health=self.health.value if self.health else '',
                         imu_published=self.published['imu'],
                         odom_published=self.published['odom'], refused=self.refused,
                         **{k: v for k, v in c.items()})

    def _publish_imu(self, stamp, accel) -> None:
        est = self.est
        q, rate = est.attitude()
        msg = Imu()
        msg.header.stamp = stamp
        msg.header.frame_id = topics.BODY_FRAME
        msg.orientation = quat_to_msg(q)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
            float(rate[0]), float(rate[1]), float(rate[2]))
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
            float(accel[0]), float(accel[1]), float(accel[2]))
        p = est.p_cov
        for i in range(3):
            msg.orientation_covariance[4 * i] = float(p[6 + i, 6 + i])
            msg.angular_velocity_covariance[4 * i] = float(p[9 + i, 9 + i] + self.gyro_var[i])
            msg.linear_acceleration_covariance[4 * i] = float(self.accel_var[i])
        self.pub_imu.publish(msg)
        self.published['imu'] += 1

    def _publish_odom(self, stamp) -> None:
        est = self.est
        x = est.xn
        q = x[6:10]
        pose_cov, twist_cov = est.odometry_covariances(self.gyro_var)
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = topics.WORLD_FRAME
        msg.child_frame_id = topics.BODY_FRAME
        pp = msg.pose.pose.position
        pp.x, pp.y, pp.z = float(x[0]), float(x[1]), float(x[2])
        msg.pose.pose.orientation = quat_to_msg(q)
        v_b = rotation_matrix(np.asarray(q)).T @ x[3:6]
        tl = msg.twist.twist.linear
        tl.x, tl.y, tl.z = float(v_b[0]), float(v_b[1]), float(v_b[2])
        w = est.body_rate_rad_s
        ta = msg.twist.twist.angular
        ta.x, ta.y, ta.z = float(w[0]), float(w[1]), float(w[2])
        msg.pose.covariance = [float(v) for v in pose_cov.reshape(-1)]
        msg.twist.covariance = [float(v) for v in twist_cov.reshape(-1)]
        self.pub_odom.publish(msg)
        self.published['odom'] += 1


NODE_CLASS = StateEstimatorNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
