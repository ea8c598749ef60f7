"""Faults in the running graph (issue 10): nodes killed, frozen, restarted, impersonated, fuzzed.

One graph for the module (quad_msgs_tools.fault_graph: the default graph's processes and
bring-up, the scenario player left out, the plant airborne at 3 m, real time, lockstep); the
tests run in file order and each leaves the vehicle hovering under full control for the next.

Stated tolerances:
- a flight node in use is found lost within 100 ms of sim time (the executive's report, against
  the probe's sim time at the kill; the wall-time figures are in benchmarks/bench_faults.py);
- no crash: never at the ground faster than 1 m/s, tilt below 30 deg;
- the angle layer killed with the standby running: altitude loss < 0.1 m, no ESC time-out, the
  standby in command within 30 ms (sim) of the primary's last command;
- a restarted node rejoins without an uncommanded climb (< 0.05 m above where it rejoined);
- the executive restarted mid-air: within 0.3 m, and never a disable;
- fuzz: every node alive, the vehicle within 0.3 m of its hover height, each input's refusal or
  its publisher's rejection on /diagnostics;
- foreign publishers of angle/enable and attitude_cmd: reported (naming them) and ignored.
"""
import math
import time

from geometry_msgs.msg import PoseStamped, QuaternionStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import pytest
from sensor_msgs.msg import Imu, JointState, Joy
from std_msgs.msg import Bool

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import ns_to_stamp
from quad_msgs_tools.fault_graph import bag_diagnostics, FaultGraph

HOVER_Z = 3.0
DETECT_SIM_S = 0.1
ERROR, OK = 2, 0        # DiagnosticStatus levels, as the probe stores them (ints)
FUZZ_FRAME = 'fuzz'      # the probe ignores odom in this frame (its own fuzz)


@pytest.fixture(scope='module')
def g(tmp_path_factory):
    fg = FaultGraph(tmp_path_factory.mktemp('faults'), hover_z_m=HOVER_Z)
    try:
        fg.start()
        yield fg
    finally:
        notes = fg.close()
        print('fault graph stopped', notes)


@pytest.fixture(autouse=True)
def _restart_the_dead(g):
    """After each test, every graph node that is not running is started again: a test that
    fails half-way (before its own restart) must not leave the next tests without, e.g., the
    primary angle layer (a take-off is then refused and every later test fails with it)."""
    yield
    if g.closed:                  # the last test stops the graph on purpose
        return
    for name, ok in g.alive().items():
        if not ok:
            g.restart(name)


def _safe(g, t0, t1=math.inf):
    rows = g.window(t0, t1)
    assert rows, 'no odom in the window'
    crash = [r for r in rows if r[3] <= 0.01 and r[4] < -1.0]
    assert not crash, f'hit the ground at {crash[0][4]:.2f} m/s'
    tilt = max(math.degrees(max(abs(r[5]), abs(r[6]))) for r in rows)
    assert tilt < 30.0, f'tilt {tilt:.1f} deg'


def _z_range(g, t0, t1=math.inf):
    z = [r[3] for r in g.window(t0, t1)]
    return min(z), max(z)


def _latency(g, node, t_kill_sim, after_wall):
    assert g.spin_until(lambda: g.losses(node, after_wall), timeout_s=30.0), \
        f'{node} never reported lost'
    d = g.losses(node, after_wall)[0]
    return float(d.values['t_s']) - t_kill_sim, d


def _back(g, node, after_wall, timeout_s=60.0):
    ok = g.spin_until(lambda: g.find_diag(
        lambda d: d.name.endswith('executive: supervision') and d.values.get('node') == node
        and 'is back' in d.message, after_wall), timeout_s)
    assert ok, f'{node} never reported back'


def _wait_mode(g, label, after_wall, timeout_s=60.0):
    ok = g.spin_until(lambda: any(w >= after_wall and m == label for w, _, m in g.modes),
                      timeout_s)
    assert ok, f'mode {label} never seen (last {g.mode})'
    return next(s for w, s, m in g.modes if w >= after_wall and m == label)


