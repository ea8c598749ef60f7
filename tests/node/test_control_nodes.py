"""Layers 1-3 as real processes against plant_sim, compared with the in-process batch runner.

Tolerances (stated in docs/control.md): the graph reaches the requested position within 5 cm;
its final position matches the batch runner's within 5 cm and its xy settling time (into a
5 cm ball for good) within 15 % + 0.2 s. The residue comes from DDS delivery of the 100 Hz outer
loops (odom -> thrust/attitude takes one message hop the batch runner does not have).
"""
import math
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, QuaternionStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, String

from node_common import start_node

from quad_msgs_tools import qos
from quad_msgs_tools.convert import ns_to_stamp, pose_msg, quat_to_msg, stamp_to_ns
from quad_msgs_tools.probe import RosProbe

TARGET = (1.0, 0.5, 1.5, 0.0)
RUN_S = 12.0


@pytest.fixture
def graph(node_logs, ros_env):
    procs = []

    def start(plant=True, enabled=True, **plant_params):
        if plant:
            pp = {'initial.position_m': [0.0, 0.0, 1.0], 'initial.rotors_at_hover': True,
                  'lockstep': True, 'wait_for_first_command': True, 'real_time_factor': 1.0}
            pp.update(plant_params)
            procs.append(start_node('plant', 'quad_plant.plant_node', node_logs, ros_env,
                                    ['plant.yaml'], **pp))
        for layer in ('angle', 'height', 'position'):
            procs.append(start_node(layer, f'quad_control.{layer}_node', node_logs, ros_env,
                                    ['control.yaml'], enabled_at_start=enabled))
        return procs
    yield start
    codes = [p.stop(signal.SIGINT) for p in procs]
    assert all(c == 0 for c in codes), [(p.argv[2], c, p.output()[-2000:])
                                        for p, c in zip(procs, codes)]


def _settling_time(t, xy, target_xy, tol=0.05):
    err = np.hypot(xy[:, 0] - target_xy[0], xy[:, 1] - target_xy[1])
    outside = np.nonzero(err > tol)[0]
    return t[0] if len(outside) == 0 else t[min(outside[-1] + 1, len(t) - 1)]


def _batch_reference():
    from quad_control.core.batch import BatchRunner
    from quad_plant.core.params import os4_params
    r = BatchRunner(os4_params(), initial_position_m=(0.0, 0.0, 1.0), rotors_at_hover=True)
    r.set_position_ref(*TARGET)
    r.run(RUN_S)
    log = r.log()
    return log.t_s, log.position_m


def test_graph_reaches_reference_and_matches_batch(graph):
    # lockstep as a readiness signal: the plant waits up to 1 s (not 20 ms) for the angle
    # layer's answer to each imu frame, so a loaded machine slows the run instead of letting
    # the plant fly on stale commands (the comparison with the batch runner assumes lockstep)
    procs = graph(lockstep_timeout_s=1.0)
    with RosProbe('control_probe') as probe:
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        states = probe.collect(String, '/quad/height/state', qos.LATCHED)
        pub = probe.node.create_publisher(PoseStamped, '/quad/position_ref', qos.COMMAND)
        assert probe.wait_for_subscribers(pub, 180.0, count=2), [p.output() for p in procs]
        assert probe.spin_until(lambda: len(odom) > 20, 60.0), [p.output() for p in procs]
        t_req = stamp_to_ns(odom[-1].header.stamp) * 1e-9
        pub.publish(pose_msg(odom[-1].header.stamp, 'world', *TARGET))
        assert probe.spin_until(
            lambda: stamp_to_ns(odom[-1].header.stamp) * 1e-9 > t_req + RUN_S, 120.0)
    t = np.array([stamp_to_ns(m.header.stamp) * 1e-9 for m in odom]) - t_req
    p = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                  for m in odom])
    keep = (t >= 0.0) & (t <= RUN_S)
    t, p = t[keep], p[keep]
    final = p[-1]
    assert np.linalg.norm(final - np.array(TARGET[:3])) < 0.05, final
    assert 'HOVER' in [s.data for s in states]
    tb, pb = _batch_reference()
    assert np.linalg.norm(final - pb[-1]) < 0.05, (final, pb[-1])
    ts_graph = _settling_time(t, p[:, :2], TARGET[:2])
    ts_batch = _settling_time(tb, pb[:, :2], TARGET[:2])
    assert abs(ts_graph - ts_batch) < 0.15 * ts_batch + 0.2, (ts_graph, ts_batch)


