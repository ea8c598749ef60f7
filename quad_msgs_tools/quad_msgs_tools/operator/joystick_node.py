"""joystick: the pilot's sticks as sensor_msgs/Joy, from a Linux joystick, keyboard or script.

Usage::

    python -m quad_msgs_tools.operator.joystick_node --ros-args -r __ns:=/quad \\
        --params-file ros2_ws/config/operator.yaml -p source:=keyboard
    ... -p source:=device -p device:=/dev/input/js0
    ... -p source:=profile -p profile_file:=ros2_ws/scenarios/profiles/fbw_demo.yaml

Publishes:
    /joy (sensor_msgs/Joy, reliable, depth 10) at ``rate_hz``: axes [roll, pitch, yaw, throttle]
        in [-1, 1] (+ = left, forward, turn left, climb), buttons [takeoff, land, flip, mode];
        header.stamp = node clock (sim time), frame_id ``frame_id``. See docs/operator.md.
    /diagnostics (diagnostic_msgs/DiagnosticArray): the source's health, every
        ``diagnostics_period_s``; a WARN the moment a source is lost (device unplugged or read
        error, terminal closed, profile over, clock stalled), while /joy carries neutral sticks.

Sources (parameter ``source``):
    device    a /dev/input/js* device through the kernel joystick API (struct js_event), read
              non-blocking; axes scaled to [-1, 1] with ``deadzone`` as the ROS joy driver does,
              then mapped to the layout by ``device_axis_map``/``device_axis_scale``/
              ``device_button_map``. A lost device is re-opened every ``reconnect_period_s``.
    keyboard  keys from the terminal (stdin, or ``keyboard_tty``), no echo, non-canonical
              (works over ssh): w/s pitch, a/d roll, q/e yaw, r/f throttle, space centre,
              t take-off, l land, x flip, m mode; sticks spring back after ``key_hold_s``.
    profile   a scripted profile file (YAML or CSV key frames) played against the node clock
              (sim time under use_sim_time); t = 0 is the first tick.

Parameters:
    source (string, 'keyboard'), rate_hz (double, 50.0), frame_id (string, 'joy'),
    device (string, '/dev/input/js0'), deadzone (double, 0.05), device_axis_map
    (int[4], [3, 4, 0, 1]), device_axis_scale (double[4], [1, 1, 1, 1]), device_button_map
    (int[4], [0, 1, 2, 3]), reconnect_period_s (double, 1.0), keyboard_tty (string, '' = stdin),
    key_deflection (double, 0.5), key_hold_s (double, 0.6), button_hold_s (double, 0.3),
    profile_file (string; a relative name not found is looked up under ros2_ws/scenarios/),
    stale_timeout_s (double, 1.0: wall seconds without a fresh sample, e.g.
    a stalled /clock, before neutral + WARN), diagnostics_period_s (double, 1.0).
"""
import os
import sys
import termios
import time
from typing import Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy

from quad_msgs_tools import diagnostics, qos, topics
from quad_msgs_tools.params import ConfigError, declare_parameters, Param
from quad_msgs_tools.process import run_node
from quad_msgs_tools.operator._common import resolve_operator_file
from quad_msgs_tools.operator.joystick import (DeviceLost, DeviceMap, JoyFrame, JsDevice,
                                               KeyboardMapper, KEYMAP_HELP, load_profile, NEUTRAL)
from quad_msgs_tools.operator.mission_io import InputError

PARAMS = [
    Param('source', 'keyboard', 'input source: device | keyboard | profile',
          choices=('device', 'keyboard', 'profile')),
    Param('rate_hz', 50.0, 'Joy publish rate [Hz] (node clock for a profile, wall otherwise)',
          1.0, 1000.0),
    Param('frame_id', 'joy', 'header.frame_id of the Joy messages'),
    Param('device', '/dev/input/js0', 'Linux joystick device (kernel joystick API)'),
    Param('deadzone', 0.05, 'fraction of axis travel cut out around centre (as ROS joy)',
          0.0, 0.9),
    Param('device_axis_map', [3, 4, 0, 1],
          'device axis feeding [roll, pitch, yaw, throttle] (-1: none)', -1, 255),
    Param('device_axis_scale', [1.0, 1.0, 1.0, 1.0],
          'sign/scale of [roll, pitch, yaw, throttle] after the ROS joy scaling', -1.0, 1.0),
    Param('device_button_map', [0, 1, 2, 3],
          'device button feeding [takeoff, land, flip, mode] (-1: none)', -1, 255),
    Param('reconnect_period_s', 1.0, 're-open a lost device this often [s, wall]', 0.05, 60.0),
    Param('keyboard_tty', '', "terminal to read keys from ('' = stdin)"),
    Param('key_deflection', 0.5, 'stick deflection of a lower-case key (upper case: 1.0)',
          0.05, 1.0),
    Param('key_hold_s', 0.6, 'a stick springs back this long after its last key [s, wall]',
          0.05, 10.0),
    Param('button_hold_s', 0.3, 'a button reads 1 this long after its key [s, wall]',
          0.02, 10.0),
    Param('profile_file', '', 'scripted profile (YAML or CSV) for source=profile'),
    Param('stale_timeout_s', 1.0,
          'wall seconds without a fresh sample (e.g. /clock stalled) before neutral + WARN',
          0.05, 60.0),
    Param('diagnostics_period_s', 1.0, 'period of the /diagnostics status [s, wall]', 0.1, 60.0),
]


