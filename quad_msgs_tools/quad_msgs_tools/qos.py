"""Named QoS profiles of the topic contract (DESIGN.md).

- SENSOR: reliable, keep last 10 -- the plant's state must not be dropped silently.
- SENSOR_PUB: the same with a history of 100 on the publisher side, so a reader that falls
  behind for a moment (the recorder on a loaded machine) is served from the publisher's history
  instead of losing samples; control subscribers keep depth 10 and so never work off a backlog.
- COMMAND: reliable, keep last 10 -- motor/thrust/attitude commands and references.
- LATCHED: reliable, transient local, depth 1 -- state, mode, enable and planned_path topics:
  a late joiner sees the current value.
- CLOCK: reliable, keep last 1 -- /clock (a stale sim time is never worth delivering).
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
SENSOR_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                   reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
