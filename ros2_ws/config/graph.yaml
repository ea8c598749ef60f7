# The default mission (the README's main command): the whole graph, one process per node,
# recorded to a bag. The scenario player is the driver: when its timetable ends, the run ends.
name: default_mission
namespace: /quad
driver: scenario
nodes:
  - name: recorder
    module: quad_msgs_tools.bag.recorder_node
    standalone: true
    set: {bag_path: '{run_dir}/bag'}
  - name: plant_sim
    module: quad_plant.plant_node
    params: [plant.yaml]
    use_sim_time: false
    set: {real_time_factor: 3.0, lockstep: true}
  - name: angle_controller
    module: quad_control.angle_node
    params: [control.yaml]
  - name: height_controller
    module: quad_control.height_node
    params: [control.yaml]
  - name: position_controller
    module: quad_control.position_node
    params: [control.yaml]
  - name: executive
    module: quad_navigation.executive_node
    params: [navigation.yaml]
  - name: navigation
    module: quad_navigation.navigation_node
    params: [navigation.yaml]
  - name: looping
    module: quad_navigation.looping_node
    params: [navigation.yaml]
  - name: scenario
    module: quad_msgs_tools.operator.scenario_node
    standalone: true
    params: [operator.yaml]
    args: ['--file', '{ws}/scenarios/default_mission.yaml']
