"""Sensor models: IMU (gyro + accelerometer), position fix, height (barometer or range).

Every model takes an ``np.random.Generator`` (never global state) and draws its random numbers
from it in fixed blocks, so a seed gives the same measurement series whatever the caller's
cadence. Outputs are frozen dataclasses with their covariance. Frames: world ENU, body FLU
(MODEL_SPEC 1); the IMU measures in its own sensor frame, a fixed small rotation of the body
frame (the misalignment).

**IMU: Bosch BMI088** (the IMU of the Crazyflie 2.1 and of Pixhawk-class flight controllers).
Data sheet BST-BMI088-DS001 (rev. 1.9), read through a tabulated transcription, not the PDF
itself (verify before quoting):

=============================  ==========================  =============================
quantity                       data sheet                  used here
=============================  ==========================  =============================
gyro noise density             0.014 deg/s/sqrt(Hz) typ    N_g = 2.443e-4 rad/s/sqrt(Hz)
                               (Table 5)
gyro zero-rate offset          +-1 deg/s typ; TCO          turn-on residual after the boot
                               +-0.015 deg/s/K (Table 5)   calibration: 0.015 deg/s/K x 10 K
                                                           = 0.15 deg/s (1 sigma) [PROP dT]
gyro bias stability            < 2 deg/h (Bosch product    bias random walk K_g with Allan
                               flyer; not in the sheet)    sigma(100 s) = 2 deg/h:
                                                           K_g = B sqrt(3/100 s) = 1.68e-6
                                                           rad/s/sqrt(s) [PROP tau]
accel noise density            160 (x, y) / 190 (z)        N_a = 1.569e-3 / 1.863e-3
                               ug/sqrt(Hz), +-3 g, normal  m/s^2/sqrt(Hz)
                               mode (Table 4)
accel zero-g offset            20 mg typ; TCO < 0.2 mg/K   turn-on residual after
                               (Table 4)                   calibration: 0.2 mg/K x 10 K =
                                                           2 mg (1 sigma) [PROP dT]
accel bias stability           not published               [PROP] B_a = 0.1 mg ->
                                                           K_a = 1.70e-4 m/s^2/sqrt(s)
alignment error                0.5 deg typ (Table 4)       misalignment drawn per axis
                                                           with sigma 0.5 deg, fixed
ranges                         +-2000 deg/s, +-24 g        outputs clipped
=============================  ==========================  =============================

Noise convention (Kalibr's IMU noise model): the noise density N is the continuous white-noise
density, so a sample at rate f_s has sigma_d = N sqrt(f_s) and the bias random walk
b_k+1 = b_k + K sqrt(dt) xi. The estimator uses the same convention.

What a sample is: ``gyro = M omega_b(t_k) + b_g + n_g`` (the body rate at the sample time) and
``accel = M f_b + b_a + n_a`` with f_b the *mean* specific force over the last sample interval
(:func:`mean_specific_force`, from the velocity change: a delta-velocity IMU, which makes the
estimator's velocity integration consistent). M = R_mis^T is the fixed misalignment. Not
modelled: scale-factor errors, g-sensitivity, vibration, temperature, the sensor's digital
low-pass filter.

**Position sensor** (:data:`POSITION_PROFILES`): 'mocap' (motion capture: 100 Hz, 1 mm, 5 ms
latency, heading 0.1 deg [PROP, typical of Vicon/OptiTrack rigid bodies]) and 'gnss' (10 Hz,
0.1 m horizontal / 0.2 m vertical white noise (RTK-float class), 50 ms latency, a 2 deg compass
heading [PROP]; a standalone receiver such as the u-blox M10 is ~15x worse, 1.5 m CEP, and its
error is time-correlated, which is not modelled). A fix is measured at t, stamped t and
delivered at t + latency.

**Height** (:data:`HEIGHT_PROFILES`): 'baro' (TE MS5611 class barometer: at OSR 4096 the RMS
resolution is 0.012 mbar = 0.10 m near sea level [SRC data sheet p.4]; 50 Hz; a bias random walk
of 0.01 m/sqrt(s) for temperature and prop-wash drift [PROP]; referenced to the ground at z = 0
at start-up, ISA pressure) and 'range' (a time-of-flight range finder pointing down along -z_B:
50 Hz, sigma 5 mm + 1 % of range, 0.05-4 m, valid for tilt < 30 deg [PROP, VL53L1X class]). A
range sensor measures z / (cos(phi) cos(theta)) over flat ground at z = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import List, Optional, Tuple

import numpy as np

from quad_plant.core.rotation import quat_from_euler, rotation_matrix, wrap_angle

__all__ = ['STANDARD_GRAVITY_M_S2', 'ImuConfig', 'ImuSample', 'ImuModel', 'mean_specific_force',
           'PositionSensorConfig', 'PositionFix', 'PositionSensor', 'POSITION_PROFILES',
           'HeightSensorConfig', 'HeightSample', 'HeightSensor', 'HEIGHT_PROFILES',
           'SensorSuiteConfig', 'SensorSuite', 'pressure_from_altitude', 'altitude_from_pressure',
           'position_profile', 'height_profile']

STANDARD_GRAVITY_M_S2 = 9.80665     # g_0, the unit of the data sheet's 'g' and 'ug'
_G0 = STANDARD_GRAVITY_M_S2
_BLOCK = 512                        # samples per block of random numbers

# ISA troposphere [SRC ICAO standard atmosphere]
_P0_PA = 101325.0
_T0_K = 288.15
_LAPSE_K_M = 0.0065
_ISA_EXP = 5.255877                 # g0 M / (R L)


def pressure_from_altitude(altitude_m):
    """ISA static pressure (Pa) at a pressure altitude (m above the 101325 Pa level)."""
    return _P0_PA * (1.0 - _LAPSE_K_M * np.asarray(altitude_m, dtype=float) / _T0_K) ** _ISA_EXP


def altitude_from_pressure(pressure_pa):
    """Inverse of :func:`pressure_from_altitude`: pressure altitude (m) of a static pressure."""
    return _T0_K / _LAPSE_K_M * (1.0 - (np.asarray(pressure_pa, dtype=float) / _P0_PA)
                                 ** (1.0 / _ISA_EXP))


def _vec3(name: str, value, positive: bool = False) -> Tuple[float, float, float]:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape == (1,):
        v = np.repeat(v, 3)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f'{name}: need 3 finite values (or one), got {value!r}')
    if np.any(v < 0.0) or (positive and np.any(v <= 0.0)):
        raise ValueError(f'{name}: must be {">" if positive else ">="} 0, got {value!r}')
    return (float(v[0]), float(v[1]), float(v[2]))


def _nonneg(name: str, value, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value < 0.0 or (positive and value <= 0.0):
        raise ValueError(f'{name}: must be a finite number {">" if positive else ">="} 0, got '
                         f'{value!r}')
    return float(value)


def _named_profile(kind: str, profiles: dict, name: str, overrides: dict):
    """``profiles[name]`` with ``overrides`` replaced (ValueError naming the known profiles)."""
    if name not in profiles:
        raise ValueError(f'{kind} profile: must be one of {tuple(profiles)}, got {name!r}')
    return replace(profiles[name], **overrides)


class _Normals:
    """Standard normals from a Generator in fixed blocks of (block, width)."""

    def __init__(self, rng: np.random.Generator, width: int) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError('rng: need a numpy.random.Generator')
        self.rng = rng
        self.width = width
        self._buf = np.empty((0, width))
        self._i = 0

    def row(self) -> np.ndarray:
        if self._i >= len(self._buf):
            self._buf = self.rng.standard_normal((_BLOCK, self.width))
            self._i = 0
        r = self._buf[self._i]
        self._i += 1
        return r


# ------------------------------------------------------------------------------------ IMU

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class ImuConfig:
    """IMU error model; defaults from the Bosch BMI088 data sheet (module docstring).

    Attributes:
        rate_hz: sample rate, Hz.
        gyro_noise_density_rad_s_rt_hz: (3,) N_g, rad/s/sqrt(Hz).
        accel_noise_density_m_s2_rt_hz: (3,) N_a, m/s^2/sqrt(Hz).
        gyro_bias_walk_rad_s_rt_s: K_g, rad/s/sqrt(s).
        accel_bias_walk_m_s2_rt_s: K_a, m/s^2/sqrt(s).
        gyro_turn_on_bias_std_rad_s: 1 sigma of the initial gyro bias per axis, rad/s.
        accel_turn_on_bias_std_m_s2: 1 sigma of the initial accelerometer bias per axis, m/s^2.
        misalignment_std_rad: 1 sigma per axis of the fixed sensor-frame rotation, rad.
        misalignment_rad: the rotation (roll, pitch, yaw of the sensor frame in the body
            frame), rad; None: drawn with misalignment_std_rad.
        gyro_bias_rad_s, accel_bias_m_s2: explicit initial biases (3,); None: drawn.
        gyro_range_rad_s, accel_range_m_s2: output clipping.
    """

    rate_hz: float = 500.0
    gyro_noise_density_rad_s_rt_hz: Tuple[float, float, float] = (0.014 * _DEG,) * 3
    accel_noise_density_m_s2_rt_hz: Tuple[float, float, float] = (160e-6 * _G0, 160e-6 * _G0,
                                                                  190e-6 * _G0)
    gyro_bias_walk_rad_s_rt_s: float = 2.0 / 3600.0 * _DEG * math.sqrt(3.0 / 100.0)
    accel_bias_walk_m_s2_rt_s: float = 0.1e-3 * _G0 * math.sqrt(3.0 / 100.0)
    gyro_turn_on_bias_std_rad_s: float = 0.015 * 10.0 * _DEG
    accel_turn_on_bias_std_m_s2: float = 0.2e-3 * 10.0 * _G0
    misalignment_std_rad: float = 0.5 * _DEG
    misalignment_rad: Optional[Tuple[float, float, float]] = None
    gyro_bias_rad_s: Optional[Tuple[float, float, float]] = None
    accel_bias_m_s2: Optional[Tuple[float, float, float]] = None
    gyro_range_rad_s: float = 2000.0 * _DEG
    accel_range_m_s2: float = 24.0 * _G0

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming it)."""
        _nonneg('rate_hz', self.rate_hz, positive=True)
        for name in ('gyro_noise_density_rad_s_rt_hz', 'accel_noise_density_m_s2_rt_hz'):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))
        for name in ('gyro_bias_walk_rad_s_rt_s', 'accel_bias_walk_m_s2_rt_s',
                     'gyro_turn_on_bias_std_rad_s', 'accel_turn_on_bias_std_m_s2',
                     'misalignment_std_rad'):
            _nonneg(name, getattr(self, name))
        _nonneg('gyro_range_rad_s', self.gyro_range_rad_s, positive=True)
        _nonneg('accel_range_m_s2', self.accel_range_m_s2, positive=True)
        for name in ('misalignment_rad', 'gyro_bias_rad_s', 'accel_bias_m_s2'):
            v = getattr(self, name)
            if v is not None:
                a = np.asarray(v, dtype=float).reshape(-1)
                if a.shape != (3,) or not np.all(np.isfinite(a)):
                    raise ValueError(f'{name}: need 3 finite values or None, got {v!r}')
                object.__setattr__(self, name, tuple(float(x) for x in a))

    @property
    def dt_s(self) -> float:
        """Sample period, s."""
        return 1.0 / self.rate_hz

    @property
    def gyro_noise_std_rad_s(self) -> np.ndarray:
        """(3,) per-sample white-noise sigma N_g sqrt(f_s), rad/s."""
        return np.asarray(self.gyro_noise_density_rad_s_rt_hz) * math.sqrt(self.rate_hz)

    @property
    def accel_noise_std_m_s2(self) -> np.ndarray:
        """(3,) per-sample white-noise sigma N_a sqrt(f_s), m/s^2."""
        return np.asarray(self.accel_noise_density_m_s2_rt_hz) * math.sqrt(self.rate_hz)

    @classmethod
    def ideal(cls, rate_hz: float = 500.0) -> 'ImuConfig':
        """No noise, no bias, no misalignment (for tests and truth-like runs)."""
        return cls(rate_hz=rate_hz, gyro_noise_density_rad_s_rt_hz=(0.0,) * 3,
                   accel_noise_density_m_s2_rt_hz=(0.0,) * 3, gyro_bias_walk_rad_s_rt_s=0.0,
                   accel_bias_walk_m_s2_rt_s=0.0, gyro_turn_on_bias_std_rad_s=0.0,
                   accel_turn_on_bias_std_m_s2=0.0, misalignment_std_rad=0.0)


