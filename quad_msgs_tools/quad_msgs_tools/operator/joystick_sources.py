"""Joystick input sources (ROS-free): Linux js device decoding, keyboard key map, scripted profiles

The Joy layout the project publishes on ``/joy`` (sign convention of the ROS ``joy`` driver, which
negates the kernel values so that stick left / stick up are positive; REP-103 body FLU):

========  ==========  ===========================================================
index     name        +1 means
========  ==========  ===========================================================
axes[0]   roll        lateral stick left  -> fly left   (+y body)
axes[1]   pitch       stick forward       -> fly forward (+x body)
axes[2]   yaw         stick left          -> turn left (counter-clockwise, +yaw)
axes[3]   throttle    stick up            -> climb (spring-centred: 0 holds height)
buttons   0 takeoff, 1 land, 2 flip, 3 mode (toggle fly-by-wire / position)
========  ==========  ===========================================================

Every source can end in a *lost* state (device unplugged, terminal closed, profile over, clock
stalled); the node then publishes ``NEUTRAL`` (sticks centred, buttons released) and a WARN, never
the last deflection.
"""
from dataclasses import dataclass, field
import errno
import math
import os
from pathlib import Path
import struct
from typing import Any, Sequence

from quad_msgs_tools.operator.mission_io import (as_number, InputError, mapping_child, read_text,
                                                 sequence_lines, yaml_load_with_lines)

AXIS_NAMES = ('roll', 'pitch', 'yaw', 'throttle')
BUTTON_NAMES = ('takeoff', 'land', 'flip', 'mode')
N_AXES = len(AXIS_NAMES)
N_BUTTONS = len(BUTTON_NAMES)


@dataclass(frozen=True)
class JoyFrame:
    """One joystick sample in the project layout: axes in [-1, 1], buttons 0/1."""

    axes: tuple[float, ...] = (0.0,) * N_AXES
    buttons: tuple[int, ...] = (0,) * N_BUTTONS

    def is_neutral(self) -> bool:
        return all(a == 0.0 for a in self.axes) and all(b == 0 for b in self.buttons)


NEUTRAL = JoyFrame()


# -------------------------------------------------------------------------------------------------
# Linux joystick API (linux/joystick.h): struct js_event { __u32 time; __s16 value; __u8 type;
# __u8 number; }  -- 8 bytes, native byte order.

JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_EVENT = struct.Struct('=IhBB')
JS_AXIS_MAX = 32767.0


@dataclass(frozen=True)
class JsEvent:
    """A decoded js_event: time [ms, driver clock], value, type (without INIT), number, init."""

    time_ms: int
    value: int
    type: int
    number: int
    init: bool = False


def pack_js_event(time_ms: int, value: int, type_: int, number: int) -> bytes:
    """Encode a js_event (for fake devices in tests and tools)."""
    return JS_EVENT.pack(time_ms & 0xFFFFFFFF, int(value), type_ & 0xFF, number & 0xFF)


def decode_js_events(buf: bytes) -> tuple[list[JsEvent], bytes]:
    """Decode whole js_event records from ``buf``; return them and the incomplete remainder."""
    n = len(buf) // JS_EVENT.size
    events = []
    for i in range(n):
        t, value, typ, number = JS_EVENT.unpack_from(buf, i * JS_EVENT.size)
        events.append(JsEvent(t, value, typ & ~JS_EVENT_INIT, number, bool(typ & JS_EVENT_INIT)))
    return events, bytes(buf[n * JS_EVENT.size:])


def scale_axis(value: int, deadzone: float) -> float:
    """A raw axis value in [-32767, 32767] -> [-1, 1] as the ROS ``joy`` driver does.

    The deadzone (a fraction of full travel) is cut out and the rest rescaled to full range, and
    the sign is inverted (kernel: left/up negative; ROS: left/up positive).
    """
    dz = JS_AXIS_MAX * deadzone
    v = float(value)
    if v > dz:
        v -= dz
    elif v < -dz:
        v += dz
    else:
        return 0.0
    out = -v / (JS_AXIS_MAX * (1.0 - deadzone))
    return max(-1.0, min(1.0, out))


@dataclass
class JsState:
    """The device's raw axes and buttons, grown to the highest number seen (as joy does)."""

    deadzone: float = 0.05
    axes: list[float] = field(default_factory=list)
    buttons: list[int] = field(default_factory=list)

    def apply(self, ev: JsEvent) -> None:
        if ev.type == JS_EVENT_AXIS:
            if ev.number >= len(self.axes):
                self.axes.extend([0.0] * (ev.number + 1 - len(self.axes)))
            self.axes[ev.number] = scale_axis(ev.value, self.deadzone)
        elif ev.type == JS_EVENT_BUTTON:
            if ev.number >= len(self.buttons):
                self.buttons.extend([0] * (ev.number + 1 - len(self.buttons)))
            self.buttons[ev.number] = 1 if ev.value else 0

    def reset(self) -> None:
        self.axes.clear()
        self.buttons.clear()


