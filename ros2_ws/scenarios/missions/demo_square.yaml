# A short planned mission within 4 m of the origin (world frame, metres; yaw_deg optional).
# The first point is where the default mission's position request leaves the vehicle; the
# mission flies at constant height (the LQT tracks x and y, the height layer holds z).
waypoints:
  - [2.0, 0.0, 2.0]
  - [2.0, 2.0, 2.0]
  - [0.0, 2.0, 2.0]
  - [0.0, 0.0, 2.0]
