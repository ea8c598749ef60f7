# The README's default mission: take-off, one position request, a short planned waypoint
# mission, landing -- about 56 s of sim time (run accelerated by the graph script).
# t is sim time since the player started (no offset).
name: default_mission
description: Demo flight -- take-off, a position request, a 4-point planned mission, landing.
end_after_s: 10.0
entries:
  - {t: 1.0, request: takeoff, required: true, retry_for_s: 5.0}
  - {t: 6.0, request: goal, x: 2.0, y: 0.0, z: 2.0, yaw_deg: 0.0, required: true}
  - t: 20.0
    request: mission
    required: true
    retry_for_s: 5.0          # execute_mission needs a plan and a hover
    file: missions/demo_square.yaml
  - {t: 46.0, request: land, required: true}
