"""The joystick node as a process: profile on sim time, keyboard through a pty, fake js device.

Each test starts one node (stopped by its PID in a finally) and a RosProbe on a private context.
"""
import os

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.event_handler import SubscriptionEventCallbacks
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy

from quad_msgs_tools import qos
from quad_msgs_tools.operator.joystick import JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, \
    pack_js_event
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe

MODULE = 'quad_msgs_tools.operator.joystick_node'
PARAMS_FILE = CONFIG_DIR / 'operator.yaml'


def _start(params, node_logs, ros_env, use_sim_time=False, name='joystick'):
    argv = node_argv(MODULE, params_files=[PARAMS_FILE], params=params,
                     use_sim_time=use_sim_time)
    return NodeProcess(argv, node_logs / f'{name}.log', env=ros_env).start()


def _warnings(diags):
    return [s.message for arr in diags for s in arr.status
            if s.level == DiagnosticStatus.WARN]


def _wait_joy_publisher(probe, proc, timeout_sec=15.0):
    ok = probe.spin_until(lambda: probe.node.count_publishers('/joy') > 0 or not proc.alive(),
                          timeout_sec)
    assert ok and proc.alive(), proc.output()


def test_profile_plays_on_sim_time_and_ends_neutral(tmp_path, node_logs, ros_env):
    profile = tmp_path / 'p.yaml'
    profile.write_text(
        'interpolation: step\nend: neutral\nduration_s: 3.0\nrows:\n'
        '  - {t: 0.0, axes: [0, 0, 0, 0]}\n'
        '  - {t: 1.0, axes: [0, 0.5, 0, 0]}\n'
        '  - {t: 2.0, axes: [-0.25, 0, 0.75, 0], buttons: [0, 0, 1, 0]}\n')
    proc = _start({'source': 'profile', 'profile_file': str(profile), 'rate_hz': 50.0,
                   'stale_timeout_s': 5.0}, node_logs, ros_env, use_sim_time=True)
    try:
        with RosProbe('joy_probe') as probe:
            joys: list = []
            matched = []      # the reader's matched-publisher count (QoS event): delivery is on
            probe.node.create_subscription(
                Joy, '/joy', joys.append, qos.COMMAND,
                event_callbacks=SubscriptionEventCallbacks(
                    matched=lambda st: matched.append(st.current_count)))
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            clock_pub = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
            _wait_joy_publisher(probe, proc)
            # the profile starts with the first clock: every /joy message from then on must
            # reach the probe (a publisher seen in the graph is not yet a matched one; a slow
            # clean-clone run lost the first second of the profile that way)
            assert probe.spin_until(lambda: matched and matched[-1] > 0, 15.0), proc.output()
            assert probe.wait_for_subscribers(clock_pub, 15.0)
            sim = {'t_ns': 50_000_000_000}       # the sim clock starts at 50 s

            def tick():                         # 4x real time: 20 ms of sim every 5 ms
                sim['t_ns'] += 20_000_000
                clock_pub.publish(Clock(clock=_stamp(sim['t_ns'])))
            probe.node.create_timer(0.005, tick)
            ended = probe.spin_until(
                lambda: any('profile ended' in m for m in _warnings(diags)), 20.0)
            probe.spin_for(0.3)
        assert ended, proc.output()
        assert proc.alive(), proc.output()
    finally:
        proc.stop()

    # in the order the node stamped them (sim time): the schedule is judged on the stamps, and
    # delivery order over DDS is not the publishing order once a reliable sample is resent
    # (seen once in a clean-clone run: a neutral sample stamped 54.48 s taken before 51.6 s)
    joys = sorted(joys, key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    t = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in joys]
    axes = [tuple(round(a, 6) for a in m.axes) for m in joys]
    buttons = [tuple(m.buttons) for m in joys]
    assert len(joys) > 100
    assert all(len(a) == 4 and len(b) == 4 for a, b in zip(axes, buttons))
    i1 = axes.index((0.0, 0.5, 0.0, 0.0))
    i2 = axes.index((-0.25, 0.0, 0.75, 0.0))
    i3 = next(i for i in range(i2, len(axes)) if axes[i] == (0.0, 0.0, 0.0, 0.0))
    assert all(a == (0.0,) * 4 for a in axes[:i1])              # neutral before the first row
    assert set(axes[i1:i2]) == {(0.0, 0.5, 0.0, 0.0)}
    assert buttons[i2] == (0, 0, 1, 0) and buttons[i1] == (0, 0, 0, 0)
    # Key frames at t0 + 1, 2, 3 s of sim time: each change shows first on a message stamped at
    # or after it, the message before carries the old value. Some t0 must satisfy all three
    # (exact, whatever ticks a loaded machine skipped); wall-clock playing at 4x would not.
    lo = max(t[i1 - 1] - 1.0, t[i2 - 1] - 2.0, t[i3 - 1] - 3.0)
    hi = min(t[i1] - 1.0, t[i2] - 2.0, t[i3] - 3.0)
    assert lo < hi + 1e-9, (t[i1 - 1], t[i1], t[i2 - 1], t[i2], t[i3 - 1], t[i3])
    # ... and pins t0: the window is no wider than the shortest gap around a change. (Not the
    # change-to-change spacing: a CI run saw 0.72 s between the first two, one change having
    # shown only on a message 0.28 s of sim time late, ticks skipped at 4x while the machine
    # was busy, and the schedule still exact.)
    assert hi - lo < 0.25, (lo, hi)
    # after the end: neutral, never the last deflection
    assert all(a == (0.0,) * 4 and b == (0,) * 4 for a, b in zip(axes[i3:], buttons[i3:]))
    # stamps are sim time, in steps of the 50 Hz rate
    assert t[0] > 50.0 and t[-1] < 200.0
    steps = sorted(b - a for a, b in zip(t[i1:i3], t[i1 + 1:i3]))
    assert steps[len(steps) // 2] == pytest.approx(0.02, abs=0.005)   # median: the 50 Hz rate


def _stamp(t_ns):
    from builtin_interfaces.msg import Time
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _t(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def test_keyboard_through_a_pty(node_logs, ros_env):
    # Timings are read from the node's own message stamps (its clock, the one key_hold_s runs
    # on), not from this process's wall clock: a loaded machine delays what the probe sees, not
    # what the node stamped. key_hold_s is 2 s so that "space centres before the hold" cannot
    # be confused with the hold unless the probe stalls for 2 s.
    master, slave = os.openpty()
    slave_name = os.ttyname(slave)
    hold_s = 2.0
    proc = _start({'source': 'keyboard', 'keyboard_tty': slave_name, 'key_hold_s': hold_s,
                   'button_hold_s': 0.3, 'key_deflection': 0.5}, node_logs, ros_env)
    os.close(slave)
    try:
        with RosProbe('kbd_probe') as probe:
            joys = probe.collect(Joy, '/joy', qos.COMMAND)
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            _wait_joy_publisher(probe, proc)
            assert probe.spin_until(lambda: len(joys) > 5, 10.0), proc.output()

            def seen(pred, timeout=10.0):
                """The first message after now that satisfies pred (None on timeout)."""
                start = len(joys)
                ok = probe.spin_until(lambda: any(pred(m) for m in joys[start:]), timeout)
                return next((m for m in joys[start:] if pred(m)), None) if ok else None

            os.write(master, b'w')
            assert seen(lambda m: tuple(m.axes) == (0.0, 0.5, 0.0, 0.0)), proc.output()
            os.write(master, b'D')        # upper case: full roll right, pitch still held
            assert seen(lambda m: tuple(m.axes) == (-1.0, 0.5, 0.0, 0.0))
            os.write(master, b'\x1b[A')   # arrow up: pitch forward, roll still held
            os.write(master, b't')
            assert seen(lambda m: m.buttons[0] == 1 and m.axes[1] == 0.5)
            os.write(master, b'qr')
            keyed = seen(lambda m: m.axes[2] == 0.5 and m.axes[3] == 0.5)
            assert keyed
            # no more keys: the sticks spring back to centre key_hold_s after the last key,
            # not before (stamps of the node's messages)
            back = seen(lambda m: all(a == 0.0 for a in m.axes) and m.buttons[0] == 0,
                        timeout=hold_s + 10.0)
            assert back, proc.output()
            assert _t(back) - _t(keyed) >= hold_s - 0.05, (_t(keyed), _t(back))
            between = [m for m in joys if _t(keyed) <= _t(m) < _t(back)]
            assert all(m.axes[2] == 0.5 and m.axes[3] == 0.5 for m in between)
            os.write(master, b'W')
            pushed = seen(lambda m: m.axes[1] == 1.0)
            assert pushed
            os.write(master, b' ')        # space centres at once, before key_hold_s
            centred = seen(lambda m: all(a == 0.0 for a in m.axes))
            assert centred
            assert _t(centred) - _t(pushed) < hold_s, (_t(pushed), _t(centred))
            os.write(master, b'A')
            assert seen(lambda m: m.axes[0] == 1.0)
            os.close(master)              # the terminal goes away: neutral + WARN, not frozen
            master = None
            assert probe.spin_until(lambda: any('keyboard lost' in w for w in _warnings(diags)),
                                    10.0), proc.output()
            n = len(joys)
            probe.spin_until(lambda: len(joys) > n + 10, 10.0)
            assert all(tuple(m.axes) == (0.0,) * 4 for m in joys[n:])
        assert proc.alive(), proc.output()
    finally:
        if master is not None:
            os.close(master)
        proc.stop()


def test_device_fifo_events_then_unplug(tmp_path, node_logs, ros_env):
    dev = tmp_path / 'js0'
    os.mkfifo(dev)
    writer = os.open(dev, os.O_RDWR | os.O_NONBLOCK)   # a writer before the node opens it
    proc = _start({'source': 'device', 'device': str(dev), 'deadzone': 0.0,
                   'reconnect_period_s': 0.2}, node_logs, ros_env)
    try:
        with RosProbe('dev_probe') as probe:
            joys = probe.collect(Joy, '/joy', qos.COMMAND)
            diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
            _wait_joy_publisher(probe, proc)
            init = b''.join(pack_js_event(0, 0, JS_EVENT_AXIS | JS_EVENT_INIT, i)
                            for i in range(6))
            init += b''.join(pack_js_event(0, 0, JS_EVENT_BUTTON | JS_EVENT_INIT, i)
                             for i in range(4))
            os.write(writer, init)
            # right stick: x (axis 3) half right, y (axis 4) full up; left stick x (0) left
            os.write(writer, pack_js_event(100, 16384, JS_EVENT_AXIS, 3)
                     + pack_js_event(101, -32767, JS_EVENT_AXIS, 4)
                     + pack_js_event(102, -32767, JS_EVENT_AXIS, 0)
                     + pack_js_event(103, 1, JS_EVENT_BUTTON, 2))
            want = (-0.5, 1.0, 1.0, 0.0)

            def deflected(m):
                return (all(abs(a - b) < 1e-3 for a, b in zip(m.axes, want))
                        and tuple(m.buttons) == (0, 0, 1, 0))
            assert probe.spin_until(lambda: any(deflected(m) for m in joys), 10.0), \
                proc.output()
            os.close(writer)           # unplugged: the device reads end-of-file / ENODEV
            writer = None
            os.unlink(dev)
            assert probe.spin_until(
                lambda: any('joystick device lost' in w for w in _warnings(diags)), 5.0), \
                proc.output()
            n = len(joys)
            probe.spin_until(lambda: len(joys) > n + 10, 3.0)
            assert len(joys) > n + 10
            assert all(tuple(m.axes) == (0.0,) * 4 and tuple(m.buttons) == (0,) * 4
                       for m in joys[n:])
            # the periodic status keeps saying WARN while the device is away
            k = len(diags)
            assert probe.spin_until(lambda: len(_warnings(diags[k:])) > 0, 3.0)
            # re-plug: the device node comes back (a new FIFO at the same path); the node
            # re-opens it within reconnect_period_s, says so, and the sticks move again
            os.mkfifo(dev)
            writer = os.open(dev, os.O_RDWR | os.O_NONBLOCK)
            k = len(diags)
            os.write(writer, init + pack_js_event(200, 32767, JS_EVENT_AXIS, 4))
            want = (0.0, -1.0, 0.0, 0.0)      # right stick y full down: pitch back

            def replugged(m):
                return all(abs(a - b) < 1e-3 for a, b in zip(m.axes, want))
            assert probe.spin_until(lambda: any(replugged(m) for m in joys[n:]), 10.0), \
                proc.output()
            assert probe.spin_until(lambda: any(
                'connected' in s.message and s.level == DiagnosticStatus.OK
                for a in diags[k:] for s in a.status), 10.0), proc.output()
            assert 'joystick source back' in proc.output()
        assert proc.alive(), proc.output()
    finally:
        if writer is not None:
            os.close(writer)
        proc.stop()
