"""recorder as a real process: every published message recorded byte-identical (both storages),
recorded QoS, /diagnostics counts, and a clean close (exit 0) on SIGINT and on SIGTERM."""
import json
import signal

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

from quad_msgs_tools import qos
from quad_msgs_tools.bag.common import JOURNAL_NAME
from quad_msgs_tools.node_process import node_argv, NodeProcess, wait_until
from quad_msgs_tools.probe import RosProbe

N_ODOM = 300
#: the test publishers keep every sample until the recorder acknowledges it: with the contract's
#: depth 10 a recorder descheduled for a few ms on a loaded machine would lose samples that were
#: overwritten in the publisher's history, and the byte-for-byte check would fail for no fault
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=N_ODOM + 10,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def recorder(bag, node_logs, ros_env, **params) -> NodeProcess:
    base = {'bag_path': str(bag), 'flush_period_s': 0.2, 'discovery_period_s': 0.2,
            'diagnostics_period_s': 0.3}
    base.update(params)
    argv = node_argv('quad_msgs_tools.bag.recorder_node', params=base, use_sim_time=False)
    return NodeProcess(argv, node_logs / f'recorder_{bag.name}.log', env=ros_env).start()


def journal_count(bag) -> int:
    try:
        lines = (bag / JOURNAL_NAME).read_text().splitlines()
    except FileNotFoundError:
        return -1
    flushes = [json.loads(x) for x in lines if '"flush"' in x]
    return flushes[-1]['count'] if flushes else 0