@dataclass
class ImuSample:
    """One IMU sample in the sensor frame (nominally body FLU).

    Attributes:
        t_s: sample time, s.
        gyro_rad_s: (3,) angular rate, rad/s.
        accel_m_s2: (3,) specific force (mean over the last sample interval), m/s^2;
            +g up when hovering.
        gyro_covariance: (3, 3) white-noise covariance, (rad/s)^2 (diagonal).
        accel_covariance: (3, 3) white-noise covariance, (m/s^2)^2 (diagonal).
    """

    t_s: float
    gyro_rad_s: np.ndarray
    accel_m_s2: np.ndarray
    gyro_covariance: np.ndarray
    accel_covariance: np.ndarray


def mean_specific_force(v_prev_w_m_s, v_now_w_m_s, q_prev, q_now, dt_s: float,
                        gravity_m_s2: float) -> Tuple[float, float, float]:
    """Mean specific force over [t - dt, t] in body axes, from the velocity change, m/s^2.

    ``f_b = R_mid^T ((v_now - v_prev) / dt + g e_z)`` with R_mid the rotation of the normalised
    mean quaternion q_prev + q_now (midpoint rule). At rest on the ground, or hovering, it reads
    +g up, as a real accelerometer.

    Args:
        v_prev_w_m_s, v_now_w_m_s: (3,) world velocities at t - dt and t, m/s.
        q_prev, q_now: (4,) attitudes [w, x, y, z] body -> world at t - dt and t.
        dt_s: the interval, s. gravity_m_s2: g.

    Returns:
        (fx, fy, fz) body, m/s^2.
    """
    pw, px, py, pz = q_prev
    cw, cx, cy, cz = q_now
    if pw * cw + px * cx + py * cy + pz * cz < 0.0:
        cw, cx, cy, cz = -cw, -cx, -cy, -cz
    w, x, y, z = pw + cw, px + cx, py + cy, pz + cz
    n2 = w * w + x * x + y * y + z * z
    s2 = 2.0 / n2
    inv = 1.0 / dt_s
    ax = (v_now_w_m_s[0] - v_prev_w_m_s[0]) * inv
    ay = (v_now_w_m_s[1] - v_prev_w_m_s[1]) * inv
    az = (v_now_w_m_s[2] - v_prev_w_m_s[2]) * inv + gravity_m_s2
    # R^T a, R of the normalised mean quaternion
    return ((1.0 - s2 * (y * y + z * z)) * ax + s2 * (x * y + w * z) * ay
            + s2 * (x * z - w * y) * az,
            s2 * (x * y - w * z) * ax + (1.0 - s2 * (x * x + z * z)) * ay
            + s2 * (y * z + w * x) * az,
            s2 * (x * z + w * y) * ax + s2 * (y * z - w * x) * ay
            + (1.0 - s2 * (x * x + y * y)) * az)


