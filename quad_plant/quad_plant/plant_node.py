"""plant_sim: the nonlinear quadrotor plant as a ROS 2 (managed) node; it owns simulation time.

Lifecycle (quad_msgs_tools.lifecycle): configure builds the vehicle and the plant, compiles the
numba kernel (or loads numba's cache) and runs a warm-up step; activate starts publishing the
state at t = 0; sim time starts when the node is active and ``hold_sim_time`` is false (the
graph's lifecycle manager sets it false once every node is active). Deactivate pauses time.

Publishes
    /clock               rosgraph_msgs/Clock        every ``clock_period_s`` of sim time
    imu                  sensor_msgs/Imu            ``imu_rate_hz`` (500): attitude, body rates,
                                                    specific force (body FLU)
    odom                 nav_msgs/Odometry          ``odom_rate_hz`` (100): pose in ``world``,
                                                    twist in ``base_link``
    rotor_state          sensor_msgs/JointState     ``odom_rate_hz``: velocity = Omega [rad/s],
                                                    effort = motor current [A]
    vehicle              std_msgs/String (latched)  the vehicle flown: a complete vehicle file
                                                    with its hash (every node checks its own)
  with ``sensors.enabled`` (the graph's ``estimator: ekf``; issue 11) the controllers' imu and
  odom come from the state estimator instead, and the plant publishes its sensor models
  (quad_plant.core.environment, the batch twin's law) and the truth:
    sensors/imu          sensor_msgs/Imu            ``imu_rate_hz``: gyro + accelerometer with
                                                    noise, bias walk and misalignment (BMI088);
                                                    no orientation (REP 145)
    sensors/position     geometry_msgs/PoseWithCovarianceStamped  the position sensor
                                                    (``sensors.position``: mocap 100 Hz / 1 mm /
                                                    5 ms, gnss 10 Hz / 0.1 m / 50 ms), stamped at
                                                    the measurement, published after its latency
    sensors/height       sensor_msgs/FluidPressure  the barometer (50 Hz, 0.1 m, bias walk)
    ground_truth/odom    nav_msgs/Odometry          ``odom_rate_hz``: the exact state (analysis,
                                                    recorder, metrics; no controller reads it)
    /diagnostics         diagnostic_msgs/DiagnosticArray: refused/clamped commands, command
                         timeout (motors off), loop latency p50/p99, achieved real-time factor,
                         electrical energy per rotor, messages published per stream
                         (<stream>_published; odom/rotor_state include the one of that tick)
Subscribes
    motor_cmd            sensor_msgs/JointState     effort = voltage [V] for rotor_1..rotor_4
Parameters (ros2_ws/config/plant.yaml; read-only after start unless said)
    vehicle_file                 the vehicle description (ros2_ws/config/vehicles/*.yaml, by
                                 name or path); published on ``vehicle`` for the other nodes
    initial.position_m [x, y, z], initial.yaw_rad, initial.rotors_at_hover
    rotor_scale [k1..k4]         static-characteristic scale per rotor (imbalance, paper 5.3)
    effects.<name>               ground_effect, descent_effects, body_drag, hub_forces,
                                 rolling_moments, gyroscopic
    wind.speed_m_s, wind.direction_deg (blowing FROM, clockwise from north), wind.turbulence
                                 (none|light|moderate|severe, MIL-F-8785C Dryden), wind.seed:
                                 the wind of quad_plant.core.wind through the rotor and body
                                 aerodynamics (read-only)
    sensors.enabled, sensors.position (mocap|gnss), sensors.height (baro|none), sensors.seed
                                 the sensor models above (read-only; the graph's ``sensors:``)
    sensors.position_stream      false: the position sensor's stream is lost (nothing measured
                                 or published) -- a fault to inject at run time
    wind.update                  writable: a JSON/YAML mapping of wind keys (a scenario's
                                 ``wind`` entry) that modifies the wind from the next step
                                 (Environment.change_wind, the batch twin's law); a bad one is
                                 refused with the reason, an applied one reported (``wind``)
    real_time_factor             1 = real time; larger runs faster (paced, never faster)
    integration_dt_s             fixed RK4 step (default 0.001)
    imu_rate_hz, odom_rate_hz, clock_period_s
    command_timeout_s            no motor_cmd for this long (sim time) -> motors off
    lockstep, lockstep_timeout_s after each imu frame, wait (bounded, wall time) for the motor
                                 command computed from it before integrating on; only while
                                 a controller is in the loop (a command came during the
                                 previous frame): a disabled angle layer (landed) costs one
                                 wait, not one per frame
    diagnostics_period_s         sim-time period of the health summary
    hold_sim_time                hold sim time at its start value (publishing the state) until
                                 set false (the graph runner releases it; released once)
    autostart                    configure + activate at start (default true: a hand start)

Invalid commands (NaN/Inf, wrong entry count, unknown names, voltages outside [-0.5 V,
1.25 U_max]) are refused and reported; voltages outside [0, U_max] are clamped and counted. With
``integrity.motor_cmd`` set (the graph: the angle instances and looping), a motor_cmd publisher
of another node is reported at ERROR (quad_msgs_tools.integrity); its messages are still
validated one by one and taken (the motors cannot ignore their bus). The node never dies on bad input. SIGINT and SIGTERM end it with
exit code 0.
"""
from collections import deque
import dataclasses
import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclpyClock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from sensor_msgs.msg import Imu, JointState