@pytest.mark.parametrize('storage,sig', [('mcap', signal.SIGINT), ('sqlite3', signal.SIGTERM)])
def test_record_byte_identical_and_clean_close(probe, node_logs, ros_env, tmp_path, storage,
                                               sig):
    bag = tmp_path / f'rec_{storage}'
    # a latched value published before the recorder exists must still be recorded
    pub_mode = probe.node.create_publisher(String, '/quad/mode', qos.LATCHED)
    mode_bytes = serialize_message(String(data='POSITION'))
    pub_mode.publish(mode_bytes)
    pub_odom = probe.node.create_publisher(Odometry, '/quad/odom', DEEP)
    diags = probe.collect(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
    # what DDS delivers (the serialized payload may be padded to 4 bytes) is what must be in
    # the bag, byte for byte: a raw subscription in the probe sees the same bytes
    # (a second participant: within one participant FastDDS hands over the unpadded buffer)
    listener = RosProbe('bag_record_listener')
    wire = {'/quad/odom': [], '/quad/mode': []}
    for topic, cls, prof in (('/quad/odom', Odometry, DEEP),
                             ('/quad/mode', String, qos.LATCHED)):
        listener.node.create_subscription(cls, topic, wire[topic].append, prof, raw=True)
    rec = recorder(bag, node_logs, ros_env, storage=storage)
    try:
        # the probe's own raw subscription is one; the recorder's is the second
        assert probe.wait_for_subscribers(pub_odom, 20.0, count=2), rec.output()
        sent = []
        for k in range(N_ODOM):
            m = Odometry()
            m.header.stamp.sec, m.header.stamp.nanosec = k, 1000 * k
            m.header.frame_id = 'world'
            m.pose.pose.position.x = 0.5 * k
            m.pose.pose.orientation.w = 1.0
            m.twist.twist.angular.z = -1e-3 * k
            data = serialize_message(m)
            pub_odom.publish(data)
            sent.append(data)
            probe.spin_for(0.001)
            listener.executor.spin_once(timeout_sec=0.001)

        assert listener.spin_until(lambda: len(wire['/quad/odom']) == N_ODOM
                                   and len(wire['/quad/mode']) == 1, 15.0), len(wire['/quad/odom'])
        assert probe.spin_until(lambda: journal_count(bag) >= N_ODOM + 1, 15.0), (
            journal_count(bag), rec.output())

        def diag_count():
            for arr in diags:
                for st in arr.status:
                    vals = {kv.key: kv.value for kv in st.values}
                    if 'recorder' in st.name and vals.get('count /quad/odom') == str(N_ODOM):
                        return True
            return False
        assert probe.spin_until(diag_count, 10.0), 'no recorder /diagnostics with the count'
        assert rec.alive()
    finally:
        code = rec.stop(sig)
        listener.close()
    assert code == 0, rec.output()
    assert (bag / 'metadata.yaml').exists() and not (bag / JOURNAL_NAME).exists()
    got: dict[str, list[bytes]] = {}
    with Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        for conn, _t, data in r.messages():
            got.setdefault(conn.topic, []).append(bytes(data))
    assert got['/quad/odom'] == [bytes(x) for x in wire['/quad/odom']]  # in order, byte for byte
    # the latched value reached the recorder as a late joiner's historical sample, which FastDDS
    # pads to 4 bytes (rosbag2 records the same bytes); the payload itself is unchanged
    assert len(got['/quad/mode']) == 1 and len(got['/quad/mode'][0]) % 4 == 0
    # and they are the messages sent (CDR prefix; only DDS alignment padding may follow)
    assert all(g[:len(s)] == s and not g[len(s):].strip(b'\0') for g, s in
               zip(got['/quad/odom'], sent)) and len(got['/quad/odom']) == N_ODOM
    m = got['/quad/mode'][0]
    assert m[:len(mode_bytes)] == mode_bytes and not m[len(mode_bytes):].strip(b'\0')
    assert len(m) - len(mode_bytes) < 4
    q_mode = conns['/quad/mode'].ext.offered_qos_profiles[0]
    q_odom = conns['/quad/odom'].ext.offered_qos_profiles[0]
    assert q_mode.durability == QosDurability.TRANSIENT_LOCAL
    assert q_odom.durability == QosDurability.VOLATILE
    assert q_odom.reliability == QosReliability.RELIABLE
    assert conns['/quad/odom'].msgtype == 'nav_msgs/msg/Odometry'
    log = rec.output()
    assert f'closed {bag}' in log and 'Traceback' not in log


def test_late_publisher_picked_up(probe, node_logs, ros_env, tmp_path):
    """A topic that appears after the recorder started is discovered and recorded."""
    bag = tmp_path / 'late'
    rec = recorder(bag, node_logs, ros_env, topics=['thrust_cmd', '/joy'])
    try:
        assert wait_until(lambda: journal_count(bag) >= 0, 20.0), rec.output()
        probe.spin_for(1.0)
        from geometry_msgs.msg import WrenchStamped
        pub = probe.node.create_publisher(WrenchStamped, '/quad/thrust_cmd', DEEP)
        assert probe.wait_for_subscribers(pub, 20.0), rec.output()
        for k in range(20):
            w = WrenchStamped()
            w.wrench.force.z = float(k)
            pub.publish(w)
            probe.spin_for(0.005)
        assert probe.spin_until(lambda: journal_count(bag) >= 20, 10.0), rec.output()
    finally:
        code = rec.stop(signal.SIGINT)
    assert code == 0, rec.output()
    with Reader(bag) as r:
        assert {c.topic: c.msgcount for c in r.connections} == {'/quad/thrust_cmd': 20}


def test_sim_time_stamps(probe, node_logs, ros_env, tmp_path):
    """Under use_sim_time the bag time is the /clock time at reception; a latched message that
    arrives before the first /clock is written with the first clock time, not at 0."""
    from rosgraph_msgs.msg import Clock
    bag = tmp_path / 'sim'
    pub_mode = probe.node.create_publisher(String, '/quad/mode', qos.LATCHED)
    pub_mode.publish(String(data='POSITION'))
    pub_clock = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
    pub_odom = probe.node.create_publisher(Odometry, '/quad/odom', DEEP)
    base = {'bag_path': str(bag), 'discovery_period_s': 0.2, 'topics': ['odom', 'mode']}
    argv = node_argv('quad_msgs_tools.bag.recorder_node', params=base, use_sim_time=True)
    rec = NodeProcess(argv, node_logs / 'recorder_sim.log', env=ros_env).start()
    t_sim = 1000 * 10**9
    try:
        assert probe.wait_for_subscribers(pub_odom, 20.0), rec.output()
        assert probe.wait_for_subscribers(pub_clock, 20.0), rec.output()
        probe.spin_for(0.5)  # the latched mode arrives while there is no clock yet
        for k in range(50):
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(t_sim + k * 10_000_000, 10**9)
            pub_clock.publish(c)
            probe.spin_for(0.005)
            pub_odom.publish(Odometry())
            probe.spin_for(0.005)
        assert probe.spin_until(lambda: journal_count(bag) >= 51, 15.0), rec.output()
    finally:
        code = rec.stop(signal.SIGTERM)
    assert code == 0, rec.output()
    with Reader(bag) as r:
        stamps = {}
        for conn, t, _ in r.messages():
            stamps.setdefault(conn.topic, []).append(t)
    assert len(stamps['/quad/odom']) == 50 and len(stamps['/quad/mode']) == 1
    assert t_sim <= stamps['/quad/mode'][0] <= t_sim + 10_000_000
    assert all(t_sim <= t <= t_sim + 500_000_000 for t in stamps['/quad/odom'])
    assert stamps['/quad/odom'] == sorted(stamps['/quad/odom'])