class ImuModel:
    """BMI088-class IMU: white noise, bias random walk, turn-on bias, fixed misalignment.

    Args:
        config: ImuConfig.
        rng: generator (initial biases and misalignment are drawn first, then the noise, in
            blocks of 512 samples x 12 normals: gyro noise, accel noise, gyro walk, accel walk).

    Attributes:
        gyro_bias_rad_s, accel_bias_m_s2: (3,) true biases at the next sample (analysis, tests).
        misalignment: (3, 3) M, body -> sensor (v_sensor = M v_body).
        misalignment_rad: the three angles M was built from, rad.
    """

    def __init__(self, config: ImuConfig, rng: np.random.Generator) -> None:
        if not isinstance(config, ImuConfig):
            raise TypeError('config: need an ImuConfig')
        if not isinstance(rng, np.random.Generator):
            raise TypeError('rng: need a numpy.random.Generator')
        self.config = config
        self.rng = rng
        init = rng.standard_normal(9)
        c = config
        bg = (np.array(c.gyro_bias_rad_s) if c.gyro_bias_rad_s is not None
              else c.gyro_turn_on_bias_std_rad_s * init[0:3])
        ba = (np.array(c.accel_bias_m_s2) if c.accel_bias_m_s2 is not None
              else c.accel_turn_on_bias_std_m_s2 * init[3:6])
        self._bias = np.concatenate([bg, ba])          # bias at the start of the next block
        mis = (np.array(c.misalignment_rad) if c.misalignment_rad is not None
               else c.misalignment_std_rad * init[6:9])
        self.misalignment_rad = mis
        self.misalignment = rotation_matrix(quat_from_euler(*mis)).T   # Rz Ry Rx of the 3 angles
        self._m = tuple(self.misalignment.reshape(-1).tolist())
        self._sigma = np.concatenate([c.gyro_noise_std_rad_s, c.accel_noise_std_m_s2])
        self._walk = np.concatenate([np.full(3, c.gyro_bias_walk_rad_s_rt_s),
                                     np.full(3, c.accel_bias_walk_m_s2_rt_s)]) * math.sqrt(c.dt_s)
        self.gyro_covariance = np.diag(self._sigma[0:3] ** 2)
        self.accel_covariance = np.diag(self._sigma[3:6] ** 2)
        self.gyro_covariance.setflags(write=False)
        self.accel_covariance.setflags(write=False)
        self._add: list = []        # per sample: bias + white noise, 6 floats
        self._add_arr = np.empty((0, 6))
        self._biases: list = []     # per sample: the true biases, 6 floats
        self._i = 0
        self._kernel = None

    def _refill(self) -> None:
        n = self.rng.standard_normal((_BLOCK, 12))
        steps = n[:, 6:12] * self._walk
        bias = self._bias + np.vstack([np.zeros((1, 6)), np.cumsum(steps[:-1], axis=0)])
        self._bias = bias[-1] + steps[-1]
        self._biases = bias.tolist()
        self._add_arr = bias + n[:, 0:6] * self._sigma
        self._add = self._add_arr.tolist()
        self._i = 0

    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        """(3,) true gyro bias of the next sample, rad/s."""
        if self._i >= len(self._biases):
            return self._bias[0:3].copy()
        return np.array(self._biases[self._i][0:3])

    @property
    def accel_bias_m_s2(self) -> np.ndarray:
        """(3,) true accelerometer bias of the next sample, m/s^2."""
        if self._i >= len(self._biases):
            return self._bias[3:6].copy()
        return np.array(self._biases[self._i][3:6])

    def sample(self, t_s: float, omega_b_rad_s, specific_force_b_m_s2) -> ImuSample:
        """Measure the true body rate at t_s and the mean specific force of the last period.

        ``gyro = M omega + b_g + n_g``, ``accel = M f + b_a + n_a``, clipped to the ranges;
        the biases then walk by one sample period.

        Args:
            t_s: sample time, s.
            omega_b_rad_s: (3,) true body rate at t_s, body, rad/s.
            specific_force_b_m_s2: (3,) true mean specific force over the last period, body,
                m/s^2.

        Returns:
            ImuSample.
        """
        g, a = self.sample_arrays(omega_b_rad_s, specific_force_b_m_s2)
        return ImuSample(float(t_s), g, a, self.gyro_covariance, self.accel_covariance)

    def sample_from_states(self, x_prev: np.ndarray, x_now: np.ndarray, dt_s: float,
                           gravity_m_s2: float) -> Tuple[np.ndarray, np.ndarray]:
        """Sample from two plant states (25,) dt_s apart: the gyro reads x_now's body rate, the
        accelerometer the mean specific force between them (:func:`mean_specific_force`).

        The compiled twin (``imu_kernel.py``) of ``sample_arrays(x_now[10:13],
        mean_specific_force(...))``, the same numbers (the batch runner's fast path).

        Returns:
            (gyro (3,), accel (3,)).
        """
        if self._kernel is None:
            from . import imu_kernel  # noqa: PLC0415 (numba: compile / cache load on first use)
            self._kernel = imu_kernel.imu_sample_from_states
            self._m_arr = self.misalignment.reshape(-1).copy()
        if self._i >= len(self._add):
            self._refill()
        i = self._i
        self._i += 1
        return self._kernel(x_prev, x_now, dt_s, gravity_m_s2, self._m_arr, self._add_arr[i],
                            self.config.gyro_range_rad_s, self.config.accel_range_m_s2)

    def sample_arrays(self, omega_b_rad_s, specific_force_b_m_s2) -> Tuple[np.ndarray, np.ndarray]:
        """:meth:`sample` without the dataclass: (gyro (3,), accel (3,)) arrays (the fast path
        of the batch runner; the same numbers)."""
        if self._i >= len(self._add):
            self._refill()
        e = self._add[self._i]
        self._i += 1
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = self._m
        wx, wy, wz = omega_b_rad_s
        fx, fy, fz = specific_force_b_m_s2
        g = [m0 * wx + m1 * wy + m2 * wz + e[0], m3 * wx + m4 * wy + m5 * wz + e[1],
             m6 * wx + m7 * wy + m8 * wz + e[2]]
        a = [m0 * fx + m1 * fy + m2 * fz + e[3], m3 * fx + m4 * fy + m5 * fz + e[4],
             m6 * fx + m7 * fy + m8 * fz + e[5]]
        lg = self.config.gyro_range_rad_s
        la = self.config.accel_range_m_s2
        if max(g) > lg or min(g) < -lg:
            g = [min(max(v, -lg), lg) for v in g]
        if max(a) > la or min(a) < -la:
            a = [min(max(v, -la), la) for v in a]
        return np.array(g), np.array(a)


