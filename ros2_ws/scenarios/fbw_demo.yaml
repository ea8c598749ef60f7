# Fly-by-wire demo: take off, switch to fly-by-wire, fly profiles/fbw_demo.yaml on /joy (the
# player publishes it: do not run the joystick node at the same time), back to position, land.
name: fbw_demo
description: Fly-by-wire with a scripted joystick profile.
end_after_s: 8.0
entries:
  - {t: 1.0, request: takeoff, required: true, retry_for_s: 5.0}
  - {t: 8.0, request: mode, mode: fly_by_wire, required: true}
  - {t: 9.0, request: joystick_profile, file: profiles/fbw_demo.yaml}
  - {t: 31.0, request: mode, mode: position, required: true}
  - {t: 34.0, request: land, required: true}
