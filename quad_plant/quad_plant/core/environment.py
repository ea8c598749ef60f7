"""The world around the plant: wind and the sensor models, stepped on the plant's step grid.

One law in two harnesses: the batch twin (``quad_control.core.batch.BatchRunner``) and the plant
node (``quad_plant.plant_node``) both call :class:`Environment` at plant step ``k`` (time
``t = k dt``, state ``s`` before the step from ``k``), so the same seeds give the same wind and
the same measurements in both. Per step, in this order:

1. :meth:`Environment.wind_tick` -- every ``1 / wind.update_rate_hz``: sample the wind (steady +
   gusts + Dryden turbulence, ``quad_plant.core.wind``) at the vehicle and write it into the
   plant (``Plant.set_wind``), held until the next sample;
2. :meth:`Environment.imu_tick` -- every IMU period: gyro and accelerometer (the mean specific
   force since the previous sample, ``quad_plant.core.sensors.ImuModel``);
3. :meth:`Environment.position_tick` -- the position fixes delivered at ``t`` (measured at the
   sensor's rate, delivered after its latency);
4. :meth:`Environment.height_tick` -- every height-sensor period: a barometer or range sample.

ROS-free (numpy); the steps a harness does between them (an estimator's predict and updates)
are the harness's.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .rotation import euler_zyx_wxyz
from .sensors import HeightSample, PositionFix, SensorSuite, SensorSuiteConfig
from .wind import parse_wind_config, WindConfig, WindModel

__all__ = ['Environment', 'steps_per_period']


def steps_per_period(rate_hz: float, dt_s: float, what: str) -> int:
    """Plant steps per period of a ``rate_hz`` tick; the period must be a whole number of
    steps (``ValueError`` naming ``what`` otherwise)."""
    n = 1.0 / (float(rate_hz) * dt_s)
    k = int(round(n))
    if k < 1 or abs(n - k) > 1e-6 * max(1.0, n):
        raise ValueError(f'{what} ({rate_hz:g} Hz) is not a whole number of plant steps of '
                         f'{dt_s * 1e3:g} ms')
    return k


class Environment:
    """Wind and sensors of one flight (either may be absent).

    Args:
        plant: the ``quad_plant.core.plant.Plant`` flown (its wind is set here; its outputs give
            the first IMU sample's specific force).
        dt_s: the plant step, s.
        wind: WindConfig or WindModel (None: the plant's wind is left alone).
        sensors: SensorSuiteConfig or SensorSuite (None: no measurements).
        gravity_m_s2: g of the vehicle (the mean specific force of the IMU).
        calm_wind: the (calm) configuration a :meth:`change_wind` starts from while there is no
            wind model, e.g. the seed of a plant configured in calm air (default WindConfig()).

    Attributes:
        wind_div, imu_div, position_div, height_div: plant steps per tick (0: no such tick).
        wind_now_w_m_s: (3,) the wind acting now, world ENU, m/s.
    """

    def __init__(self, plant, dt_s: float, wind: Optional[object] = None,
                 sensors: Optional[object] = None, gravity_m_s2: float = 9.81,
                 calm_wind: Optional[WindConfig] = None) -> None:
        if isinstance(wind, WindConfig):
            wind = WindModel(wind)
        if wind is not None and not isinstance(wind, WindModel):
            raise TypeError('wind: need a WindConfig or WindModel')
        if isinstance(sensors, SensorSuiteConfig):
            sensors = SensorSuite(sensors)
        if sensors is not None and not isinstance(sensors, SensorSuite):
            raise TypeError('sensors: need a SensorSuiteConfig or SensorSuite')
        self.plant = plant
        self.dt_s = float(dt_s)
        self.wind: Optional[WindModel] = wind
        self.sensors: Optional[SensorSuite] = sensors
        self.gravity_m_s2 = float(gravity_m_s2)
        self.wind_div = (steps_per_period(wind.config.update_rate_hz, dt_s, 'wind update_rate_hz')
                         if wind is not None else 0)
        if sensors is not None:
            c = sensors.config
            self.imu_div = steps_per_period(c.imu.rate_hz, dt_s, 'IMU rate_hz')
            self.position_div = steps_per_period(c.position.rate_hz, dt_s,
                                                 'position sensor rate_hz')
            self.height_div = (steps_per_period(c.height.rate_hz, dt_s, 'height sensor rate_hz')
                               if sensors.height is not None else 0)
        else:
            self.imu_div = self.position_div = self.height_div = 0
        self.wind_now_w_m_s = np.zeros(3)
        self._imu_prev: Optional[np.ndarray] = None
        self.calm_wind = calm_wind if calm_wind is not None else WindConfig()

    def change_wind(self, block, t_s: float) -> WindConfig:
        """A wind change at time t_s (a scenario's ``wind`` entry): ``block`` (a mapping of
        :data:`quad_plant.core.wind.WIND_KEYS`) modifies the current wind -- keys not given keep
        their values, gusts are added and start relative to t_s (``parse_wind_config``). The
        turbulence state carries over; without a wind model so far, one starts here (seeded by
        the result's seed). Both harnesses call this, at the step the change takes effect.

        Returns:
            the wind configuration now in force.

        Raises:
            ValueError: a bad block (the key named), or an update_rate_hz change.
        """
        base = self.wind.config if self.wind is not None else self.calm_wind
        cfg = parse_wind_config(block, time_offset_s=t_s, base=base)
        if self.wind is None:
            self.wind_div = steps_per_period(cfg.update_rate_hz, self.dt_s, 'wind update_rate_hz')
            self.wind = WindModel(cfg)
        else:
            self.wind.reconfigure(cfg)
        return cfg

    @property
    def divisors(self) -> List[int]:
        """The tick periods in plant steps (for a harness that chunks its steps)."""
        return [d for d in (self.wind_div, self.imu_div, self.position_div, self.height_div)
                if d]

    def wind_tick(self, k: int, t_s: float, s: Sequence[float]) -> bool:
        """Sample the wind at step k and set it in the plant; True when it was sampled."""
        if not self.wind_div or k % self.wind_div:
            return False
        w = self.wind.update(t_s, s[0:3], s[3:6])
        self.plant.set_wind(w)
        self.wind_now_w_m_s = w
        return True

    def imu_tick(self, k: int, s: np.ndarray, voltages_v) -> Optional[Tuple[np.ndarray,
                                                                               np.ndarray]]:
        """(gyro (3,) rad/s, accel (3,) m/s^2) at step k, or None off the IMU grid."""
        if not self.imu_div or k % self.imu_div:
            return None
        imu = self.sensors.imu
        if self._imu_prev is None:
            f_b = self.plant.outputs(s, voltages_v).specific_force_b_m_s2.tolist()
            out = imu.sample_arrays(s[10:13].tolist(), f_b)
        else:   # the mean specific force since the last sample (compiled, = the reference)
            out = imu.sample_from_states(self._imu_prev, s, self.imu_div * self.dt_s,
                                         self.gravity_m_s2)
        self._imu_prev = s
        return out

    def position_tick(self, k: int, t_s: float, s: Sequence[float]) -> List[PositionFix]:
        """The position fixes delivered at step k (oldest first; often none)."""
        if not self.position_div:
            return []
        pos = self.sensors.position
        if k % self.position_div == 0 and pos.measurement_due(t_s):
            return pos.update(t_s, s[0:3], self.yaw_rad(s))
        if pos.pending:
            return pos.poll(t_s)
        return []

    def height_tick(self, k: int, t_s: float, s: Sequence[float]) -> Optional[HeightSample]:
        """A height sample at step k, or None."""
        if not self.height_div or k % self.height_div:
            return None
        return self.sensors.height.update(t_s, s[0:3], s[6:10])

    @staticmethod
    def yaw_rad(s: Sequence[float]) -> float:
        """ZYX yaw of the state's attitude, rad."""
        return euler_zyx_wxyz(s[6], s[7], s[8], s[9])[2] if math.isfinite(s[6]) else 0.0