def _goto(g, x, y, z, timeout_s=120.0):
    pub = g.publisher(PoseStamped, topics.GOAL_POSE, qos.COMMAND)
    from quad_msgs_tools.convert import pose_msg
    t = time.monotonic()
    pub.publish(pose_msg(ns_to_stamp(int(g.sim_s * 1e9)), topics.WORLD_FRAME, x, y, z, 0.0))
    _wait_mode(g, 'POSITION:DONE', t, timeout_s)
    g.wait_sim(1.0)
    g.drop_publisher(pub)


# ------------------------------------------------------------------------------- the start
def test_starts_airborne_in_position_hold(g):
    """The executive starts with the vehicle in the air: POSITION:HOLD, never LANDED, never a
    disable; the hover holds 3 m."""
    assert g.modes[0][2] == 'POSITION:HOLD', g.modes[:3]
    assert all(not m.startswith('LANDED') for _, _, m in g.modes)
    assert all(v for _, _, v in g.enables), g.enables
    g.wait_sim(1.0)
    lo, hi = _z_range(g, g.sim_s - 1.0)
    assert abs(lo - HOVER_Z) < 0.1 and abs(hi - HOVER_Z) < 0.1, (lo, hi)


# ------------------------------------------------------------------------- the angle layer
def test_standby_takes_over_when_the_angle_layer_dies(g):
    z0 = g.z
    t_sim, t_wall = g.kill('angle_controller')
    g.wait_sim(3.0)
    took = g.find_diag(lambda d: d.name.endswith('angle_controller_standby: standby') and
                       'takes command' in d.message, t_wall)
    assert took, 'the standby never took command'
    assert float(took[0].values['gap_sim_s']) <= 0.03, took[0].values
    lo, _ = _z_range(g, t_sim)
    assert z0 - lo < 0.1, f'lost {z0 - lo:.3f} m'
    assert not g.find_diag(lambda d: 'motor_cmd timeout' in d.message, t_wall)
    # the standby answers before the executive's limit; on a loaded machine the executive may
    # still see a short gap (a WARN report), never a confirmed loss (FAILSAFE)
    assert not [d for d in g.losses('angle', t_wall) if d.values.get('confirmed')], \
        'the angle layer was confirmed lost'
    assert not any(m.startswith('FAILSAFE') for w, _, m in g.modes if w >= t_wall)
    assert g.mode.startswith('POSITION'), g.mode
    _safe(g, t_sim)
    # the primary comes back: the standby steps back
    t_back = time.monotonic()
    g.restart('angle_controller')
    assert g.spin_until(lambda: g.find_diag(
        lambda d: d.name.endswith('angle_controller_standby: standby') and
        'commands again' in d.message, t_back), 30.0)
    g.wait_sim(2.0)
    lo, hi = _z_range(g, t_sim)
    assert z0 - lo < 0.1 and hi - z0 < 0.1, (z0, lo, hi)


# ---------------------------------------------------------------------- the position layer
def test_position_layer_lost_is_a_level_hold_then_rejoins(g):
    x0, y0 = g.track[-1][1:3]
    t_sim, t_wall = g.kill('position_controller')
    lat, d = _latency(g, 'position', t_sim, t_wall)
    assert lat <= DETECT_SIM_S, f'detected after {lat * 1e3:.0f} ms of sim time'
    assert d.values.get('response') == 'level_hold'
    _wait_mode(g, 'POSITION:DEGRADED', t_wall, 10.0)
    g.wait_sim(2.0)
    rows = g.window(t_sim)
    assert max(abs(r[3] - HOVER_Z) for r in rows) < 0.1
    assert max(math.hypot(r[1] - x0, r[2] - y0) for r in rows) < 0.25
    _safe(g, t_sim)
    t_back = time.monotonic()
    g.restart('position_controller')
    _back(g, 'position', t_back)
    t_hold = _wait_mode(g, 'POSITION:HOLD', t_back, 30.0)
    g.wait_sim(2.0)
    rows = g.window(t_hold)
    assert max(r[3] for r in rows) - rows[0][3] < 0.05, 'uncommanded climb'
    assert max(math.hypot(r[1] - rows[0][1], r[2] - rows[0][2]) for r in rows) < 0.1


