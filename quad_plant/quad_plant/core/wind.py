"""Wind for the plant: steady wind, discrete 1-cosine gusts, Dryden turbulence (MIL-F-8785C).

The plant sees the air-relative velocity ``v_i = R^T (p_dot - w_wind) + omega x r_i``
(MODEL_SPEC 2.1), so one wind vector ``w_wind`` (world ENU, m/s, the velocity of the air) enters
the blade-element loads, hub forces, inflow and body drag alike. This module makes that vector; the
RK4 step (``kernel.py`` / ``dynamics_numpy.py``) only reads it, so the step stays a pure function
of (state, voltages, packed parameters including the wind).

Three parts, summed in the world frame::

    w_wind(t) = w_steady + sum_j w_gust,j(t) + R_mw [u_g, v_g, w_g](t)

- **Steady wind**: ``speed_m_s`` from ``direction_deg``, the meteorological convention (the
  direction the wind blows FROM, clockwise from north; ENU: north = +y, east = +x). A wind from
  90 deg (east) blows towards -x: ``w_steady = -speed (sin d, cos d, 0)``. Uniform in height
  [PROP: no shear profile; the vehicle flies at 1-6 m].
- **Discrete gusts** (:class:`GustConfig`): the 1-cosine shape of MIL-F-8785C 3.7.4 / CS-25.341,
  in time: rise ``0.5 (1 - cos(pi tau / rise_s))`` to the full amplitude, hold for ``hold_s``
  (``hold_s = 0``: the classic full 1-cosine of length 2 rise_s; a long hold: MIL's ramp-and-hold
  gust), and the mirrored fall back to zero.
- **Dryden turbulence**, low-altitude form of MIL-F-8785C 3.7.2 / MIL-HDBK-1797 (h in ft,
  10 ft <= h <= 1000 ft, W20 the mean wind speed at 20 ft = 6 m)::

      L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2
      sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

  W20 is 15 / 30 / 45 kt for light / moderate / severe turbulence (the standard's categories) or
  ``turbulence_w20_m_s`` if given (e.g. the actual 6 m wind). Below 10 ft the 10 ft values are
  used (the standard's lower limit; the vehicle hovers at 1 m). Spectra, one-sided in temporal
  frequency omega [rad/s], with the transport speed V::

      Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
      Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2
      Phi_w: as Phi_v with L_w, sigma_w;      integral_0^inf Phi d omega = sigma^2

  MIL-HDBK-1797 writes the same low-altitude spectra with halved v/w scale lengths and 2L in the
  formulas; the spectra are identical. The components u, v, w are along the mean-wind axes (u
  along the horizontal direction the wind blows to, v horizontal to its left, w up), as the
  standard defines them at low altitude. Linear turbulence only: the rotational gust terms
  (p_g, q_g, r_g ~ spatial gradients over the vehicle span, 0.46 m here against L_w >= 3 m) are
  not modelled.

  Taylor's frozen field: the turbulence is a spatial field advected past the vehicle at
  V = |w_steady - v_vehicle|, floored at ``min_transport_speed_m_s`` [PROP, 1 m/s: for hover in
  calm air the frozen-field argument gives V -> 0, where the spectra stop being defined].

**Discretisation.** The shaping filters are stepped at a fixed rate (``update_rate_hz``, 100 Hz
by default) outside the RK4 step and held (ZOH) between samples. Each is discretised exactly for
the stationary process: u: ``x+ = a x + sigma sqrt(1 - a^2) xi``, a = exp(-V dt / L); v, w: the
critically damped realisation ``(1 + T s)^2 z = n``, y = K (z + sqrt(3) T z_dot), T = L / V, with
``Phi_d = expm(A dt)`` and ``Q_d = P_inf - Phi_d P_inf Phi_d^T`` (closed forms), so the samples
have exactly the Dryden autocovariance at every lag and their spectrum is the analytic one up to
aliasing of the tail. The filters start from their stationary distribution (drawn), not from zero.
Every random number comes from the ``np.random.Generator`` handed in (no global state): the same
seed gives the same wind series. Coefficients are recomputed when (h, V) change by more than 1 %
and cached on a log grid.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from typing import Any, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = ['KNOT_M_S', 'FOOT_M', 'TURBULENCE_W20_M_S', 'GustConfig', 'WindConfig',
           'DrydenParameters', 'parse_wind_config', 'dryden_low_altitude', 'dryden_psd',
           'steady_wind_vector', 'gust_profile', 'DrydenTurbulence', 'WindModel']

KNOT_M_S = 0.514444          # m/s per knot
FOOT_M = 0.3048              # m per foot
# W20 (mean wind at 20 ft) of the MIL-F-8785C low-altitude turbulence categories [SRC 3.7.2]
TURBULENCE_W20_M_S = {'none': 0.0, 'light': 15.0 * KNOT_M_S, 'moderate': 30.0 * KNOT_M_S,
                      'severe': 45.0 * KNOT_M_S}
_H_MIN_FT = 10.0             # low-altitude model range [SRC MIL-F-8785C]
_H_MAX_FT = 1000.0
_SQRT3 = math.sqrt(3.0)
_GRID = 0.01                 # relative step of the coefficient cache (1 %)
_BLOCK = 256                 # random numbers are drawn in blocks of this many samples


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name}: must be a real number, got {value!r}')
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f'{name}: must be finite, got {value!r}')
    return v


@dataclass(frozen=True)
class GustConfig:
    """One discrete 1-cosine gust (MIL-F-8785C 3.7.4 shape, in time).

    Attributes:
        start_s: time the gust starts, s (absolute simulation time).
        rise_s: time from zero to the full amplitude, s (> 0). Half the length of the classic
            full 1-cosine gust.
        hold_s: time at the full amplitude, s (>= 0; 0 gives the classic full 1-cosine).
        speed_m_s: horizontal amplitude, m/s (>= 0).
        direction_deg: direction the gust blows FROM, deg clockwise from north (as the wind).
        vertical_m_s: vertical amplitude, m/s (+ = updraft).
    """

    start_s: float = 0.0
    rise_s: float = 0.5
    hold_s: float = 0.0
    speed_m_s: float = 0.0
    direction_deg: float = 0.0
    vertical_m_s: float = 0.0

    def __post_init__(self) -> None:
        """Validate: finite numbers, rise_s > 0, hold_s >= 0, speed_m_s >= 0."""
        for f in fields(self):
            _real(f.name, getattr(self, f.name))
        if self.rise_s <= 0.0:
            raise ValueError(f'rise_s: must be > 0, got {self.rise_s!r}')
        if self.hold_s < 0.0:
            raise ValueError(f'hold_s: must be >= 0, got {self.hold_s!r}')
        if self.speed_m_s < 0.0:
            raise ValueError(f'speed_m_s: must be >= 0, got {self.speed_m_s!r}')

    @property
    def amplitude_w_m_s(self) -> np.ndarray:
        """(3,) full-amplitude gust velocity, world ENU, m/s."""
        return steady_wind_vector(self.speed_m_s, self.direction_deg) + \
            np.array([0.0, 0.0, self.vertical_m_s])

    @property
    def end_s(self) -> float:
        """Time the gust is over, s."""
        return self.start_s + 2.0 * self.rise_s + self.hold_s


@dataclass(frozen=True)
class WindConfig:
    """Wind parameters (one ``wind:`` YAML block or scenario entry, see :func:`parse_wind_config`).

    Attributes:
        speed_m_s: steady horizontal wind speed, m/s (>= 0).
        direction_deg: direction the wind blows FROM, deg clockwise from north (ENU: north +y).
        turbulence: 'none', 'light', 'moderate' or 'severe' (MIL-F-8785C categories, W20 =
            15 / 30 / 45 kt).
        turbulence_w20_m_s: W20 for the turbulence intensities, m/s; overrides the category's
            (None: the category's value). Give the actual 6 m wind here to tie the intensity to
            it (sigma_w = 0.1 W20).
        gusts: discrete gusts.
        seed: seed of the turbulence generator (``np.random.default_rng(seed)``).
        update_rate_hz: rate of the wind samples (turbulence filters, gust evaluation), Hz;
            the wind is held between samples.
        min_transport_speed_m_s: floor of the frozen-field transport speed V, m/s [PROP].
    """

    speed_m_s: float = 0.0
    direction_deg: float = 0.0
    turbulence: str = 'none'
    turbulence_w20_m_s: Optional[float] = None
    gusts: Tuple[GustConfig, ...] = field(default_factory=tuple)
    seed: int = 0
    update_rate_hz: float = 100.0
    min_transport_speed_m_s: float = 1.0

    def __post_init__(self) -> None:
        """Validate every field; a bad value raises ``ValueError`` naming it."""
        _real('speed_m_s', self.speed_m_s)
        _real('direction_deg', self.direction_deg)
        if self.speed_m_s < 0.0:
            raise ValueError(f'speed_m_s: must be >= 0, got {self.speed_m_s!r}')
        if self.turbulence not in TURBULENCE_W20_M_S:
            raise ValueError(f'turbulence: must be one of {tuple(TURBULENCE_W20_M_S)}, got '
                             f'{self.turbulence!r}')
        if self.turbulence_w20_m_s is not None:
            if _real('turbulence_w20_m_s', self.turbulence_w20_m_s) < 0.0:
                raise ValueError('turbulence_w20_m_s: must be >= 0, got '
                                 f'{self.turbulence_w20_m_s!r}')
        if not isinstance(self.gusts, tuple) or \
                not all(isinstance(g, GustConfig) for g in self.gusts):
            raise ValueError('gusts: must be a tuple of GustConfig')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed: must be an integer >= 0, got {self.seed!r}')
        if _real('update_rate_hz', self.update_rate_hz) <= 0.0:
            raise ValueError(f'update_rate_hz: must be > 0, got {self.update_rate_hz!r}')
        if _real('min_transport_speed_m_s', self.min_transport_speed_m_s) <= 0.0:
            raise ValueError('min_transport_speed_m_s: must be > 0, got '
                             f'{self.min_transport_speed_m_s!r}')

    @property
    def w20_m_s(self) -> float:
        """W20 used for the turbulence intensities, m/s (0: no turbulence)."""
        if self.turbulence == 'none':
            return 0.0
        if self.turbulence_w20_m_s is not None:
            return float(self.turbulence_w20_m_s)
        return TURBULENCE_W20_M_S[self.turbulence]

    @property
    def is_calm(self) -> bool:
        """No steady wind, no gust and no turbulence."""
        return self.speed_m_s == 0.0 and self.w20_m_s == 0.0 and not self.gusts


def describe_wind(cfg: 'WindConfig') -> str:
    """One line for logs and /diagnostics: steady wind, turbulence, gusts, seed."""
    turb = cfg.turbulence + (f' (W20 {cfg.turbulence_w20_m_s:g} m/s)'
                             if cfg.turbulence_w20_m_s is not None else '')
    return (f'{cfg.speed_m_s:g} m/s from {cfg.direction_deg:g} deg, turbulence {turb}, '
            f'{len(cfg.gusts)} gust(s), seed {cfg.seed}')


_WIND_KEYS = ('speed_m_s', 'direction_deg', 'turbulence', 'turbulence_w20_m_s', 'gust', 'gusts',
              'seed', 'update_rate_hz', 'min_transport_speed_m_s')
#: the keys of a ``wind:`` block or scenario entry
WIND_KEYS = _WIND_KEYS
_GUST_KEYS = tuple(f.name for f in fields(GustConfig))


def _parse_gust(d: Any, time_offset_s: float) -> GustConfig:
    if not isinstance(d, Mapping):
        raise ValueError(f'wind.gust: each gust must be a mapping, got {d!r}')
    bad = sorted(set(d) - set(_GUST_KEYS))
    if bad:
        raise ValueError(f'wind.gust: unknown key(s) {bad}; known: {list(_GUST_KEYS)}')
    kw = {k: _real(f'wind.gust.{k}', v) for k, v in d.items()}
    kw['start_s'] = kw.get('start_s', 0.0) + time_offset_s
    try:
        return GustConfig(**kw)
    except ValueError as e:
        raise ValueError(f'wind.gust.{e}') from None


def parse_wind_config(block: Optional[Mapping[str, Any]], time_offset_s: float = 0.0,
                      base: Optional[WindConfig] = None) -> WindConfig:
    """Parse a ``wind:`` mapping (plant YAML block or scenario entry) into a WindConfig.

    Keys: ``speed_m_s``, ``direction_deg``, ``turbulence`` (none|light|moderate|severe),
    ``turbulence_w20_m_s``, ``gust`` (one mapping or a list; keys start_s, rise_s, hold_s,
    speed_m_s, direction_deg, vertical_m_s), ``gusts`` (a list), ``seed``, ``update_rate_hz``,
    ``min_transport_speed_m_s``. Example::

        wind: {speed_m_s: 3.0, direction_deg: 90, turbulence: light,
               gust: {start_s: 5.0, rise_s: 0.5, speed_m_s: 2.0, direction_deg: 0}}

    Args:
        block: the mapping (None or empty: calm air, or ``base`` unchanged).
        time_offset_s: added to every gust's start_s (a scenario entry at time t gives t here,
            so its gusts start relative to the entry).
        base: the configuration a scenario entry modifies; keys not given keep its values, its
            gusts are kept and the new ones appended (None: the WindConfig defaults).

    Returns:
        WindConfig.

    Raises:
        ValueError: an unknown key or a bad value, naming it (``wind.<key>: ...``).
    """
    base = base if base is not None else WindConfig()
    if block is None:
        return base
    if not isinstance(block, Mapping):
        raise ValueError(f'wind: must be a mapping, got {type(block).__name__}')
    bad = sorted(set(block) - set(_WIND_KEYS))
    if bad:
        raise ValueError(f'wind: unknown key(s) {bad}; known: {list(_WIND_KEYS)}')
    kw = {f.name: getattr(base, f.name) for f in fields(WindConfig)}
    offset = _real('time_offset_s', time_offset_s)
    gusts = list(base.gusts)
    for key in ('gust', 'gusts'):
        if key in block:
            g = block[key]
            items = g if isinstance(g, (list, tuple)) else [g]
            gusts.extend(_parse_gust(item, offset) for item in items)
    kw['gusts'] = tuple(gusts)
    for key, value in block.items():
        if key in ('gust', 'gusts'):
            continue
        if key == 'turbulence':
            if not isinstance(value, str):
                raise ValueError(f'wind.turbulence: must be a string, got {value!r}')
            kw[key] = value.strip().lower()
        elif key == 'seed':
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'wind.seed: must be an integer, got {value!r}')
            kw[key] = value
        elif key == 'turbulence_w20_m_s' and value is None:
            kw[key] = None
        else:
            kw[key] = _real(f'wind.{key}', value)
    try:
        return WindConfig(**kw)
    except ValueError as e:
        raise ValueError(f'wind.{e}') from None


# ----------------------------------------------------------------------------- Dryden maths

@dataclass(frozen=True)
class DrydenParameters:
    """Low-altitude Dryden intensities (m/s) and scale lengths (m) at one altitude."""

    sigma_u_m_s: float
    sigma_v_m_s: float
    sigma_w_m_s: float
    length_u_m: float
    length_v_m: float
    length_w_m: float


def dryden_low_altitude(altitude_m: float, w20_m_s: float) -> DrydenParameters:
    """MIL-F-8785C low-altitude intensities and scale lengths.

    Args:
        altitude_m: height above ground, m; clamped to [10, 1000] ft (the model's range).
        w20_m_s: mean wind speed at 20 ft (6 m), m/s.

    Returns:
        DrydenParameters: sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 +
        0.000823 h)^0.4, L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft, lengths
        returned in m).
    """
    h_ft = min(max(float(altitude_m) / FOOT_M, _H_MIN_FT), _H_MAX_FT)
    c = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * float(w20_m_s)
    sigma_uv = sigma_w / c ** 0.4
    l_w = h_ft * FOOT_M
    l_uv = h_ft / c ** 1.2 * FOOT_M
    return DrydenParameters(sigma_uv, sigma_uv, sigma_w, l_uv, l_uv, l_w)


def dryden_psd(omega_rad_s, sigma_m_s: float, length_m: float, speed_m_s: float,
               component: str) -> np.ndarray:
    """Analytic Dryden PSD, one-sided in temporal frequency omega (rad/s): (m/s)^2 / (rad/s).

    Args:
        omega_rad_s: frequencies, rad/s (array-like).
        sigma_m_s, length_m: intensity and scale length of the component.
        speed_m_s: transport speed V, m/s.
        component: 'u' (first order) or 'v' / 'w' (second order with the sqrt(3) zero).

    Returns:
        Phi(omega), same shape as omega_rad_s; integral over [0, inf) equals sigma^2.
        Per Hz (one-sided): S(f) = 2 pi Phi(2 pi f).
    """
    w = np.asarray(omega_rad_s, dtype=float)
    x2 = (length_m * w / speed_m_s) ** 2
    if component == 'u':
        return sigma_m_s ** 2 * (2.0 * length_m / (math.pi * speed_m_s)) / (1.0 + x2)
    if component in ('v', 'w'):
        return (sigma_m_s ** 2 * (length_m / (math.pi * speed_m_s)) * (1.0 + 3.0 * x2)
                / (1.0 + x2) ** 2)
    raise ValueError(f"component: must be 'u', 'v' or 'w', got {component!r}")


def steady_wind_vector(speed_m_s: float, direction_deg: float) -> np.ndarray:
    """(3,) wind velocity, world ENU, m/s, of a wind blowing FROM direction_deg (from north, cw).

    A wind from the north (0 deg) blows towards -y; from the east (90 deg) towards -x.
    """
    d = math.radians(direction_deg)
    return np.array([-speed_m_s * math.sin(d), -speed_m_s * math.cos(d), 0.0])


def gust_profile(gust: GustConfig, t_s: float) -> float:
    """Shape factor in [0, 1] of a 1-cosine gust at time t_s (rise, hold, mirrored fall)."""
    tau = t_s - gust.start_s
    r = gust.rise_s
    if tau <= 0.0 or tau >= 2.0 * r + gust.hold_s:
        return 0.0
    if tau < r:
        return 0.5 * (1.0 - math.cos(math.pi * tau / r))
    if tau <= r + gust.hold_s:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * (2.0 * r + gust.hold_s - tau) / r))


class _Coefficients:
    """Discrete filter coefficients of the three components for one (h, V, W20) cell."""

    __slots__ = ('au', 'bu', 'phi', 'chol', 'k_out', 'sqrt_p')

    def __init__(self, p: DrydenParameters, speed_m_s: float, dt_s: float) -> None:
        self.au = math.exp(-speed_m_s * dt_s / p.length_u_m)
        self.bu = p.sigma_u_m_s * math.sqrt(max(1.0 - self.au * self.au, 0.0))
        self.phi = []
        self.chol = []
        self.k_out = []
        self.sqrt_p = []
        for sigma, length in ((p.sigma_v_m_s, p.length_v_m), (p.sigma_w_m_s, p.length_w_m)):
            t = length / speed_m_s
            w = 1.0 / t
            e = math.exp(-w * dt_s)
            f11, f12 = e * (1.0 + w * dt_s), e * dt_s
            f21, f22 = -e * w * w * dt_s, e * (1.0 - w * dt_s)
            p11, p22 = 0.25 * w, 0.25 * w ** 3            # P_inf for unit-intensity input
            q11 = p11 - (f11 * f11 * p11 + f12 * f12 * p22)
            q12 = -(f11 * f21 * p11 + f12 * f22 * p22)
            q22 = p22 - (f21 * f21 * p11 + f22 * f22 * p22)
            l11 = math.sqrt(max(q11, 0.0))
            l21 = q12 / l11 if l11 > 0.0 else 0.0
            l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
            self.phi.append((f11, f12, f21, f22))
            self.chol.append((l11, l21, l22))
            # y = K (z + sqrt3 T zdot), var(z + sqrt3 T zdot) = 1/T  ->  K = sigma sqrt(T)
            self.k_out.append((sigma * math.sqrt(t), _SQRT3 * t))
            self.sqrt_p.append((math.sqrt(p11), math.sqrt(p22)))


class DrydenTurbulence:
    """Three Dryden shaping filters (u, v, w in mean-wind axes) stepped at a fixed rate.

    Args:
        rng: the np.random.Generator every random number is drawn from.
        update_rate_hz: sample rate, Hz (dt = 1 / rate).

    The first call starts each filter from its stationary distribution at the conditions of that
    call. Random numbers are drawn from ``rng`` in blocks of 256 samples x 5 normals, so the
    series depends only on the seed and the number of samples taken.
    """

    def __init__(self, rng: np.random.Generator, update_rate_hz: float = 100.0) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError('rng: need a numpy.random.Generator')
        if not update_rate_hz > 0.0:
            raise ValueError(f'update_rate_hz: must be > 0, got {update_rate_hz!r}')
        self.rng = rng
        self.dt_s = 1.0 / float(update_rate_hz)
        self._x = None                 # [u, z_v, zd_v, z_w, zd_w]
        self._cache: dict = {}
        self._noise = np.empty((0, 5))
        self._i = 0
        self._key = None
        self._coef: Optional[_Coefficients] = None

    def _cell(self, altitude_m: float, speed_m_s: float, w20_m_s: float):
        h = min(max(altitude_m, _H_MIN_FT * FOOT_M), _H_MAX_FT * FOOT_M)
        kh = int(round(math.log(h) / _GRID))
        kv = int(round(math.log(speed_m_s) / _GRID))
        return kh, kv, w20_m_s

    def coefficients(self, altitude_m: float, speed_m_s: float, w20_m_s: float) -> _Coefficients:
        """Coefficients for (h, V, W20), from a 1 % log-grid cache (cell centre values)."""
        key = self._cell(altitude_m, speed_m_s, w20_m_s)
        if key == self._key:
            return self._coef
        c = self._cache.get(key)
        if c is None:
            h = math.exp(key[0] * _GRID)
            v = math.exp(key[1] * _GRID)
            c = _Coefficients(dryden_low_altitude(h, w20_m_s), v, self.dt_s)
            self._cache[key] = c
        self._key, self._coef = key, c
        return c

    def _normals(self) -> np.ndarray:
        if self._i >= len(self._noise):
            self._noise = self.rng.standard_normal((_BLOCK, 5))
            self._i = 0
        row = self._noise[self._i]
        self._i += 1
        return row

    def _start(self, c: _Coefficients) -> None:
        n = self._normals()
        sv, sw = c.sqrt_p
        self._x = [c.bu / math.sqrt(1.0 - c.au * c.au) * n[0] if c.au < 1.0 else 0.0,
                   sv[0] * n[1], sv[1] * n[2], sw[0] * n[3], sw[1] * n[4]]

    def step(self, altitude_m: float, speed_m_s: float, w20_m_s: float) -> Tuple[float, ...]:
        """Output the current sample (u, v, w) [m/s], then advance the filters by one dt.

        Args:
            altitude_m: height above ground, m (clamped to the model's range).
            speed_m_s: transport speed V, m/s (> 0).
            w20_m_s: W20, m/s (sigma_w = 0.1 W20).

        Returns:
            (u, v, w) in mean-wind axes, m/s.
        """
        c = self.coefficients(altitude_m, speed_m_s, w20_m_s)
        if self._x is None:
            self._start(c)
        x = self._x
        (kv, tv), (kw, tw) = c.k_out
        out = (x[0], kv * (x[1] + tv * x[2]), kw * (x[3] + tw * x[4]))
        n = self._normals()
        x[0] = c.au * x[0] + c.bu * n[0]
        for j, base in ((0, 1), (1, 3)):
            f11, f12, f21, f22 = c.phi[j]
            l11, l21, l22 = c.chol[j]
            z, zd = x[base], x[base + 1]
            x[base] = f11 * z + f12 * zd + l11 * n[1 + 2 * j]
            x[base + 1] = f21 * z + f22 * zd + l21 * n[1 + 2 * j] + l22 * n[2 + 2 * j]
        return out

    def advance(self, n_samples: int, altitude_m: float, speed_m_s: float,
                w20_m_s: float) -> np.ndarray:
        """n_samples consecutive samples at fixed conditions: (n, 3) array of (u, v, w), m/s.

        The same numbers as n_samples calls of :meth:`step` (same recursion, same draws from the
        generator; the tests check it), in a tighter loop for long series.
        """
        n = int(n_samples)
        out = np.empty((n, 3))
        if n == 0:
            return out
        c = self.coefficients(altitude_m, speed_m_s, w20_m_s)
        if self._x is None:
            self._start(c)
        au, bu = c.au, c.bu
        (v11, v12, v21, v22), (w11, w12, w21, w22) = c.phi
        (vl11, vl21, vl22), (wl11, wl21, wl22) = c.chol
        (kv, tv), (kw, tw) = c.k_out
        u, zv, zdv, zw, zdw = self._x
        k = 0
        while k < n:
            if self._i >= len(self._noise):
                self._noise = self.rng.standard_normal((_BLOCK, 5))
                self._i = 0
            m = min(n - k, len(self._noise) - self._i)
            noise = self._noise[self._i:self._i + m].tolist()
            rows = out[k:k + m]
            ys = []
            for n0, n1, n2, n3, n4 in noise:
                ys.append((u, kv * (zv + tv * zdv), kw * (zw + tw * zdw)))
                u = au * u + bu * n0
                zv, zdv = (v11 * zv + v12 * zdv + vl11 * n1,
                           v21 * zv + v22 * zdv + vl21 * n1 + vl22 * n2)
                zw, zdw = (w11 * zw + w12 * zdw + wl11 * n3,
                           w21 * zw + w22 * zdw + wl21 * n3 + wl22 * n4)
            rows[:] = ys
            self._i += m
            k += m
        self._x = [u, zv, zdv, zw, zdw]
        return out


class WindModel:
    """Wind vector for the plant from a WindConfig: ``update(t, position, velocity) -> (3,)``.

    The wind is sampled at ``config.update_rate_hz`` (ticks at t = k / rate) and held in between;
    a call at time t returns the sample of the last tick <= t, computing any ticks passed since
    the previous call from the position and velocity given (the caller's state at the call). Both
    the batch runner and a plant node call it at the start of plant steps, so they see the same
    series for the same seed.

    Args:
        config: WindConfig.
        rng: generator for the turbulence (default ``np.random.default_rng(config.seed)``).
    """

    def __init__(self, config: WindConfig, rng: Optional[np.random.Generator] = None) -> None:
        if not isinstance(config, WindConfig):
            raise TypeError('config: need a WindConfig')
        self._rng = rng if rng is not None else np.random.default_rng(config.seed)
        self._turb = DrydenTurbulence(self._rng, config.update_rate_hz)
        self._tick = -1
        self._value = np.zeros(3)
        self.gust_w_m_s = np.zeros(3)
        self.turbulence_w_m_s = np.zeros(3)
        self.reconfigure(config)

    @property
    def config(self) -> WindConfig:
        """The current configuration."""
        return self._config

    def reconfigure(self, config: WindConfig) -> None:
        """Replace the configuration (a scenario entry); the turbulence state carries over.

        The sample rate cannot change (the filters are discretised for it).
        """
        if not isinstance(config, WindConfig):
            raise TypeError('config: need a WindConfig')
        if hasattr(self, '_config') and config.update_rate_hz != self._config.update_rate_hz:
            raise ValueError('update_rate_hz: cannot change while running')
        self._config = config
        self._steady = steady_wind_vector(config.speed_m_s, config.direction_deg)
        d = math.radians(config.direction_deg)
        # mean-wind axes: u along the direction the wind blows to, v to its left, w up
        u_hat = np.array([-math.sin(d), -math.cos(d), 0.0])
        v_hat = np.array([-u_hat[1], u_hat[0], 0.0])
        self._axes_f = ((float(u_hat[0]), float(u_hat[1])), (float(v_hat[0]), float(v_hat[1])))
        self._steady_f = tuple(float(x) for x in self._steady)
        self.steady_w_m_s = self._steady.copy()
        self._gust_amp = [(g, tuple(float(x) for x in g.amplitude_w_m_s)) for g in config.gusts]
        self._w20 = config.w20_m_s

    @property
    def period_s(self) -> float:
        """Sample period, s."""
        return 1.0 / self._config.update_rate_hz

    def _sample(self, t_s: float, position_m, velocity_m_s) -> np.ndarray:
        sx, sy, sz = self._steady_f
        gx = gy = gz = 0.0
        for g, (ax, ay, az) in self._gust_amp:
            if g.start_s < t_s < g.end_s:
                f = gust_profile(g, t_s)
                gx += f * ax
                gy += f * ay
                gz += f * az
        tx = ty = tz = 0.0
        if self._w20 > 0.0:
            rx = sx - float(velocity_m_s[0])
            ry = sy - float(velocity_m_s[1])
            rz = sz - float(velocity_m_s[2])
            v = max(math.sqrt(rx * rx + ry * ry + rz * rz), self._config.min_transport_speed_m_s)
            u, vv, w = self._turb.step(float(position_m[2]), v, self._w20)
            (ux, uy), (vx, vy) = self._axes_f
            tx = ux * u + vx * vv
            ty = uy * u + vy * vv
            tz = w
        self.gust_w_m_s = np.array([gx, gy, gz])
        self.turbulence_w_m_s = np.array([tx, ty, tz])
        return np.array([sx + gx + tx, sy + gy + ty, sz + gz + tz])

    def update(self, t_s: float, position_m: Sequence[float],
               velocity_m_s: Sequence[float]) -> np.ndarray:
        """Wind at time t_s, world ENU, m/s (3,): the sample of the last tick <= t_s.

        Args:
            t_s: simulation time, s (non-decreasing between calls).
            position_m: (3,) vehicle position, world, m (its z sets the turbulence altitude).
            velocity_m_s: (3,) vehicle velocity, world, m/s (sets the transport speed).

        Returns:
            (3,) wind velocity (the model keeps no reference to it).
        """
        k = int(math.floor(t_s * self._config.update_rate_hz + 1e-9))
        while self._tick < k:
            self._tick += 1
            self._value = self._sample(self._tick * self.period_s, position_m, velocity_m_s)
        return self._value.copy()
