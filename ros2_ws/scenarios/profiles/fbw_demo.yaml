# A fly-by-wire demo profile for the joystick node (source: profile) or a scenario's
# joystick_profile entry. t: seconds since the profile started (node clock = sim time).
# axes: [roll (+left), pitch (+forward), yaw (+left/CCW), throttle (+climb)] in [-1, 1];
# buttons: [takeoff, land, flip, mode]. v_ref = 2 m/s x stick (MODEL_SPEC §6.7).
interpolation: step     # hold each row until the next (linear: ramp the axes)
end: neutral            # after duration_s: centre the sticks (hold: keep the last row)
duration_s: 20.0
rows:
  - {t: 0.0,  axes: [0.0, 0.0, 0.0, 0.0]}
  - {t: 1.0,  axes: [0.0, 0.5, 0.0, 0.0]}    # forward at 1 m/s for 3 s
  - {t: 4.0,  axes: [0.0, 0.0, 0.0, 0.0]}    # release: hold position
  - {t: 6.0,  axes: [0.5, 0.0, 0.0, 0.0]}    # left at 1 m/s for 3 s
  - {t: 9.0,  axes: [0.0, 0.0, 0.0, 0.0]}
  - {t: 11.0, axes: [0.0, 0.0, 0.5, 0.0]}    # turn left for 2 s
  - {t: 13.0, axes: [0.0, 0.0, 0.0, 0.0]}
  - {t: 15.0, axes: [0.0, 0.0, 0.0, 0.5]}    # sticks at rest: throttle raises the height
  - {t: 17.0, axes: [0.0, 0.0, 0.0, 0.0]}
