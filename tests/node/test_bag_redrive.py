"""Re-drive: a recorded flight replayed into fresh control nodes makes them recompute its commands.

Phase 1 flies plant_sim + the three control layers on a position request (a 0.4 m climb: the
height automaton goes through CHANGE, SETTLE and HOVER) and records it; the layers start
disabled and are enabled once the recorder records every topic, so the bag holds the flight
from t = 0 (the plant holds time until the first motor command) and the re-drive replays the
same enables. Phase 2 starts fresh
control layers and the replayer with ``redrive:=true`` (state and references only, /clock from
the bag) and records what the layers publish. The height layer is a deterministic function of
the odom stream and the reference, so its recomputed thrust_cmd, paired with the recorded one by
header stamp (= the odom stamp it was computed from), must be the recorded one: the replayer
plays the state and the reference at their senders' header stamps (replay.py, ``order``), so the
reference reaches the re-driven layers between the same two odom samples as in flight, not a few
ticks later as its receive time at the recorder would place it; and it waits after each odom
until the height layer has answered it (``lockstep_on``), so a stalled process on
a loaded machine cannot hand the layers a backlog whose callbacks run out of order (seen before:
the replayer 0.4 s late at the start, CHANGE entered 16 ticks late, 0.49 N of integrator offset);
and it skips the odom samples the flown layers never answered (``skip_unanswered``: a depth-10
subscription may drop samples under load, and the flown integrator never saw those). One run
under load still showed a constant 0.13 N offset before that option existed; whether a skipped
sample caused it was not pinned down (the runs since agree to 0.0 mN). Asserted over the whole flight,
CHANGE included: median and 95th percentile of the difference < 1 mN (measured: 0.0 mN at
every one of 552 pairs; a layer that outputs the hover feed-forward, is fed
the wrong state, or gets the reference late would be off by tenths of a newton), and most
commands have a twin (a control subscriber has depth 10 by design, so on a loaded machine either
run may skip an odom sample).
"""
import signal

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from quad_msgs_tools import qos
from quad_msgs_tools.bag.load import load_flight
from quad_msgs_tools.convert import pose_msg, stamp_to_ns
from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess, wait_until
from quad_msgs_tools.probe import RosProbe

FLY_S = 6.0


LAYERS = ('angle', 'height', 'position')
#: what the recorder must be recording before sim time starts (the layers start disabled and
#: are enabled by the test, so the whole flight from t = 0 is in the bag, and the re-drive
#: replays the same enables at the same time)
RECORDED = ('/quad/odom', '/quad/imu', '/quad/thrust_cmd', '/quad/attitude_cmd',
            '/quad/motor_cmd', '/quad/position_ref', '/quad/angle/enable',
            '/quad/height/enable', '/quad/position/enable')


def _layers(node_logs, ros_env, tag):
    return [NodeProcess(node_argv(f'quad_control.{layer}_node',
                                  params_files=[CONFIG_DIR / 'control.yaml'],
                                  params={'enabled_at_start': False}),
                        node_logs / f'{tag}_{layer}.log', env=ros_env).start()
            for layer in LAYERS]


def _recorder(node_logs, ros_env, tag, bag):
    return NodeProcess(node_argv('quad_msgs_tools.bag.recorder_node',
                                 params={'bag_path': str(bag), 'discovery_period_s': 0.2}),
                       node_logs / f'{tag}_recorder.log', env=ros_env).start()


def _stop(procs):
    return [p.stop(signal.SIGINT) for p in procs]


