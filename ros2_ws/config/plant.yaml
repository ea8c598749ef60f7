# plant_sim parameters (quad_plant/quad_plant/plant_node.py has the full card).
# The vehicle is a vehicle description file (ros2_ws/config/vehicles/<name>.yaml: every field with
# its unit and source); the graph runner passes the same file to every node (graph file
# "vehicle:", or fly.sh --vehicle FILE / --set vehicle.FIELD=VALUE). Every value is validated
# in configure; a bad one is refused with a message naming the parameter or field.
/**/plant_sim:
  ros__parameters:
    use_sim_time: false          # the plant owns time: it publishes /clock
    initial.position_m: [0.0, 0.0, 0.0]   # world ENU, m (on the ground)
    initial.yaw_rad: 0.0
    initial.rotors_at_hover: false
    rotor_scale: [1.0, 1.0, 1.0, 1.0]     # k_i, thrust scale per rotor (paper 5.3 imbalance)
    effects.ground_effect: true
    effects.descent_effects: true         # vortex ring / windmill brake inflow correction
    effects.body_drag: true
    effects.hub_forces: true
    effects.rolling_moments: true
    effects.gyroscopic: true
    # wind (quad_plant/core/wind.py): steady + MIL-F-8785C Dryden turbulence, seeded; it acts
    # through the rotors' and the body's air-relative velocity
    wind.speed_m_s: 0.0
    wind.direction_deg: 0.0               # blowing FROM, clockwise from north (ENU +y)
    wind.turbulence: none                 # none | light | moderate | severe
    wind.seed: 0
    # the sensor models: set by the graph file's "estimator: ekf" / "sensors:" block
    sensors.enabled: false
    sensors.position: mocap               # mocap (100 Hz, 1 mm, 5 ms) | gnss (10 Hz, 0.1 m, 50 ms)
    sensors.height: baro                  # baro | none
    sensors.seed: 0
    sensors.position_stream: true         # false at run time: the position sensor's stream is lost
    real_time_factor: 1.0        # 1 = real time; e.g. 5.0 runs five times faster
    integration_dt_s: 0.001      # RK4 at 1 kHz
    imu_rate_hz: 500.0
    odom_rate_hz: 100.0
    clock_period_s: 0.005        # 200 Hz of sim time: enough for 100 Hz timers, cheap for every node
    command_timeout_s: 0.2       # sim seconds without motor_cmd -> motors off
    wait_for_first_command: false   # true for an airborne start: hold t = 0 until the controllers answer
    wait_for_first_command_timeout_s: 60.0
    lockstep: false
    lockstep_timeout_s: 0.02
    min_callbacks_per_frame: 1   # spins after each imu frame even when behind (composed: more)
    diagnostics_period_s: 1.0
