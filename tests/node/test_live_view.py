"""live_view as a real process, read by a Foxglove protocol client (quad_msgs_tools.live.client).

- Flying: plant_sim + the three control layers fly to a position reference; the client receives
  the true pose (world -> base_link) equal to the plant's odom, the scene (vehicle with four
  rotors, trail, reference, planned_path) at the view rate (25 Hz; accepted: 60 %..110 % of it
  on this loaded 2-core machine, where the wall-clock timer slips), and the forwarded odom
  bytes unchanged and without gaps. A late client still gets the latched mode.
- Replay: the replayer plays a synthetic flight at 4x into live_view (no change to the
  replayer); the transforms are the bag's poses, and the scene rate stays at the view rate
  while odom is forwarded at 4 x 100 Hz.
- A busy port and a malformed bind address are refused at start (exit 2, the parameter named).
"""
import math
import re
import signal
import socket
import time

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from quad_msgs_tools import qos
from quad_msgs_tools.bag.record import jazzy_typestore
from quad_msgs_tools.bag.synth import SyntheticBag
from quad_msgs_tools.convert import pose_msg, stamp_to_ns
from quad_msgs_tools.live import layout as L
from quad_msgs_tools.live.client import FoxgloveClient
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess, wait_until
from quad_msgs_tools.probe import RosProbe

TARGET = (1.0, 0.5, 1.5, 0.0)
RATE_HZ = 25.0
SERVING = re.compile(r'serving (ws://127\.0\.0\.1:\d+)')


def _start(name, module, node_logs, ros_env, files=(), use_sim_time=True, **params):
    argv = node_argv(module, params_files=[CONFIG_DIR / f for f in files], params=params,
                     use_sim_time=use_sim_time)
    return NodeProcess(argv, node_logs / f'{name}.log', env=ros_env).start()


