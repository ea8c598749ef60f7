# The live Foxglove view (quad_msgs_tools.live_view_node; docs/operator.md "Watching live").
# Open in Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765, then
# Layouts -> Import from file -> ros2_ws/config/foxglove_layout.json.
/**/live_view:
  ros__parameters:
    use_sim_time: true
    host: 127.0.0.1             # loopback; 0.0.0.0 serves every interface (with a warning)
    port: 8765                  # 0 = any free port (the log says which)
    scene_rate_hz: 25.0         # wall clock: the cost does not grow with the sim rate
    static_period_s: 1.0        # planned_path and waypoints re-sent for late viewers
    trail_length_s: 60.0
    trail_spacing_m: 0.03
    trail_max_points: 1000
    forward_topics: ['']        # [''] = the default set (quad_msgs_tools/live/channels.py)
    sampled_topics: ['']        # [''] = [motor_cmd] (500 Hz, forwarded at the view rate)
    pose_topics: [ground_truth/odom, odom]
    queue_depth: 50
    discovery_period_s: 1.0
    diagnostics_period_s: 1.0