# ------------------------------------------------------------------------- position sensor

@dataclass(frozen=True)
class PositionSensorConfig:
    """Position sensor (motion capture or GNSS-like), white noise and a fixed latency.

    Attributes:
        name: profile name.
        rate_hz: measurement rate, Hz.
        noise_std_m: (3,) white-noise sigma per world axis, m.
        latency_s: delay from measurement to delivery, s (>= 0).
        yaw_noise_std_rad: sigma of the heading measurement, rad; None: no heading.
    """

    name: str = 'mocap'
    rate_hz: float = 100.0
    noise_std_m: Tuple[float, float, float] = (0.001, 0.001, 0.001)
    latency_s: float = 0.005
    yaw_noise_std_rad: Optional[float] = 0.1 * _DEG

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming it)."""
        _nonneg('rate_hz', self.rate_hz, positive=True)
        object.__setattr__(self, 'noise_std_m', _vec3('noise_std_m', self.noise_std_m))
        _nonneg('latency_s', self.latency_s)
        if self.yaw_noise_std_rad is not None:
            _nonneg('yaw_noise_std_rad', self.yaw_noise_std_rad)


POSITION_PROFILES = {
    'mocap': PositionSensorConfig('mocap', 100.0, (0.001, 0.001, 0.001), 0.005, 0.1 * _DEG),
    'gnss': PositionSensorConfig('gnss', 10.0, (0.10, 0.10, 0.20), 0.050, 2.0 * _DEG),
}


def position_profile(name: str, **overrides) -> PositionSensorConfig:
    """A named position-sensor profile ('mocap' or 'gnss'), with optional field overrides."""
    return _named_profile('position', POSITION_PROFILES, name, overrides)


@dataclass(frozen=True)
class PositionFix:
    """One position (and heading) measurement.

    Attributes:
        t_s: measurement time (the stamp), s.
        available_s: time it is delivered (t_s + latency), s.
        position_m: (3,) measured position, world ENU, m.
        covariance_m2: (3, 3) measurement covariance, m^2.
        yaw_rad: measured heading (ZYX yaw), rad, or None.
        yaw_variance_rad2: its variance, rad^2, or None.
    """

    t_s: float
    available_s: float
    position_m: np.ndarray
    covariance_m2: np.ndarray
    yaw_rad: Optional[float] = None
    yaw_variance_rad2: Optional[float] = None


class PositionSensor:
    """Measures at ``rate_hz`` (ticks at k / rate) and delivers after ``latency_s``.

    Call :meth:`update` at every step of the caller (at least at the measurement rate); it
    measures when a tick is due and returns the fixes that have become available. Set
    ``enabled = False`` to model a lost stream (nothing is measured or delivered).

    Args:
        config: PositionSensorConfig.
        rng: generator.
    """

    def __init__(self, config: PositionSensorConfig, rng: np.random.Generator) -> None:
        if not isinstance(config, PositionSensorConfig):
            raise TypeError('config: need a PositionSensorConfig')
        self.config = config
        self.enabled = True
        self._noise = _Normals(rng, 4)
        self._sigma = np.asarray(config.noise_std_m)
        self._cov = np.diag(self._sigma ** 2)
        self._cov.setflags(write=False)
        self._yaw_var = (None if config.yaw_noise_std_rad is None
                         else config.yaw_noise_std_rad ** 2)
        self._next_tick = 0
        self._queue: List[PositionFix] = []

    def measure(self, t_s: float, position_m, yaw_rad: float,
                latency_s: Optional[float] = None) -> PositionFix:
        """One measurement of the true position/yaw at t_s (not queued)."""
        n = self._noise.row()
        lat = self.config.latency_s if latency_s is None else latency_s
        p = np.asarray(position_m, dtype=float) + self._sigma * n[0:3]
        yaw = None
        if self._yaw_var is not None:
            yaw = wrap_angle(float(yaw_rad) + self.config.yaw_noise_std_rad * n[3])
        return PositionFix(float(t_s), float(t_s) + lat, p, self._cov, yaw, self._yaw_var)

    def measurement_due(self, t_s: float) -> bool:
        """A measurement tick is due at t_s (so :meth:`update` would measure)."""
        return self.enabled and \
            int(math.floor(t_s * self.config.rate_hz + 1e-9)) >= self._next_tick

    def update(self, t_s: float, position_m, yaw_rad: float) -> List[PositionFix]:
        """Measure if a tick is due at t_s; return the fixes delivered by t_s (oldest first).

        Args:
            t_s: current time, s.
            position_m: (3,) true position at t_s, world, m.
            yaw_rad: true yaw at t_s, rad.
        """
        if not self.enabled:
            self._queue.clear()
            self._next_tick = int(math.floor(t_s * self.config.rate_hz + 1e-9)) + 1
            return []
        k = int(math.floor(t_s * self.config.rate_hz + 1e-9))
        if k >= self._next_tick:
            self._queue.append(self.measure(t_s, position_m, yaw_rad))
            self._next_tick = k + 1
        return self.poll(t_s)

    def poll(self, t_s: float) -> List[PositionFix]:
        """The queued fixes delivered by t_s (oldest first), without measuring."""
        out = []
        while self._queue and self._queue[0].available_s <= t_s + 1e-9:
            out.append(self._queue.pop(0))
        return out

    @property
    def pending(self) -> int:
        """Fixes measured but not delivered yet."""
        return len(self._queue)


# --------------------------------------------------------------------------- height sensor

@dataclass(frozen=True)
class HeightSensorConfig:
    """Height sensor: barometer ('baro') or downward range finder ('range').

    Attributes:
        kind: 'baro' or 'range'.
        rate_hz: rate, Hz.
        noise_std_m: white-noise sigma, m (range: plus noise_fraction x range).
        noise_fraction: range only, the part of sigma proportional to the range.
        bias_walk_m_rt_s: baro only, bias random walk, m/sqrt(s).
        bias_turn_on_std_m: baro only, 1 sigma of the initial bias, m (0: zeroed at start-up).
        min_range_m, max_range_m: range only, valid interval, m.
        max_tilt_rad: range only, no reading beyond this tilt, rad.
    """

    kind: str = 'baro'
    rate_hz: float = 50.0
    noise_std_m: float = 0.10
    noise_fraction: float = 0.0
    bias_walk_m_rt_s: float = 0.01
    bias_turn_on_std_m: float = 0.0
    min_range_m: float = 0.05
    max_range_m: float = 4.0
    max_tilt_rad: float = 30.0 * _DEG

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming it)."""
        if self.kind not in ('baro', 'range'):
            raise ValueError(f"kind: must be 'baro' or 'range', got {self.kind!r}")
        _nonneg('rate_hz', self.rate_hz, positive=True)
        for name in ('noise_std_m', 'noise_fraction', 'bias_walk_m_rt_s', 'bias_turn_on_std_m',
                     'min_range_m', 'max_range_m', 'max_tilt_rad'):
            _nonneg(name, getattr(self, name))
        if self.max_range_m <= self.min_range_m:
            raise ValueError('max_range_m: must be > min_range_m')