def test_disabled_layers_publish_nothing_and_bad_refs_refused(graph):
    procs = graph(enabled=False)
    with RosProbe('control_probe2') as probe:
        motor = probe.collect(JointState, '/quad/motor_cmd', qos.COMMAND)
        thrust = probe.collect(WrenchStamped, '/quad/thrust_cmd', qos.COMMAND)
        att = probe.collect(QuaternionStamped, '/quad/attitude_cmd', qos.COMMAND)
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        pub = probe.node.create_publisher(PoseStamped, '/quad/position_ref', qos.COMMAND)
        en = {layer: probe.node.create_publisher(Bool, f'/quad/{layer}/enable', qos.LATCHED)
              for layer in ('angle', 'height', 'position')}
        assert probe.wait_for_subscribers(pub, 180.0, count=2), [p.output() for p in procs]
        # the plant holds t = 0 and publishes the initial state; nobody answers
        assert probe.spin_until(lambda: len(odom) > 5, 60.0)
        probe.spin_for(1.0)
        assert not motor and not thrust and not att
        # enable: commands flow and the vehicle holds its position
        for p in en.values():
            p.publish(Bool(data=True))
        assert probe.spin_until(lambda: len(motor) > 100 and len(thrust) > 10 and len(att) > 10,
                                60.0), [p.output()[-1500:] for p in procs]
        stamp = odom[-1].header.stamp
        bad = [pose_msg(stamp, 'world', math.nan, 0.0, 1.0, 0.0),
               pose_msg(stamp, 'world', 0.0, 0.0, 50.0, 0.0),
               pose_msg(stamp, 'world', 99.0, 0.0, 1.0, 0.0)]
        for m in bad:
            pub.publish(m)
        msgs = lambda: [(s.name, s.message) for a in diags for s in a.status  # noqa
                        if 'refused' in s.message]

        def named_by_both():
            # both layers that take position_ref name each kind of refusal (repeats of one
            # kind within 0.5 s are folded into one report: a flood must not flood)
            return all(any(node in n and word in m for n, m in msgs())
                       for node in ('height_controller', 'position_controller')
                       for word in ('NaN', 'envelope'))
        assert probe.spin_until(named_by_both, 20.0), msgs()
        probe.spin_for(2.0)
        pos = odom[-1].pose.pose.position
        assert abs(pos.x) < 0.05 and abs(pos.y) < 0.05 and abs(pos.z - 1.0) < 0.05, pos
        # disable again: silence
        for p in en.values():
            p.publish(Bool(data=False))
        probe.spin_for(1.0)
        n = len(motor), len(thrust), len(att)
        probe.spin_for(0.5)
        assert (len(motor), len(thrust), len(att)) == n


def test_stale_imu_gives_safe_descent(node_logs, ros_env):
    """No plant: the probe owns /clock and sends a few imu frames, then stops them."""
    angle = start_node('angle', 'quad_control.angle_node', node_logs, ros_env, ['control.yaml'],
                       enabled_at_start=True, state_timeout_s=0.05)
    try:
        with RosProbe('stale_probe') as probe:
            motor = probe.collect(JointState, '/quad/motor_cmd', qos.COMMAND)
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            clock = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
            imu = probe.node.create_publisher(Imu, '/quad/imu', qos.SENSOR)
            assert probe.wait_for_subscribers(imu, 60.0), angle.output()
            assert probe.wait_for_subscribers(clock, 10.0)
            t_ns = 1_000_000_000
            # 0.1 s of healthy frames at 500 Hz of sim time, each sent once the layer answered
            # the one before (its motor_cmd carries the frame's stamp): a layer descheduled on a
            # busy machine (seen beside two CPU burners: its EventsExecutor silent for 2 s, then
            # the watchdog's fallback) would otherwise find only the last 10 frames queued
            for _ in range(50):
                t_ns += 2_000_000
                clock.publish(Clock(clock=ns_to_stamp(t_ns)))
                m = Imu()
                m.header.stamp = ns_to_stamp(t_ns)
                m.orientation = quat_to_msg((1.0, 0.0, 0.0, 0.0))
                imu.publish(m)
                assert probe.spin_until(lambda t=t_ns: any(
                    stamp_to_ns(c.header.stamp) == t for c in motor[-5:]), 30.0), \
                    (t_ns, angle.output())
            assert len(motor) >= 50
            healthy = np.array(motor[-1].effort)
            for _ in range(100):  # the clock runs on, the imu has stopped
                t_ns += 2_000_000
                clock.publish(Clock(clock=ns_to_stamp(t_ns)))
                probe.spin_for(0.004)
            assert probe.spin_until(lambda: any(
                'safe level descent' in s.message for a in diags for s in a.status), 10.0)
            safe = np.array(motor[-1].effort)
            # reduced collective, level: all four equal and below the hover voltage
            assert np.ptp(safe) < 1e-6 and np.all(safe < healthy.mean() - 0.05), (safe, healthy)
    finally:
        code = angle.stop()
    assert code == 0, angle.output()
