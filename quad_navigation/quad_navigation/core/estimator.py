"""State estimator core: an error-state (multiplicative) EKF fusing IMU, position and height.

ROS-free (numpy + the numba kernel of ``eskf_kernel.py``; ``eskf.py`` is the numpy reference and
documents the equations). A node wraps it in four calls::

    est = StateEstimator(EstimatorConfig.from_sensors(sensor_suite_config))
    est.predict(imu_sample)              # every IMU sample (500 Hz): propagation
    est.update_position(fix)             # every position fix (stamped at its measurement time)
    est.update_height(height_sample)     # every barometer / range sample
    est.attitude()  -> (q, rate)         # for the angle layer, at the IMU rate
    est.estimate()  -> NavEstimate       # odometry with covariance, health, counters (100 Hz)

States: position, velocity (world ENU), attitude of the IMU frame (quaternion, local 3-dof error),
gyro bias, accelerometer bias, barometer bias (16 error states). Initialisation from the first
position fix (position, heading when the fix carries one) and the gravity-aligned accelerometer
(roll, pitch). Each update is gated by the chi-square test on its normalised innovation squared
(``gate_probability``, default 0.9999); rejections are counted. Delayed fixes (latency) are
compared with the estimate at their stamp, kept in a 0.5 s history, and the correction is applied
to the current state (the error-state transition over a few ms is taken as identity).

Health (:class:`Health`): INITIALIZING until the first fix; OK; STALE when no position update was
accepted for ``position_timeout_s``; DIVERGED (latched until :meth:`StateEstimator.reset`) on a
non-finite state, a covariance beyond its bounds, or ``max_consecutive_rejections`` position fixes
rejected in a row.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import Dict, Optional, Tuple

import numpy as np

from quad_navigation.core import eskf
from quad_plant.core.params import VehicleParams
from quad_plant.core.rotation import quat_yaw, wrap_angle
from quad_plant.core.sensors import (HeightSample, ImuSample, PositionFix, SensorSuiteConfig)

__all__ = ['Health', 'EstimatorConfig', 'NavEstimate', 'StateEstimator', 'chi2_gate']

_DEG = math.pi / 180.0


class Health(str, enum.Enum):
    """What the estimator reports (``value`` is the string a node publishes)."""

    INITIALIZING = 'INITIALIZING'
    OK = 'OK'
    STALE = 'STALE'
    DIVERGED = 'DIVERGED'


HEALTH_CODES = {Health.INITIALIZING: 0, Health.OK: 1, Health.STALE: 2, Health.DIVERGED: 3}


def chi2_gate(dof: int, probability: float) -> float:
    """Chi-square quantile: the NIS gate of a dof-dimensional innovation (scipy.stats)."""
    from scipy.stats import chi2  # noqa: PLC0415 (only at construction)
    return float(chi2.ppf(probability, dof))


def _vec3(name: str, v) -> Tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape == (1,):
        a = np.repeat(a, 3)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a < 0.0):
        raise ValueError(f'{name}: need 3 finite values >= 0, got {v!r}')
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of the error-state EKF (docs/estimation.md).

    The process noise is the IMU's data-sheet noise (the same numbers as the sensor model,
    ``from_sensors``) times ``process_noise_scale``; the initial covariance is the ``initial_*``
    sigmas (position and heading from the first fix).

    Attributes:
        gyro_noise_density_rad_s_rt_hz, accel_noise_density_m_s2_rt_hz: (3,) N_g, N_a.
        gyro_bias_walk_rad_s_rt_s, accel_bias_walk_m_s2_rt_s, baro_bias_walk_m_rt_s: K_g, K_a,
            K_h (random walks).
        process_noise_scale: multiplies N_a and N_g (>= 1 covers unmodelled errors).
        estimate_accel_bias: False fixes b_a = 0 (no covariance, no walk).
        initial_velocity_std_m_s, initial_tilt_std_rad, initial_yaw_std_rad (used when the
            first fix has no heading), initial_gyro_bias_std_rad_s, initial_accel_bias_std_m_s2:
            1 sigma of the initial estimate.
        gate_probability: chi-square probability of the innovation gate.
        position_timeout_s: STALE after this long without an accepted position update.
        max_position_std_m, max_velocity_std_m_s, max_attitude_std_rad: DIVERGED beyond (the
            position and velocity bounds only while aided: unaided growth is STALE).
        max_consecutive_rejections: DIVERGED after this many position fixes rejected in a row.
        rate_error_time_s: tau, an attitude process noise that grows with the body rate: a
            gyro-equivalent error of tau |omega|^2 (the fraction |omega| tau of the rate)
            held for about a second, i.e. a white-noise density (tau |omega|^2)^2 x 1 s added
            to the gyro's on each axis [PROP]. It stands for what the filter does not model
            and what only shows at high rates, growing with the turn per sample interval
            (omega dt): the 2 ms integration of the attitude and of the specific force over an
            interval in which the body turns by up to 1.5 deg (the flip's 750 deg/s); tau =
            dt / 2 by default. 0 turns it off. Without it, the flip's spin made the filter so
            confident that 20+ motion-capture fixes in a row failed the gate (NIS 100-1300,
            innovations of 1-3 cm) although the estimate was within 2 cm of the truth, and the
            health latched DIVERGED: the vehicle landed after a flip it had flown well (E4 on
            the sensors, seed 1). At hover rates (< 1 rad/s) it adds < 1e-6 rad^2/s.
        history_s: how far back a delayed fix can be stamped.
        imu_rate_hz: nominal IMU rate (history size).
        gravity_m_s2: g of the navigation frame.
        backend: 'numba' (compiled kernel) or 'numpy' (reference, slow).
    """

    gyro_noise_density_rad_s_rt_hz: Tuple[float, float, float] = (0.014 * _DEG,) * 3
    accel_noise_density_m_s2_rt_hz: Tuple[float, float, float] = (1.569e-3, 1.569e-3, 1.863e-3)
    gyro_bias_walk_rad_s_rt_s: float = 1.68e-6
    accel_bias_walk_m_s2_rt_s: float = 1.70e-4
    baro_bias_walk_m_rt_s: float = 0.01
    process_noise_scale: float = 1.0
    estimate_accel_bias: bool = True
    initial_velocity_std_m_s: float = 0.2
    initial_tilt_std_rad: float = 1.0 * _DEG
    initial_yaw_std_rad: float = math.pi
    initial_gyro_bias_std_rad_s: float = 0.3 * _DEG
    initial_accel_bias_std_m_s2: float = 0.03
    gate_probability: float = 0.9999
    position_timeout_s: float = 0.5
    max_position_std_m: float = 3.0
    max_velocity_std_m_s: float = 3.0
    max_attitude_std_rad: float = 20.0 * _DEG
    max_consecutive_rejections: int = 20
    rate_error_time_s: float = 1e-3
    history_s: float = 0.5
    imu_rate_hz: float = 500.0
    gravity_m_s2: float = VehicleParams.gravity_m_s2
    backend: str = 'numba'

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming it)."""
        for name in ('gyro_noise_density_rad_s_rt_hz', 'accel_noise_density_m_s2_rt_hz'):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))
        for name in ('gyro_bias_walk_rad_s_rt_s', 'accel_bias_walk_m_s2_rt_s',
                     'baro_bias_walk_m_rt_s', 'initial_velocity_std_m_s',
                     'initial_tilt_std_rad', 'initial_yaw_std_rad',
                     'initial_gyro_bias_std_rad_s', 'initial_accel_bias_std_m_s2',
                     'rate_error_time_s'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0.0:
                raise ValueError(f'{name}: must be a finite number >= 0, got {v!r}')
        for name in ('process_noise_scale', 'position_timeout_s', 'max_position_std_m',
                     'max_velocity_std_m_s', 'max_attitude_std_rad', 'history_s',
                     'imu_rate_hz', 'gravity_m_s2'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0.0:
                raise ValueError(f'{name}: must be a finite number > 0, got {v!r}')
        if not 0.5 < self.gate_probability < 1.0:
            raise ValueError(f'gate_probability: must be in (0.5, 1), got '
                             f'{self.gate_probability!r}')
        if isinstance(self.max_consecutive_rejections, bool) or \
                not isinstance(self.max_consecutive_rejections, int) or \
                self.max_consecutive_rejections < 1:
            raise ValueError('max_consecutive_rejections: must be an integer >= 1')
        if self.backend not in ('numba', 'numpy'):
            raise ValueError(f"backend: must be 'numba' or 'numpy', got {self.backend!r}")

    @classmethod
    def from_sensors(cls, sensors: SensorSuiteConfig, **overrides) -> 'EstimatorConfig':
        """Tuning matched to a sensor suite: its IMU noise and walks, its barometer walk, the
        IMU's turn-on bias sigmas (x 2) as the initial bias sigmas, and a position timeout of
        max(0.5 s, 5 periods of the position sensor)."""
        imu = sensors.imu
        kw = dict(
            gyro_noise_density_rad_s_rt_hz=imu.gyro_noise_density_rad_s_rt_hz,
            accel_noise_density_m_s2_rt_hz=imu.accel_noise_density_m_s2_rt_hz,
            gyro_bias_walk_rad_s_rt_s=imu.gyro_bias_walk_rad_s_rt_s,
            accel_bias_walk_m_s2_rt_s=imu.accel_bias_walk_m_s2_rt_s,
            initial_gyro_bias_std_rad_s=max(2.0 * imu.gyro_turn_on_bias_std_rad_s, 0.05 * _DEG),
            initial_accel_bias_std_m_s2=max(2.0 * imu.accel_turn_on_bias_std_m_s2, 0.005),
            position_timeout_s=max(0.5, 5.0 / sensors.position.rate_hz),
            history_s=max(0.5, 4.0 * sensors.position.latency_s),
            imu_rate_hz=imu.rate_hz)
        if sensors.height is not None and sensors.height.kind == 'baro':
            kw['baro_bias_walk_m_rt_s'] = max(sensors.height.bias_walk_m_rt_s, 1e-4)
        kw.update(overrides)
        return cls(**kw)


@dataclass(frozen=True)
class NavEstimate:
    """The estimate at one time (for a node's odometry message and the analysis).

    Attributes:
        t_s: time of the estimate (the last IMU sample), s.
        position_m, velocity_m_s: (3,) world ENU.
        quaternion: (4,) [w, x, y, z], IMU (body) frame -> world.
        body_rate_rad_s: (3,) bias-corrected gyro of the last sample, body.
        gyro_bias_rad_s, accel_bias_m_s2: (3,) estimated biases. baro_bias_m: barometer bias.
        covariance: (16, 16) error-state covariance (layout in eskf.py).
        health: Health.
        counters: copy of the counters (predictions, position_accepted, position_rejected,
            height_accepted, height_rejected, too_old, held (fixes stamped ahead of the
            filter, fused when it got there), consecutive_rejections).
    """

    t_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    quaternion: np.ndarray
    body_rate_rad_s: np.ndarray
    gyro_bias_rad_s: np.ndarray
    accel_bias_m_s2: np.ndarray
    baro_bias_m: float
    covariance: np.ndarray
    health: Health
    counters: Dict[str, int] = field(default_factory=dict)


class StateEstimator:
    """Error-state EKF (module docstring). Not thread-safe; call from one thread.

    Args:
        config: EstimatorConfig.
    """

    def __init__(self, config: Optional[EstimatorConfig] = None) -> None:
        self.config = config if config is not None else EstimatorConfig()
        c = self.config
        if c.backend == 'numba':
            from quad_navigation.core import eskf_kernel  # noqa: PLC0415
            self._predict_k = eskf_kernel.predict_store
            self._update_k = eskf_kernel.update_inplace
        else:
            self._predict_k = self._predict_ref
            self._update_k = self._update_ref
        s2 = c.process_noise_scale ** 2
        self._noise = np.zeros(16)
        self._noise[3:6] = s2 * np.asarray(c.accel_noise_density_m_s2_rt_hz) ** 2
        self._noise[6:9] = s2 * np.asarray(c.gyro_noise_density_rad_s_rt_hz) ** 2
        self._gyro_psd = self._noise[6:9].tolist()
        self._half_dt = 0.5 / c.imu_rate_hz     # a stamp within this of a sample is that sample
        self._tau2 = float(c.rate_error_time_s) ** 2 * 1.0     # x 1 s: a density
        self._noise[9:12] = c.gyro_bias_walk_rad_s_rt_s ** 2
        self._noise[12:15] = c.accel_bias_walk_m_s2_rt_s ** 2 if c.estimate_accel_bias else 0.0
        self._noise[15] = c.baro_bias_walk_m_rt_s ** 2
        self._gates = {m: chi2_gate(m, c.gate_probability) for m in (1, 3, 4)}
        self._n_hist = int(math.ceil(c.history_s * c.imu_rate_hz)) + 2
        self._g = float(c.gravity_m_s2)
        # work arrays of the position update (3: position, 4: position + heading)
        self._y3, self._y4 = np.zeros(3), np.zeros(4)
        self._h3, self._h4 = np.zeros((3, 16)), np.zeros((4, 16))
        for hh in (self._h3, self._h4):
            hh[0, 0] = hh[1, 1] = hh[2, 2] = 1.0
        self._r3, self._r4 = np.zeros((3, 3)), np.zeros((4, 4))
        self._y1, self._r1 = np.zeros(1), np.zeros((1, 1))
        self._h_baro = np.zeros((1, 16))
        self._h_baro[0, 2] = self._h_baro[0, 15] = 1.0
        self.reset()

    # ---------------------------------------------------------------- lifecycle
    def reset(self) -> None:
        """Back to INITIALIZING: the next position fix (with an IMU sample) re-initialises."""
        self.xn = np.zeros(eskf.N_NOMINAL)
        self.xn[6] = 1.0
        self.p_cov = np.eye(eskf.N_ERROR)
        self.initialized = False
        self.t_s = -math.inf
        self._gyro_prev: Optional[np.ndarray] = None
        self._gyro = np.zeros(3)
        self._gyro_list: Optional[list] = None
        self._accel: Optional[np.ndarray] = None
        self._baro_ready = False
        self._hist_t = np.full(self._n_hist, -math.inf)
        self._hist_x = np.zeros((self._n_hist, 10))
        self._hist_i = 0
        self._last_position_s = -math.inf
        self._diverged_reason = ''
        self.counters: Dict[str, int] = dict(predictions=0, position_accepted=0,
                                             position_rejected=0, height_accepted=0,
                                             height_rejected=0, too_old=0, held=0,
                                             consecutive_rejections=0)
        self._held: list = []      # fixes stamped ahead of the filter, fused when it gets there
        self.last_position_nis = math.nan
        self.last_height_nis = math.nan

    def initialize(self, t_s: float, accel_m_s2, fix: PositionFix) -> None:
        """Initialise from a specific-force sample (gravity-aligned: roll, pitch) and a fix.

        Args:
            t_s: time of the estimate, s (the IMU sample's).
            accel_m_s2: (3,) accelerometer sample (at rest or hovering), IMU frame.
            fix: PositionFix: position (and heading when it has one, else yaw 0 with
                ``initial_yaw_std_rad``).
        """
        c = self.config
        a = np.asarray(accel_m_s2, dtype=float)
        roll = math.atan2(a[1], a[2])
        pitch = math.atan2(-a[0], math.hypot(a[1], a[2]))
        yaw = float(fix.yaw_rad) if fix.yaw_rad is not None else 0.0
        yaw_var = (float(fix.yaw_variance_rad2) if fix.yaw_rad is not None
                   else c.initial_yaw_std_rad ** 2)
        from quad_plant.core.state import quat_from_euler  # noqa: PLC0415
        self.xn = np.zeros(eskf.N_NOMINAL)
        self.xn[0:3] = fix.position_m
        self.xn[6:10] = quat_from_euler(roll, pitch, yaw)
        p = np.zeros((eskf.N_ERROR, eskf.N_ERROR))
        p[0:3, 0:3] = np.asarray(fix.covariance_m2, dtype=float)
        p[3:6, 3:6] = np.eye(3) * c.initial_velocity_std_m_s ** 2
        p[6, 6] = p[7, 7] = c.initial_tilt_std_rad ** 2
        p[8, 8] = yaw_var
        p[9:12, 9:12] = np.eye(3) * c.initial_gyro_bias_std_rad_s ** 2
        if c.estimate_accel_bias:
            p[12:15, 12:15] = np.eye(3) * c.initial_accel_bias_std_m_s2 ** 2
        p[15, 15] = 1.0
        self.p_cov = p
        self.initialized = True
        self.t_s = float(t_s)
        self._hist_t[:] = -math.inf
        self._hist_i = 0
        self._hist_t[0] = self.t_s
        self._hist_x[0] = self.xn[0:10]
        self._last_position_s = float(t_s)
        self._baro_ready = False

    # ---------------------------------------------------------------- propagation
    def predict(self, imu: ImuSample) -> None:
        """Propagate to the IMU sample's time (before initialisation: remember it)."""
        self.predict_raw(imu.t_s, imu.gyro_rad_s, imu.accel_m_s2)

    def predict_raw(self, t_s: float, gyro_rad_s: np.ndarray, accel_m_s2: np.ndarray) -> None:
        """:meth:`predict` from plain arrays: t_s s, gyro (3,) rad/s, accel (3,) m/s^2 (float64
        arrays, kept by reference: pass fresh ones)."""
        self._gyro = gyro_rad_s
        self._accel = accel_m_s2
        self._gyro_list = None
        if not self.initialized:
            self._gyro_prev = gyro_rad_s
            self.t_s = t_s
            return
        dt = t_s - self.t_s
        if not dt > 0.0:
            return                      # duplicate or out-of-order sample: ignored
        prev = self._gyro_prev if self._gyro_prev is not None else gyro_rad_s
        if self._tau2:
            gx, gy, gz = gyro_rad_s.tolist()
            w2 = gx * gx + gy * gy + gz * gz
            extra = self._tau2 * w2 * w2
            noise, base = self._noise, self._gyro_psd
            noise[6] = base[0] + extra
            noise[7] = base[1] + extra
            noise[8] = base[2] + extra
        i = self._hist_i = (self._hist_i + 1) % self._n_hist
        self._predict_k(self.xn, self.p_cov, prev, gyro_rad_s, accel_m_s2, dt, self._noise,
                        self._g, self._hist_x, i)
        self._hist_t[i] = t_s
        self._gyro_prev = gyro_rad_s
        self.t_s = t_s
        self.counters['predictions'] += 1
        if self._held:
            due = [f for f in self._held if f.t_s <= t_s + self._half_dt]
            if due:
                self._held = [f for f in self._held if f.t_s > t_s + self._half_dt]
                for fix in due:             # in arrival order
                    self.update_position(fix)

    @property
    def gyro_last(self) -> list:
        """The last gyro sample as 3 floats, rad/s (raw, bias not removed)."""
        if self._gyro_list is None:
            self._gyro_list = self._gyro.tolist()
        return self._gyro_list

    def _predict_ref(self, xn, p_cov, gp, g, a, dt, noise, grav, hist_x, hist_i) -> None:
        x, p = eskf.predict(xn, p_cov, gp, g, a, dt, noise, grav)
        xn[:] = x
        p_cov[:, :] = p
        hist_x[hist_i] = xn[0:10]

    def _update_ref(self, xn, p_cov, y, h, r, gate):
        x, p, nis, ok = eskf.update(xn, p_cov, y, h, r, gate)
        xn[:] = x
        p_cov[:, :] = p
        return nis, ok

    # ---------------------------------------------------------------- updates
    def _history(self, t_s: float) -> Optional[np.ndarray]:
        """Stored (p, v, q) at the stored time nearest t_s, or None if older than the history.

        A fix stamped at or after the last prediction uses the current state."""
        if t_s >= self.t_s - 0.5 / self.config.imu_rate_hz:
            return self.xn[0:10]
        back = int(round((self.t_s - t_s) * self.config.imu_rate_hz))
        if back < self._n_hist:
            j = (self._hist_i - back) % self._n_hist
            if abs(self._hist_t[j] - t_s) <= 0.5 / self.config.imu_rate_hz:
                return self._hist_x[j]
        j = int(np.argmin(np.abs(self._hist_t - t_s)))   # irregular IMU timing
        if abs(self._hist_t[j] - t_s) > 1.5 / self.config.imu_rate_hz:
            return None
        return self._hist_x[j]

    def update_position(self, fix: PositionFix) -> bool:
        """Fuse a position fix (and its heading); initialises the filter if needed.

        Args:
            fix: PositionFix, stamped at its measurement time (up to ``history_s`` old).

        Returns:
            True when the fix was used (initialisation or an accepted update).
        """
        if not self.initialized:
            if self._accel is None:
                return False
            self.initialize(self.t_s if math.isfinite(self.t_s) else fix.t_s, self._accel, fix)
            return True
        if fix.t_s > self.t_s + self._half_dt:
            # stamped ahead of the filter: its IMU samples up to that time are still on their way
            # (a loaded machine delivers the streams out of step). Compared with the state of an
            # older time it would fail the gate -- a CI run rejected 20 such fixes in a row while
            # the vehicle climbed, and the health latched DIVERGED; it is fused when the
            # prediction reaches its stamp (:meth:`predict_raw`); if the IMU stream has stopped,
            # the oldest held fix is dropped (too_old) once a history's worth is waiting
            if len(self._held) >= self._n_hist:
                self._held.pop(0)
                self.counters['too_old'] += 1
            self._held.append(fix)
            self.counters['held'] += 1
            return False
        hist = self._history(fix.t_s)
        if hist is None:
            self.counters['too_old'] += 1
            return False
        pz = fix.position_m
        hl = hist.tolist()
        if fix.yaw_rad is not None:
            m = 4
            y, h, r = self._y4, self._h4, self._r4
            y[3] = wrap_angle(fix.yaw_rad - quat_yaw(hl[6:10]))
            h[3, 6:9] = eskf.yaw_jacobian(self.xn[6:10])
            r[0:3, 0:3] = fix.covariance_m2
            r[3, 3] = fix.yaw_variance_rad2
        else:
            m = 3
            y, h, r = self._y3, self._h3, self._r3
            r[:, :] = fix.covariance_m2
        y[0] = pz[0] - hl[0]
        y[1] = pz[1] - hl[1]
        y[2] = pz[2] - hl[2]
        nis, ok = self._update_k(self.xn, self.p_cov, y, h, r, self._gates[m])
        self.last_position_nis = float(nis)
        if ok:
            self.counters['position_accepted'] += 1
            self.counters['consecutive_rejections'] = 0
            self._last_position_s = max(self._last_position_s, self.t_s)
        else:
            self.counters['position_rejected'] += 1
            self.counters['consecutive_rejections'] += 1
        return bool(ok)

    def update_height(self, sample: HeightSample) -> bool:
        """Fuse a barometer or range sample; the first barometer sample sets the baro bias.

        Returns:
            True when used (bias initialisation or an accepted update).
        """
        if not self.initialized:
            return False
        xn = self.xn
        if sample.kind == 'baro':
            if not self._baro_ready:
                xn[16] = sample.value_m - xn[2]
                self.p_cov[15, :] = 0.0
                self.p_cov[:, 15] = 0.0
                self.p_cov[15, 15] = sample.variance_m2 + self.p_cov[2, 2]
                self._baro_ready = True
                return True
            y = self._y1
            y[0] = sample.value_m - (xn[2] + xn[16])
            h = self._h_baro
        elif sample.kind == 'range':
            pred, jac = eskf.range_jacobian(xn)
            y = self._y1
            y[0] = sample.value_m - pred
            h = jac.reshape(1, 16)
        else:
            raise ValueError(f'height sample kind: {sample.kind!r}')
        r = self._r1
        r[0, 0] = sample.variance_m2
        nis, ok = self._update_k(xn, self.p_cov, y, h, r, self._gates[1])
        self.last_height_nis = float(nis)
        self.counters['height_accepted' if ok else 'height_rejected'] += 1
        return bool(ok)

    # ---------------------------------------------------------------- outputs
    @property
    def health(self) -> Health:
        """Health at the time of the last IMU sample (DIVERGED latches until reset)."""
        if not self.initialized:
            return Health.INITIALIZING
        if self._diverged_reason:
            return Health.DIVERGED
        c = self.config
        d = self.p_cov.diagonal().tolist()
        # unaided (no fix for position_timeout_s) the position and velocity covariances grow by
        # design -- dead reckoning: that is STALE, not a divergence; a fix coming back is fused
        # against the grown covariance (a 3 m hover without fixes passes 3 m of position sigma
        # in about 21 s, and the filter used to latch DIVERGED on the ground after a landing)
        aided = self.t_s - self._last_position_s <= c.position_timeout_s
        reason = ''
        if not (math.isfinite(sum(d)) and math.isfinite(float(self.xn.sum()))):
            reason = 'non-finite state or covariance'
        elif aided and max(d[0:3]) > c.max_position_std_m ** 2:
            reason = 'position covariance beyond bound'
        elif aided and max(d[3:6]) > c.max_velocity_std_m_s ** 2:
            reason = 'velocity covariance beyond bound'
        elif max(d[6:8]) > c.max_attitude_std_rad ** 2:
            reason = 'attitude covariance beyond bound'
        elif self.counters['consecutive_rejections'] >= c.max_consecutive_rejections:
            reason = f'{self.counters["consecutive_rejections"]} position fixes rejected in a row'
        if reason:
            self._diverged_reason = reason
            return Health.DIVERGED
        if self.t_s - self._last_position_s > c.position_timeout_s:
            return Health.STALE
        return Health.OK

    @property
    def health_reason(self) -> str:
        """Why the health is not OK ('' when OK)."""
        h = self.health
        if h is Health.DIVERGED:
            return self._diverged_reason
        if h is Health.STALE:
            return f'no position update for {self.t_s - self._last_position_s:.2f} s'
        if h is Health.INITIALIZING:
            return 'waiting for the first position fix'
        return ''

    @property
    def position_m(self) -> np.ndarray:
        """(3,) world position, m (a view: copy before keeping)."""
        return self.xn[0:3]

    @property
    def velocity_m_s(self) -> np.ndarray:
        """(3,) world velocity, m/s (a view)."""
        return self.xn[3:6]

    @property
    def quaternion(self) -> np.ndarray:
        """(4,) attitude [w, x, y, z] (a view)."""
        return self.xn[6:10]

    @property
    def body_rate_rad_s(self) -> np.ndarray:
        """(3,) last gyro sample minus the estimated gyro bias, rad/s."""
        return self._gyro - self.xn[10:13]

    def attitude(self) -> Tuple[np.ndarray, np.ndarray]:
        """(quaternion (4,), bias-corrected body rate (3,)) for the angle layer (copies)."""
        return self.xn[6:10].copy(), self._gyro - self.xn[10:13]

    def estimate(self) -> NavEstimate:
        """The full estimate with covariance, health and counters (copies)."""
        x = self.xn
        return NavEstimate(self.t_s, x[0:3].copy(), x[3:6].copy(), x[6:10].copy(),
                           self._gyro - x[10:13], x[10:13].copy(), x[13:16].copy(),
                           float(x[16]), self.p_cov.copy(), self.health, dict(self.counters))

    def odometry_covariances(self, gyro_noise_var_rad2_s2=None) -> Tuple[np.ndarray, np.ndarray]:
        """Covariances in the nav_msgs/Odometry convention.

        Returns:
            pose (6, 6): position (world) and orientation as a world-frame rotation vector
            (dtheta_w = R dtheta); twist (6, 6): linear velocity in the body frame
            (v_b = R^T v, d v_b = R^T dv + [v_b]x dtheta) and the body rate (bias covariance
            plus the gyro white noise ``gyro_noise_var_rad2_s2`` (3,) if given).
        """
        r = eskf.quat_rot(self.xn[6:10])
        p = self.p_cov
        pose = np.zeros((6, 6))
        pose[0:3, 0:3] = p[0:3, 0:3]
        pose[0:3, 3:6] = p[0:3, 6:9] @ r.T
        pose[3:6, 0:3] = pose[0:3, 3:6].T
        pose[3:6, 3:6] = r @ p[6:9, 6:9] @ r.T
        v_b = r.T @ self.xn[3:6]
        j = np.hstack([r.T, eskf.skew(v_b)])          # d v_b / d(dv, dtheta)
        pvt = p[3:9, 3:9]
        twist = np.zeros((6, 6))
        twist[0:3, 0:3] = j @ pvt @ j.T
        twist[3:6, 3:6] = p[9:12, 9:12]
        if gyro_noise_var_rad2_s2 is not None:
            twist[3:6, 3:6] += np.diag(np.asarray(gyro_noise_var_rad2_s2, dtype=float))
        return pose, twist
