"""angle_controller: layer 1, the roll/pitch/yaw cascade with the attitude-priority mixer.

Computes on every ``imu`` frame and answers with a motor command stamped with that frame's
stamp (the plant measures the state->motor loop latency from it).

Subscribes
    imu               sensor_msgs/Imu                 attitude and body rates (500 Hz)
    attitude_cmd      geometry_msgs/QuaternionStamped roll/pitch/yaw reference (position layer,
                                                      fly-by-wire or LQT)
    thrust_cmd        geometry_msgs/WrenchStamped     force.z = collective thrust [N]
    angle/enable      std_msgs/Bool (transient local) the executive's switch
    looping/state     std_msgs/String (transient local) CONTROL_ACTIVATION / ABORTED: the
                                                      level-first law on the quaternion tilt
    motor_cmd         sensor_msgs/JointState          the other instance's commands (role
                                                      standby only: who is in command)
    mode              std_msgs/String (transient local) FAILSAFE:LOOP_LOST: level first too
Publishes
    motor_cmd         sensor_msgs/JointState          effort = voltage [V], rotor_1..rotor_4;
                                                      header.frame_id = this node's name (the
                                                      instance in command)
    angle/role        std_msgs/String (transient local) IN_COMMAND or STANDBY (this instance:
                                                      <node>/role)
    /diagnostics      refused/clamped/ignored inputs, stale state (safe descent), mixer
                      saturation, a standby taking command, untrusted inputs, 'receiving imu'
                      (its first imu sample: once a second for 10 s)
Lifecycle: managed (quad_msgs_tools.lifecycle); configure loads the design (cache), builds the
mixer and the cascade and runs one warm-up update; active + enabled: it commands the motors.
Parameters (ros2_ws/config/control.yaml)
    autostart, vehicle_file, enabled_at_start, state_timeout_s, reference_timeout_s
    (layer_node.py)
    max_attitude_ref_rad      references tilting more than this are refused (held: last good);
                              accepted ones are clamped to the paper's +-8 deg by the cascade
    max_thrust_n              thrust commands above what the four rotors give at U_max (from the
                              vehicle's static characteristic; 0 = that) are clamped to it
    role                      primary (commands from the start) or standby: runs the same law
                              on the same inputs, publishes nothing while another instance
                              commands, and takes command when it stops (takeover_sim_s of sim
                              time, or takeover_wall_s of wall time with sim time advancing)
    safe_descent_thrust_fraction   collective (x hover thrust) of the stale-state safe mode
    rotor_scale_compensation  known per-rotor thrust scales to compensate ([] = off, default)

Without a thrust command the layer holds the trim (hover thrust). With no attitude reference it
holds level at the yaw it had when enabled. A stale imu (none within state_timeout_s of sim
time) makes it command a safe level descent at reduced thrust and report it. An untrusted
attitude_cmd (an unexpected publisher, quad_msgs_tools.integrity) holds level at the last yaw;
an untrusted thrust_cmd holds the last trusted collective.
"""
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import QuaternionStamped, WrenchStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from quad_control.layer_node import LayerNode
from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import euler_from_quat, motor_cmd_msg, quat_from_msg, stamp_to_ns
from quad_msgs_tools.params import Param
from quad_msgs_tools.process import node_main
from quad_msgs_tools.streams import Freshness
from quad_plant.core.envelope import check_stamp, check_state


#: a standby in command steps back when the primary has commanded steadily this long (sim) [s]
YIELD_AFTER_S = 0.1
#: looping/state values in which the angle layer runs the level-first law (MODEL_SPEC 6.9 step 6)
LEVEL_FIRST_STATES = ('CONTROL_ACTIVATION', 'ABORTED')