from quad_msgs_tools import qos, topics
from quad_msgs_tools.integrity import PublisherGuard
from quad_msgs_tools.convert import ns_to_stamp, parse_motor_cmd, quat_to_msg, stamp_to_ns
from quad_msgs_tools.lifecycle import ManagedNode, VEHICLE_FILE
from quad_msgs_tools.params import ConfigError, Param
from quad_msgs_tools.process import run_node, stop_requested
from quad_plant.core import state as st
from quad_plant.environment_io import ENVIRONMENT_PARAMS, PlantEnvironment
from quad_plant.core.params import Effects
from quad_plant.core.plant import Plant


def _params_spec() -> list[Param]:
    spec = [VEHICLE_FILE]
    spec += [
        Param('initial.position_m', [0.0, 0.0, 0.0], 'Initial CoG position, world ENU [m]',
              read_only=True),
        Param('initial.yaw_rad', 0.0, 'Initial yaw [rad]', min=-math.pi, max=math.pi,
              read_only=True),
        Param('initial.rotors_at_hover', False,
              'Start with rotors at hover speed (an airborne start)', read_only=True),
        Param('rotor_scale', [1.0, 1.0, 1.0, 1.0],
              'Static-characteristic thrust scale k_i per rotor (imbalance)', read_only=True),
        Param('real_time_factor', 1.0, 'Sim seconds per wall second', min=0.05, max=200.0,
              read_only=True),
        Param('integration_dt_s', 0.001, 'Fixed RK4 step [s]', min=1e-4, max=0.002,
              read_only=True),
        Param('imu_rate_hz', 500.0, 'imu publish rate, sim time [Hz]', min=10.0, max=1000.0,
              read_only=True),
        Param('odom_rate_hz', 100.0, 'odom and rotor_state rate, sim time [Hz]', min=1.0,
              max=1000.0, read_only=True),
        Param('clock_period_s', 0.005, '/clock publish period, sim time [s]', min=0.001,
              max=0.02, read_only=True),
        Param('command_timeout_s', 0.2, 'No motor_cmd for this long (sim) -> motors off [s]',
              min=0.005, max=10.0),
        Param('wait_for_first_command', False,
              'Hold sim time at 0 until the first motor_cmd (an airborne start needs the '
              'controllers up first)', read_only=True),
        Param('wait_for_first_command_timeout_s', 60.0,
              'Wall-clock limit of that wait; then time starts anyway [s]', min=0.0, max=3600.0,
              read_only=True),
        Param('lockstep', False, 'Wait for the command computed from each imu frame',
              read_only=True),
        Param('lockstep_timeout_s', 0.02, 'Bounded lockstep wait, wall time [s]', min=0.0,
              max=1.0),
        Param('min_callbacks_per_frame', 1,
              'Callbacks served after every imu frame even when behind schedule', min=1,
              max=1000, read_only=True),
        Param('diagnostics_period_s', 1.0, 'Health summary period, sim time [s]', min=0.05,
              max=60.0),
        Param('integrity.motor_cmd', [''], 'Nodes allowed to publish motor_cmd ([""]: not '
              'checked; the graph sets the angle instances and looping)', read_only=True),
        Param('hold_sim_time', False,
              'Hold sim time (publishing the state) until set false; the graph runner releases '
              'it once every node is active'),
    ]
    spec += ENVIRONMENT_PARAMS     # wind and sensors (quad_plant.environment_io)
    for f in dataclasses.fields(Effects):
        spec.append(Param(f'effects.{f.name}', True, f'Plant effect on/off: {f.name}',
                          read_only=True))
    return spec