# -------------------------------------------------------------------- the navigation layer
def test_navigation_lost_in_fly_by_wire_holds_the_position(g):
    ok, why = g.call(topics.SRV_SET_MODE_FLY_BY_WIRE)
    assert ok, why
    joy = g.publisher(Joy, topics.JOY, qos.COMMAND)
    axes = [0.0, 0.5, 0.0, 0.0]                     # half pitch stick: forward

    def stick():
        m = Joy()
        m.axes = list(axes)
        m.buttons = [0, 0, 0, 0]
        joy.publish(m)
    timer = g.probe.node.create_timer(0.02, stick)
    try:
        g.wait_sim(1.5)
        assert g.mode.startswith('FLY_BY_WIRE'), g.mode
        t_sim, t_wall = g.kill('navigation')
        lat, d = _latency(g, 'navigation', t_sim, t_wall)
        assert lat <= DETECT_SIM_S, f'detected after {lat * 1e3:.0f} ms of sim time'
        assert d.values.get('response') == 'hold_position'
        axes[1] = 0.0                                # the pilot lets go
        t_hold = _wait_mode(g, 'POSITION:NAVIGATION_LOST', t_wall, 10.0)
        g.wait_sim(4.0)
    finally:
        g.probe.node.destroy_timer(timer)
        g.drop_publisher(joy)
    rows = g.window(g.sim_s - 1.0)
    assert max(math.hypot(r[1] - rows[-1][1], r[2] - rows[-1][2]) for r in rows) < 0.05
    _safe(g, t_hold - 1.0)
    t_back = time.monotonic()
    g.restart('navigation')
    _back(g, 'navigation', t_back)
    _wait_mode(g, 'POSITION:HOLD', t_back, 30.0)
    _goto(g, 0.0, 0.0, HOVER_Z)


# ------------------------------------------------------------------------ the looping node
def test_looping_node_killed_while_not_in_use_is_reported(g):
    t_sim, t_wall = g.kill('looping')
    ok = g.spin_until(lambda: g.losses('looping', t_wall), 15.0)
    assert ok, 'the dead looping node was never reported'
    assert g.losses('looping', t_wall)[0].values.get('response') == 'report'
    assert g.mode.startswith('POSITION'), g.mode
    t_back = time.monotonic()
    g.restart('looping')
    _back(g, 'looping', t_back)
    _safe(g, t_sim)


# ------------------------------------------------------------------------ the height layer
def test_height_layer_lost_is_a_controlled_descent(g):
    t_sim, t_wall = g.kill('height_controller')
    lat, d = _latency(g, 'height', t_sim, t_wall)
    assert lat <= DETECT_SIM_S, f'detected after {lat * 1e3:.0f} ms of sim time'
    assert d.values.get('response') == 'descent_collective'
    _wait_mode(g, 'LANDING:HEIGHT_LOST', t_wall, 10.0)
    _wait_mode(g, 'LANDED', t_wall, 120.0)
    _safe(g, t_sim)
    assert g.z < 0.05
    t_back = time.monotonic()
    g.restart('height_controller')
    _back(g, 'height', t_back)
    ok, why = g.call(topics.SRV_TAKEOFF)
    assert ok, why
    t_up = _wait_mode(g, 'POSITION:HOLD', t_back, 120.0)
    g.wait_sim(1.0)
    assert max(r[3] for r in g.window(t_up)) < 1.3, 'the take-off overshot'
    _goto(g, 0.0, 0.0, HOVER_Z)


# ------------------------------------------------------------------------------ the executive
def test_executive_restarted_mid_air_holds_the_vehicle(g):
    z0 = g.z
    n_enables = len(g.enables)
    t_sim, t_wall = g.kill('executive')
    g.wait_sim(2.0)                  # the layers fly on their last enables and references
    g.restart('executive')
    _wait_mode(g, 'POSITION:HOLD', t_wall, 30.0)
    g.wait_sim(2.0)
    assert all(v for _, _, v in g.enables[n_enables:]), 'a disable was published'
    lo, hi = _z_range(g, t_sim)
    assert z0 - lo < 0.3 and hi - z0 < 0.3, (z0, lo, hi)
    _safe(g, t_sim)


