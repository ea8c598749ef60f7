"""The keyboard source (ROS-free): key map, help text, and the mapper with spring-back sticks.

Keys come from a terminal in non-canonical mode without echo (so it works over ssh): w/s pitch,
a/d roll, q/e yaw, r/f throttle (arrows = w/s/a/d, upper case = full stick), space centres all,
t/l/x/m press take-off/land/flip/mode, Ctrl-C/Ctrl-D quit. A stick springs back to centre when
no key repeats for ``key_hold_s``; a button reads 1 for ``button_hold_s``.
"""
from dataclasses import dataclass, field
import math

from quad_msgs_tools.operator.joystick.layout import JoyFrame, N_AXES, N_BUTTONS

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