class JoystickNode(Node):
    """Publishes Joy from one source; neutral and a WARN whenever the source is lost."""

    def __init__(self) -> None:
        super().__init__('joystick')
        v = declare_parameters(self, PARAMS)
        self._p = v
        self._source = v['source']
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._pub = self.create_publisher(Joy, topics.JOY, qos.COMMAND)
        self._diag = diagnostics.DiagnosticsReporter(self)
        self._last_publish_wall = time.monotonic()
        self._stalled = False
        self._lost_reason = ''         # '' while the source is healthy
        self._status_msg = 'starting'
        self._dev: JsDevice | None = None
        self._kbd: KeyboardMapper | None = None
        self._tty_fd: int | None = None
        self._tty_saved = None
        self._tty_own = False
        self._profile = None
        self._t0_ns: int | None = None
        period = 1.0 / v['rate_hz']

        if self._source == 'device':
            try:
                dmap = DeviceMap(tuple(int(i) for i in v['device_axis_map']),
                                 tuple(float(k) for k in v['device_axis_scale']),
                                 tuple(int(i) for i in v['device_button_map']))
            except ValueError as exc:
                raise ConfigError(f"parameter 'device_axis_map'/'device_button_map': {exc}")
            self._dmap = dmap
            self._dev = JsDevice(v['device'], v['deadzone'])
            self._next_reconnect = 0.0
            self._got_events = False
            self._try_open()
            self._timer = self.create_timer(period, self._tick_device, clock=self._wall)
        elif self._source == 'keyboard':
            self._open_tty(v['keyboard_tty'])
            self._kbd = KeyboardMapper(v['key_deflection'], v['key_hold_s'], v['button_hold_s'])
            self._timer = self.create_timer(period, self._tick_keyboard, clock=self._wall)
        else:
            if not v['profile_file']:
                raise ConfigError("parameter 'profile_file': source=profile needs a file")
            try:
                self._profile = load_profile(resolve_operator_file(v['profile_file']))
            except InputError as exc:
                raise ConfigError(f"parameter 'profile_file': {exc}") from None
            self._status_msg = f'profile {v["profile_file"]} waiting for the clock'
            # Sim-time timer: ticks on /clock, so the profile follows sim time exactly.
            self._timer = self.create_timer(period, self._tick_profile)
        self._watchdog = self.create_timer(0.1, self._check_stale, clock=self._wall)
        self._diag_timer = self.create_timer(v['diagnostics_period_s'], self._publish_status,
                                             clock=self._wall)
        self.get_logger().info(f'joystick source {self._source} at {v["rate_hz"]:g} Hz on '
                               f'{self._pub.topic_name}')

    # ---------------------------------------------------------------- publishing and health
    def _publish(self, frame: JoyFrame) -> None:
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._p['frame_id']
        msg.axes = [float(a) for a in frame.axes]
        msg.buttons = [int(b) for b in frame.buttons]
        self._pub.publish(msg)
        self._last_publish_wall = time.monotonic()
        if self._stalled:
            self._stalled = False
            self.get_logger().info('joystick samples flowing again')

    def _lost(self, reason: str) -> None:
        """The source went away: neutral sticks now, one WARN (log + /diagnostics)."""
        if self._lost_reason != reason:
            self._lost_reason = reason
            self.get_logger().warning(f'{reason}: publishing neutral sticks')
            self._diag.report(diagnostics.WARN, f'{reason}: sticks centred', name='joystick',
                              source=self._source)
        self._status_msg = reason

    def _healthy(self, message: str) -> None:
        if self._lost_reason:
            self.get_logger().info(f'joystick source back: {message}')
            self._diag.report(diagnostics.OK, message, name='joystick', source=self._source)
        self._lost_reason = ''
        self._status_msg = message

    def _publish_status(self) -> None:
        level = diagnostics.WARN if (self._lost_reason or self._stalled) else diagnostics.OK
        self._diag.set_status('joystick', level, self._status_msg, source=self._source)
        self._diag.publish_periodic()

    def _check_stale(self) -> None:
        """No fresh sample for stale_timeout_s (e.g. /clock stopped): neutral + WARN."""
        idle = time.monotonic() - self._last_publish_wall
        if idle > self._p['stale_timeout_s'] and not self._stalled:
            self._publish(NEUTRAL)
            self._stalled = True
            msg = f'no fresh joystick sample for {idle:.1f} s (clock stalled?)'
            self.get_logger().warning(f'{msg}: publishing neutral sticks')
            self._diag.report(diagnostics.WARN, f'{msg}: sticks centred', name='joystick',
                              source=self._source)
            self._status_msg = msg

    # ---------------------------------------------------------------- device
    def _try_open(self) -> None:
        assert self._dev is not None
        self._next_reconnect = time.monotonic() + self._p['reconnect_period_s']
        try:
            self._dev.open()
            self._got_events = False
            if not self._lost_reason:
                self._status_msg = f'{self._dev.path} open'
        except DeviceLost as exc:
            self._lost(f'joystick device lost: {exc.strerror}')

    def _tick_device(self) -> None:
        dev = self._dev
        assert dev is not None
        if not dev.is_open and time.monotonic() >= self._next_reconnect:
            self._try_open()
        if dev.is_open:
            try:
                events = dev.read_events()
                if events and not self._got_events:
                    self._got_events = True
                    self._healthy(f'{dev.path} connected')
            except DeviceLost as exc:
                self._lost(f'joystick device lost: {exc.strerror}')
                self._next_reconnect = time.monotonic() + self._p['reconnect_period_s']
        frame = self._dmap.frame(dev.state) if dev.is_open and not self._lost_reason else NEUTRAL
        self._publish(frame)

    # ---------------------------------------------------------------- keyboard
    def _open_tty(self, path: str) -> None:
        try:
            if path:
                fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
                self._tty_own = True
            else:
                fd = sys.stdin.fileno()
                os.set_blocking(fd, False)
        except OSError as exc:
            raise ConfigError(f"parameter 'keyboard_tty': cannot open {path}: {exc}") from None
        if not os.isatty(fd):
            raise ConfigError("parameter 'keyboard_tty': source=keyboard needs a terminal "
                              f"({path or 'stdin'} is not one)")
        self._tty_fd = fd
        self._tty_saved = termios.tcgetattr(fd)
        attrs = termios.tcgetattr(fd)
        attrs[3] &= ~(termios.ICANON | termios.ECHO)   # keys at once, no echo; signals kept
        attrs[6][termios.VMIN] = 1      # with O_NONBLOCK: no key -> EAGAIN, hangup -> EOF/EIO
        attrs[6][termios.VTIME] = 0
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
        try:
            os.write(fd, (KEYMAP_HELP.format(hold=self._p['key_hold_s']) + '\n').encode())
        except OSError:
            pass
        self._status_msg = f'keyboard on {path or "stdin"}'

    def _close_tty(self) -> None:
        if self._tty_fd is None:
            return
        try:
            termios.tcsetattr(self._tty_fd, termios.TCSANOW, self._tty_saved)
        except (OSError, termios.error):
            pass
        if self._tty_own:
            try:
                os.close(self._tty_fd)
            except OSError:
                pass
        else:
            try:
                os.set_blocking(self._tty_fd, True)
            except OSError:
                pass
        self._tty_fd = None

    def _tick_keyboard(self) -> None:
        kbd = self._kbd
        assert kbd is not None
        now = time.monotonic()
        if self._tty_fd is not None:
            try:
                while True:
                    data = os.read(self._tty_fd, 256)
                    if not data:
                        raise OSError('end of input')
                    kbd.feed(data, now)
                    if len(data) < 256:
                        break
            except BlockingIOError:
                pass
            except OSError as exc:
                self._close_tty()
                kbd.centre()
                self._lost(f'keyboard lost ({exc})')
        if kbd.quit_requested:
            raise KeyboardInterrupt
        self._publish(kbd.frame(now) if self._tty_fd is not None else NEUTRAL)

    # ---------------------------------------------------------------- profile
    def _tick_profile(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self._t0_ns is None:
            self._t0_ns = now_ns
            self._healthy(f'profile {self._p["profile_file"]} playing')
        t_s = (now_ns - self._t0_ns) * 1e-9
        frame, over = self._profile.sample(t_s)
        if over and self._profile.end == 'neutral':
            self._lost('joystick profile ended')
        self._publish(frame)

    def destroy_node(self) -> None:
        self._close_tty()
        if self._dev is not None:
            self._dev.close()
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> None:
    sys.exit(run_node(JoystickNode, args))


if __name__ == '__main__':
    main()