# --------------------------------------------------------------------------------- freezes
@pytest.mark.parametrize('node', ['angle_controller', 'position_controller', 'navigation',
                                  'looping'])
def test_a_frozen_node_for_one_second(g, node):
    z0 = g.z
    t_sim, t_wall = g.freeze(node, 1.0)
    g.wait_sim(3.0)
    assert all(g.alive().values()), g.alive()
    if node == 'position_controller':
        lat, _ = _latency(g, 'position', t_sim, t_wall)
        assert lat <= DETECT_SIM_S, f'detected after {lat * 1e3:.0f} ms of sim time'
        _back(g, 'position', t_wall)
    assert g.spin_until(lambda: g.mode in ('POSITION:HOLD', 'POSITION:DONE'), 30.0), g.mode
    lo, hi = _z_range(g, t_sim)
    assert z0 - lo < 0.15 and hi - z0 < 0.15, (z0, lo, hi)
    _safe(g, t_sim)
    g.wait_sim(1.0)


# ------------------------------------------------------------------------------------- fuzz
def _set(msg, path, value):
    *head, last = path.split('.')
    obj = msg
    for name in head:
        obj = getattr(obj, name)
    setattr(obj, last, value)


def _one_field(msg_type, path):
    """``maker(value)``: a maker of a fresh ``msg_type`` with the field at ``path`` (dotted) set
    to ``value``, the rest left at its defaults."""
    def maker(value):
        def make():
            m = msg_type()
            _set(m, path, value)
            return m
        return make
    return maker


def _odom_like(g, **fields):
    """A plausible odom (hovering at 3 m, now) with ``fields`` set ('pose.pose.position.x':
    value); frame 'fuzz' so that the probe does not take it for the vehicle's."""
    m = Odometry()
    m.header.stamp = ns_to_stamp(int(g.sim_s * 1e9))
    m.header.frame_id = FUZZ_FRAME
    m.pose.pose.position.z = HOVER_Z
    m.pose.pose.orientation.w = 1.0
    for path, value in fields.items():
        _set(m, path, value)
    return m


