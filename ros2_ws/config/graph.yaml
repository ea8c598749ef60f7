# The default mission (the README's main command): the whole graph, one process per node,
# recorded to a bag. The scenario player is the driver: when its timetable ends, the run ends.
#
# The runner (quad_msgs_tools.graph) is the graph's lifecycle manager: the managed flight nodes
# (plant_sim ... executive) start with autostart:=false, are configured all at once and then
# activated one by one in the order listed here; the nodes with wait_ready: true must report
# ready on /diagnostics; only then sim time starts (the plant holds t = 0 until then).
# Fly another timetable with: ros2_ws/scripts/fly.sh --scenario FILE
name: default_mission
namespace: /quad
# the one vehicle of the run (ros2_ws/config/vehicles/<name>.yaml or a path): the runner writes
# the complete file next to the bag and passes it to every node as vehicle_file
vehicle: os4
# vehicle_overrides: {mass_kg: 0.6}      # fields changed for this run (validated)
# the flight envelope of every node of the run (goals, waypoints, scenario entries, layer
# references); default |x|, |y| <= 10 m, 0.3 <= z <= 10 m (quad_msgs_tools/core/flight_envelope.py)
# envelope: {x_min_m: -5.25, x_max_m: 5.25, y_min_m: -5.25, y_max_m: 5.25}
# serve the flight live to Foxglove on ws://127.0.0.1:8765 (or: fly.sh --live-view); optional:
# the view's end never ends the flight
live_view: false
# what the controllers read (issue 11): truth -- the plant's exact imu and odom; ekf -- the plant
# runs its sensor models (BMI088 IMU, a position sensor, a barometer; the truth goes to
# ground_truth/odom) and the state estimator (an error-state EKF) publishes imu and odom
# (or: fly.sh --estimator ekf). The sensors of "ekf": position mocap|gnss, height baro|none, seed
estimator: truth
# sensors: {position: mocap, height: baro, seed: 0}
driver: scenario
startup_timeout_s: 300.0
nodes:
  - name: recorder
    module: quad_msgs_tools.bag.recorder_node
    standalone: true
    wait_ready: true
    set: {bag_path: '{run_dir}/bag'}
  - name: plant_sim
    module: quad_plant.plant_node
    params: [plant.yaml, integrity.yaml]
    use_sim_time: false
    set: {real_time_factor: 3.0, lockstep: true}
  - name: angle_controller
    module: quad_control.angle_node
    params: [control.yaml, integrity.yaml]
  # hot standby of the angle layer: the same law on the same inputs, silent while the primary
  # commands the motors, in command within 6 ms (sim) when it stops (docs/executive.md, Faults)
  - name: angle_controller_standby
    module: quad_control.angle_node
    params: [control.yaml, integrity.yaml]
    params_of: angle_controller
    set: {role: standby}
  - name: height_controller
    module: quad_control.height_node
    params: [control.yaml, integrity.yaml]
  - name: position_controller
    module: quad_control.position_node
    params: [control.yaml, integrity.yaml]
  - name: navigation
    module: quad_navigation.navigation_node
    params: [navigation.yaml]
  - name: looping
    module: quad_navigation.looping_node
    params: [navigation.yaml]
  - name: executive
    module: quad_navigation.executive_node
    params: [navigation.yaml]
  - name: scenario
    module: quad_msgs_tools.operator.scenario_node
    standalone: true
    wait_ready: true
    params: [operator.yaml]
    set: {scenario_file: '{ws}/scenarios/default_mission.yaml'}
