"""Named QoS profiles of the topic contract (DESIGN.md).

- SENSOR: reliable, keep last 10 -- the plant's state must not be dropped silently.
- SENSOR_PUB: the publishers of the 500/100 Hz streams (imu, odom, rotor_state, motor_cmd,
  thrust_cmd, attitude_cmd): a history of 100, so a reader that falls behind for a moment (the
  recorder on a loaded machine) is served from the publisher's history instead of losing
  samples (control subscribers keep depth 10 and so never work off a backlog); and liveness:
  an offered deadline of 100 ms (>= every stream's period) and AUTOMATIC liveliness with a 1 s
  lease, so a supervising subscriber is told when a stream stops or its writer dies.
- SUPERVISION: the supervising subscriptions (the executive's of motor_cmd, thrust_cmd,
  attitude_cmd; the standby angle layer's of motor_cmd): requests that deadline and lease and
  gets the deadline-missed and liveliness-changed events. Control subscribers request neither
  (SENSOR, COMMAND), so a publisher without a deadline (a replayed old bag, a test probe) still
  reaches them.
- COMMAND: reliable, keep last 10 -- motor/thrust/attitude commands and references.
- LATCHED: reliable, transient local, depth 1 -- state, mode, enable and planned_path topics:
  a late joiner sees the current value.
- CLOCK: reliable, keep last 1 -- /clock (a stale sim time is never worth delivering).
- OBSERVER: reliable, keep last 1000 -- a reader that watches a stream without acting on it (a
  test probe, an analysis tool): a depth-10 reader descheduled for 70 ms on a loaded machine
  loses 100 Hz samples at rtf 2 that the writer did send; it never works off a backlog it
  acts on, so it may keep every sample.
- INTEGRATOR: reliable, keep last 100 -- a reader that integrates every sample of a stream (the
  state estimator's IMU and sensors: a lost IMU sample is a lost increment of the attitude):
  0.2 s of a 500 Hz stream rides out a descheduled reader, and the filter works off the
  backlog in stamp order.
"""
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

#: offered / requested deadline of the streams, and the writers' liveliness lease
STREAM_DEADLINE = Duration(seconds=0.1)
LIVELINESS_LEASE = Duration(seconds=1.0)

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
SENSOR_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, deadline=STREAM_DEADLINE,
                        liveliness=LivelinessPolicy.AUTOMATIC,
                        liveliness_lease_duration=LIVELINESS_LEASE)
SUPERVISION = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, deadline=STREAM_DEADLINE,
                         liveliness=LivelinessPolicy.AUTOMATIC,
                         liveliness_lease_duration=LIVELINESS_LEASE)
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                   reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
OBSERVER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
INTEGRATOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