class AngleControllerNode(LayerNode):
    LAYER = 'angle'
    NODE_NAME = 'angle_controller'

    def executor_kind(self) -> str:
        """The hot standby acts when the primary dies: the wait-set executor, never the
        EventsExecutor that a dead peer can stall (lifecycle.ManagedNode.EXECUTOR_KIND)."""
        return 'single' if self.cfg.get('role') == 'standby' else ''
    EXTRA_PARAMS = [
        Param('max_attitude_ref_rad', 0.6, 'Refuse attitude references beyond this tilt',
              min=0.01, max=1.5),
        Param('max_thrust_n', 0.0, 'Clamp thrust commands above this [N] (0: what the four '
              'rotors give at U_max, from the vehicle)', min=0.0, max=1e3),
        Param('role', 'primary', 'primary: in command from the start; standby: takes command '
              'when no other angle instance commands', read_only=True,
              choices=('primary', 'standby')),
        Param('takeover_sim_s', 0.02, 'Standby: take command after this long (sim, and 10 ms '
              'of wall) without another instance\'s motor_cmd [s]', min=0.002, max=1.0),
        Param('takeover_wall_s', 0.03, '... or this long (wall) with sim time advancing by a '
              'frame [s]', min=0.005, max=1.0),
        Param('safe_descent_thrust_fraction', 0.9,
              'Collective of the stale-state safe descent (x hover thrust)', min=0.3,
              max=1.0),
        Param('rotor_scale_compensation', [0.0],
              'Known thrust scale k_i per rotor to compensate ([0.0] = off)',
              read_only=True),
    ]

    def configure_layer(self) -> None:
        from quad_control.core.angle import AngleController
        from quad_control.core.mixer import Mixer
        self.progress('building the mixer and the angle cascade')
        comp = [float(k) for k in self.cfg['rotor_scale_compensation']]
        comp_arg = comp if len(comp) == 4 else None
        self.mixer = Mixer(self.vehicle, rotor_scale_compensation=comp_arg)
        self.ctrl = AngleController(self.design.angle, self.mixer)
        self.hover_thrust_n = self.vehicle.mass_kg * self.vehicle.gravity_m_s2
        self.max_thrust_n = self.cfg['max_thrust_n'] or \
            4.0 * self.mixer.characteristic.thrust_max_n
        self.ctrl.update(0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, self.hover_thrust_n)
        self.in_command = self.cfg['role'] == 'primary'
        self.other_cmd = (None, None)   # (sim s, wall s) of the other instance's last command
        self.other_since = 0.0          # sim s its current run of commands started
        self.takeovers = 0
        self.last_yaw = 0.0
        self.enabled_at = (self.now_s(), time.monotonic())
        self.attitude_ref: tuple[float, float, float] | None = None
        self.thrust_n: float | None = None
        self.last_att = None  # (roll, pitch, yaw, omega) of the last imu frame
        self.imu_fresh = Freshness('imu', self.cfg['state_timeout_s'])
        self.ref_fresh = Freshness('attitude_cmd', self.cfg['reference_timeout_s'])
        self.thrust_fresh = Freshness('thrust_cmd', self.cfg['reference_timeout_s'])
        self.saturated_frames = 0
        self.frames = 0
        self.pub_motor = self.pub(JointState, topics.MOTOR_CMD, qos.SENSOR_PUB)
        self.pub_role = self.pub(String, f'{self.get_name()}/role', qos.LATCHED)
        if self.cfg['role'] == 'standby':
            # only the standby watches the other instance's commands (the primary would take
            # its own 500 Hz stream back for nothing: one callback per frame on the hot path).
            # Its two 500 Hz streams are polled by a thread of its own (ManagedNode.polled_sub,
            # every POLL_PERIOD_S of wall time): on its wait-set executor one wake per message
            # cost it half a core (bench_flight), and the thread keeps taking over even if the
            # executor stalls. motor_cmd first: the primary's last command is taken before the
            # imu frame whose takeover check would miss it; after each poll the takeover check
            # runs on wall time too (after_poll).
            self.polled_sub(JointState, topics.MOTOR_CMD, self._on_motor_cmd, qos.SUPERVISION)
            self.polled_sub(Imu, topics.IMU, self._on_imu, qos.SENSOR)
        else:
            self.sub(Imu, topics.IMU, self._on_imu, qos.SENSOR)
        self.guarded_sub(QuaternionStamped, topics.ATTITUDE_CMD, self._on_attitude,
                         qos.COMMAND)
        self.guarded_sub(WrenchStamped, topics.THRUST_CMD, self._on_thrust, qos.COMMAND)
        self.level_first = False
        self.loop_level_first = False
        self.mode_level_first = False
        self.sub(String, topics.state_topic('looping'), self._on_looping, qos.LATCHED)
        self.sub(String, topics.MODE, self._on_mode, qos.LATCHED)
        self.timer(0.02, self._watchdog)
        self.timer(1.0, self._health)

    # --- inputs --------------------------------------------------------------------------
    def _on_attitude(self, msg: QuaternionStamped) -> None:
        try:
            roll, pitch, yaw = euler_from_quat(quat_from_msg(msg.quaternion))
        except ValueError as exc:
            self.refuse('attitude_cmd', str(exc))
            return
        lim = self.cfg['max_attitude_ref_rad']
        if abs(roll) > lim or abs(pitch) > lim:
            self.refuse('attitude_cmd', f'roll {math.degrees(roll):.1f} deg / pitch '
                        f'{math.degrees(pitch):.1f} deg beyond {math.degrees(lim):.1f} deg')
            return
        self.attitude_ref = (roll, pitch, yaw)
        if self.ref_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'attitude_cmd fresh again', name='attitude_cmd')

    def _on_thrust(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force.z
        if not math.isfinite(f) or f < 0.0:
            self.refuse('thrust_cmd', f'force.z={f!r} N is not a thrust')
            return
        if f > self.max_thrust_n:
            # more than the four rotors can give at U_max: clamped to what they can
            self.count('clamped thrust_cmd')
            f = self.max_thrust_n
        self.thrust_n = float(f)
        if self.thrust_fresh.touch(self.now_s()):
            self.diag.report(DiagnosticStatus.OK, 'thrust_cmd fresh again', name='thrust_cmd')

    def _on_looping(self, msg: String) -> None:
        # the flip's control activation (after a loop or an abort) levels first, on the
        # quaternion tilt error: the same law the batch twin runs (AngleController.level_first)
        self.loop_level_first = msg.data in LEVEL_FIRST_STATES
        self.level_first = self.loop_level_first or self.mode_level_first

    def _on_mode(self, msg: String) -> None:
        # the looping node lost mid-flip: the executive's FAILSAFE:LOOP_LOST levels first too
        self.mode_level_first = msg.data == 'FAILSAFE:LOOP_LOST'
        self.level_first = self.loop_level_first or self.mode_level_first

    def on_trust_changed(self, topic: str, trusted: bool) -> None:
        if not trusted and topic.endswith('/' + topics.ATTITUDE_CMD):
            self.attitude_ref = (0.0, 0.0, self.last_yaw)     # hold level, yaw as it is

    # --- hot standby -----------------------------------------------------------------------
    def activate(self) -> None:
        self._publish_role()

    def _publish_role(self) -> None:
        self.pub_role.publish(String(data='IN_COMMAND' if self.in_command else 'STANDBY'))

    def _on_motor_cmd(self, msg: JointState) -> None:
        sender = msg.header.frame_id
        if sender in ('', self.get_name(), 'looping'):
            return
        t = stamp_to_ns(msg.header.stamp) * 1e-9
        last = self.other_cmd[0]
        if last is None or t - last > self.cfg['takeover_sim_s'] or t < last:
            self.other_since = t             # its commands (re)started here
        self.other_cmd = (t, time.monotonic())
        if self.in_command and self.cfg['role'] == 'standby' and \
                t - self.other_since >= YIELD_AFTER_S:
            # the primary commands again, steadily (restarted, or back from a stall): the
            # standby steps back (not at its first command: a primary that stalls now and
            # then on a loaded machine would make the two swap at every stall)
            self.in_command = False
            self._publish_role()
            self.diag.report(DiagnosticStatus.OK, f'{sender} commands again: standby',
                             name='standby', takeovers=self.takeovers)
            self.get_logger().info(f'{sender} commands again: back to standby',
                                   throttle_duration_sec=1.0)

    def after_poll(self) -> None:
        # the standby's poll thread, every POLL_PERIOD_S of wall time: the wall rule of the
        # takeover must not wait for an imu frame (a lockstepped plant behind a dead primary
        # crawls one frame per lockstep timeout)
        if self.cfg['role'] == 'standby':
            self._takeover_check()

    def _takeover_check(self, now_sim: float | None = None) -> None:
        """Standby: take command when no other instance commands (sim or wall rule)."""
        if self.in_command or not self.enabled or self.last_att is None:
            return
        now_sim = self.now_s() if now_sim is None else now_sim
        t_sim, t_wall = self.other_cmd
        if t_sim is None:
            t_sim, t_wall = self.enabled_at
        gap_sim, gap_wall = now_sim - t_sim, time.monotonic() - t_wall
        c = self.cfg
        # the sim rule also needs 10 ms of wall time: a primary a few frames late on a loaded
        # machine is alive (its commands arrive, late); the wall rule catches a dead primary
        # behind a lockstepped plant that crawls one frame per 20 ms of wall time
        if (gap_sim > c['takeover_sim_s'] and gap_wall > 0.01) or \
                (gap_wall > c['takeover_wall_s'] and gap_sim >= 0.002):
            self.in_command = True
            self._publish_role()
            why = (f'no motor_cmd from another angle instance for {gap_sim * 1e3:.0f} ms of sim '
                   f'time ({gap_wall * 1e3:.0f} ms wall): the standby takes command')
            self.takeovers += 1
            self.diag.report(DiagnosticStatus.WARN, why, name='standby', gap_sim_s=gap_sim,
                             gap_wall_s=gap_wall, takeovers=self.takeovers)
            self.get_logger().warning(why, throttle_duration_sec=1.0)

    def on_enable_changed(self, enabled: bool) -> None:
        # a re-enabled layer starts level at the current yaw, with the trim, until told more
        self.attitude_ref = None
        self.thrust_n = None
        self.enabled_at = (self.now_s(), time.monotonic())

    def _on_imu(self, msg: Imu) -> None:
        try:
            q = quat_from_msg(msg.orientation)
            w = (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z)
            check_state(rate_rad_s=w)
            check_stamp(stamp_to_ns(msg.header.stamp) * 1e-9, self.stamp_now_s())
        except ValueError as exc:
            self.refuse('imu', str(exc))
            return
        roll, pitch, yaw = euler_from_quat(q)
        self.last_att = (roll, pitch, yaw, w)
        self.last_yaw = yaw
        self.state_sample(self.imu_fresh, 'imu fresh again: normal control')
        if not self.enabled:
            return
        if self.attitude_ref is None:
            self.attitude_ref = (0.0, 0.0, yaw)
        thrust = self.hover_thrust_n if self.thrust_n is None else self.thrust_n
        if self.level_first:
            res = self.ctrl.level_first(q, w, thrust)
        else:
            res = self.ctrl.update(roll, pitch, yaw, w, *self.attitude_ref, thrust)
        self.frames += 1
        self.saturated_frames += bool(res.saturated)
        if not self.in_command:
            self._takeover_check(stamp_to_ns(msg.header.stamp) * 1e-9)
        if self.in_command:
            self.pub_motor.publish(motor_cmd_msg(msg.header.stamp, res.voltages_v,
                                                 self.get_name()))

    # --- safety --------------------------------------------------------------------------
    def _watchdog(self) -> None:
        now = self.now_s()
        for s in (self.ref_fresh, self.thrust_fresh):
            if s.check(now) and self.enabled:
                self.diag.report(DiagnosticStatus.WARN,
                                 f'{s.name} stale for {s.timeout_s:g} s: holding the last valid',
                                 name=s.name)
        went_stale = self.imu_fresh.check(now)
        if not self.enabled or not self.imu_fresh.stale:
            return
        if went_stale:
            self.diag.report(DiagnosticStatus.ERROR,
                             f'imu stale for {self.imu_fresh.timeout_s:g} s: safe level descent '
                             f'at {self.cfg["safe_descent_thrust_fraction"]:.0%} hover thrust',
                             name='imu')
            self.get_logger().error('imu stale: safe level descent')
        frac = self.cfg['safe_descent_thrust_fraction']
        if self.last_att is not None:
            r, p, y, w = self.last_att
            res = self.ctrl.level_descent(r, p, y, (0.0, 0.0, 0.0), self.hover_thrust_n, frac)
            u = res.voltages_v
        else:
            from quad_control.core.angle import safe_descent_voltages
            u = safe_descent_voltages(self.mixer, self.hover_thrust_n, frac)
        if self.in_command:
            self.pub_motor.publish(motor_cmd_msg(self.get_clock().now().to_msg(), u,
                                                 self.get_name()))

    def _health(self) -> None:
        if self.frames:
            frac = self.saturated_frames / self.frames
            level = DiagnosticStatus.WARN if frac > 0.5 else DiagnosticStatus.OK
            self.diag.set_status('mixer', level, 'mixer saturation', frames=self.frames,
                                 saturated_fraction=frac, enabled=self.enabled,
                                 in_command=self.in_command, **self.counts)
            self.diag.publish_periodic()
            self.frames = self.saturated_frames = 0


NODE_CLASS = AngleControllerNode

main = node_main(NODE_CLASS, executor_kind='events')  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
