"""A recorder killed with SIGKILL mid-flight: `quad-bag recover` rebuilds a valid bag that has
every message up to at most ~1 s before the kill (both storages)."""
import os
import signal
import subprocess
import sys
import time

from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

from quad_msgs_tools.bag.common import JOURNAL_NAME
from quad_msgs_tools.node_process import node_argv, NodeProcess

RATE_HZ = 100.0
MAX_LOSS_S = 1.0


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_then_recover_loses_at_most_1s(probe, node_logs, ros_env, tmp_path, storage):
    bag = tmp_path / f'killed_{storage}'
    argv = node_argv('quad_msgs_tools.bag.recorder_node', use_sim_time=False,
                     params={'bag_path': str(bag), 'storage': storage,
                             'discovery_period_s': 0.2})  # default flush period (0.5 s)
    rec = NodeProcess(argv, node_logs / f'recorder_{storage}.log', env=ros_env).start()
    # a deep publisher history: on a loaded machine a KEEP_LAST 10 writer overwrites unacked
    # samples (a DDS loss, not the recorder's); this test is about what the kill loses
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = probe.node.create_publisher(Odometry, '/quad/odom', deep)
    sent_at: list[float] = []
    try:
        assert probe.wait_for_subscribers(pub, 20.0), rec.output()
        t0 = time.monotonic()
        k = 0
        kill_at = None
        while time.monotonic() - t0 < 4.0:  # 4 s of 100 Hz, SIGKILL at 3 s
            m = Odometry()
            m.pose.pose.position.x = float(k)
            pub.publish(m)
            sent_at.append(time.monotonic())
            k += 1
            if kill_at is None and time.monotonic() - t0 >= 3.0:
                os.kill(rec.pid, signal.SIGKILL)
                kill_at = time.monotonic()
            probe.spin_until(lambda: time.monotonic() >= t0 + k / RATE_HZ, 1.0)
        rec.proc.wait(timeout=10)
    finally:
        rec.stop(signal.SIGINT)
    assert rec.proc.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists() and (bag / JOURNAL_NAME).exists()

    p = subprocess.run([sys.executable, '-m', 'quad_msgs_tools.bag.cli', '-q', 'recover',
                        str(bag)], capture_output=True, text=True, timeout=60, env=ros_env)
    assert p.returncode == 0, p.stderr
    assert (bag / 'metadata.yaml').exists()
    p = subprocess.run([sys.executable, '-m', 'quad_msgs_tools.bag.cli', '-q', 'info', str(bag)],
                       capture_output=True, text=True, timeout=60, env=ros_env)
    assert p.returncode == 0, p.stderr  # every message readable

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == '/quad/odom']
        seqs = [int(r.deserialize(d, c.msgtype).pose.pose.position.x)
                for c, _t, d in r.messages(connections=conns)]
    assert seqs, 'nothing recovered'
    assert seqs == list(range(seqs[0], seqs[-1] + 1)), 'a gap inside the recovered span'
    assert seqs[0] == 0, 'the first messages were lost'
    lost_s = kill_at - sent_at[seqs[-1]]
    print(f'{storage}: recovered {len(seqs)} of {sum(t <= kill_at for t in sent_at)} '
          f'published before the kill; lost the last {lost_s:.3f} s')
    assert lost_s <= MAX_LOSS_S, f'lost {lost_s:.3f} s before the kill'
