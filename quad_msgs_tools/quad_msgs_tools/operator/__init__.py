"""Operator interface: joystick (device, keyboard, scripted profile), goal and waypoint publishers,
and the scenario timetable player.

The ``*_node`` modules are thin rclpy wrappers; ``joystick`` (a package), ``mission_io`` and
``scenario`` are ROS-free (stdlib + PyYAML) and unit-tested without DDS.
"""