@dataclass(frozen=True)
class DeviceMap:
    """Which raw device axis/button feeds each layout slot (-1: none), and an axis sign/scale.

    The default suits Xbox/PlayStation pads on Linux in "mode 2": right stick roll (3) and pitch
    (4), left stick yaw (0) and throttle (1); buttons A/cross, B/circle, X/square, Y/triangle.
    """

    axes: tuple[int, ...] = (3, 4, 0, 1)
    axis_scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    buttons: tuple[int, ...] = (0, 1, 2, 3)

    def __post_init__(self) -> None:
        if len(self.axes) != N_AXES or len(self.axis_scale) != N_AXES:
            raise ValueError(f'device axis map and scale need {N_AXES} entries '
                             f'({", ".join(AXIS_NAMES)})')
        if len(self.buttons) != N_BUTTONS:
            raise ValueError(f'device button map needs {N_BUTTONS} entries '
                             f'({", ".join(BUTTON_NAMES)})')

    def frame(self, state: JsState) -> JoyFrame:
        axes = []
        for idx, k in zip(self.axes, self.axis_scale):
            v = state.axes[idx] * k if 0 <= idx < len(state.axes) else 0.0
            axes.append(max(-1.0, min(1.0, v)))
        buttons = [state.buttons[idx] if 0 <= idx < len(state.buttons) else 0
                   for idx in self.buttons]
        return JoyFrame(tuple(axes), tuple(buttons))


class DeviceLost(OSError):
    """The joystick device is gone (unplugged, read error, end of file) or cannot be opened."""


class JsDevice:
    """A /dev/input/js* device (or any file/FIFO carrying js_event records), read non-blocking."""

    def __init__(self, path: str | Path, deadzone: float = 0.05) -> None:
        self.path = str(path)
        self.state = JsState(deadzone=deadzone)
        self._fd: int | None = None
        self._buf = b''

    @property
    def is_open(self) -> bool:
        return self._fd is not None

    def open(self) -> None:
        """Open the device non-blocking. Raises DeviceLost if it cannot be opened."""
        self.close()
        try:
            self._fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        except OSError as exc:
            raise DeviceLost(exc.errno, f'cannot open {self.path}: {exc.strerror}') from None
        self.state.reset()
        self._buf = b''

    def close(self) -> None:
        if self._fd is not None:
            try:
                os.close(self._fd)
            except OSError:
                pass
            self._fd = None

    def read_events(self, max_bytes: int = 8 * 512) -> list[JsEvent]:
        """Read what is pending (never blocks) and apply it to ``state``.

        Raises:
            DeviceLost: read error (ENODEV, EIO, ...) or end of file (the writer went away);
                the device is closed.
        """
        if self._fd is None:
            raise DeviceLost(errno.EBADF, f'{self.path} is not open')
        events: list[JsEvent] = []
        while True:
            try:
                chunk = os.read(self._fd, max_bytes)
            except BlockingIOError:
                break
            except OSError as exc:
                self.close()
                raise DeviceLost(exc.errno, f'read error on {self.path}: {exc.strerror}') from None
            if not chunk:
                self.close()
                raise DeviceLost(errno.ENODEV, f'{self.path}: end of file (device gone)')
            evs, self._buf = decode_js_events(self._buf + chunk)
            for ev in evs:
                self.state.apply(ev)
            events.extend(evs)
            if len(chunk) < max_bytes:
                break
        return events


# -------------------------------------------------------------------------------------------------
# Keyboard

# key -> (axis index, direction). Lower case: ``key_deflection``; upper case: full deflection.
KEY_AXES = {
    'w': (1, +1.0), 's': (1, -1.0),     # pitch: forward / back
    'a': (0, +1.0), 'd': (0, -1.0),     # roll: left / right
    'q': (2, +1.0), 'e': (2, -1.0),     # yaw: left (CCW) / right
    'r': (3, +1.0), 'f': (3, -1.0),     # throttle: up / down
}
# ANSI arrow keys (ESC [ A..D) act like w/s/d/a.
ARROW_AXES = {'A': (1, +1.0), 'B': (1, -1.0), 'C': (0, -1.0), 'D': (0, +1.0)}
KEY_BUTTONS = {'t': 0, 'l': 1, 'x': 2, 'm': 3}   # take-off, land, flip, mode
KEY_CENTRE = ' '
KEY_QUIT = ('\x03', '\x04')                       # Ctrl-C, Ctrl-D (raw mode has no signals)

