# MODEL_SPEC §9.2 E1 -- the paper's Table 1 timetable, flip at 130 s.
#
# E1 starts hovering at (0, 0, 1) with yaw 0. The vehicle starts landed, so a set-up phase
# takes off and settles at 1 m first; the paper's timetable then starts at time_offset_s:
#   sim time since the player started = t (paper, Table 1) + 20 s.
# So the request "0 s -> (0, 0, 5, 0)" is sent at sim time 20 s, the flip at 150 s, and the
# player ends at 170 s (end_after_s: the flip's 15 s recovery window plus margin).
name: table1_timetable
description: Paper Table 1 (E1) position requests with the z -> xy -> yaw sequencing, then a flip.
time_offset_s: 20.0
end_after_s: 20.0
setup:
  - {t: 1.0, request: takeoff, required: true, retry_for_s: 5.0,
     note: vehicle starts landed at the origin}
  - {t: 8.0, request: goal, x: 0.0, y: 0.0, z: 1.0, yaw_deg: 0.0, required: true,
     note: 'E1 initial hover at (0, 0, 1)'}
entries:
  - {t: 0.0, request: goal, x: 0.0, y: 0.0, z: 5.0, yaw_deg: 0.0, required: true}
  - {t: 45.0, request: goal, x: 0.0, y: 5.0, z: 5.0, yaw_deg: 90.0, required: true}
  - {t: 70.0, request: goal, x: 5.0, y: 0.0, z: 5.5, yaw_deg: 60.0, required: true}
  - {t: 105.0, request: goal, x: 0.0, y: 0.0, z: 5.0, yaw_deg: 0.0, required: true}
  - {t: 130.0, request: flip, required: true}