def test_redrive_recomputes_the_recorded_commands(tmp_path, node_logs, ros_env):
    bag1, bag2 = tmp_path / 'flown', tmp_path / 'redriven'
    plant = NodeProcess(node_argv(
        'quad_plant.plant_node', params_files=[CONFIG_DIR / 'plant.yaml'], use_sim_time=False,
        params={'initial.position_m': [0.0, 0.0, 1.0], 'initial.rotors_at_hover': True,
                'lockstep': True, 'wait_for_first_command': True,
                # lockstep as a readiness signal (the angle layer's answer), not a 20 ms deadline
                'lockstep_timeout_s': 1.0}),
        node_logs / 'plant.log', env=ros_env)
    procs = [_recorder(node_logs, ros_env, 'fly', bag1), plant.start(),
             *_layers(node_logs, ros_env, 'fly')]
    try:
        with RosProbe('redrive_fly') as probe:
            odom = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
            pub = probe.node.create_publisher(PoseStamped, '/quad/position_ref', qos.COMMAND)
            enables = [probe.node.create_publisher(Bool, f'/quad/{layer}/enable', qos.LATCHED)
                       for layer in LAYERS]
            # both outer layers and the recorder listen to position_ref
            assert probe.wait_for_subscribers(pub, 90.0, count=3), [p.output() for p in procs]
            # the plant holds t = 0 (no motor command yet): once the recorder records every
            # topic, enable the layers; their first motor command starts sim time
            rec = procs[0]
            assert probe.spin_until(lambda: all(f'recording {t} [' in rec.output()
                                                for t in RECORDED), 90.0), rec.output()
            for e in enables:
                e.publish(Bool(data=True))
            assert probe.spin_until(
                lambda: odom and stamp_to_ns(odom[-1].header.stamp) > 300_000_000, 60.0)
            t0 = stamp_to_ns(odom[-1].header.stamp) * 1e-9
            pub.publish(pose_msg(odom[-1].header.stamp, 'world', 0.5, 0.3, 1.4, 0.0))
            assert probe.spin_until(
                lambda: stamp_to_ns(odom[-1].header.stamp) * 1e-9 > t0 + FLY_S, 90.0)
    finally:
        codes = _stop(procs)  # the recorder first: it was started first
    assert codes[0] == 0, procs[0].output()

    replayer = NodeProcess(node_argv('quad_msgs_tools.bag.replayer_node', use_sim_time=False,
                                     params={'bag': str(bag1), 'redrive': True,
                                             'wait_for_subscribers_s': 60.0,
                                             # height + position layers and the recorder
                                             'wait_topics': ['position_ref', 'odom'],
                                             'min_subscribers': 3,
                                             # each odom waits for the layers' answers to it
                                             'lockstep_on': 'odom',
                                             # (the height layer: its thrust is what
                                             # is compared; each layer skips its own samples)
                                             'lockstep_answers': ['thrust_cmd'],
                                             # ... and only the odom the flown one answered
                                             'skip_unanswered': True}),
                           node_logs / 'replayer.log', env=ros_env)
    procs = [_recorder(node_logs, ros_env, 'redrive', bag2), *_layers(node_logs, ros_env, 'rd')]
    try:
        # the replayer's subscriber wait is satisfied by the recorder alone: start it only once
        # every layer has said it is ready
        # ('layer ready' here; a managed layer logs 'active' once configured and activated)
        assert wait_until(lambda: all('layer ready' in p.output() or ': active' in p.output()
                                      for p in procs[1:]), 120.0), [p.output() for p in procs]
        procs.append(replayer.start())
        replayer.proc.wait(timeout=180)
    finally:
        codes = _stop(procs)
    assert replayer.proc.returncode == 0, replayer.output()
    assert 'lockstep on /quad/odom' in replayer.output(), replayer.output()
    print([ln for ln in replayer.output().splitlines() if 'lockstep on' in ln][-1])
    assert codes[0] == 0, procs[0].output()

    flown, redriven = load_flight(bag1), load_flight(bag2)
    # Series.t is seconds since each bag's own start: back to absolute (header) sim time
    t1 = flown.thrust_cmd.t + flown.start_ns * 1e-9
    t2 = redriven.thrust_cmd.t + redriven.start_ns * 1e-9
    f1, f2 = flown.thrust_cmd['f'], redriven.thrust_cmd['f']
    assert len(t1) > 300 and len(t2) > 0.8 * len(t1), (len(t1), len(t2))
    # pair by stamp (both are the stamps of the odom messages they were computed from)
    idx = np.searchsorted(t1, t2)
    ok = (idx < len(t1)) & (np.abs(t1[np.minimum(idx, len(t1) - 1)] - t2) < 1e-5)
    assert ok.sum() > 200 and ok.sum() > 0.5 * len(t1), (ok.sum(), len(t1), len(t2))
    diff = np.abs(f1[idx[ok]] - f2[ok])
    print(f'{len(t1)} flown and {len(t2)} re-driven thrust commands recorded')
    print(f're-drive thrust difference over {len(diff)} pairs: median {np.median(diff) * 1e3:.3f} '
          f'mN, p95 {np.percentile(diff, 95) * 1e3:.3f} mN, max {diff.max() * 1e3:.1f} mN')
    # the whole flight, the climb (CHANGE) included
    assert np.median(diff) < 1e-3, (np.median(diff), np.percentile(diff, 95), diff.max())
    assert np.percentile(diff, 95) < 1e-3, np.percentile(diff, 95)
    # and the re-driven layers also produced attitude and motor commands from the replay
    assert len(redriven.attitude_cmd.t) > 0.8 * len(flown.attitude_cmd.t)
    assert len(redriven.motor_cmd.t) > 0.5 * len(flown.motor_cmd.t)