class PlantSim(ManagedNode):
    """Thin wrapper: parameters -> Plant, a paced integration loop, msgs in and out."""

    NODE_NAME = 'plant_sim'
    #: callbacks served per frame when behind schedule (compose raises it: one executor for all)
    min_callbacks_per_frame = 1

    @classmethod
    def params_spec(cls) -> list[Param]:
        return _params_spec()

    def configure(self) -> None:
        v = self.cfg
        from quad_plant.core.vehicle_file import dump_vehicle, load_vehicle, VehicleFileError
        try:
            self.vehicle_info = load_vehicle(v['vehicle_file'] or None)
        except VehicleFileError as exc:
            raise ConfigError(f"parameter 'vehicle_file': {exc}") from None
        self.params = self.vehicle_info.params
        self.vehicle_text = dump_vehicle(self.vehicle_info)
        try:
            effects = Effects(**{f.name: bool(v[f'effects.{f.name}'])
                                 for f in dataclasses.fields(Effects)})
            scale = [float(x) for x in v['rotor_scale']]
            if len(scale) != 4 or not all(0.2 <= k <= 2.0 for k in scale):
                raise ValueError('needs 4 values in [0.2, 2.0]')
        except ValueError as exc:
            raise ConfigError(f"parameter 'rotor_scale': {exc}") from None
        pos = [float(x) for x in v['initial.position_m']]
        if len(pos) != 3 or not all(math.isfinite(x) for x in pos) or pos[2] < 0.0:
            raise ConfigError("parameter 'initial.position_m': needs [x, y, z] with z >= 0")
        self.progress('compiling the plant kernel (numba; loaded from its cache after the '
                      'first run)')
        self.plant = Plant(self.params, effects=effects, rotor_scale=tuple(scale))
        self.progress('warm-up step')
        self.x = self.plant.initial_state(position_m=pos, yaw_rad=float(v['initial.yaw_rad']),
                                          rotors_at_hover=bool(v['initial.rotors_at_hover']))
        self.plant.step(self.x, np.zeros(4), float(v['integration_dt_s']))
        self.plant.outputs(self.x, np.zeros(4))
        self.dt_s = float(v['integration_dt_s'])
        self.rtf = float(v['real_time_factor'])
        self.steps_per_imu = max(1, round(1.0 / (v['imu_rate_hz'] * self.dt_s)))
        self.steps_per_odom = max(1, round(1.0 / (v['odom_rate_hz'] * self.dt_s)))
        self.steps_per_clock = max(1, round(v['clock_period_s'] / self.dt_s))
        self.steps_per_diag = max(1, round(v['diagnostics_period_s'] / self.dt_s))
        self.step_count = 0
        self.t_ns = 0
        self.voltages = np.zeros(4)
        self.last_cmd_step: int | None = None
        self.timed_out = True
        self.counts = {'refused': 0, 'clamped': 0, 'timeouts': 0, 'commands': 0}
        # messages published per stream (the recorder's zero-drop check compares with these)
        self.published = {'clock': 0, 'imu': 0, 'odom': 0, 'rotor_state': 0}
        self.latency_ms: deque = deque(maxlen=5000)
        self.imu_wall: dict[int, float] = {}
        self.awaiting_stamp: int | None = None
        # a motor_cmd arrived since the last imu frame: a controller is in the loop, so the
        # next frame waits for its answer (lockstep)
        self.commanded_since_imu = False
        self.min_callbacks_per_frame = max(self.min_callbacks_per_frame,
                                           int(v['min_callbacks_per_frame']))
        self.sim_started = False
        self.wall_start: float | None = None

        self.pub_clock = self.pub(Clock, topics.CLOCK, qos.CLOCK)
        # wind and sensors (quad_plant.environment_io; the law: core.environment, the twin's)
        if getattr(self, 'env', None) is not None:
            self.env.close()            # configured again: the old models take no updates
        self.env = PlantEnvironment(self, self.plant, self.dt_s, v, self.params.gravity_m_s2)
        sensors = self.env.sensors_on   # the controllers read the estimator's imu and odom
        self.pub_imu = self.pub(Imu, topics.SENSOR_IMU if sensors else topics.IMU,
                                qos.SENSOR_PUB)
        self.pub_odom = self.pub(Odometry, topics.GROUND_TRUTH_ODOM if sensors else topics.ODOM,
                                 qos.SENSOR_PUB)
        self.pub_rotor = self.pub(JointState, topics.ROTOR_STATE, qos.SENSOR_PUB)
        self.pub_vehicle = self.pub(String, topics.VEHICLE, qos.LATCHED)
        # who may command the motors (quad_msgs_tools.integrity): a foreign publisher is
        # reported at ERROR; its messages are not ignored (ignoring every motor_cmd while it
        # is there would stop the motors after the ESC time-out: worse than validating each)
        motor_topic = self.guard_topic = self.resolve_topic_name(topics.MOTOR_CMD)
        self.guard = PublisherGuard(self, {motor_topic: [n for n in v['integrity.motor_cmd']
                                                         if n]}, enforce=False)
        self.sub(JointState, topics.MOTOR_CMD, self._on_motor_cmd, qos.COMMAND,
                 event_callbacks=SubscriptionEventCallbacks(
                     matched=self.guard.matched_callback(motor_topic))
                 if self.guard.expected else None)
        if self.guard.expected:
            self.timer(0.5, self.guard.check, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'plant_sim: vehicle {self.vehicle_info.name} ({self.vehicle_info.path}, hash '
            f'{self.vehicle_info.hash}), hover at {self._hover_v():.3f} V, '
            f'rtf {self.rtf:g}, dt {self.dt_s * 1e3:g} ms, start {pos}')

    def activate(self) -> None:
        self.pub_vehicle.publish(String(data=self.vehicle_text))
        self._publish_clock()
        self._publish_imu()
        self._publish_odom()

    def _hover_v(self) -> float:
        from quad_plant.core.trim import hover_trim
        return hover_trim(self.params).voltage_v

    # --- inputs --------------------------------------------------------------------------
    def _on_motor_cmd(self, msg: JointState) -> None:
        if self.guard.expected:
            self.guard.trusted(self.guard_topic)      # report-only: checks the graph
        u_max = self.params.u_max_v
        try:
            u = parse_motor_cmd(msg)
            if np.any(u < -0.5) or np.any(u > 1.25 * u_max):
                # far outside what an ESC takes: not a command (a corrupt or forged message)
                raise ValueError(f'voltages {np.round(u, 3).tolist()} outside [-0.5, '
                                 f'{1.25 * u_max:g}] V')
        except ValueError as exc:
            self.counts['refused'] += 1
            # throttled per kind of refusal: each distinct reason reaches /diagnostics
            self.diag.report_throttled(DiagnosticStatus.ERROR, f'motor_cmd refused: {exc}',
                                       name='motor_cmd', refused=self.counts['refused'])
            return
        if np.any(u < 0.0) or np.any(u > u_max):
            self.counts['clamped'] += 1
            u = np.clip(u, 0.0, u_max)
        self.voltages = u
        self.counts['commands'] += 1
        self.last_cmd_step = self.step_count
        self.commanded_since_imu = True
        if self.timed_out and self.counts['commands'] > 0:
            if self.counts['timeouts'] > 0:
                self.diag.report(DiagnosticStatus.OK, 'motor_cmd resumed', name='motor_cmd')
            self.timed_out = False
        stamp_ns = stamp_to_ns(msg.header.stamp)
        sent = self.imu_wall.pop(stamp_ns, None)
        if sent is not None:
            self.latency_ms.append((time.monotonic() - sent) * 1e3)
        if self.awaiting_stamp is not None and stamp_ns >= self.awaiting_stamp:
            self.awaiting_stamp = None

    # --- the paced loop ------------------------------------------------------------------
    def _held(self) -> bool:
        """Sim time does not run: not active yet (or deactivated), or held by the manager."""
        if not self.active:
            return True
        if not self.sim_started:
            if self.get_parameter('hold_sim_time').value:
                return True
            self.sim_started = True
            self.get_logger().info('sim time starts')
        return False

    def _serve_held(self, executor) -> None:
        """While time does not run: serve callbacks, publish the state at the held time."""
        next_pub = 0.0
        while not (stop_requested() or self.finalized) and self._held():
            if self.active and time.monotonic() >= next_pub:
                self._publish_clock()
                self._publish_imu()
                self._publish_odom()
                next_pub = time.monotonic() + 0.05
            executor.spin_once(timeout_sec=0.01)

    def run(self, executor) -> None:
        """Integrate until stopped, paced to ``real_time_factor``, serving callbacks in between.

        Time holds while the node is not active (configuring, inactive) or ``hold_sim_time``
        is true; it starts at the first frame after both clear.
        """
        wall0 = None
        lockstep = bool(self.cfg.get('lockstep', False))
        while not (stop_requested() or self.finalized):
            if self._held():
                self._serve_held(executor)
                wall0 = None
                continue
            if wall0 is None:
                if self.step_count == 0 and self.cfg['wait_for_first_command']:
                    self._wait_for_first_command(executor)
                    if not self.active:
                        continue
                wall0 = time.monotonic() - self.step_count * self.dt_s / self.rtf
                if self.wall_start is None:
                    self.wall_start = time.monotonic()
            realism = self.env.active
            for _ in range(self.steps_per_imu):
                self._check_timeout()
                if realism:             # wind and sensors at this step, then the step
                    self.env.tick(self.step_count, self.x, self.voltages)
                self.x = self.plant.step(self.x, self.voltages, self.dt_s)
                self.step_count += 1
                self.t_ns = round(self.step_count * self.dt_s * 1e9)
                if self.step_count % self.steps_per_clock == 0:
                    self._publish_clock()
                if self.step_count % self.steps_per_odom == 0:
                    self._publish_odom()
                if self.step_count % self.steps_per_diag == 0:
                    self._publish_health()
            self._publish_imu()
            if lockstep and not self.timed_out and self.commanded_since_imu:
                self.awaiting_stamp = self.t_ns
            self.commanded_since_imu = False
            # serve callbacks until this frame's wall deadline (and the lockstep reply)
            deadline = wall0 + self.step_count * self.dt_s / self.rtf
            behind = time.monotonic() - deadline
            if behind > 0.05:
                # Fell behind (load, a slow start): drop the backlog instead of sprinting.
                wall0 += behind
                deadline += behind
            lock_deadline = time.monotonic() + float(self.cfg['lockstep_timeout_s'])
            if time.monotonic() >= deadline:
                # Behind schedule: still serve a few ready callbacks, so a loaded (or composed)
                # graph runs slower than asked instead of starving its services and timers.
                for _ in range(self.min_callbacks_per_frame):
                    executor.spin_once(timeout_sec=0.0)
            while True:
                now = time.monotonic()
                waiting = self.awaiting_stamp is not None and now < lock_deadline
                if (now >= deadline and not waiting) or stop_requested() or not self.active:
                    break
                timeout = max(0.0, (lock_deadline if waiting else deadline) - now)
                executor.spin_once(timeout_sec=min(timeout, 0.05))
            self.awaiting_stamp = None

    def _wait_for_first_command(self, executor) -> None:
        """Publish the initial state at t = 0 until a motor command arrives (bounded)."""
        self.get_logger().info('holding sim time at 0 until the first motor_cmd')
        deadline = time.monotonic() + float(self.cfg['wait_for_first_command_timeout_s'])
        next_pub = 0.0
        while self.counts['commands'] == 0 and time.monotonic() < deadline \
                and not stop_requested() and self.active:
            if time.monotonic() >= next_pub:
                self._publish_clock()
                self._publish_imu()
                self._publish_odom()
                next_pub = time.monotonic() + 0.05
            executor.spin_once(timeout_sec=0.01)
        if self.counts['commands'] == 0:
            self.get_logger().warning('no motor_cmd came: starting sim time anyway')
        self.last_cmd_step = 0

    def _check_timeout(self) -> None:
        limit = float(self.get_parameter('command_timeout_s').value)
        if self.timed_out:
            self.voltages = np.zeros(4)
            return
        if self.last_cmd_step is None or \
                (self.step_count - self.last_cmd_step) * self.dt_s > limit:
            self.timed_out = True
            self.voltages = np.zeros(4)
            self.counts['timeouts'] += 1
            self.diag.report(DiagnosticStatus.WARN,
                             f'no motor_cmd for {limit:g} s: motors off (ESC signal loss)',
                             name='motor_cmd', timeouts=self.counts['timeouts'])
            self.get_logger().warning('motor_cmd timeout: motors off')

    # --- outputs -------------------------------------------------------------------------
    def _publish_clock(self) -> None:
        self.pub_clock.publish(Clock(clock=ns_to_stamp(self.t_ns)))
        self.published['clock'] += 1

    def _publish_imu(self) -> None:
        if self.env.sensors_on:         # the IMU model's sample of this step (sensors/imu)
            msg = self.env.imu_msg(self.step_count, self.x, self.voltages,
                                   ns_to_stamp(self.t_ns))
        else:
            out = self.plant.outputs(self.x, self.voltages)
            msg = Imu()
            msg.header.stamp = ns_to_stamp(self.t_ns)
            msg.header.frame_id = topics.BODY_FRAME
            msg.orientation = quat_to_msg(self.x[st.QUAT])
            w = self.x[st.OMEGA_B]
            msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
                float(w[0]), float(w[1]), float(w[2]))
            f = out.specific_force_b_m_s2
            msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
                float(f[0]), float(f[1]), float(f[2]))
        self.imu_wall[self.t_ns] = time.monotonic()
        if len(self.imu_wall) > 200:
            for k in sorted(self.imu_wall)[:100]:
                del self.imu_wall[k]
        self.pub_imu.publish(msg)
        self.published['imu'] += 1

    def _publish_odom(self) -> None:
        x = self.x
        stamp = ns_to_stamp(self.t_ns)
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = topics.WORLD_FRAME
        msg.child_frame_id = topics.BODY_FRAME
        p = x[st.POS]
        msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (
            float(p[0]), float(p[1]), float(p[2]))
        msg.pose.pose.orientation = quat_to_msg(x[st.QUAT])
        v_b = st.rotation_matrix(x[st.QUAT]).T @ x[st.VEL]
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (
            float(v_b[0]), float(v_b[1]), float(v_b[2]))
        w = x[st.OMEGA_B]
        msg.twist.twist.angular.x, msg.twist.twist.angular.y, msg.twist.twist.angular.z = (
            float(w[0]), float(w[1]), float(w[2]))
        self.pub_odom.publish(msg)
        self.published['odom'] += 1
        out = self.plant.outputs(x, self.voltages)
        rs = JointState(name=list(topics.ROTOR_NAMES),
                        velocity=[float(o) for o in x[st.ROTOR_SPEED]],
                        effort=[float(i) for i in out.current_a])
        rs.header.stamp = stamp
        self.pub_rotor.publish(rs)
        self.published['rotor_state'] += 1

    def _publish_health(self) -> None:
        wall = time.monotonic() - (self.wall_start or time.monotonic())
        sim = self.step_count * self.dt_s
        lat = np.array(self.latency_ms) if self.latency_ms else np.zeros(1)
        level = DiagnosticStatus.WARN if self.timed_out else DiagnosticStatus.OK
        energy = self.x[st.ENERGY]
        self.diag.set_status(
            'plant', level, 'motors off (no command)' if self.timed_out else 'running',
            sim_time_s=sim, achieved_rtf=sim / wall if wall > 0 else 0.0,
            latency_p50_ms=float(np.percentile(lat, 50)),
            latency_p99_ms=float(np.percentile(lat, 99)),
            latency_max_ms=float(np.max(lat)), latency_samples=len(self.latency_ms),
            commands=self.counts['commands'], refused=self.counts['refused'],
            clamped=self.counts['clamped'], timeouts=self.counts['timeouts'],
            energy_j_total=float(np.sum(energy)),
            **{f'energy_j_rotor_{i + 1}': float(e) for i, e in enumerate(energy)},
            z_m=float(self.x[2]), vehicle=self.vehicle_info.name,
            vehicle_hash=self.vehicle_info.hash,
            **{f'{k}_published': n for k, n in self.published.items()})
        self.diag.publish_periodic()


NODE_CLASS = PlantSim


def main(args=None) -> int:
    return run_node(PlantSim, args, spin=lambda node, executor: node.run(executor),
                    executor_kind='events')


if __name__ == '__main__':
    raise SystemExit(main())
