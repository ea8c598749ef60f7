"""Joystick sources without DDS: js_event decoding (fake devices), key map, profiles."""
import errno
import os

import pytest

from quad_msgs_tools.operator import joystick as js
from quad_msgs_tools.operator.mission_io import InputError


# ------------------------------------------------------------------ js_event decoding
def test_js_event_is_8_bytes_and_round_trips():
    raw = js.pack_js_event(1234, -32767, js.JS_EVENT_AXIS | js.JS_EVENT_INIT, 3)
    assert len(raw) == 8
    events, rest = js.decode_js_events(raw + raw[:5])
    assert rest == raw[:5]
    assert events == [js.JsEvent(1234, -32767, js.JS_EVENT_AXIS, 3, init=True)]


@pytest.mark.parametrize('value, deadzone, expected', [
    (0, 0.05, 0.0),
    (32767, 0.0, -1.0),        # kernel right/down is positive; ROS joy negates
    (-32767, 0.0, 1.0),        # kernel left/up negative -> +1
    (-32767, 0.05, 1.0),       # deadzone rescaled: full travel stays full
    (1000, 0.05, 0.0),         # inside the deadzone (0.05 * 32767 = 1638)
    (-(1638 + 15564), 0.05, 0.5),
    (-32768, 0.0, 1.0),        # clamped
])
def test_scale_axis_as_ros_joy(value, deadzone, expected):
    assert js.scale_axis(value, deadzone) == pytest.approx(expected, abs=1e-4)


def test_state_grows_and_maps_to_layout():
    st = js.JsState(deadzone=0.0)
    for ev in [js.JsEvent(0, -32767, js.JS_EVENT_AXIS, 3),
               js.JsEvent(0, 16384, js.JS_EVENT_AXIS, 4),
               js.JsEvent(0, 1, js.JS_EVENT_BUTTON, 2)]:
        st.apply(ev)
    assert len(st.axes) == 5 and len(st.buttons) == 3
    frame = js.DeviceMap().frame(st)     # default map: roll=3, pitch=4, yaw=0, throttle=1
    assert frame.axes == pytest.approx((1.0, -0.5, 0.0, 0.0), abs=1e-4)
    assert frame.buttons == (0, 0, 1, 0)
    flipped = js.DeviceMap(axis_scale=(1.0, -1.0, 1.0, 1.0)).frame(st)
    assert flipped.axes[1] == pytest.approx(0.5, abs=1e-4)


def test_device_map_needs_four_entries():
    with pytest.raises(ValueError, match='4 entries'):
        js.DeviceMap(axes=(0, 1, 2))


def _fifo(tmp_path):
    path = tmp_path / 'js0'
    os.mkfifo(path)
    writer = os.open(path, os.O_RDWR | os.O_NONBLOCK)   # keeps a writer so the reader sees no EOF
    return path, writer


def test_fake_device_fifo_events_then_loss(tmp_path):
    path, writer = _fifo(tmp_path)
    dev = js.JsDevice(path, deadzone=0.0)
    dev.open()
    assert dev.read_events() == []                     # nothing pending: EAGAIN, not an error
    os.write(writer, js.pack_js_event(10, 0, js.JS_EVENT_AXIS | js.JS_EVENT_INIT, 4)
             + js.pack_js_event(11, -32767, js.JS_EVENT_AXIS, 4)
             + js.pack_js_event(12, 1, js.JS_EVENT_BUTTON, 0)[:4])   # half an event
    evs = dev.read_events()
    assert [e.number for e in evs] == [4, 4]
    assert js.DeviceMap().frame(dev.state).axes[1] == pytest.approx(1.0)
    os.write(writer, js.pack_js_event(12, 1, js.JS_EVENT_BUTTON, 0)[4:])
    dev.read_events()
    assert dev.state.buttons == [1]
    os.close(writer)                                  # unplugged: the writer goes away
    with pytest.raises(js.DeviceLost) as info:
        dev.read_events()
    assert info.value.errno == errno.ENODEV
    assert not dev.is_open
    os.unlink(path)
    with pytest.raises(js.DeviceLost, match='cannot open'):
        dev.open()


def test_fake_device_regular_file_of_events(tmp_path):
    path = tmp_path / 'events.bin'
    path.write_bytes(b''.join(js.pack_js_event(i, 32767 * (-1) ** i, js.JS_EVENT_AXIS, 0)
                              for i in range(5)))
    dev = js.JsDevice(path, deadzone=0.0)
    dev.open()
    assert len(dev.read_events()) == 5
    assert dev.state.axes == [pytest.approx(-1.0)]    # the last event (i=4: +32767) -> -1
    with pytest.raises(js.DeviceLost):                # then end of file: the device is gone
        dev.read_events()


