"""Joystick input sources (ROS-free): Linux js device decoding, keyboard key map, scripted profiles

=============  ===================================================================================
module         holds
=============  ===================================================================================
layout.py      the Joy layout on ``/joy`` (axis and button names and signs), ``JoyFrame``,
               ``NEUTRAL``
device.py      the Linux joystick device: js_event decoding, raw state scaled as ROS ``joy``,
               ``DeviceMap`` (device axis/button -> layout slot), ``JsDevice`` and ``DeviceLost``
               (unplug, re-open after a re-plug)
keyboard.py    the key map, its help text and ``KeyboardMapper`` (sticks spring back)
profile.py     scripted profiles: key frames from YAML or CSV (``csv`` module), sampled
               ``step``/``linear`` with an ``end`` of neutral, hold or loop
=============  ===================================================================================

Every source can end in a *lost* state (device unplugged, terminal closed, profile over, clock
stalled); the node then publishes ``NEUTRAL`` (sticks centred, buttons released) and a WARN, never
the last deflection. The names below are the package's interface: import them from here.
"""
from quad_msgs_tools.operator.joystick.device import (decode_js_events, DeviceLost, DeviceMap,
                                                      JS_EVENT_AXIS, JS_EVENT_BUTTON,
                                                      JS_EVENT_INIT, JsDevice, JsEvent, JsState,
                                                      pack_js_event, scale_axis)
from quad_msgs_tools.operator.joystick.keyboard import KeyboardMapper, KEYMAP_HELP
from quad_msgs_tools.operator.joystick.layout import AXIS_NAMES, BUTTON_NAMES, JoyFrame, NEUTRAL
from quad_msgs_tools.operator.joystick.profile import (load_profile, parse_profile_csv,
                                                       parse_profile_yaml, Profile, ProfileRow)

__all__ = [
    'AXIS_NAMES', 'BUTTON_NAMES', 'DeviceLost', 'DeviceMap', 'JoyFrame', 'JS_EVENT_AXIS',
    'JS_EVENT_BUTTON', 'JS_EVENT_INIT', 'JsDevice', 'JsEvent', 'JsState', 'KeyboardMapper',
    'KEYMAP_HELP', 'NEUTRAL', 'Profile', 'ProfileRow', 'decode_js_events', 'load_profile',
    'pack_js_event', 'parse_profile_csv', 'parse_profile_yaml', 'scale_axis',
]
