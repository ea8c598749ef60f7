# MODEL_SPEC §9.3 E2 -- square search pattern (0,0) -> (5,0) -> (5,5) -> (0,5) at z = 5 m.
#
# Set-up: take off and hover at (0, 0, 5); the mission is sent at time_offset_s = 20 s of sim
# time after the player started (t below counts from there). The planner (Ho-Cook + LQT) plans
# it, publishes planned_path, and the player then calls execute_mission. The LQT run with
# planning lasts ~19.5 s plus an 8 s hold: end_after_s leaves room for it.
name: search_pattern
description: Paper E2 square search pattern at 5 m, planned (Ho-Cook) and tracked by the LQT.
time_offset_s: 20.0
end_after_s: 35.0
setup:
  - {t: 1.0, request: takeoff, required: true, retry_for_s: 5.0}
  - {t: 5.0, request: goal, x: 0.0, y: 0.0, z: 5.0, yaw_deg: 0.0, required: true,
     note: 'hover at (0, 0, 5)'}
entries:
  - t: 0.0
    request: mission
    required: true
    execute: true
    points:
      - [0.0, 0.0, 5.0]
      - [5.0, 0.0, 5.0]
      - [5.0, 5.0, 5.0]
      - [0.0, 5.0, 5.0]