# ------------------------------------------------------------------ keyboard
def test_keyboard_keys_deflect_and_spring_back():
    kb = js.KeyboardMapper(key_deflection=0.5, key_hold_s=0.6, button_hold_s=0.3)
    kb.feed(b'w', 0.0)
    assert kb.frame(0.1).axes == (0.0, 0.5, 0.0, 0.0)
    kb.feed(b'W', 0.5)                                  # upper case: full stick, and a repeat
    assert kb.frame(1.0).axes == (0.0, 1.0, 0.0, 0.0)   # 0.5 s after the repeat: still held
    assert kb.frame(1.2).axes == (0.0, 0.0, 0.0, 0.0)   # spring back after key_hold_s
    kb.feed(b'adqerf', 2.0)                             # later keys on an axis replace earlier
    assert kb.frame(2.0).axes == (-0.5, 0.0, -0.5, -0.5)
    kb.feed(b' ', 2.1)
    assert kb.frame(2.1).is_neutral()


def test_keyboard_buttons_arrows_and_split_escape():
    kb = js.KeyboardMapper()
    kb.feed(b't', 0.0)
    assert kb.frame(0.1).buttons == (1, 0, 0, 0)
    assert kb.frame(0.4).buttons == (0, 0, 0, 0)
    kb.feed(b'lxm', 1.0)
    assert kb.frame(1.0).buttons == (0, 1, 1, 1)
    kb.feed(b'\x1b[', 2.0)                              # arrow split across two reads
    kb.feed(b'D', 2.0)
    assert kb.frame(2.0).axes[0] == 0.5                 # left arrow = roll left
    kb.feed(b'\x1b[A', 2.0)
    assert kb.frame(2.0).axes[1] == 0.5
    assert not kb.quit_requested
    kb.feed(b'\x04', 3.0)
    assert kb.quit_requested


# ------------------------------------------------------------------ profiles
PROFILE = """\
interpolation: step
end: neutral
duration_s: 4.0
rows:
  - {t: 0.0, axes: [0, 0, 0, 0]}
  - {t: 1.0, axes: [0, 0.5, 0, 0], buttons: [1]}
  - [2.0, [0.25, 0, 0, -0.5]]
"""


def test_profile_step_hold_and_neutral_end():
    p = js.parse_profile_yaml(PROFILE, 'p.yaml')
    assert p.sample(0.5) == (js.NEUTRAL, False)
    f, over = p.sample(1.5)
    assert f.axes == (0.0, 0.5, 0.0, 0.0) and f.buttons == (1, 0, 0, 0) and not over
    assert p.sample(3.9)[0].axes == (0.25, 0.0, 0.0, -0.5)
    assert p.sample(4.1) == (js.NEUTRAL, True)
    assert p.sample(-1.0) == (js.NEUTRAL, False)


def test_profile_linear_hold_and_loop():
    lin = js.parse_profile_yaml(PROFILE.replace('step', 'linear').replace('neutral', 'hold'), 'p')
    assert lin.sample(1.5)[0].axes == pytest.approx((0.125, 0.25, 0.0, -0.25))
    f, over = lin.sample(100.0)
    assert over and f.axes == (0.25, 0.0, 0.0, -0.5)     # hold keeps the last row
    loop = js.parse_profile_yaml(PROFILE.replace('neutral', 'loop'), 'p')
    assert loop.sample(5.5)[0].axes == (0.0, 0.5, 0.0, 0.0)   # 5.5 mod 4 = 1.5


def test_profile_csv():
    p = js.parse_profile_csv('# demo\ntime_s,pitch,flip\n0,0,0\n1.0,0.5,1\n', 'p.csv')
    assert p.sample(1.0) == (js.JoyFrame((0.0, 0.5, 0.0, 0.0), (0, 0, 1, 0)), False)
    assert p.sample(0.5)[0].is_neutral()
    assert p.sample(1.2) == (js.NEUTRAL, True)       # no duration: the last row ends it


