# A short planned mission within 4 m of the origin (world frame, metres; yaw_deg optional).
# The first point is where the default mission's position request leaves the vehicle.
waypoints:
  - [2.0, 0.0, 2.0]
  - [2.0, 2.0, 2.5]
  - [0.0, 2.0, 2.5]
  - [0.0, 0.0, 2.0]
