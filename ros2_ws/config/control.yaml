# Control layers 1-3 (quad_control). Gains are not here: each node derives them at start from
# the vehicle parameters (quad_control/core/design.py; `python -m quad_control.core.design`).
/**/angle_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false          # the executive enables the layers
    state_timeout_s: 0.05            # no imu for 50 ms (sim) -> safe level descent
    reference_timeout_s: 1.0
    max_attitude_ref_rad: 0.6        # refuse references tilting more than ~34 deg
    max_thrust_n: 40.0
    safe_descent_thrust_fraction: 0.9
    rotor_scale_compensation: [0.0]  # [k1, k2, k3, k4] to compensate a known imbalance; [0.0] = off
/**/height_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false
    state_timeout_s: 0.1
    reference_timeout_s: 1000000.0   # position_ref is published on change only
    envelope.xy_max_m: 10.0
    envelope.z_min_m: 0.0
    envelope.z_max_m: 10.0
    tilt_compensation: true
/**/position_controller:
  ros__parameters:
    use_sim_time: true
    enabled_at_start: false
    state_timeout_s: 0.1
    reference_timeout_s: 1000000.0
    envelope.xy_max_m: 10.0
    envelope.z_min_m: 0.0
    envelope.z_max_m: 10.0