@pytest.mark.parametrize('text, match', [
    ('rows:\n  - {t: 0, axes: [0, 1.5]}\n',
     r'p: row 1 \(line 2\): axes\[1\]=1.5 \(pitch\) is outside'),
    ('rows:\n  - {t: 0}\n  - {t: 0, axes: [0]}\n', r'row 2 \(line 3\): t=0 is not after'),
    ('rows:\n  - {t: .nan}\n', r'row 1 \(line 2\): t=nan is not a finite number'),
    ('rows:\n  - {t: 0, buttons: [2]}\n', r'buttons\[0\]=2 \(takeoff\) is not 0 or 1'),
    ('rows:\n  - {t: 0, axes: [0, 0, 0, 0, 0]}\n', r'5 axes, at most 4'),
    ('rows:\n  - {t: 0, stick: 1}\n', r"unknown key\(s\) \['stick'\]"),
    ('end: freeze\nrows:\n  - {t: 0}\n', r"end 'freeze' is not one of"),
    ('rows: [\n', r'p: line \d+: malformed YAML'),
    ('rows: []\n', r'no rows'),
])
def test_profile_refusals_name_the_row(text, match):
    with pytest.raises(InputError, match=match):
        js.parse_profile_yaml(text, 'p')


def test_profile_csv_refusals():
    with pytest.raises(InputError, match=r'p.csv: row 2 \(line 3\): axes\[0\]=nan'):
        js.parse_profile_csv('time_s,roll\n0,0\n1,nan\n', 'p.csv')
    with pytest.raises(InputError, match=r'line 1: header'):
        js.parse_profile_csv('time_s,elevator\n0,0\n', 'p.csv')


#: CSV text -> how its refusal starts: the file, and the row and line (or the line) where one is
CSV_REFUSALS = {
    'roll,time_s\n0,0\n': 'p.csv: line 1: header must start with time_s',
    '# c\n\nTIME_S,roll,Roll\n0,0,0\n': 'p.csv: line 3: header must start',     # roll twice
    'time_s,roll\n0,0\n\n1\n': 'p.csv: row 2 (line 4): expected 2 columns, got 1',
    'time_s,roll\n0,0,\n': 'p.csv: row 1 (line 2): expected 2 columns, got 3',
    'time_s,pitch\n0,up\n': "p.csv: row 1 (line 2): axes[1]='up' is not a number",
    'time_s,pitch\n,0\n': "p.csv: row 1 (line 2): t='' is not a number",
    'time_s,yaw\n0,1.5  # far\n': 'p.csv: row 1 (line 2): axes[2]=1.5 (yaw) is outside [-1, 1]',
    'time_s,b2\n0,0.5\n': 'p.csv: row 1 (line 2): buttons[2]=0.5 (flip) is not 0 or 1',
    'time_s,mode\n0,on\n': "p.csv: row 1 (line 2): buttons[3]='on' (mode) is not 0 or 1",
    'time_s\n-1\n': 'p.csv: row 1 (line 2): t=-1 is negative',
    't,throttle\n0,0\n0,0.5\n': 'p.csv: row 2 (line 3): t=0 is not after the previous row t=0',
    'time_s,roll\n': 'p.csv: the profile has no rows',
    '# nothing\n\n': 'p.csv: empty profile',
    # quoting, now that the csv module reads the file
    'time_s,roll\n0,"0.5\n': 'p.csv: line 2: malformed CSV (unexpected end of data)',
    'time_s,roll\n0,"0.5" x\n': "p.csv: line 2: malformed CSV (',' expected after '\"')",
    'time_s,roll\n0,"0.5\n1",0\n': 'p.csv: line 2: a quoted field runs on past the end',
}


@pytest.mark.parametrize('text', CSV_REFUSALS)
def test_profile_csv_refusals_name_the_line(text):
    with pytest.raises(InputError) as info:
        js.parse_profile_csv(text, 'p.csv')
    assert str(info.value).startswith(CSV_REFUSALS[text])


def test_profile_csv_is_read_as_csv():
    # quoted fields (as spreadsheets write them), spaces around fields, comments, aliases
    p = js.parse_profile_csv('"time_s", "A1",b0 # hdr\n0,"0.5", 1\n\n2 ,-0.5,0\n', 'p.csv')
    assert [(r.t_s, r.axes, r.buttons, r.line) for r in p.rows] == [
        (0.0, (0.0, 0.5, 0.0, 0.0), (1, 0, 0, 0), 2), (2.0, (0.0, -0.5, 0.0, 0.0), (0,) * 4, 4)]


def test_pure_operator_modules_do_not_import_ros():
    import subprocess
    import sys
    code = ('import sys\n'
            'import quad_msgs_tools.operator.joystick\n'
            'import quad_msgs_tools.operator.mission_io\n'
            'import quad_msgs_tools.operator.scenario\n'
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'sensor_msgs', "
            "'geometry_msgs', 'nav_msgs', 'std_srvs')]\n"
            'assert not bad, bad\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
