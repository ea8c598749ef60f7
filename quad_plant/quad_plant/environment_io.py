"""The ROS side of plant_sim's wind and sensor models (issue 11): parameters, publishers, ticks.

Glue, not law: the wind, the sensor models and the order they are sampled in are
quad_plant.core.environment.Environment, which the batch twin steps too (the same seed, the same
flight). plant_sim owns one :class:`PlantEnvironment`, ticks it once per plant step (the state at
step k, before the step from it) and publishes its raw IMU sample at the IMU rate; the position
fixes (after their latency) and the barometer samples are published here as they come.

Publishes (with ``sensors.enabled``)
    sensors/position   geometry_msgs/PoseWithCovarianceStamped  stamped at the measurement
    sensors/height     sensor_msgs/FluidPressure  the barometer
(sensors/imu is published by plant_sim with its frame: :meth:`PlantEnvironment.imu_msg`.)
Parameters: :data:`ENVIRONMENT_PARAMS` (plant_sim's card lists them).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from sensor_msgs.msg import FluidPressure
import yaml

from quad_msgs_tools import qos, topics
from quad_msgs_tools.convert import height_msg, position_fix_msg, raw_imu_msg
from quad_msgs_tools.params import ConfigError, Param
from quad_plant.core.environment import Environment, steps_per_period
from quad_plant.core.sensors import HEIGHT_CHOICES, POSITION_PROFILES, sensor_suite_config
from quad_plant.core.wind import describe_wind, parse_wind_config, TURBULENCE_W20_M_S, WindConfig

ENVIRONMENT_PARAMS = [
    Param('wind.speed_m_s', 0.0, 'Steady wind speed [m/s]', min=0.0, max=30.0, read_only=True),
    Param('wind.direction_deg', 0.0, 'Direction the wind blows from, clockwise from north '
          '[deg]', min=-360.0, max=360.0, read_only=True),
    Param('wind.turbulence', 'none', 'Dryden turbulence class (MIL-F-8785C)',
          choices=tuple(TURBULENCE_W20_M_S), read_only=True),
    Param('wind.seed', 0, 'Seed of the turbulence', min=0, max=2 ** 31 - 1, read_only=True),
    Param('sensors.enabled', False, 'Sensor models on: publish sensors/* and ground_truth/odom '
          'instead of the exact imu and odom', read_only=True),
    Param('sensors.position', 'mocap', 'Position sensor profile',
          choices=tuple(sorted(POSITION_PROFILES)), read_only=True),
    Param('sensors.height', 'baro', 'Height sensor', choices=HEIGHT_CHOICES, read_only=True),
    Param('sensors.seed', 0, 'Seed of the sensor noise', min=0, max=2 ** 31 - 1,
          read_only=True),
    Param('sensors.position_stream', True,
          'false: the position sensor stream is lost (a fault to inject)'),
    Param('wind.update', '', 'A wind change at run time (a scenario\'s wind entry): a JSON or '
          'YAML mapping of wind keys that modifies the wind in force from the next step; its '
          'gusts start relative to now', check=lambda v: _wind_update_problem(v)),
]


def _wind_block(text: str) -> dict:
    """The mapping of a ``wind.update`` value (ValueError: not a mapping of wind keys)."""
    try:
        block = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f'not YAML/JSON: {exc}') from None
    if not isinstance(block, dict):
        raise ValueError(f'must be a mapping of wind keys, got {text!r}')
    if 'update_rate_hz' in block:
        raise ValueError('update_rate_hz cannot change in flight')
    parse_wind_config(block)        # every key and value checked (the same rule as applied)
    return block


def _wind_update_problem(value) -> str:
    if not isinstance(value, str) or not value.strip():
        return ''                   # '' (the default) changes nothing
    try:
        _wind_block(value)
    except ValueError as exc:
        return str(exc)
    return ''


class PlantEnvironment:
    """Wind and sensors of plant_sim, built from its parameter values.

    Args:
        node: plant_sim (a quad_msgs_tools.lifecycle.ManagedNode; its ``published`` counters
            get ``position`` and ``height``).
        plant: the plant flown.
        dt_s: the plant step [s].
        values: the node's parameter values (``wind.*``, ``sensors.*``, ``imu_rate_hz``).
        gravity_m_s2: the vehicle's g.

    Raises:
        ConfigError: a parameter the models refuse (named), or an IMU model rate other than
            ``imu_rate_hz``.
    """

    def __init__(self, node, plant, dt_s: float, values: dict, gravity_m_s2: float) -> None:
        v = values
        try:
            wind = WindConfig(speed_m_s=float(v['wind.speed_m_s']),
                              direction_deg=float(v['wind.direction_deg']),
                              turbulence=str(v['wind.turbulence']), seed=int(v['wind.seed']))
        except ValueError as exc:
            raise ConfigError(f"parameter 'wind.{exc}") from None
        sensors = None
        if v['sensors.enabled']:
            try:
                sensors = sensor_suite_config(str(v['sensors.position']),
                                              str(v['sensors.height']), int(v['sensors.seed']))
            except ValueError as exc:
                raise ConfigError(f"parameter '{exc}") from None
        try:
            self.env = Environment(plant, dt_s, wind=None if wind.is_calm else wind,
                                   sensors=sensors, gravity_m_s2=gravity_m_s2, calm_wind=wind)
            if sensors is not None and self.env.imu_div != steps_per_period(
                    float(v['imu_rate_hz']), dt_s, 'imu_rate_hz'):
                raise ValueError(f'the IMU model runs at {sensors.imu.rate_hz:g} Hz, '
                                 f'imu_rate_hz is {v["imu_rate_hz"]:g}')
        except ValueError as exc:
            raise ConfigError(f'sensors/wind: {exc}') from None
        self.node = node
        self.dt_s = float(dt_s)
        self.active = self.env.wind is not None or self.env.sensors is not None
        self.sensors_on = self.env.sensors is not None
        self.last_step = -1             # the last step ticked
        self.imu_sample = None          # the IMU model's last (gyro, accel)
        self._wind_cb = node.add_post_set_parameters_callback(self._on_set)
        self._apply_update(str(v.get('wind.update') or ''))   # given at start: from t = 0
        if self.sensors_on:
            c = sensors.imu
            self.imu_var = (c.gyro_noise_std_rad_s ** 2, c.accel_noise_std_m_s2 ** 2)
            self.pub_fix = node.pub(PoseWithCovarianceStamped, topics.SENSOR_POSITION,
                                    qos.SENSOR_PUB)
            self.pub_height = node.pub(FluidPressure, topics.SENSOR_HEIGHT, qos.SENSOR_PUB)
            node.published.update(position=0, height=0)

    def close(self) -> None:
        """Stop taking wind updates (the node is cleaned up or configured anew)."""
        self.node.remove_post_set_parameters_callback(self._wind_cb)

    def _on_set(self, params) -> None:
        for p in params:
            if p.name == 'wind.update':
                self._apply_update(str(p.value))

    def _apply_update(self, text: str) -> None:
        if not text.strip():
            return                          # '' (the default) changes nothing
        try:
            self.change_wind(_wind_block(text))
        except ValueError as exc:           # valid alone, not on top of the wind in force
            why = f'wind.update not applied: {exc}'
            self.node.get_logger().error(why)
            self.node.diag.report(DiagnosticStatus.ERROR, why, name='wind')

    def change_wind(self, block: dict) -> None:
        """A wind change from the next step on (Environment.change_wind, the batch twin's law):
        called between steps (parameter callbacks run on the stepping thread)."""
        node = self.node
        k = node.step_count
        cfg = self.env.change_wind(block, k * self.dt_s)
        self.active = True
        text = f'wind changed at t = {k * self.dt_s:.3f} s: {describe_wind(cfg)}'
        node.get_logger().info(text)
        node.diag.report(DiagnosticStatus.OK, text, name='wind', t_s=k * self.dt_s,
                         speed_m_s=cfg.speed_m_s, direction_deg=cfg.direction_deg,
                         turbulence=cfg.turbulence, gusts=len(cfg.gusts), seed=cfg.seed)

    def tick(self, k: int, x, voltages_v) -> None:
        """Wind and sensors at step k (the state at k, before the step from it); once per step,
        a no-op when step k had its tick."""
        if k <= self.last_step:
            return
        self.last_step = k
        env, t = self.env, k * self.dt_s
        env.wind_tick(k, t, x)
        if not self.sensors_on:
            return
        if k % env.position_div == 0:   # a lost stream: nothing measured or published
            env.sensors.position.enabled = bool(
                self.node.get_parameter('sensors.position_stream').value)
        imu = env.imu_tick(k, x, voltages_v)
        if imu is not None:
            self.imu_sample = imu
        for fix in env.position_tick(k, t, x):
            self.pub_fix.publish(position_fix_msg(fix))
            self.node.published['position'] += 1
        h = env.height_tick(k, t, x)
        if h is not None:
            self.pub_height.publish(height_msg(h))
            self.node.published['height'] += 1

    def imu_msg(self, k: int, x, voltages_v, stamp):
        """sensors/imu at step k: the IMU model's sample (taken by step k's tick)."""
        self.tick(k, x, voltages_v)
        gyro, accel = self.imu_sample
        return raw_imu_msg(stamp, gyro, accel, *self.imu_var)