KEYMAP_HELP = """\
keyboard: w/s pitch fwd/back  a/d roll left/right  q/e yaw left/right  r/f throttle up/down
          arrows = w/s/a/d  UPPER CASE = full stick  space = centre all
          t take-off  l land  x flip  m mode  Ctrl-C quit
          sticks spring back to centre when no key repeats for {hold:.2f} s"""


@dataclass
class KeyboardMapper:
    """Turns key presses into a JoyFrame; sticks spring back after ``key_hold_s`` of silence.

    Args:
        key_deflection: stick deflection of a lower-case key (upper case gives 1.0).
        key_hold_s: a stick stays deflected this long after its last key press (longer than the
            terminal's key-repeat delay, ~0.25-0.6 s, so a held key keeps the stick deflected).
        button_hold_s: a button reads 1 for this long after its key press.
    """

    key_deflection: float = 0.5
    key_hold_s: float = 0.6
    button_hold_s: float = 0.3
    _axis_value: list[float] = field(default_factory=lambda: [0.0] * N_AXES)
    _axis_time: list[float] = field(default_factory=lambda: [-math.inf] * N_AXES)
    _button_time: list[float] = field(default_factory=lambda: [-math.inf] * N_BUTTONS)
    _pending: str = ''
    quit_requested: bool = False

    def feed(self, data: bytes | str, now_s: float) -> None:
        """Process the bytes the terminal delivered at ``now_s`` (seconds, any monotonic clock)."""
        text = data.decode('latin-1') if isinstance(data, (bytes, bytearray)) else data
        text = self._pending + text
        self._pending = ''
        i = 0
        while i < len(text):
            ch = text[i]
            if ch == '\x1b':
                if i + 1 >= len(text) or (text[i + 1] == '[' and i + 2 >= len(text)):
                    self._pending = text[i:]   # an escape sequence split across reads
                    break
                if text[i + 1] == '[':
                    code = text[i + 2]
                    if code in ARROW_AXES:
                        self._deflect(*ARROW_AXES[code], self.key_deflection, now_s)
                    i += 3
                    continue
                i += 1
                continue
            self.press(ch, now_s)
            i += 1

    def press(self, ch: str, now_s: float) -> None:
        """One key."""
        if ch in KEY_QUIT:
            self.quit_requested = True
        elif ch == KEY_CENTRE:
            self.centre()
        elif ch in KEY_AXES:
            self._deflect(*KEY_AXES[ch], self.key_deflection, now_s)
        elif ch.lower() in KEY_AXES and ch.isupper():
            self._deflect(*KEY_AXES[ch.lower()], 1.0, now_s)
        elif ch.lower() in KEY_BUTTONS:
            self._button_time[KEY_BUTTONS[ch.lower()]] = now_s

    def _deflect(self, axis: int, sign: float, magnitude: float, now_s: float) -> None:
        self._axis_value[axis] = sign * magnitude
        self._axis_time[axis] = now_s

    def centre(self) -> None:
        self._axis_value = [0.0] * N_AXES
        self._axis_time = [-math.inf] * N_AXES

    def frame(self, now_s: float) -> JoyFrame:
        axes = tuple(v if now_s - t < self.key_hold_s else 0.0
                     for v, t in zip(self._axis_value, self._axis_time))
        buttons = tuple(1 if now_s - t < self.button_hold_s else 0 for t in self._button_time)
        return JoyFrame(axes, buttons)


# -------------------------------------------------------------------------------------------------
# Scripted profiles

PROFILE_END = ('neutral', 'hold', 'loop')
PROFILE_INTERPOLATION = ('step', 'linear')


@dataclass(frozen=True)
class ProfileRow:
    """A key frame: from ``t_s`` (seconds since the profile start) these axes/buttons apply."""

    t_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]
    line: int = 0


