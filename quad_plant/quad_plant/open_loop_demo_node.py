"""open_loop_demo: a scripted open-loop motor profile against plant_sim (no controller).

The plant's first demo: hover voltage on all rotors, then a rotor-imbalance pulse on rotors 1
and 2 (front pair), which pitches the vehicle (paper section 5.3), then hover voltage again.
It answers every imu frame with a motor command stamped with that frame's stamp, and exits 0
after ``duration_s`` of sim time, printing a one-line summary.

Subscribes
    imu          sensor_msgs/Imu          drives the command timing
    odom         nav_msgs/Odometry        for the summary
Publishes
    motor_cmd    sensor_msgs/JointState   effort = voltage [V], rotors 1..4
Parameters
    hover_voltage_v     -1 = the hover trim of the vehicle preset
    pulse_start_s, pulse_duration_s, pulse_delta_v   the imbalance pulse on rotors 1 and 2
    duration_s          sim time after which the demo ends
"""
import math

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import euler_from_quat, motor_cmd_msg, stamp_to_ns
from quad_msgs_tools.params import declare_parameters, Param
from quad_msgs_tools.process import run_node, spin_until_stopped


class Done(Exception):
    """The profile has ended."""


PARAMS = [
    Param('hover_voltage_v', -1.0, 'Hover voltage (-1 = trim of the preset)', min=-1.0,
          max=12.0),
    Param('pulse_start_s', 2.0, 'Imbalance pulse start, sim time [s]', min=0.0),
    Param('pulse_duration_s', 0.1, 'Imbalance pulse length [s]', min=0.0, max=5.0),
    Param('pulse_delta_v', 0.5, 'Voltage added to rotors 1 and 2 [V]', min=-6.0, max=6.0),
    Param('duration_s', 4.0, 'Demo length, sim time [s]', min=0.1, max=600.0),
]


class OpenLoopDemo(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__('open_loop_demo', **node_kwargs)
        v = declare_parameters(self, PARAMS)
        self.cfg = v
        u_h = v['hover_voltage_v']
        if u_h < 0.0:
            from quad_plant.core.params import os4_params
            from quad_plant.core.trim import hover_trim
            u_h = hover_trim(os4_params()).voltage_v
        self.u_hover = u_h
        self.t0_ns = None
        self.last_odom = None
        self.max_pitch_deg = 0.0
        self.pub = self.create_publisher(JointState, topics.MOTOR_CMD, qos.COMMAND)
        self.create_subscription(Imu, topics.IMU, self._on_imu, qos.SENSOR)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, qos.SENSOR)
        self.finished = False

    def _on_odom(self, msg: Odometry) -> None:
        self.last_odom = msg

    def _on_imu(self, msg: Imu) -> None:
        t_ns = stamp_to_ns(msg.header.stamp)
        if self.t0_ns is None:
            self.t0_ns = t_ns
        t = (t_ns - self.t0_ns) * 1e-9
        c = self.cfg
        u = [self.u_hover] * 4
        if c['pulse_start_s'] <= t < c['pulse_start_s'] + c['pulse_duration_s']:
            u[0] += c['pulse_delta_v']
            u[1] += c['pulse_delta_v']
        self.pub.publish(motor_cmd_msg(msg.header.stamp, u))
        q = msg.orientation
        pitch = euler_from_quat((q.w, q.x, q.y, q.z))[1]
        self.max_pitch_deg = max(self.max_pitch_deg, abs(math.degrees(pitch)))
        if t >= c['duration_s']:
            p = self.last_odom.pose.pose.position if self.last_odom else None
            where = f'x {p.x:+.3f} m, y {p.y:+.3f} m, z {p.z:.3f} m' if p else 'no odom'
            print(f'open-loop demo: {t:.2f} s sim, hover {self.u_hover:.3f} V, pulse '
                  f'{c["pulse_delta_v"]:+.2f} V on rotors 1+2 for {c["pulse_duration_s"]:g} s; '
                  f'peak |pitch| {self.max_pitch_deg:.1f} deg; final {where}', flush=True)
            raise Done


NODE_CLASS = OpenLoopDemo


def main(args=None) -> int:
    def spin(node, executor):
        try:
            spin_until_stopped(executor)
        except Done:
            pass
    return run_node(OpenLoopDemo, args, spin=spin)


if __name__ == '__main__':
    raise SystemExit(main())
