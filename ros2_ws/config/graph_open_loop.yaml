# The plant's open-loop demo (issue 2): hover voltage, then an imbalance pulse on rotors 1+2.
name: open_loop_demo
namespace: /quad
driver: open_loop_demo
nodes:
  - name: recorder
    module: quad_msgs_tools.bag.recorder_node
    standalone: true
    wait_ready: true
    use_sim_time: true
    set: {bag_path: '{run_dir}/bag'}
  - name: plant_sim
    module: quad_plant.plant_node
    params: [plant.yaml]
    use_sim_time: false
    set:
      initial.position_m: [0.0, 0.0, 1.0]
      initial.rotors_at_hover: true
      real_time_factor: 2.0
      lockstep: true
      wait_for_first_command: true
  - name: open_loop_demo
    module: quad_plant.open_loop_demo_node
    standalone: true
    set: {duration_s: 4.0}
