"""plant_sim as a real process over DDS: the sim-time schedule at rtf 5, bad input, timeout,
clean exit. Wall-clock figures (achieved rtf, latency) are the benchmarks'."""
import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from sensor_msgs.msg import Imu, JointState

from node_common import stopped_cleanly

from quad_msgs_tools import qos
from quad_msgs_tools.convert import motor_cmd_msg, stamp_to_ns
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_plant.core.params import os4_params
from quad_plant.core.trim import hover_trim

U_HOVER = hover_trim(os4_params()).voltage_v
RTF = 5.0


def _plant(node_logs, ros_env, **params) -> NodeProcess:
    # airborne start: hold t = 0 until the test's responder answers, or the vehicle falls
    # (motors off) for as long as the responder takes to come up on a loaded machine
    base = {'initial.position_m': [0.0, 0.0, 2.0], 'initial.rotors_at_hover': True,
            'wait_for_first_command': True}
    base.update(params)
    argv = node_argv('quad_plant.plant_node', params_files=[CONFIG_DIR / 'plant.yaml'],
                     params=base, use_sim_time=False)
    return NodeProcess(argv, node_logs / 'plant_sim.log', env=ros_env).start()


def _trim_responder(probe, plant, voltages=None, topic='imu'):
    """Answer every imu (or odom) message with a motor command stamped with its stamp; returns
    once the plant subscribes to the commands (180 s: its start on a loaded machine)."""
    pub = probe.node.create_publisher(JointState, '/quad/motor_cmd', qos.COMMAND)
    state = {'u': [U_HOVER] * 4 if voltages is None else voltages, 'on': True}

    def on_state(msg):
        if state['on']:
            pub.publish(motor_cmd_msg(msg.header.stamp, state['u']))
    probe.node.create_subscription(Imu if topic == 'imu' else Odometry, f'/quad/{topic}',
                                   on_state, qos.SENSOR)
    assert probe.wait_for_subscribers(pub, 180.0), plant.output()
    return pub, state


def _diag_messages(diags) -> list[str]:
    return [s.message for arr in diags for s in arr.status]


def _plant_status(diags) -> list[dict]:
    """Every 'plant' health status seen so far, as a dict of its values (floats)."""
    out = []
    for arr in diags:
        for s in arr.status:
            if s.name.endswith('plant'):
                out.append({kv.key: float(kv.value) for kv in s.values
                            if kv.key not in ('hardware_id', 'vehicle', 'vehicle_hash')})
    return out


def test_rates_sim_time_and_hover(probe, node_logs, ros_env):
    """At the accelerated rtf the issue asked for (5): the publish schedule holds on sim time
    exactly, the plant never runs faster than asked, and the trim hovers. The achieved speed is a
    benchmark figure (docs/benchmarks.md), not asserted here: on a loaded machine the plant runs
    slower than asked, by design."""
    # the command timeout (sim time) is long here: at 5x a 40 ms stall of this probe would
    # otherwise cut the motors, and the test is about the schedule, not the timeout
    plant = _plant(node_logs, ros_env, real_time_factor=RTF, diagnostics_period_s=0.5,
                   command_timeout_s=10.0)
    with stopped_cleanly(plant, signal.SIGINT):
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        # the trim answered at 100 Hz keeps this probe light (no 2.5 kHz imu subscription here)
        _trim_responder(probe, plant, topic='odom')
        assert probe.spin_until(lambda: len(_plant_status(diags)) >= 2, 60.0), plant.output()
        first = _plant_status(diags)[-1]
        w0 = time.monotonic()
        # a readiness signal, not a wall window: wait until 6 s of sim time have passed
        assert probe.spin_until(lambda: _plant_status(diags)[-1]['sim_time_s']
                                >= first['sim_time_s'] + 6.0, 120.0), plant.output()
        wall = time.monotonic() - w0
        last = _plant_status(diags)[-1]
        sim = last['sim_time_s'] - first['sim_time_s']
        print(f'plant at rtf {RTF:g} requested: {sim / wall:.2f} achieved over {wall:.1f} s wall '
              f'(load-dependent; the benchmark owns this figure)')
        # never faster than asked (the pacing is absolute; load can only slow it down)
        assert sim / wall <= 1.05 * RTF, sim / wall
        assert 0.0 < last['achieved_rtf'] <= 1.02 * RTF, last['achieved_rtf']
        # the schedule on sim time: exactly 500 imu, 100 odom / rotor_state and 200 /clock per
        # simulated second (the counters include the tick of the report)
        for stream, hz in (('imu', 500.0), ('odom', 100.0), ('rotor_state', 100.0),
                           ('clock', 200.0)):
            n = last[f'{stream}_published'] - first[f'{stream}_published']
            assert n == pytest.approx(hz * sim, abs=1.0), (stream, n, sim)
        # every odom received is on the 10 ms grid of sim time, in order (t = 0 repeats while
        # the plant holds time for the first command)
        stamps = np.array([stamp_to_ns(m.header.stamp) for m in odom])
        assert np.all(stamps % 10_000_000 == 0) and np.all(np.diff(stamps[stamps > 0]) > 0)
        # trim voltages from the hover trim hold the altitude in open loop for a few seconds
        assert abs(odom[-1].pose.pose.position.z - 2.0) < 0.1, odom[-1].pose.pose.position.z
        assert plant.alive()