def _start_live_view(node_logs, ros_env, **params):
    lv = _start('live_view', 'quad_msgs_tools.live_view_node', node_logs, ros_env,
                ['live_view.yaml'], port=0, **params)
    assert wait_until(lambda: SERVING.search(lv.output()) or not lv.alive(), 60.0), lv.output()
    assert lv.alive(), lv.output()
    return lv, SERVING.search(lv.output()).group(1)


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process [s] (Linux /proc)."""
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    import os
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _ns(stamp) -> int:
    return int(stamp.seconds) * 1_000_000_000 + int(stamp.nanos)


def _in_window(msgs, w0, w1):
    return [m for m in msgs if w0 <= m[2] <= w1]


@pytest.fixture
def procs():
    started = []
    yield started
    codes = [p.stop(signal.SIGINT) for p in started]
    assert all(c == 0 for c in codes), [(p.argv[2], c, p.output()[-2000:])
                                        for p, c in zip(started, codes)]


def test_live_view_serves_the_flying_vehicle(procs, node_logs, ros_env):
    procs.append(_start('plant', 'quad_plant.plant_node', node_logs, ros_env, ['plant.yaml'],
                        use_sim_time=False, **{
                            'initial.position_m': [0.0, 0.0, 1.0],
                            'initial.rotors_at_hover': True, 'lockstep': True,
                            'wait_for_first_command': True, 'real_time_factor': 1.0}))
    for layer in ('angle', 'height', 'position'):
        procs.append(_start(layer, f'quad_control.{layer}_node', node_logs, ros_env,
                            ['control.yaml'], enabled_at_start=True))
    lv, url = _start_live_view(node_logs, ros_env)
    procs.append(lv)
    with RosProbe('live_probe') as probe, FoxgloveClient(url) as client:
        client.connect(timeout_s=20.0)
        odom_raw: list[bytes] = []
        probe.node.create_subscription(Odometry, '/quad/odom', odom_raw.append,
                                       qos.SENSOR_PUB, raw=True)
        ref = probe.node.create_publisher(PoseStamped, '/quad/position_ref', qos.COMMAND)
        mode = probe.node.create_publisher(String, '/quad/mode', qos.LATCHED)
        plan = probe.node.create_publisher(Path, '/quad/planned_path', qos.LATCHED)
        # height, position and live_view read position_ref
        # (a cold numba/design cache makes the layers configure for ~60 s on a loaded machine)
        assert probe.wait_for_subscribers(ref, 180.0, count=3), [p.output()[-800:] for p in procs]
        assert probe.spin_until(lambda: len(odom_raw) > 20, 60.0)
        first = deserialize_message(odom_raw[-1], Odometry)
        stamp = first.header.stamp
        path = Path()
        path.header.frame_id = 'world'
        path.poses = [pose_msg(stamp, 'world', x, y, z, 0.0)
                      for x, y, z in ((0, 0, 1), (1, 0, 1.5), (1, 0.5, 1.5))]
        plan.publish(path)
        mode.publish(String(data='POSITION:XY'))
        ref.publish(pose_msg(stamp, 'world', *TARGET))
        t_req = stamp_to_ns(stamp) * 1e-9
        w0 = time.monotonic() + 0.5
        cpu0 = None

        def sim_s():
            return stamp_to_ns(deserialize_message(odom_raw[-1], Odometry).header.stamp) * 1e-9
        assert probe.spin_until(lambda: time.monotonic() > w0, 5.0)
        cpu0, wall0 = _cpu_s(lv.pid), time.monotonic()
        assert probe.spin_until(lambda: sim_s() > t_req + 4.0, 60.0)
        w1 = time.monotonic()
        cpu = (_cpu_s(lv.pid) - cpu0) / (w1 - wall0)
        # a client that connects late still gets the latched mode (re-sent every second)
        with FoxgloveClient(url, want=lambda t: t == '/quad/mode') as late:
            late.connect(timeout_s=10.0)
            assert probe.spin_until(lambda: late.count('/quad/mode') > 0, 10.0)
            late_mode = late.decode('/quad/mode', late.received('/quad/mode')[-1][1]).data
        probe.spin_for(0.3)

    chans = client.topics()
    for name in ('/quad/live/scene', '/quad/live/tf', '/quad/odom', '/quad/motor_cmd',
                 '/quad/position_ref', '/diagnostics'):
        assert name in chans, sorted(chans)
    assert '/quad/imu' not in chans
    assert chans['/quad/live/scene']['schemaName'] == 'foxglove.SceneUpdate'
    assert chans['/quad/odom']['schemaName'] == 'nav_msgs/msg/Odometry'

    # rates over the moving window
    window = w1 - w0
    scene = _in_window(client.received('/quad/live/scene'), w0, w1)
    tf = _in_window(client.received('/quad/live/tf'), w0, w1)
    print(f'live_view: scene {len(scene) / window:.1f} Hz, tf {len(tf) / window:.1f} Hz, '
          f'odom forwarded {len(_in_window(client.received("/quad/odom"), w0, w1)) / window:.1f}'
          f' Hz over {window:.1f} s wall; live_view CPU {100 * cpu:.1f} % of a core')
    for n in (len(scene), len(tf)):
        assert 0.6 * RATE_HZ * window <= n <= 1.1 * RATE_HZ * window + 1, (n, window)

    # forwarded odom: the plant's bytes, in order, no gap, from the first message the probe got
    # too (the view's subscription can match the plant before the probe's: what the plant sent
    # before that, the probe never saw). The plant re-sends its held t = 0 state while it waits
    # for the first motor command: those samples are byte-identical, so the two sequences are
    # aligned on the first forwarded sample the probe got exactly once
    fwd = [m[1] for m in client.received('/quad/odom')]
    counts = {}
    for m in odom_raw:
        counts[m] = counts.get(m, 0) + 1
    fwd = fwd[next((i for i, m in enumerate(fwd) if counts.get(m) == 1), len(fwd)):]
    assert len(fwd) > 100
    k = odom_raw.index(fwd[0])
    assert fwd == odom_raw[k:k + len(fwd)]

    # the pose: every transform is a plant odom pose (same stamp, same numbers)
    odom_by_stamp = {}
    for data in fwd:
        m = deserialize_message(data, Odometry)
        p = m.pose.pose.position
        odom_by_stamp[stamp_to_ns(m.header.stamp)] = (p.x, p.y, p.z)
    poses = []
    for log_ns, data, _w in tf:
        (t,) = client.decode('/quad/live/tf', data).transforms
        assert (t.parent_frame_id, t.child_frame_id) == ('world', 'base_link')
        ns = _ns(t.timestamp)
        xyz = (t.translation.x, t.translation.y, t.translation.z)
        assert odom_by_stamp[ns] == pytest.approx(xyz, abs=1e-12)
        assert log_ns == ns
        poses.append(xyz)
    start, end = np.array(poses[0]), np.array(poses[-1])
    goal = np.array(TARGET[:3])
    assert np.linalg.norm(end - start) > 0.2, (start, end)         # it moved ...
    assert np.linalg.norm(goal - end) < np.linalg.norm(goal - start) - 0.2  # ... to the goal

    # the scene: the vehicle with four rotors, the trail ending at the vehicle, the reference
    last = client.decode('/quad/live/scene', scene[-1][1])
    ents = {e.id: e for e in last.entities}
    assert {'vehicle', 'reference', 'velocity'} <= set(ents)
    veh = ents['vehicle']
    assert veh.frame_id == 'base_link' and veh.frame_locked
    assert len(veh.cylinders) == 4
    assert veh.texts[-1].text == 'POSITION:XY'
    hubs = sorted((round(c.pose.position.x, 6), round(c.pose.position.y, 6))
                  for c in veh.cylinders)
    a = round(0.232 / math.sqrt(2), 6)
    assert hubs == [(-a, -a), (-a, a), (a, -a), (a, a)]
    # rotor discs coloured by motor voltage (not the grey of 'no motor_cmd')
    assert all(c.color.a >= 0.7 for c in veh.cylinders)
    sphere = ents['reference'].spheres[0].pose.position
    assert (sphere.x, sphere.y, sphere.z) == pytest.approx(TARGET[:3])
    # the trail comes in pieces ('trail/<k>', the newest re-sent each tick); put together from
    # the latest version of each, it is one line ending at the vehicle
    pieces = {}
    for _l, d, _w in scene:
        for e in client.decode('/quad/live/scene', d).entities:
            if e.id.startswith('trail/') and e.lines:
                pieces[int(e.id.split('/')[1])] = [(p.x, p.y, p.z) for p in e.lines[0].points]
    assert pieces and sorted(pieces) == list(range(min(pieces), max(pieces) + 1))
    for k in sorted(pieces)[:-1]:
        assert pieces[k][-1] == pieces[k + 1][0]      # the pieces join up
    trail = np.array([p for k in sorted(pieces) for p in pieces[k]])
    stamp_ns = _ns(veh.timestamp)
    assert len(trail) >= 5
    assert np.linalg.norm(trail[-1] - np.array(odom_by_stamp[stamp_ns])) < 0.05
    planned = [e for _l, d, _w in client.received('/quad/live/scene')
               for e in client.decode('/quad/live/scene', d).entities
               if e.id == 'planned_path' and e.lines]
    assert planned and len(planned[-1].lines[0].points) == 3
    # the mode: forwarded live, and re-sent to a late client
    modes = [client.decode('/quad/mode', d).data for _l, d, _w in client.received('/quad/mode')]
    assert 'POSITION:XY' in modes and late_mode == 'POSITION:XY'
    # server time is sim time
    assert client.server_times and abs(client.server_times[-1][0] * 1e-9 - sim_s()) < 1.0

    # every layout path on an advertised channel names real fields of its advertised type
    ts = jazzy_typestore()
    checked = 0
    for cfg in L.build_layout()['configById'].values():
        for s in cfg.get('paths', []):
            topic = L.topic_of(s['value'])
            if topic in chans and chans[topic]['encoding'] == 'cdr':
                L.resolve_path(s['value'], chans[topic]['schemaName'], ts)
                checked += 1
    assert checked >= 10


def test_replay_into_the_view(procs, node_logs, ros_env, tmp_path):
    """A recorded flight (synthetic) replayed at 4x: the view shows the bag's poses."""
    n, dt_ns, t0 = 300, 10_000_000, 1_000_000_000
    with SyntheticBag(tmp_path / 'bag') as b:
        b.string('mode', t0, 'TRAJECTORY')
        b.path('waypoints', t0, [(0, 0, 2), (3, 0, 2), (3, 1, 2)])
        for k in range(n):
            b.odom(t0 + k * dt_ns, (0.01 * k, 0.0, 2.0), vel_b=(1.0, 0.0, 0.0))
        bag_poses = {t: deserialize_message(d, Odometry).pose.pose.position
                     for t, d in b.raw['/quad/odom']}
    lv, url = _start_live_view(node_logs, ros_env)
    procs.append(lv)
    with FoxgloveClient(url) as client:
        client.connect(timeout_s=20.0)
        rep = _start('replayer', 'quad_msgs_tools.bag.replayer_node', node_logs, ros_env,
                     use_sim_time=False, bag=str(tmp_path / 'bag'), rate=4.0,
                     wait_for_subscribers_s=30.0,
                     # every topic the view must show: it subscribes to each as it appears
                     wait_topics=['odom', '/clock', 'waypoints', 'mode'])
        procs.append(rep)
        assert wait_until(lambda: not rep.alive(), 60.0), rep.output()
        assert wait_until(lambda: client.count('/quad/odom') >= n, 10.0), (
            client.count('/quad/odom'), lv.output()[-1500:])
        time.sleep(0.3)  # the view tick after the last message (25 Hz) has gone out
    odom = client.received('/quad/odom')
    assert len(odom) == n                       # every replayed message forwarded once
    span = odom[-1][2] - odom[0][2]
    assert span == pytest.approx((n - 1) * dt_ns * 1e-9 / 4.0, rel=0.3, abs=0.1)
    tf = client.received('/quad/live/tf')
    assert len(tf) >= 5
    for _log, data, _w in tf:
        (t,) = client.decode('/quad/live/tf', data).transforms
        assert t.translation.x == pytest.approx(bag_poses[_ns(t.timestamp)].x, abs=1e-12)
    last = client.decode('/quad/live/tf', tf[-1][1]).transforms[0]
    assert last.translation.x == pytest.approx(0.01 * (n - 1), abs=1e-9)
    # throttled: ~25 Hz of scenes while odom came at ~400 Hz
    scenes = client.received('/quad/live/scene')
    rate = (len(scenes) - 1) / max(scenes[-1][2] - scenes[0][2], 1e-3)
    assert rate <= 1.1 * RATE_HZ + 1, rate
    ents = [e for _l, d, _w in scenes for e in client.decode('/quad/live/scene', d).entities]
    wps = [e for e in ents if e.id == 'waypoints' and e.spheres]
    assert wps and [s.pose.position.x for s in wps[-1].spheres] == [0, 3, 3]
    assert [e for e in ents if e.id == 'vehicle'][-1].texts[-1].text == 'TRAJECTORY'
    # ready (for a graph runner's wait_ready) once the pose topic is subscribed; seen here on
    # the forwarded /diagnostics
    statuses = [st for _l, d, _w in client.received('/diagnostics')
                for st in client.decode('/diagnostics', d).status]
    assert any(st.name == '/quad/live_view: ready' for st in statuses), [
        st.name for st in statuses]


def test_bad_port_and_bind_address_are_refused(node_logs, ros_env):
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        busy = s.getsockname()[1]
        cases = [({'port': busy}, "parameter 'port'", 'in use'),
                 ({'host': 'not-an-address'}, "parameter 'host'", 'not an IP address')]
        for params, name, why in cases:
            p = _start('live_view_bad', 'quad_msgs_tools.live_view_node', node_logs, ros_env,
                       ['live_view.yaml'], **params)
            try:
                assert wait_until(lambda: not p.alive(), 60.0), p.output()
            finally:
                code = p.stop()
            assert code == 2, p.output()
            assert name in p.output() and why in p.output(), p.output()
