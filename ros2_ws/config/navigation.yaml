# Layer 4 and the executive (quad_navigation): executive, navigation, looping.
# Each node's module docstring is its interface card; docs/executive.md explains the modes.
# Keys use /** so they match under any namespace. Doubles are written with a decimal point.
#
# Joy layout (docs/operator.md, the same for every joystick source):
#   axes[0] roll     +1 = stick left   -> fly left   (+y body)
#   axes[1] pitch    +1 = stick fwd    -> fly forward (+x body)
#   axes[2] yaw      +1 = stick left   -> turn left (CCW, +yaw)
#   axes[3] throttle +1 = stick up     -> climb (applied only while the other sticks rest)
#   buttons: [0] takeoff, [1] land, [2] flip, [3] mode (fly-by-wire <-> position)

# The flight envelope (envelope.x_min_m ... envelope.z_max_m) is not set here: one definition
# for the whole graph (quad_msgs_tools/core/flight_envelope.py), changed for a run in the graph
# file's `envelope:` block (ros2_ws/config/graph.yaml).
/**/executive:
  ros__parameters:
    use_sim_time: true
    rate_hz: 50.0
    odom_timeout_s: 0.2            # no odom for 0.2 s (sim) -> STALE_STATE -> FAILSAFE
    takeoff_height_m: 1.0
    takeoff_tolerance_m: 0.1
    safe_altitude_m: 3.0           # flips refused below
    land_rate_m_s: 0.5             # height-reference descent rate (LANDING, FAILSAFE)
    landed_height_m: 0.05          # on the ground: z < 0.05 m and |v| < 0.15 m/s for 0.5 s
    landed_speed_m_s: 0.15
    landed_hold_s: 0.5
    ref_republish_period_s: 1.0
    mission_start_tolerance_m: 0.5
    loop_arm_timeout_s: 5.0
    loop_timeout_s: 15.0
    failsafe_thrust_fraction: 0.9  # last-resort collective (stale odom), x m g
    joy.enabled: true
    joy.timeout_s: 0.5
    joy.axis_roll: 0
    joy.axis_pitch: 1
    joy.axis_yaw: 2
    joy.axis_throttle: 3
    joy.scale_roll: 1.0
    joy.scale_pitch: 1.0
    joy.scale_yaw: 1.0
    joy.scale_throttle: 1.0
    joy.deadband: 0.05
    joy.button_takeoff: 0
    joy.button_land: 1
    joy.button_flip: 2
    joy.button_mode: 3
    fbw.v_max_m_s: 2.0             # Table 2
    fbw.k_v_rad_per_m_s: 0.15
    fbw.throttle_rate_m_s: 0.5
    fbw.yaw_rate_rad_s: 0.8

/**/navigation:
  ros__parameters:
    use_sim_time: true
    variant: lqt                   # lqt (Ho-Cook planned) | lqt_star (straight legs)
    v_nom_m_s: 1.0
    v_max_m_s: 2.0                 # Table 2
    a_max_m_s2: 0.5
    refine_eps_m: 0.0              # 0 = no midpoint insertion
    line_speed_m_s: 2.0            # LQT*
    max_points: 50
    prepend_tolerance_m: 0.05
    k_v_rad_per_m_s: 0.15          # fly-by-wire velocity P gain
    # tilt_limit_deg: Table 2 clamp (quad_msgs_tools/core/limits.py); set it here to change it
    velocity_ref_timeout_s: 0.5
    state_timeout_s: 0.1
    mission_z: plan                # plan: waypoint z planned with x, y | hold: planar (WARN)

/**/looping:
  ros__parameters:
    use_sim_time: true
    flip_rate_rad_s: 12.566370614359172   # 4 pi (720 deg/s)
    thrust_max_n: 3.95             # N, 12 V climbing at 2.6 m/s (MODEL_SPEC 5)
    tau1_lag_factor: 0.5           # tau_1 = analytic + 0.5 tau_m
    tau1_s: 0.0                    # 0 = computed
    safe_altitude_m: 3.0
    trigger_climb_rate_m_s: 2.6
    lift_off_timeout_s: 2.0
    rotation_timeout_s: 1.5
    level_tilt_deg: 5.0
    level_rate_rad_s: 0.5

# the state estimator (graph file "estimator: ekf"; quad_navigation/state_estimator_node.py):
# sensors.position / sensors.height come from the graph file's one "sensors:" block (the plant's)
/**/state_estimator:
  ros__parameters:
    use_sim_time: true
    odom_rate_hz: 100.0            # odom on the IMU stamps (the plant's odom rate)
    diagnostics_period_s: 1.0
