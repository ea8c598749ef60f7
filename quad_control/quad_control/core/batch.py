"""Deterministic in-process closed loop: quad_plant Plant + layers 1-3, no DDS.

Schedule (DESIGN.md timing; rates are arguments): plant 1 kHz, angle layer 500 Hz, height and
position layers 100 Hz, layer-4 hooks 100 Hz. Within one plant tick k (t = k dt) the order is::

    if outer tick:  hooks(runner, t)  ->  height.update, position.update   (state at t)
    if angle tick:  angle.update -> mixer -> voltages (held until the next angle tick)
                    motor override, if set, replaces the voltages (looping, raw tests)
    if log tick:    append a log row (state at t, the voltages applied over [t, t + dt))
    state <- plant.step(state, voltages, dt)

Reference sources:

- ``set_position_ref(x, y, z, yaw)``: world ENU [m], yaw [rad]; used by the height layer (z) and
  the position layer (x, y, yaw).
- ``set_height_ref(z, vz)``: a moving height reference [m] and its rate [m/s] (layer 4's planned
  z in TRAJECTORY, as the height node follows ``trajectory_ref``); the next
  ``set_position_ref`` makes it a step reference again (rate 0).
- ``set_attitude_ref(roll, pitch, yaw)``: external attitude reference (layer 4: LQT, fly-by-wire).
  It is used whenever the position layer is disabled (``disable_position=True`` does both); with
  the position layer enabled the position layer's output wins.
- ``set_thrust(thrust_n)``: collective used while the height layer is disabled (default m g).
- ``set_motor_override(v4)`` / ``clear_motor_override()``: raw rotor voltages that replace the
  angle layer (the looping automaton's open-loop states).

Realism (optional, all off by default; off, the loop and its results are exactly as before):

- ``wind``: a ``quad_plant.core.wind.WindConfig`` (or ``WindModel``). At every wind tick
  (``update_rate_hz``, 100 Hz default) the wind is sampled from the state and written into the
  plant (``Plant.set_wind``), held over the plant steps until the next tick.
- ``sensors``: a ``quad_plant.core.sensors.SensorSuiteConfig`` (or ``SensorSuite``): the IMU
  is sampled at every angle tick (its rate must equal ``angle_rate_hz``) from the body rate at t
  and the mean specific force since the last sample; the position sensor measures at its rate
  and delivers after its latency; the height sensor at its rate.
- ``estimator``: an object with the StateEstimator interface of
  ``quad_navigation.core.estimator`` (``initialize(t, accel, fix)``, ``predict(imu)``,
  ``update_position(fix)``, ``update_height(sample)``, ``xn`` (17,) nominal state with p, v, q
  at 0:10, ``body_rate_rad_s``, ``health``); needs ``sensors``. It is initialised at t = 0 from
  the IMU sample and a fix measured at t = 0 (the estimator is taken to have run on the ground
  before this hovering start), then predicts at every IMU sample and fuses every fix and height
  sample as they are delivered. The layers then read the estimate instead of the truth, the same
  quantities as before: height z, vz, roll, pitch and position x, y, yaw at the outer rate, the
  angle layer roll, pitch, yaw and the bias-corrected body rates at the angle rate.
  ``runner.nav_state`` is what the controllers read (the truth when the estimator is off), for
  layer-4 hooks.

Per tick the realism steps run first: wind -> IMU -> estimator predict -> position/height
measurements and updates -> (outer, angle, log as above).

Example::

    r = BatchRunner(os4_params())
    r.set_position_ref(1.0, 0.0, 1.0, 0.0)
    r.run(10.0)
    log = r.log()            # BatchLog of numpy arrays
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from quad_control.core.angle import AngleController
from quad_control.core.height import HEIGHT_STATE_CODES, HeightAutomaton, HeightOutput
from quad_control.core.mixer import Mixer, MixResult
from quad_control.core.position import PositionPDT1
from quad_plant.core.params import Effects, VehicleParams
from quad_plant.core.plant import Plant
from quad_plant.core.rotation import euler_zyx_wxyz
from quad_plant.core.environment import Environment
from quad_plant.core.sensors import SensorSuite
from quad_plant.core.wind import WindConfig, WindModel

Hook = Callable[['BatchRunner', float], None]

LOG_FIELDS = ('t_s', 'state', 'euler_rad', 'position_ref', 'attitude_ref_rad', 'thrust_cmd_n',
              'voltages_v', 'height_state', 'mix_rp_scale', 'mix_yaw_scale',
              'mix_collective_shift_v', 'mix_saturated')


@dataclass
class BatchLog:
    """Closed-loop log, one row per log tick.

    Attributes:
        t_s: (N,) time [s].
        state: (N, 25) plant state (quad_plant.core.state layout: pos, vel, quat wxyz, omega_b,
            rotor speeds, energy, induced velocity).
        euler_rad: (N, 3) roll, pitch, yaw [rad] (ZYX).
        position_ref: (N, 4) x, y, z [m], yaw [rad] (world).
        attitude_ref_rad: (N, 3) roll, pitch, yaw reference seen by the angle layer (before its
            clamp).
        thrust_cmd_n: (N,) collective thrust command [N].
        voltages_v: (N, 4) rotor voltages applied [V].
        height_state: (N,) 0 IDLE, 1 CHANGE, 2 SETTLE, 3 HOVER, -1 height layer disabled.
        mix_rp_scale, mix_yaw_scale, mix_collective_shift_v: (N,) mixer saturation report.
        mix_saturated: (N,) bool.
        nav_state: (N, 13) what the controllers read: position, velocity (world), quaternion
            [w, x, y, z], body rate; the estimate when an estimator runs, else None.
        wind_w_m_s: (N, 3) wind acting on the plant, world ENU [m/s], or None without wind.
        estimator_health: (N,) health strings of the estimator, or None.
    """

    t_s: np.ndarray
    state: np.ndarray
    euler_rad: np.ndarray
    position_ref: np.ndarray
    attitude_ref_rad: np.ndarray
    thrust_cmd_n: np.ndarray
    voltages_v: np.ndarray
    height_state: np.ndarray
    mix_rp_scale: np.ndarray
    mix_yaw_scale: np.ndarray
    mix_collective_shift_v: np.ndarray
    mix_saturated: np.ndarray
    nav_state: Optional[np.ndarray] = None
    wind_w_m_s: Optional[np.ndarray] = None
    estimator_health: Optional[np.ndarray] = None

    @property
    def position_m(self) -> np.ndarray:
        """(N, 3) world position [m]."""
        return self.state[:, 0:3]

    @property
    def velocity_m_s(self) -> np.ndarray:
        """(N, 3) world velocity [m/s]."""
        return self.state[:, 3:6]


#: ZYX Euler angles of four quaternion scalars (quad_plant.core.rotation; the one definition).
euler_from_quat = euler_zyx_wxyz


class BatchRunner:
    """Plant + angle/height/position layers on a fixed schedule.

    Args:
        params: vehicle parameters.
        design: a ``ControllerDesign`` (default: ``design.cached_design(params)``; importing
            python-control only then).
        effects: plant effects (default all on).
        rotor_scale: plant thrust scale per rotor (imbalance, MODEL_SPEC 4.3).
        mixer_rotor_scale: scale factors the mixer compensates (None: off).
        backend: plant backend ('numba' or 'numpy').
        initial_position_m: start position (world) [m].
        initial_yaw_rad: start yaw [rad].
        rotors_at_hover: start with rotors at hover speed (hovering start).
        plant_rate_hz, angle_rate_hz, outer_rate_hz, log_rate_hz: schedule; each of the last three
            must divide plant_rate_hz.
        tilt_compensation: height-layer tilt compensation.
        angle_off: what the rotors get while the angle layer is disabled and no override is
            set: 'collective' (four equal voltages of the current collective thrust) or
            'no_command' (as plant_sim with no motor_cmd: the last voltages are held for
            esc_timeout_s, then the motors are off -- the node graph's LANDED).
        esc_timeout_s: plant_sim's command_timeout_s, for angle_off='no_command'.
        wind: WindConfig or WindModel (None: calm air, the plant's wind untouched).
        sensors: SensorSuiteConfig or SensorSuite (None: no sensor models).
        estimator: a StateEstimator-like object (None: the layers read the truth); needs
            ``sensors``.
    """

    def __init__(self, params: VehicleParams, design: Optional[object] = None,
                 effects: Optional[Effects] = None,
                 rotor_scale: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
                 mixer_rotor_scale: Optional[Sequence[float]] = None,
                 backend: str = 'numba',
                 initial_position_m: Sequence[float] = (0.0, 0.0, 1.0),
                 initial_yaw_rad: float = 0.0, rotors_at_hover: bool = True,
                 plant_rate_hz: float = 1000.0, angle_rate_hz: float = 500.0,
                 outer_rate_hz: float = 100.0, log_rate_hz: float = 100.0,
                 tilt_compensation: bool = True, angle_off: str = 'collective',
                 esc_timeout_s: float = 0.2,
                 wind: Optional[object] = None, sensors: Optional[object] = None,
                 estimator: Optional[object] = None) -> None:
        if angle_off not in ('collective', 'no_command'):
            raise ValueError(f"angle_off: 'collective' or 'no_command', got {angle_off!r}")
        self.angle_off = angle_off
        self.esc_timeout_s = float(esc_timeout_s)
        self._last_command_s = 0.0
        if design is None:
            from quad_control.core.design import cached_design  # noqa: PLC0415
            design = cached_design(params)
        self.params = params
        self.design = design
        self.plant = Plant(params, effects=effects or Effects(), rotor_scale=tuple(rotor_scale),
                           backend=backend)
        self.dt_s = 1.0 / plant_rate_hz

        def div(rate: float, name: str) -> int:
            n = int(round(plant_rate_hz / rate))
            if n < 1 or abs(n * rate - plant_rate_hz) > 1e-6 * plant_rate_hz:
                raise ValueError(f'{name} must divide plant_rate_hz')
            return n
        self._angle_div = div(angle_rate_hz, 'angle_rate_hz')
        self._outer_div = div(outer_rate_hz, 'outer_rate_hz')
        self._log_div = div(log_rate_hz, 'log_rate_hz')
        self.mixer = Mixer(params, rotor_scale_compensation=mixer_rotor_scale)
        self.angle = AngleController(design.angle, self.mixer)  # type: ignore[attr-defined]
        self.height = HeightAutomaton(design.height, self.mixer.characteristic,  # type: ignore
                                      rate_hz=outer_rate_hz, tilt_compensation=tilt_compensation)
        self.position = PositionPDT1(design.position, rate_hz=outer_rate_hz)  # type: ignore
        self.hover_thrust_n = params.mass_kg * params.gravity_m_s2
        self.state = self.plant.initial_state(position_m=tuple(initial_position_m),
                                              yaw_rad=initial_yaw_rad,
                                              rotors_at_hover=rotors_at_hover)
        self.step_index = 0
        p = self.state
        self.position_ref = [float(p[0]), float(p[1]), float(p[2]), float(initial_yaw_rad)]
        self.z_rate_ref = 0.0
        self.attitude_ref_ext = [0.0, 0.0, float(initial_yaw_rad)]
        self.enabled: Dict[str, bool] = {'angle': True, 'height': True, 'position': True}
        self.thrust_ext_n = self.hover_thrust_n
        self.motor_override: Optional[np.ndarray] = None
        #: the angle layer runs the flip's level-first law (AngleController.level_first)
        self.level_first = False
        self.hooks: List[Hook] = []
        self.attitude_ref = [0.0, 0.0, float(initial_yaw_rad)]
        self.thrust_cmd_n = self.hover_thrust_n
        self.last_height: Optional[HeightOutput] = None
        self.last_mix: Optional[MixResult] = None
        self.voltages_v = self.mixer.hold_voltages(self.hover_thrust_n)
        self._rows: List[tuple] = []
        self._setup_realism(div, wind, sensors, estimator, angle_rate_hz)

    # ---------------------------------------------------------------- realism set-up
    def _setup_realism(self, div, wind, sensors, estimator, angle_rate_hz: float) -> None:
        if estimator is not None and sensors is None:
            raise ValueError('estimator: needs sensors')
        # wind and sensors: quad_plant.core.environment, the same glue the plant node steps
        env = Environment(self.plant, self.dt_s, wind=wind, sensors=sensors,
                          gravity_m_s2=self.params.gravity_m_s2)
        if env.sensors is not None and env.imu_div != self._angle_div:
            raise ValueError('sensors: the IMU rate must equal angle_rate_hz')
        self.env = env
        self.wind: Optional[WindModel] = env.wind
        self.sensors: Optional[SensorSuite] = env.sensors
        self.estimator = estimator
        self._nav = None
        self._realism_chunk()
        if estimator is not None:
            self._nav = np.full(25, np.nan)
            self._nav[0:13] = self.state[0:13]
            self._nav_list = self.state[0:13].tolist()
            self._nav_fresh = True

    def _realism_chunk(self) -> None:
        env = self.env
        self._realism = env.wind is not None or env.sensors is not None
        if not self._realism:
            return
        chunk = 0
        for d in [self._angle_div, self._outer_div, self._log_div] + env.divisors:
            chunk = math.gcd(chunk, d)
        self._real_chunk = chunk

    def change_wind(self, block) -> WindConfig:
        """A wind change from now on (a scenario's ``wind`` entry):
        quad_plant.core.environment.Environment.change_wind at the current step, as plant_sim
        does for its ``wind.update`` parameter. Returns the wind now in force."""
        was = self._realism
        cfg = self.env.change_wind(block, self.t_s)
        self.wind = self.env.wind
        self._realism_chunk()
        if self._realism and not was:       # the log rows so far get the realism columns
            self._rows[:] = [r + (None, np.zeros(3), None) for r in self._rows]
        return cfg

    @property
    def nav_state(self) -> np.ndarray:
        """(25,) the state the controllers read: the plant state, or with an estimator a vector
        whose 0:13 are the estimate (pos, vel, quat, body rate) and 13:25 NaN (not estimated)."""
        if self._nav is None:
            return self.state
        if not self._nav_fresh:
            self._nav[0:13] = self._nav_list
            self._nav_fresh = True
        return self._nav

    # ---------------------------------------------------------------- inputs
    @property
    def t_s(self) -> float:
        """Simulation time [s]."""
        return self.step_index * self.dt_s

    def set_position_ref(self, x_m: float, y_m: float, z_m: float, yaw_rad: float) -> None:
        """Reference position (world ENU) [m] and yaw [rad] for the height and position layers."""
        vals = [float(x_m), float(y_m), float(z_m), float(yaw_rad)]
        if not all(math.isfinite(v) for v in vals):
            raise ValueError('set_position_ref: non-finite reference')
        self.position_ref = vals
        self.z_rate_ref = 0.0

    def set_height_ref(self, z_m: float, vz_m_s: float = 0.0) -> None:
        """A moving height reference [m] with its rate [m/s] (HeightAutomaton vz_ref_m_s)."""
        z, vz = float(z_m), float(vz_m_s)
        if not (math.isfinite(z) and math.isfinite(vz)):
            raise ValueError('set_height_ref: non-finite reference')
        self.position_ref[2] = z
        self.z_rate_ref = vz

    def set_attitude_ref(self, roll_rad: float, pitch_rad: float, yaw_rad: float,
                         disable_position: bool = False) -> None:
        """External attitude reference [rad], used while the position layer is disabled."""
        vals = [float(roll_rad), float(pitch_rad), float(yaw_rad)]
        if not all(math.isfinite(v) for v in vals):
            raise ValueError('set_attitude_ref: non-finite reference')
        self.attitude_ref_ext = vals
        if disable_position:
            self.enabled['position'] = False

    def set_thrust(self, thrust_n: float) -> None:
        """Collective thrust [N] used while the height layer is disabled."""
        self.thrust_ext_n = float(thrust_n)

    def enable(self, angle: Optional[bool] = None, height: Optional[bool] = None,
               position: Optional[bool] = None) -> None:
        """Switch layers on/off (None leaves a layer as it is).

        Re-enabling the position layer restarts its filter at the measured position (no kick).
        With the angle layer off and no override the rotors get the voltages of the current
        collective thrust with no differential.
        """
        if position is not None:
            if position and not self.enabled['position']:
                nav = self.nav_state
                self.position.reset(float(nav[0]), float(nav[1]))
            self.enabled['position'] = bool(position)
        if height is not None:
            self.enabled['height'] = bool(height)
        if angle is not None:
            self.enabled['angle'] = bool(angle)

    def set_motor_override(self, voltages_v: Sequence[float]) -> None:
        """Raw rotor voltages (4,) [V] that replace the angle layer until cleared."""
        v = np.asarray(voltages_v, dtype=float).reshape(4)
        if not np.all(np.isfinite(v)):
            raise ValueError('set_motor_override: non-finite voltage')
        self.motor_override = np.clip(v, 0.0, self.params.u_max_v)

    def clear_motor_override(self) -> None:
        """Give the rotors back to the angle layer."""
        self.motor_override = None

    def add_hook(self, callback: Hook) -> None:
        """Register callback(runner, t_s), called at the outer rate before the outer layers."""
        self.hooks.append(callback)

    # ---------------------------------------------------------------- measurements
    def euler(self) -> tuple:
        """(roll, pitch, yaw) [rad] of the current (true) state."""
        s = self.state
        return euler_from_quat(s[6], s[7], s[8], s[9])

    def nav_euler(self) -> tuple:
        """(roll, pitch, yaw) [rad] the controllers read (of ``nav_state``)."""
        s = self.nav_state
        return euler_from_quat(s[6], s[7], s[8], s[9])

    # ---------------------------------------------------------------- loop
    def _outer(self, t: float, s: np.ndarray, eul: tuple) -> None:
        for hook in self.hooks:
            hook(self, t)
        ref = self.position_ref
        if self.enabled['height']:
            h = self.height.update(t, ref[2], float(s[2]), float(s[5]), eul[0], eul[1],
                                   self.z_rate_ref)
            self.last_height = h
            self.thrust_cmd_n = h.thrust_n
        else:
            self.thrust_cmd_n = self.thrust_ext_n
        if self.enabled['position']:
            p = self.position.update(float(s[0]), float(s[1]), eul[2], ref[0], ref[1], ref[3])
            self.attitude_ref = [p.roll_ref_rad, p.pitch_ref_rad, p.yaw_ref_rad]
        else:
            self.attitude_ref = list(self.attitude_ref_ext)

    def _angle_tick(self, t: float, q_wxyz, omega_b, eul: tuple) -> None:
        """The 500 Hz angle layer on the attitude it sees (truth or estimate): the cascade and
        mixer, or the flip's level-first law, or, while it is disabled, what the rotors get
        without it (``angle_off``); a motor override replaces all of them."""
        if self.enabled['angle'] and self.level_first:
            mix = self.angle.level_first(q_wxyz, omega_b, self.thrust_cmd_n)
            self.last_mix = mix
            self.voltages_v = mix.voltages_v
        elif self.enabled['angle']:
            a = self.attitude_ref
            mix = self.angle.update(eul[0], eul[1], eul[2], omega_b, a[0], a[1], a[2],
                                    self.thrust_cmd_n)
            self.last_mix = mix
            self.voltages_v = mix.voltages_v
        elif self.angle_off == 'collective':
            self.voltages_v = self.mixer.hold_voltages(self.thrust_cmd_n)
        elif t - self._last_command_s > self.esc_timeout_s:
            self.voltages_v = np.zeros(4)      # no command: the ESCs time out
        if self.motor_override is not None:
            self.voltages_v = self.motor_override
        if self.enabled['angle'] or self.motor_override is not None:
            self._last_command_s = t

    def run(self, duration_s: float) -> None:
        """Advance the closed loop by duration_s [s] (rounded to whole plant steps).

        Every plant step that starts a controller or log period runs those ticks first (the
        outer layers, then the angle layer); the steps between them go to the plant in one
        ``step_n`` call. With wind, sensors or the estimator (``_realism``) their ticks come
        first and the controllers read the measured (or estimated) state instead of the truth.
        """
        n = int(round(duration_s / self.dt_s))
        realism = self._realism
        dt = self.dt_s
        plant_step = self.plant.step
        step_n = getattr(self.plant, 'step_n', None)
        ad, od, ld = self._angle_div, self._outer_div, self._log_div
        chunk = self._real_chunk if realism else math.gcd(math.gcd(ad, od), ld)
        rows = self._rows
        est = self.estimator
        s = self.state
        k_end = self.step_index + n
        while self.step_index < k_end:
            k = self.step_index
            t = k * dt
            if k % chunk == 0:
                m_s = self._realism_tick(k, t, s) if realism else s
                eul = euler_from_quat(m_s[6], m_s[7], m_s[8], m_s[9])
                if k % od == 0:
                    self.state = s
                    self._outer(t, m_s, eul)
                    s = self.state  # a hook may have replaced the state
                if k % ad == 0:
                    self._angle_tick(t, m_s[6:10], (m_s[10], m_s[11], m_s[12]), eul)
                if k % ld == 0:
                    if realism:       # the truth, then what the controllers read
                        rows.append(self._row(t, s, euler_from_quat(s[6], s[7], s[8], s[9]))
                                    + (None if est is None else m_s, self.env.wind_now_w_m_s.copy(),
                                       None if est is None else est.health.value))
                    else:
                        rows.append(self._row(t, s, eul))
            m = min(chunk - k % chunk, k_end - k)  # plant steps until the next event
            if m > 1 and step_n is not None:
                s = step_n(s, self.voltages_v, dt, m)
            else:
                for _ in range(m):
                    s = plant_step(s, self.voltages_v, dt)
            self.step_index = k + m
        self.state = s

    def _realism_tick(self, k: int, t: float, s: np.ndarray) -> list:
        """Wind, sensors (``self.env``) and the estimator at plant step k (time t, state s).

        Returns:
            the 13 values (pos, vel, quat, body rate) the controllers read, as floats.
        """
        env = self.env
        sl = s[0:13].tolist()
        env.wind_tick(k, t, sl)
        if env.sensors is None:
            return sl
        est = self.estimator
        imu = env.imu_tick(k, s, self.voltages_v)
        if imu is not None and est is not None:
            gyro, accel = imu
            if not est.initialized:     # taken to have run on the ground before t = 0
                est.initialize(t, accel, env.sensors.position.measure(
                    t, s[0:3], env.yaw_rad(sl), latency_s=0.0))
            est.predict_raw(t, gyro, accel)
        fixes = env.position_tick(k, t, sl)
        if est is not None:
            for fix in fixes:
                est.update_position(fix)
        h = env.height_tick(k, t, sl)
        if h is not None and est is not None:
            est.update_height(h)
        if est is None:
            return sl
        xl = est.xn[0:13].tolist()
        gl = est.gyro_last
        xl[10] = gl[0] - xl[10]
        xl[11] = gl[1] - xl[11]
        xl[12] = gl[2] - xl[12]
        self._nav_list = xl
        self._nav_fresh = False
        return xl

    def run_until(self, t_end_s: float) -> None:
        """Advance to simulation time t_end_s [s]."""
        self.run(max(0.0, t_end_s - self.t_s))

    def _row(self, t: float, s: np.ndarray, eul: tuple) -> tuple:
        m = self.last_mix
        if self.enabled['height']:
            hs = HEIGHT_STATE_CODES[self.height.state]
        else:
            hs = -1
        if m is None or self.motor_override is not None or not self.enabled['angle']:
            mix = (1.0, 1.0, 0.0, False)
        else:
            mix = (m.roll_pitch_scale, m.yaw_scale, m.collective_shift_v, m.saturated)
        return (t, s.copy(), eul, tuple(self.position_ref), tuple(self.attitude_ref),
                self.thrust_cmd_n, np.array(self.voltages_v, dtype=float), hs) + mix

    def log(self) -> BatchLog:
        """The log so far as numpy arrays (a copy)."""
        rows = self._rows
        if not rows:
            z = np.zeros((0,))
            return BatchLog(z, np.zeros((0, 25)), np.zeros((0, 3)), np.zeros((0, 4)),
                            np.zeros((0, 3)), z, np.zeros((0, 4)), z.astype(int), z, z, z,
                            z.astype(bool))
        cols = list(zip(*rows))
        extra = {}
        if self._realism:
            if self.estimator is not None:
                extra['nav_state'] = np.array(cols[12])
                extra['estimator_health'] = np.array(cols[14], dtype=object)
            if self.wind is not None:
                extra['wind_w_m_s'] = np.array(cols[13])
        return BatchLog(np.array(cols[0]), np.array(cols[1]), np.array(cols[2]),
                        np.array(cols[3]), np.array(cols[4]), np.array(cols[5]),
                        np.array(cols[6]), np.array(cols[7], dtype=int), np.array(cols[8]),
                        np.array(cols[9]), np.array(cols[10]), np.array(cols[11], dtype=bool),
                        **extra)