def test_bad_commands_refused_and_timeout_cuts_motors(probe, node_logs, ros_env):
    plant = _plant(node_logs, ros_env, real_time_factor=1.0, command_timeout_s=0.2)
    with stopped_cleanly(plant, signal.SIGTERM):
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
        rotor = probe.collect(JointState, '/quad/rotor_state', qos.SENSOR)
        pub, state = _trim_responder(probe, plant)
        assert probe.spin_until(lambda: len(odom) > 20, 30.0), plant.output()
        stamp = odom[-1].header.stamp
        bad = [
            JointState(name=['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'],
                       effort=[U_HOVER, math.nan, U_HOVER, U_HOVER]),
            JointState(name=['rotor_1', 'rotor_2', 'rotor_3'], effort=[U_HOVER] * 3),
            JointState(name=['rotor_1', 'rotor_2', 'rotor_3', 'prop_9'], effort=[U_HOVER] * 4),
            JointState(effort=[U_HOVER, U_HOVER, math.inf, U_HOVER]),
        ]
        for m in bad:
            m.header.stamp = stamp
            pub.publish(m)
        # all four counted; each kind of refusal named once (the NaN and the Inf one are one
        # kind: reports are throttled per kind so a flood does not flood /diagnostics)
        assert probe.spin_until(
            lambda: _plant_status(diags) and _plant_status(diags)[-1]['refused'] >= 4, 10.0), \
            _diag_messages(diags)
        assert _plant_status(diags)[-1]['refused'] == 4
        msgs = ' | '.join(_diag_messages(diags))
        assert 'NaN or Inf' in msgs and 'expected 4' in msgs and 'prop_9' in msgs
        # the node keeps publishing, and the bad commands were not applied (still hovering)
        n = len(odom)
        probe.spin_for(0.5)
        assert len(odom) > n + 20 and plant.alive()
        assert abs(odom[-1].pose.pose.position.z - 2.0) < 0.1
        # far outside what an ESC takes (50 V on a 12 V vehicle): refused and named
        pub.publish(motor_cmd_msg(odom[-1].header.stamp, [U_HOVER, U_HOVER, U_HOVER, 50.0]))
        assert probe.spin_until(lambda: any('outside' in s for s in _diag_messages(diags)),
                                10.0), _diag_messages(diags)
        # just beyond the limit (1.1 U_max): clamped to U_max and counted, not refused
        u_max = os4_params().u_max_v
        pub.publish(motor_cmd_msg(odom[-1].header.stamp, [U_HOVER, U_HOVER, U_HOVER,
                                                          1.1 * u_max]))
        # stop commanding: the timeout cuts the motors and says so
        state['on'] = False
        assert probe.spin_until(
            lambda: any('motors off' in s for s in _diag_messages(diags)), 10.0)
        probe.spin_for(1.0)
        speeds = np.array(rotor[-1].velocity)
        assert np.all(speeds < 0.5 * 202.9), speeds  # spinning down under back-EMF braking
        assert odom[-1].twist.twist.linear.z < -1.0 or odom[-1].pose.pose.position.z < 1.5
        assert probe.spin_until(lambda: any(
            kv.key == 'clamped' and int(kv.value) >= 1
            for arr in diags for s in arr.status for kv in s.values), 5.0)


def test_latency_reported(probe, node_logs, ros_env):
    plant = _plant(node_logs, ros_env, real_time_factor=1.0, diagnostics_period_s=0.5)
    try:
        diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        _trim_responder(probe, plant)

        def latency():
            for arr in reversed(diags):
                for s in arr.status:
                    vals = {kv.key: kv.value for kv in s.values}
                    if 'latency_p99_ms' in vals and int(vals['latency_samples']) > 100:
                        return float(vals['latency_p50_ms']), float(vals['latency_p99_ms'])
            return None
        assert probe.spin_until(lambda: latency() is not None, 20.0), plant.output()
        p50, p99 = latency()
        # measured and ordered; the figure itself (p99 ~2 ms quiet) is the benchmark's
        # (benchmarks/bench_graph.py, docs/benchmarks.md), not a wall-clock bound in a test
        assert 0.0 < p50 <= p99, (p50, p99)
    finally:
        plant.stop()


def test_bad_parameter_refused_at_start(node_logs, ros_env):
    plant = _plant(node_logs, ros_env, real_time_factor=-3.0)
    try:
        plant.proc.wait(timeout=30)
    finally:
        code = plant.stop()
    assert code != 0
    assert 'real_time_factor' in plant.output()