@dataclass(frozen=True)
class Profile:
    """A scripted joystick profile.

    ``interpolation``: ``step`` holds each row until the next; ``linear`` ramps the axes (buttons
    always step). After ``duration_s`` (default: the last row's time) the profile ``end``s:
    ``neutral`` centres the sticks (and the node warns), ``hold`` keeps the last row, ``loop``
    starts again.
    """

    rows: tuple[ProfileRow, ...]
    interpolation: str = 'step'
    end: str = 'neutral'
    duration_s: float | None = None
    source: str = ''

    @property
    def end_s(self) -> float:
        return self.duration_s if self.duration_s is not None else self.rows[-1].t_s

    def sample(self, t_s: float) -> tuple[JoyFrame, bool]:
        """The frame at ``t_s`` seconds since start and whether the profile is over."""
        end = self.end_s
        if t_s < 0.0:
            return NEUTRAL, False
        if self.end == 'loop' and end > 0.0:
            t_s = math.fmod(t_s, end)
        elif t_s > end:
            if self.end == 'hold':
                last = self.rows[-1]
                return JoyFrame(last.axes, last.buttons), True
            return NEUTRAL, True
        rows = self.rows
        k = 0
        for i, row in enumerate(rows):
            if row.t_s <= t_s:
                k = i
            else:
                break
        if t_s < rows[0].t_s:
            return NEUTRAL, False
        cur = rows[k]
        if self.interpolation == 'linear' and k + 1 < len(rows):
            nxt = rows[k + 1]
            w = (t_s - cur.t_s) / (nxt.t_s - cur.t_s)
            axes = tuple(a + w * (b - a) for a, b in zip(cur.axes, nxt.axes))
            return JoyFrame(axes, cur.buttons), False
        return JoyFrame(cur.axes, cur.buttons), False


def _pad(values: Sequence[Any], n: int, what: str, fill: Any) -> list[Any]:
    if len(values) > n:
        raise InputError(f'{len(values)} {what}, at most {n}')
    return list(values) + [fill] * (n - len(values))


def _row(t: Any, axes: Any, buttons: Any, line: int) -> ProfileRow:
    ts = as_number(t, 't')
    if ts < 0.0:
        raise InputError(f't={ts:g} is negative')
    if axes is None:
        axes = []
    if buttons is None:
        buttons = []
    if not isinstance(axes, (list, tuple)):
        raise InputError(f'axes {axes!r} is not a list')
    if not isinstance(buttons, (list, tuple)):
        raise InputError(f'buttons {buttons!r} is not a list')
    ax = []
    for i, a in enumerate(_pad(axes, N_AXES, 'axes', 0.0)):
        v = as_number(a, f'axes[{i}]')
        if not -1.0 <= v <= 1.0:
            raise InputError(f'axes[{i}]={v:g} ({AXIS_NAMES[i]}) is outside [-1, 1]')
        ax.append(v)
    bt = []
    for i, b in enumerate(_pad(buttons, N_BUTTONS, 'buttons', 0)):
        if isinstance(b, bool):
            b = int(b)
        if isinstance(b, str) or b not in (0, 1):
            raise InputError(f'buttons[{i}]={b!r} ({BUTTON_NAMES[i]}) is not 0 or 1')
        bt.append(int(b))
    return ProfileRow(ts, tuple(ax), tuple(bt), line)


def _finish_profile(rows: list[ProfileRow], source: str, interpolation: str, end: str,
                    duration: Any) -> Profile:
    if not rows:
        raise InputError(f'{source}: the profile has no rows')
    for i in range(1, len(rows)):
        if rows[i].t_s <= rows[i - 1].t_s:
            raise InputError(f'{source}: row {i + 1}' + (f' (line {rows[i].line})'
                                                         if rows[i].line else '')
                             + f': t={rows[i].t_s:g} is not after the previous row '
                               f't={rows[i - 1].t_s:g}')
    if interpolation not in PROFILE_INTERPOLATION:
        raise InputError(f"{source}: interpolation '{interpolation}' is not one of "
                         f'{list(PROFILE_INTERPOLATION)}')
    if end not in PROFILE_END:
        raise InputError(f"{source}: end '{end}' is not one of {list(PROFILE_END)}")
    dur = None
    if duration is not None:
        try:
            dur = as_number(duration, 'duration_s')
        except InputError as exc:
            raise InputError(f'{source}: {exc}') from None
        if dur < rows[-1].t_s:
            raise InputError(f'{source}: duration_s={dur:g} is before the last row '
                             f't={rows[-1].t_s:g}')
    return Profile(tuple(rows), interpolation, end, dur, source)