HEIGHT_PROFILES = {
    'baro': HeightSensorConfig('baro', 50.0, 0.10, 0.0, 0.01, 0.0),
    'range': HeightSensorConfig('range', 50.0, 0.005, 0.01, 0.0, 0.0, 0.05, 4.0, 30.0 * _DEG),
}


def height_profile(name: str, **overrides) -> HeightSensorConfig:
    """A named height-sensor profile ('baro' or 'range'), with optional field overrides."""
    return _named_profile('height', HEIGHT_PROFILES, name, overrides)


@dataclass(frozen=True)
class HeightSample:
    """One height measurement.

    Attributes:
        t_s: measurement time, s.
        kind: 'baro' or 'range'.
        value_m: baro: pressure altitude above the start-up ground reference, m; range: distance
            to the ground along -z_B, m.
        variance_m2: its variance, m^2.
        pressure_pa: baro: static pressure (ISA), Pa; range: None.
        pressure_variance_pa2: baro: variance in Pa^2; range: None.
    """

    t_s: float
    kind: str
    value_m: float
    variance_m2: float
    pressure_pa: Optional[float] = None
    pressure_variance_pa2: Optional[float] = None


class HeightSensor:
    """Barometer or range finder at ``rate_hz``; :meth:`update` returns a sample or None.

    Args:
        config: HeightSensorConfig.
        rng: generator.

    Attributes:
        bias_m: current true barometer bias, m.
    """

    def __init__(self, config: HeightSensorConfig, rng: np.random.Generator) -> None:
        if not isinstance(config, HeightSensorConfig):
            raise TypeError('config: need a HeightSensorConfig')
        self.config = config
        self.enabled = True
        self._noise = _Normals(rng, 2)
        self.bias_m = config.bias_turn_on_std_m * float(rng.standard_normal())
        self._walk = config.bias_walk_m_rt_s * math.sqrt(1.0 / config.rate_hz)
        self._next_tick = 0
        self._dp_dh = float(pressure_from_altitude(0.0) - pressure_from_altitude(1.0))

    def update(self, t_s: float, position_m, quaternion) -> Optional[HeightSample]:
        """Measure if a tick is due at t_s.

        Args:
            t_s: current time, s.
            position_m: (3,) true position, world, m.
            quaternion: (4,) true attitude [w, x, y, z] body -> world.

        Returns:
            HeightSample, or None (no tick, disabled, or a range reading out of its limits).
        """
        k = int(math.floor(t_s * self.config.rate_hz + 1e-9))
        if k < self._next_tick:
            return None
        self._next_tick = k + 1
        if not self.enabled:
            return None
        c = self.config
        n = self._noise.row()
        z = float(position_m[2])
        if c.kind == 'baro':
            h = z + self.bias_m + c.noise_std_m * float(n[0])
            self.bias_m += self._walk * float(n[1])
            var = c.noise_std_m ** 2
            p_pa = _P0_PA * (1.0 - _LAPSE_K_M * h / _T0_K) ** _ISA_EXP
            return HeightSample(float(t_s), 'baro', h, var, p_pa, var * self._dp_dh ** 2)
        w, x, y, zq = quaternion
        nq = w * w + x * x + y * y + zq * zq
        r22 = 1.0 - 2.0 * (x * x + y * y) / nq
        if r22 < math.cos(c.max_tilt_rad):
            return None
        rng_m = z / r22
        sigma = c.noise_std_m + c.noise_fraction * rng_m
        meas = rng_m + sigma * n[0]
        if not c.min_range_m <= meas <= c.max_range_m:
            return None
        return HeightSample(float(t_s), 'range', meas, sigma * sigma)


