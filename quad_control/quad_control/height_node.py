"""height_controller: layer 2, the three-state height automaton (CHANGE / SETTLE / HOVER).

Computes on every ``odom`` message (100 Hz) while enabled.

Subscribes
    odom              nav_msgs/Odometry               z and vertical speed (twist rotated to world)
    position_ref      geometry_msgs/PoseStamped       z is this layer's reference
    trajectory_ref    nav_msgs/Odometry               in TRAJECTORY: z and vz of the planned
                                                      reference replace position_ref's z (a 3-D
                                                      mission), while fresh (< 0.1 s of sim)
    mode              std_msgs/String (transient local) TRAJECTORY selects trajectory_ref
    height/enable     std_msgs/Bool (transient local) the executive's switch
Publishes
    thrust_cmd        geometry_msgs/WrenchStamped     force.z = collective thrust [N], base_link
    height/state      std_msgs/String (transient local) CHANGE, SETTLE, HOVER (IDLE before the
                                                      first reference)
    /diagnostics      refused references, stale odom, automaton transitions, 'receiving odom'
                      (its first odom sample: once a second for 10 s)
Lifecycle: managed (quad_msgs_tools.lifecycle); configure loads the design (cache) and builds
the automaton; active + enabled: it commands the collective.
Parameters (ros2_ws/config/control.yaml)
    autostart, vehicle_file, enabled_at_start, state_timeout_s, reference_timeout_s, envelope.* (layer_node)
    tilt_compensation   divide the collective by cos(roll) cos(theta)

With no reference yet the layer holds the height it had when enabled. The integrator is never
reset (paper section 4.2); disabling the layer freezes the automaton where it is. A planned z
(trajectory_ref) is a ramp: its rate goes to the automaton (speed-error damping, SETTLE rather
than CHANGE; quad_control.core.height).
"""
import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from quad_control.layer_node import LayerNode
from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import euler_from_quat
from quad_msgs_tools.params import Param
from quad_msgs_tools.process import node_main
from quad_msgs_tools.streams import Freshness


#: a trajectory_ref older than this (sim) is not followed: position_ref's z again [s]
TRAJ_REF_TIMEOUT_S = 0.1


class HeightControllerNode(LayerNode):
    LAYER = 'height'
    NODE_NAME = 'height_controller'
    EXTRA_PARAMS = [
        Param('tilt_compensation', True, 'Divide the collective by cos(roll) cos(pitch)',
              read_only=True),
    ]

    def configure_layer(self) -> None:
        from quad_control.core.height import HeightAutomaton
        from quad_control.core.mixer import StaticCharacteristic
        self.progress('building the height automaton')
        self.automaton = HeightAutomaton(self.design.height, StaticCharacteristic(self.vehicle),
                                         rate_hz=100.0,
                                         tilt_compensation=self.cfg['tilt_compensation'])
        self.z_ref: float | None = None
        self.mode = ''
        self.traj: tuple[float, float, float] | None = None    # (t_s received, z, vz)
        self.odom_fresh = Freshness('odom', self.cfg['state_timeout_s'])
        self.n_transitions = 0
        self.pub_thrust = self.pub(WrenchStamped, topics.THRUST_CMD, qos.SENSOR_PUB)
        self.pub_state = self.pub(String, topics.state_topic('height'), qos.LATCHED)
        self.sub(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.sub(PoseStamped, topics.POSITION_REF, self._on_ref, qos.COMMAND)
        self.guarded_sub(Odometry, topics.TRAJECTORY_REF, self._on_traj, qos.SENSOR)
        self.sub(String, topics.MODE, self._on_mode, qos.LATCHED)
        self.timer(0.05, self._watchdog)

    def activate(self) -> None:
        self.pub_state.publish(String(data=self.automaton.state_name))

    def _on_ref(self, msg: PoseStamped) -> None:
        ref = self.position_ref_or_refuse(msg)
        if ref is not None:
            self.z_ref = ref[2]

    def _on_mode(self, msg: String) -> None:
        self.mode = str(msg.data)

    def _on_traj(self, msg: Odometry) -> None:
        z, vz = float(msg.pose.pose.position.z), float(msg.twist.twist.linear.z)
        if not (math.isfinite(z) and math.isfinite(vz)):
            self.refuse('trajectory_ref', 'z or vz not finite')
            return
        self.traj = (self.now_s(), z, vz)

    def _reference(self) -> tuple[float, float]:
        """(z_ref, vz_ref): trajectory_ref's in TRAJECTORY while it is fresh, else
        position_ref's z (a step, rate 0)."""
        if self.mode.startswith('TRAJECTORY') and self.traj is not None and \
                self.now_s() - self.traj[0] <= TRAJ_REF_TIMEOUT_S:
            return self.traj[1], self.traj[2]
        return self.z_ref, 0.0

    def _on_odom(self, msg: Odometry) -> None:
        sample = self.odom_sample(msg)
        if sample is None or not self.enabled:
            return
        q, (_, _, z), v_w = sample
        vz = float(v_w[2])
        if self.z_ref is None:
            self.z_ref = z
        roll, pitch, _ = euler_from_quat(q)
        t = self.now_s()
        z_ref, vz_ref = self._reference()
        out = self.automaton.update(t, z_ref, z, vz, roll, pitch, vz_ref)
        if not math.isfinite(out.thrust_n):
            # never published: the automaton starts afresh from here, and says so
            self.automaton.reset()
            self.refuse('thrust', f'the height law produced {out.thrust_n!r}: reset')
            return
        cmd = WrenchStamped()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = topics.BODY_FRAME
        cmd.wrench.force.z = float(out.thrust_n)
        self.pub_thrust.publish(cmd)
        if len(self.automaton.transitions) != self.n_transitions:
            for tr in self.automaton.transitions[self.n_transitions:]:
                t_s, a, b, why = tr
                self.get_logger().info(f'height automaton {a} -> {b} at {t_s:.2f} s ({why})')
                self.diag.report(DiagnosticStatus.OK, f'{a} -> {b}: {why}', name='automaton',
                                 t_s=t_s, z_ref_m=z_ref, z_m=z)
            self.n_transitions = len(self.automaton.transitions)
            self.pub_state.publish(String(data=self.automaton.state_name))

    def _watchdog(self) -> None:
        if self.odom_fresh.check(self.now_s()) and self.enabled:
            self.diag.report(DiagnosticStatus.ERROR,
                             f'odom stale for {self.odom_fresh.timeout_s:g} s: no thrust_cmd '
                             '(the angle layer holds the last one)', name='odom')


NODE_CLASS = HeightControllerNode

main = node_main(NODE_CLASS)  # main(args=None) -> exit code


if __name__ == '__main__':
    raise SystemExit(main())
