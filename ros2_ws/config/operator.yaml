# Operator interface parameters (quad_msgs_tools.operator): joystick, waypoints, goal, scenario.
# Used as: python -m quad_msgs_tools.operator.<x>_node --ros-args -r __ns:=/quad \
#              --params-file ros2_ws/config/operator.yaml [-p name:=value ...]
# Keys use /** so they match under any namespace. Doubles are written with a decimal point.
#
# Joy layout published on /joy (docs/operator.md), the same for every source:
#   axes[0] roll     +1 = stick left   -> fly left   (+y body)
#   axes[1] pitch    +1 = stick fwd    -> fly forward (+x body)
#   axes[2] yaw      +1 = stick left   -> turn left (CCW, +yaw)
#   axes[3] throttle +1 = stick up     -> climb (spring-centred: 0 holds the height)
#   buttons: [0] takeoff, [1] land, [2] flip, [3] mode (fly-by-wire <-> position)
# The navigation layer's joystick mapping must use these indices.

# The flight envelope (envelope.x_min_m ... envelope.z_max_m) is not set here: one definition
# for the whole graph (quad_msgs_tools/core/flight_envelope.py), changed for a run in the graph
# file's `envelope:` block (ros2_ws/config/graph.yaml).
/**/joystick:
  ros__parameters:
    use_sim_time: true
    source: keyboard            # device | keyboard | profile
    rate_hz: 50.0
    frame_id: joy
    # device: the kernel joystick API, scaled as the ROS joy driver (left/up positive)
    device: /dev/input/js0
    deadzone: 0.05
    device_axis_map: [3, 4, 0, 1]        # Xbox/PS pads, "mode 2": right stick roll/pitch,
    device_axis_scale: [1.0, 1.0, 1.0, 1.0]  # left stick yaw/throttle
    device_button_map: [0, 1, 2, 3]      # A/cross take-off, B/circle land, X/square flip, Y mode
    reconnect_period_s: 1.0
    # keyboard (w/s pitch, a/d roll, q/e yaw, r/f throttle, space centre, t/l/x/m buttons)
    keyboard_tty: ''
    key_deflection: 0.5
    key_hold_s: 0.6
    button_hold_s: 0.3
    # profile
    profile_file: ''
    stale_timeout_s: 1.0
    diagnostics_period_s: 1.0

/**/waypoints:
  ros__parameters:
    use_sim_time: true
    max_points: 100
    min_spacing_m: 0.01
    wait_for_subscriber_s: 10.0
    frame_id: world

/**/goal:
  ros__parameters:
    use_sim_time: true
    wait_for_subscriber_s: 10.0
    frame_id: world

/**/scenario:
  ros__parameters:
    use_sim_time: true
    scenario_file: ''
    max_points: 100
    min_spacing_m: 0.01
    service_timeout_s: 10.0
    response_timeout_s: 10.0
    topic_timeout_s: 10.0
    plan_timeout_s: 5.0
    clock_timeout_s: 30.0
    tick_hz: 50.0
    joy_rate_hz: 50.0
