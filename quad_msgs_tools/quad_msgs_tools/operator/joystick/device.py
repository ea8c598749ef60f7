"""The Linux joystick device (ROS-free): js_event decoding, raw state, device map, re-plug.

A ``/dev/input/js*`` device (or any file/FIFO carrying js_event records, as the tests' fake
devices do) is read non-blocking through the kernel joystick API. Raw axes are scaled to [-1, 1]
as the ROS ``joy`` driver does (deadzone cut out, sign inverted), then ``DeviceMap`` picks the
device axis/button that feeds each slot of the layout (``layout.py``).

Re-plug: a read error or end of file raises ``DeviceLost`` and closes the device (the node then
publishes NEUTRAL, not the last state); ``open()`` again (the node retries every
``reconnect_period_s``) starts from a cleared state, so a re-plugged pad never replays its old
deflection.
"""
from dataclasses import dataclass, field
import errno
import os
from pathlib import Path
import struct

from quad_msgs_tools.operator.joystick.layout import (AXIS_NAMES, BUTTON_NAMES, JoyFrame, N_AXES,
                                                      N_BUTTONS)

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
