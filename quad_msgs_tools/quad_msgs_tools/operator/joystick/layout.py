"""The Joy layout (ROS-free): axis and button names, one sample (JoyFrame) and NEUTRAL.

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
from dataclasses import dataclass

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