def _fuzz_messages(g):
    """Per input topic: (type, qos, a list of makers of bad messages, what must be reported)."""
    nan, inf, big = math.nan, math.inf, 1e308

    def odom(**kw):
        return lambda: _odom_like(g, **kw)

    def far_odom():
        m = _odom_like(g)
        m.header.stamp = ns_to_stamp(int((g.sim_s + 1e6) * 1e9))
        return m

    def imu(w=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), dt=0.0):
        def make():
            m = Imu()
            m.header.stamp = ns_to_stamp(max(0, int((g.sim_s + dt) * 1e9)))
            m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = q
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w
            return m
        return make

    def motor(names, effort):
        def make():
            m = JointState(name=list(names), effort=list(effort))
            m.header.stamp = ns_to_stamp(int(g.sim_s * 1e9))
            return m
        return make

    def att(q):
        def make():
            m = QuaternionStamped()
            m.quaternion.w, m.quaternion.x, m.quaternion.y, m.quaternion.z = q
            return m
        return make

    thrust = _one_field(WrenchStamped, 'wrench.force.z')

    def pose(x, y, z, frame=topics.WORLD_FRAME, qw=1.0):
        def make():
            m = PoseStamped()
            m.header.frame_id = frame
            m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
            m.pose.orientation.w = qw
            return m
        return make

    def path(n, bad=False):
        def build():
            m = Path()
            m.header.frame_id = topics.WORLD_FRAME
            for i in range(n):
                p = PoseStamped()
                p.pose.position.x = nan if bad and i == 1 else float(i % 5)
                p.pose.position.z = HOVER_Z
                p.pose.orientation.w = 1.0
                m.poses.append(p)
            return m
        msg = build()             # built once: a probe building 5000 poses per send is slow
        return lambda: msg

    twist = _one_field(TwistStamped, 'twist.linear.x')

    def joy(axes, buttons):
        def make():
            return Joy(axes=list(axes), buttons=list(buttons))
        return make
    rotor = ['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4']
    return {
        topics.ODOM: (Odometry, qos.SENSOR, [
            odom(**{'pose.pose.position.x': nan}), odom(**{'twist.twist.linear.z': inf}),
            odom(**{'pose.pose.position.x': big}), odom(**{'pose.pose.orientation.w': 2.0}),
            far_odom], 'odom refused'),
        topics.IMU: (Imu, qos.SENSOR, [
            imu(w=(nan, 0.0, 0.0)), imu(w=(big, 0.0, 0.0)), imu(q=(0.0, 0.0, 0.0, 0.0)),
            imu(q=(1.0, 1.0, 0.0, 0.0)), imu(dt=-1e5)], 'imu refused'),
        topics.MOTOR_CMD: (JointState, qos.COMMAND, [
            motor(rotor, [nan] * 4), motor(rotor[:3], [1.0] * 3), motor(['a', 'b', 'c', 'd'],
                                                                         [1.0] * 4),
            motor(rotor, [big] * 4)], 'motor_cmd'),
        topics.ATTITUDE_CMD: (QuaternionStamped, qos.COMMAND, [
            att((nan, 0.0, 0.0, 0.0)), att((0.0, 0.0, 0.0, 0.0)), att((0.7, 0.7, 0.0, 0.0))],
            'attitude_cmd'),
        topics.THRUST_CMD: (WrenchStamped, qos.COMMAND, [thrust(nan), thrust(-5.0),
                                                         thrust(big)], 'thrust_cmd'),
        topics.POSITION_REF: (PoseStamped, qos.COMMAND, [
            pose(nan, 0.0, 3.0), pose(big, 0.0, 3.0), pose(0.0, 0.0, 3.0, qw=2.0)],
            'position_ref'),
        topics.VELOCITY_REF: (TwistStamped, qos.COMMAND, [twist(nan), twist(inf)],
                              'velocity_ref'),
        topics.GOAL_POSE: (PoseStamped, qos.COMMAND, [
            pose(nan, 0.0, 3.0), pose(big, 0.0, 3.0), pose(1.0, 0.0, 3.0, frame='map'),
            pose(0.0, 0.0, -50.0)], 'goal_pose refused'),
        topics.WAYPOINTS: (Path, qos.COMMAND, [path(5000), path(5, bad=True)],
                           'waypoints refused'),
        topics.JOY: (Joy, qos.COMMAND, [joy([3.4e38, 0, 0, 0], [0, 0, 0, 0]),
                                        joy([nan, 0, 0, 0], [-1, -1, -1, -1])], '/joy refused'),
    }


@pytest.mark.parametrize('topic', [topics.ODOM, topics.IMU, topics.MOTOR_CMD,
                                   topics.ATTITUDE_CMD, topics.THRUST_CMD, topics.POSITION_REF,
                                   topics.VELOCITY_REF, topics.GOAL_POSE, topics.WAYPOINTS,
                                   topics.JOY])
def test_fuzzed_input_is_refused_and_the_vehicle_flies_on(g, topic):
    msg_type, profile, makers, reported = _fuzz_messages(g)[topic]
    rate_hz = 50.0 if topic == topics.WAYPOINTS else 500.0
    t_sim, t_wall = g.sim_s, time.monotonic()     # before the publisher: it is judged at once
    pub = g.publisher(msg_type, topic, profile)
    sent = [0]

    def fire():
        pub.publish(makers[sent[0] % len(makers)]())
        sent[0] += 1
    timer = g.probe.node.create_timer(1.0 / rate_hz, fire)
    try:
        g.wait_sim(2.0)
    finally:
        g.probe.node.destroy_timer(timer)
        g.drop_publisher(pub)
    g.wait_sim(1.0)
    assert sent[0] > 50, sent[0]
    assert all(g.alive().values()), g.alive()
    seen = g.find_diag(lambda d: reported in d.message and
                       (d.level == ERROR or 'refused' in d.message), t_wall)
    assert seen, f'no refusal of {topic} on /diagnostics ({sent[0]} sent)'
    lo, hi = _z_range(g, t_sim)
    assert abs(lo - HOVER_Z) < 0.3 and abs(hi - HOVER_Z) < 0.3, (lo, hi)
    assert g.mode.startswith('POSITION'), g.mode
    _safe(g, t_sim)


