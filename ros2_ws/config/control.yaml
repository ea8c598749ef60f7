# Control layers 1-3 (quad_control). Gains are not here: each node derives them at start from
# the vehicle parameters (quad_control/core/design/; `python -m quad_control.core.design`).
# The flight envelope (envelope.x_min_m ... envelope.z_max_m) is not set here: one definition
# for the whole graph (quad_msgs_tools/core/flight_envelope.py), changed for a run in the graph
# file's `envelope:` block (ros2_ws/config/graph.yaml).
/**/angle_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false          # the executive enables the layers
    state_timeout_s: 0.05            # no imu for 50 ms (sim) -> safe level descent
    reference_timeout_s: 1.0
    max_attitude_ref_rad: 0.6        # refuse references tilting more than ~34 deg
    max_thrust_n: 0.0                # clamp thrust_cmd to 4 T(U_max) of the vehicle (0 = derived)
    safe_descent_thrust_fraction: 0.9
    rotor_scale_compensation: [0.0]  # [k1, k2, k3, k4] to compensate a known imbalance; [0.0] = off
/**/height_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false
    state_timeout_s: 0.1
    reference_timeout_s: 1000000.0   # position_ref is published on change only
    tilt_compensation: true
/**/position_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false
    state_timeout_s: 0.1
    reference_timeout_s: 1000000.0