def parse_profile_yaml(text: str, source: str) -> Profile:
    """A profile from YAML::

        interpolation: step        # or linear
        end: neutral               # or hold, loop
        duration_s: 6.0            # optional; default: the last row's t
        rows:
          - {t: 0.0, axes: [0, 0, 0, 0], buttons: [0, 0, 0, 0]}
          - [1.0, [0, 0.5, 0, 0], [0, 0, 0, 0]]   # the same as a list: t, axes, buttons
    """
    data, node = yaml_load_with_lines(text, source)
    if isinstance(data, list):
        data, node = {'rows': data}, None
    if not isinstance(data, dict) or 'rows' not in data:
        raise InputError(f'{source}: a profile needs a "rows" list')
    unknown = sorted(set(map(str, data)) - {'rows', 'interpolation', 'end', 'duration_s', 'name',
                                            'description'})
    if unknown:
        raise InputError(f'{source}: unknown key(s) {unknown}')
    items = data['rows']
    if not isinstance(items, list):
        raise InputError(f'{source}: rows must be a list')
    seq = mapping_child(node, 'rows') if node is not None else None
    lines = sequence_lines(seq, len(items))
    rows = []
    for i, item in enumerate(items):
        name = f'{source}: row {i + 1}' + (f' (line {lines[i]})' if lines[i] else '')
        try:
            if isinstance(item, dict):
                bad = sorted(set(map(str, item)) - {'t', 'axes', 'buttons'})
                if bad:
                    raise InputError(f'unknown key(s) {bad} (expected t, axes, buttons)')
                if 't' not in item:
                    raise InputError('missing t')
                rows.append(_row(item['t'], item.get('axes'), item.get('buttons'), lines[i]))
            elif isinstance(item, list) and 1 <= len(item) <= 3:
                rows.append(_row(item[0], item[1] if len(item) > 1 else None,
                                 item[2] if len(item) > 2 else None, lines[i]))
            else:
                raise InputError(f'{item!r} is not a row ({{t, axes, buttons}} or '
                                 f'[t, axes, buttons])')
        except InputError as exc:
            raise InputError(f'{name}: {exc}') from None
    return _finish_profile(rows, source, str(data.get('interpolation', 'step')),
                           str(data.get('end', 'neutral')), data.get('duration_s'))


def parse_profile_csv(text: str, source: str, interpolation: str = 'step',
                      end: str = 'neutral') -> Profile:
    """A profile from CSV: a header ``time_s,roll,pitch,yaw,throttle,takeoff,land,flip,mode``
    (any subset of the axis/button names, or ``a0..a3``/``b0..b3``), then one row per key frame.
    """
    header: list[str] | None = None
    rows: list[ProfileRow] = []
    aliases = {**{n: ('a', i) for i, n in enumerate(AXIS_NAMES)},
               **{f'a{i}': ('a', i) for i in range(N_AXES)},
               **{n: ('b', i) for i, n in enumerate(BUTTON_NAMES)},
               **{f'b{i}': ('b', i) for i in range(N_BUTTONS)}}
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        fields = [f.strip() for f in line.split(',')]
        if header is None:
            header = [f.lower() for f in fields]
            bad = [h for h in header[1:] if h not in aliases]
            if header[0] not in ('time_s', 't') or bad or len(set(header)) != len(header):
                raise InputError(f'{source}: line {n}: header must start with time_s and name '
                                 f'columns from {AXIS_NAMES + BUTTON_NAMES}'
                                 + (f' (unknown: {bad})' if bad else ''))
            continue
        name = f'{source}: row {len(rows) + 1} (line {n})'
        try:
            if len(fields) != len(header):
                raise InputError(f'expected {len(header)} columns, got {len(fields)}')
            vals: list[Any] = []
            for f in fields:
                try:
                    vals.append(float(f))
                except ValueError:
                    vals.append(f)
            axes: list[Any] = [0.0] * N_AXES
            buttons: list[Any] = [0] * N_BUTTONS
            for h, v in zip(header[1:], vals[1:]):
                kind, idx = aliases[h]
                if kind == 'a':
                    axes[idx] = v
                else:
                    buttons[idx] = int(v) if isinstance(v, float) and v.is_integer() else v
            rows.append(_row(vals[0], axes, buttons, n))
        except InputError as exc:
            raise InputError(f'{name}: {exc}') from None
    if header is None:
        raise InputError(f'{source}: empty profile')
    return _finish_profile(rows, source, interpolation, end, None)


def load_profile(path: str | Path) -> Profile:
    """A profile from a ``.csv`` or YAML file."""
    text = read_text(path)
    if str(path).lower().endswith('.csv'):
        return parse_profile_csv(text, str(path))
    return parse_profile_yaml(text, str(path))


__all__ = [
    'AXIS_NAMES', 'BUTTON_NAMES', 'DeviceLost', 'DeviceMap', 'JoyFrame', 'JsDevice', 'JsEvent',
    'JsState', 'KeyboardMapper', 'NEUTRAL', 'Profile', 'ProfileRow', 'decode_js_events',
    'load_profile', 'pack_js_event', 'parse_profile_csv', 'parse_profile_yaml', 'scale_axis',
]
