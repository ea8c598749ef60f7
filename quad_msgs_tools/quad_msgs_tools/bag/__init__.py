"""Bag tools: record, replay, recover and analyse rosbag2 bags with rosbags (no ros2 CLI).

- ``record.BagWriter``: crash-safe rosbag2 writer (periodic chunk flush/commit + a journal).
- ``recover``: turn what a killed recorder left on disk into a valid bag again.
- ``replay``: the playback schedule (rate, offset, loop, topic filter, the re-drive preset).
- ``load``: bag -> ``Flight`` (numpy arrays per topic), ``bag_info``, ``read_raw``;
  ``metrics``: Flight -> typed flight metrics; ``report``: their text tables (no rclpy).
- ``recorder_node``/``replayer_node``: the rclpy nodes; ``cli``: the ``quad-bag`` command.
"""
