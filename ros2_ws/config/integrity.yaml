# Graph integrity (quad_msgs_tools/integrity.py): who may publish each command and enable input
# of a flight node. A publisher on one of these topics whose node is not listed makes the topic
# untrusted: the node reports it on /diagnostics (ERROR, naming it) and ignores the topic until
# the foreign publisher is gone. Names are node names (not namespaced); [""] = not checked.
# Without DDS-Security (not in the PyPI FastDDS build) a process can still take a listed name:
# this catches mistakes and stray tools, not an attacker (docs/architecture.md, "Integrity").
/**/angle_controller:
  ros__parameters:
    integrity.enable: [executive]
    integrity.attitude_cmd: [position_controller, navigation, executive]
    integrity.thrust_cmd: [height_controller, executive]
/**/height_controller:
  ros__parameters:
    integrity.enable: [executive]
    integrity.position_ref: [executive]
    integrity.trajectory_ref: [navigation]
/**/position_controller:
  ros__parameters:
    integrity.enable: [executive]
    integrity.position_ref: [executive]
/**/plant_sim:
  ros__parameters:
    integrity.motor_cmd: [angle_controller, angle_controller_standby, looping]