# ------------------------------------------------------------------------------- the suite

@dataclass(frozen=True)
class SensorSuiteConfig:
    """The sensors of one vehicle.

    Attributes:
        imu: ImuConfig (BMI088 defaults).
        position: PositionSensorConfig ('mocap' profile by default).
        height: HeightSensorConfig or None ('baro' profile by default).
        seed: seed of the suite; each sensor gets its own generator spawned from it
            (``np.random.SeedSequence(seed).spawn(3)``: imu, position, height).
    """

    imu: ImuConfig = field(default_factory=ImuConfig)
    position: PositionSensorConfig = field(default_factory=lambda: POSITION_PROFILES['mocap'])
    height: Optional[HeightSensorConfig] = field(default_factory=lambda: HEIGHT_PROFILES['baro'])
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate the types and the seed."""
        if not isinstance(self.imu, ImuConfig):
            raise ValueError('imu: need an ImuConfig')
        if not isinstance(self.position, PositionSensorConfig):
            raise ValueError('position: need a PositionSensorConfig')
        if self.height is not None and not isinstance(self.height, HeightSensorConfig):
            raise ValueError('height: need a HeightSensorConfig or None')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed: must be an integer >= 0, got {self.seed!r}')


class SensorSuite:
    """The three sensor models of a SensorSuiteConfig, each with its own spawned generator."""

    def __init__(self, config: SensorSuiteConfig) -> None:
        if not isinstance(config, SensorSuiteConfig):
            raise TypeError('config: need a SensorSuiteConfig')
        self.config = config
        g_imu, g_pos, g_h = (np.random.default_rng(s)
                             for s in np.random.SeedSequence(config.seed).spawn(3))
        self.imu = ImuModel(config.imu, g_imu)
        self.position = PositionSensor(config.position, g_pos)
        self.height = HeightSensor(config.height, g_h) if config.height is not None else None


#: the height-sensor profile names a configuration takes ('none': no height sensor)
HEIGHT_CHOICES = ('baro', 'none')


def sensor_suite_config(position: str = 'mocap', height: str = 'baro',
                        seed: int = 0) -> SensorSuiteConfig:
    """The suite of a graph's ``sensors:`` block (plant_sim and the state estimator build the
    same one): the BMI088 IMU, a position profile ('mocap' or 'gnss') and a height profile
    ('baro', or 'none'); ``ValueError`` naming a bad entry. (The range finder has no variance
    field in sensor_msgs/Range, so the graph does not offer it yet; the batch twin does.)"""
    if position not in POSITION_PROFILES:
        raise ValueError(f'sensors.position: must be one of {sorted(POSITION_PROFILES)}, got '
                         f'{position!r}')
    if height not in HEIGHT_CHOICES:
        raise ValueError(f'sensors.height: must be one of {list(HEIGHT_CHOICES)}, got '
                         f'{height!r}')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f'sensors.seed: must be an integer >= 0, got {seed!r}')
    return SensorSuiteConfig(position=POSITION_PROFILES[position],
                             height=HEIGHT_PROFILES[height] if height != 'none' else None,
                             seed=seed)