# ------------------------------------------------------------------------- foreign publishers
def test_foreign_enable_and_attitude_publishers_are_reported_and_ignored(g):
    t_wall, t_sim = time.monotonic(), g.sim_s
    off = g.publisher(Bool, topics.enable_topic('angle'), qos.LATCHED)
    off.publish(Bool(data=False))
    tilt = g.publisher(QuaternionStamped, topics.ATTITUDE_CMD, qos.COMMAND)
    roll20 = QuaternionStamped()
    roll20.header.frame_id = topics.WORLD_FRAME
    roll20.quaternion.w = math.cos(math.radians(10.0))      # a 20 deg roll
    roll20.quaternion.x = math.sin(math.radians(10.0))
    timer = g.probe.node.create_timer(0.01, lambda: tilt.publish(roll20))
    try:
        g.wait_sim(2.0)
    finally:
        g.probe.node.destroy_timer(timer)
    for topic in (topics.enable_topic('angle'), topics.ATTITUDE_CMD):
        rep = g.find_diag(lambda d, topic=topic: d.level == ERROR and
                          d.name.endswith('angle_controller: integrity') and
                          d.values.get('topic', '').endswith(topic), t_wall)
        assert rep, f'the foreign {topic} publisher was not reported'
        assert 'fault_probe' in rep[0].values.get('foreign', ''), rep[0].values
    rows = g.window(t_sim)
    assert max(abs(r[3] - HOVER_Z) for r in rows) < 0.1
    assert max(math.degrees(abs(r[5])) for r in rows) < 5.0, 'the foreign attitude was flown'
    g.drop_publisher(off)
    g.drop_publisher(tilt)
    assert g.spin_until(lambda: g.find_diag(
        lambda d: d.name.endswith('angle_controller: integrity') and 'trusted' in d.message
        and d.level == OK, t_wall), 15.0)
    assert g.mode.startswith('POSITION'), g.mode
    _safe(g, t_sim)


# --------------------------------------------------------- the height layer frozen; the end
def test_height_layer_frozen_lands_safely(g):
    # frozen until the executive has confirmed the loss (0.5 s of sim time after detecting
    # it): a fixed 1 s wall freeze ended before that on a loaded machine (sim slower than real
    # time), the stream resumed, and the executive rightly went back to HOLD
    t0 = time.monotonic()
    t_sim, t_wall = g.freeze_until('height_controller', lambda: any(
        d.values.get('confirmed') for d in g.losses('height', t0)), 60.0)
    lat, _ = _latency(g, 'height', t_sim, t_wall)
    assert lat <= DETECT_SIM_S, f'detected after {lat * 1e3:.0f} ms of sim time'
    _wait_mode(g, 'LANDED', t_wall, 120.0)
    assert all(g.alive().values()), g.alive()
    _safe(g, t_sim)


def test_the_simulator_killed_is_reported_and_the_bag_holds_every_fault(g):
    _, t_wall = g.kill('plant_sim')
    ok = g.spin_until(lambda: g.find_diag(
        lambda d: d.name.endswith('executive: supervision') and 'simulator' in d.message,
        t_wall), 15.0)
    assert ok, 'the executive did not report the lost simulator'
    g.close()
    recorded = bag_diagnostics(g.run_dir / 'bag')
    msgs = [m for _, m, _ in recorded]
    assert any('takes command' in m for m in msgs), 'the standby takeover is not in the bag'
    for node in ('position', 'navigation', 'height', 'looping'):
        assert any(v.get('node') == node and 'lost' in m for _, m, v in recorded), node
