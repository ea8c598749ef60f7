"""Wind: Dryden turbulence spectra and intensities (MIL-F-8785C low altitude), 1-cosine gusts,
steady-wind convention, the YAML/scenario parser, seeding; numba == numpy with wind on."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from quad_plant.core.params import VehicleParams
from quad_plant.core.plant import Plant
from quad_plant.core.wind import (DrydenTurbulence, dryden_low_altitude, dryden_psd, FOOT_M,
                                  GustConfig, gust_profile, KNOT_M_S, parse_wind_config,
                                  steady_wind_vector, TURBULENCE_W20_M_S, WindConfig, WindModel)


def test_low_altitude_intensities_and_scale_lengths():
    # MIL-F-8785C 3.7.2, h in ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
    # sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
    w20 = 30.0 * KNOT_M_S                              # moderate
    p = dryden_low_altitude(100.0 * FOOT_M, w20)
    assert p.sigma_w_m_s == pytest.approx(1.5433, rel=1e-4)
    assert p.sigma_u_m_s == pytest.approx(1.5433 / 0.2593 ** 0.4, rel=1e-4)
    assert p.sigma_v_m_s == p.sigma_u_m_s
    assert p.length_w_m == pytest.approx(30.48, rel=1e-9)
    assert p.length_u_m == pytest.approx(100.0 / 0.2593 ** 1.2 * FOOT_M, rel=1e-9)
    # below 10 ft the 10 ft values (the standard's range), above 1000 ft the 1000 ft values
    assert dryden_low_altitude(0.5, w20) == dryden_low_altitude(10.0 * FOOT_M, w20)
    assert dryden_low_altitude(1e4, w20) == dryden_low_altitude(1000.0 * FOOT_M, w20)
    assert TURBULENCE_W20_M_S['light'] == pytest.approx(7.717, rel=1e-3)
    assert TURBULENCE_W20_M_S['severe'] == pytest.approx(23.15, rel=1e-3)


def test_analytic_psd_integrates_to_the_variance():
    w = np.linspace(0.0, 2000.0, 2_000_001)
    for comp in ('u', 'v', 'w'):
        phi = dryden_psd(w, 1.3, 20.0, 5.0, comp)
        assert np.trapezoid(phi, w) == pytest.approx(1.3 ** 2, rel=2e-3)


def test_dryden_sample_psd_matches_the_analytic_one():
    # 24000 s at 25 Hz (600k samples), Welch segments of 82 s; each estimate is the mean over
    # a +-25 % band (ten bins at 0.15 Hz, 100 at 1.5 Hz), so its relative sigma is <= 2.5 %
    # (checked over 12 seeds: largest deviation 4.5 %) and 10 % is a real bound.
    # Aliasing of the tail adds <= 1.5 % at 1.5 Hz.
    fs, h, v, w20 = 25.0, 3.0, 5.0, 10.0
    turb = DrydenTurbulence(np.random.default_rng(2024), fs)
    x = turb.advance(600_000, h, v, w20)
    p = dryden_low_altitude(h, w20)
    f, s = welch(x, fs=fs, nperseg=2048, axis=0, detrend=False)
    comps = [(p.sigma_u_m_s, p.length_u_m, 'u'), (p.sigma_v_m_s, p.length_v_m, 'v'),
             (p.sigma_w_m_s, p.length_w_m, 'w')]
    for fc in (0.15, 0.5, 1.5):
        band = (f >= fc / 1.25) & (f <= fc * 1.25)
        for k, (sigma, length, comp) in enumerate(comps):
            analytic = 2.0 * math.pi * dryden_psd(2.0 * math.pi * f[band], sigma, length, v, comp)
            ratio = s[band, k].mean() / analytic.mean()
            assert ratio == pytest.approx(1.0, abs=0.10), (fc, comp, ratio)
    # and the variances (the filters start from their stationary distribution)
    assert x.std(axis=0) == pytest.approx([p.sigma_u_m_s, p.sigma_v_m_s, p.sigma_w_m_s],
                                          rel=0.05)


def test_advance_is_step_by_step_and_seeded():
    a = DrydenTurbulence(np.random.default_rng(5), 100.0)
    b = DrydenTurbulence(np.random.default_rng(5), 100.0)
    steps = np.array([a.step(2.0, 4.0, 8.0) for _ in range(700)])
    blocks = np.vstack([b.advance(300, 2.0, 4.0, 8.0), b.advance(400, 2.0, 4.0, 8.0)])
    np.testing.assert_array_equal(steps, blocks)
    c = DrydenTurbulence(np.random.default_rng(6), 100.0)
    assert np.abs(c.advance(700, 2.0, 4.0, 8.0) - steps).max() > 0.1
    with pytest.raises(TypeError, match='rng'):
        DrydenTurbulence(np.random.RandomState(1))


def test_steady_wind_blows_from_its_direction():
    np.testing.assert_allclose(steady_wind_vector(3.0, 0.0), [0.0, -3.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(steady_wind_vector(3.0, 90.0), [-3.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(steady_wind_vector(2.0, 225.0), [math.sqrt(2), math.sqrt(2), 0.0],
                               atol=1e-15)


def test_one_minus_cosine_gust_shape():
    g = GustConfig(start_s=1.0, rise_s=0.4, hold_s=0.3, speed_m_s=2.0, direction_deg=90.0,
                   vertical_m_s=1.0)
    prof = [gust_profile(g, t) for t in (0.9, 1.0, 1.2, 1.4, 1.55, 1.7, 1.9, 2.1, 2.2)]
    np.testing.assert_allclose(prof, [0, 0, 0.5, 1, 1, 1, 0.5, 0, 0], atol=1e-12)
    t = np.linspace(0.5, 2.5, 20001)
    y = np.array([gust_profile(g, tt) for tt in t])
    dy = np.diff(y) / np.diff(t)
    # C1: the slope is continuous (no jump anywhere), with its peak pi / (2 rise) mid-ramp
    assert np.abs(np.diff(dy)).max() < 0.01
    assert dy.max() == pytest.approx(math.pi / (2 * 0.4), rel=1e-3)
    np.testing.assert_allclose(g.amplitude_w_m_s, [-2.0, 0.0, 1.0], atol=1e-15)
    # classic full 1-cosine (hold 0) peaks once at start + rise
    g0 = GustConfig(start_s=0.0, rise_s=0.5, speed_m_s=1.0)
    assert gust_profile(g0, 0.5) == pytest.approx(1.0)
    assert gust_profile(g0, 0.25) == pytest.approx(gust_profile(g0, 0.75))
    assert g0.end_s == 1.0


def test_wind_model_sum_hold_and_seed():
    cfg = WindConfig(speed_m_s=3.0, direction_deg=0.0, turbulence='light', seed=11,
                     gusts=(GustConfig(start_s=0.5, rise_s=0.2, speed_m_s=1.0,
                                       direction_deg=90.0),))
    a, b = WindModel(cfg), WindModel(cfg)
    pos, vel = (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    sa = np.array([a.update(k * 1e-3, pos, vel) for k in range(1000)])
    sb = np.array([b.update(k * 1e-3, pos, vel) for k in range(0, 1000)])
    np.testing.assert_array_equal(sa, sb)
    # held at 100 Hz: constant over each 10 ms
    assert np.all(sa[0:10] == sa[0]) and np.any(sa[10] != sa[0])
    # a caller at 500 Hz sees the same samples as one at 1 kHz
    c = WindModel(cfg)
    sc = np.array([c.update(k * 2e-3, pos, vel) for k in range(500)])
    np.testing.assert_array_equal(sc, sa[0::2])
    # steady + gust + turbulence decomposition at the last tick
    np.testing.assert_allclose(a.steady_w_m_s + a.gust_w_m_s + a.turbulence_w_m_s, sa[-1],
                               atol=1e-15)
    np.testing.assert_allclose(a.steady_w_m_s, [0.0, -3.0, 0.0], atol=1e-15)
    other = WindModel(WindConfig(speed_m_s=3.0, turbulence='light', seed=12))
    so = np.array([other.update(k * 1e-3, pos, vel) for k in range(1000)])
    assert np.abs(so - sa).max() > 0.05
    calm = WindModel(WindConfig())
    assert cfg.is_calm is False and calm.config.is_calm
    assert np.all(calm.update(0.3, pos, vel) == 0.0)


def test_parse_wind_config():
    cfg = parse_wind_config({'speed_m_s': 3, 'direction_deg': 90, 'turbulence': 'Moderate',
                             'gust': {'start_s': 5.0, 'rise_s': 0.5, 'speed_m_s': 2.0},
                             'seed': 7})
    assert cfg.speed_m_s == 3.0 and cfg.turbulence == 'moderate' and cfg.seed == 7
    assert cfg.w20_m_s == pytest.approx(30 * KNOT_M_S)
    assert cfg.gusts == (GustConfig(start_s=5.0, rise_s=0.5, speed_m_s=2.0),)
    # a scenario entry at t = 20 s modifies the running config: gusts start relative to it
    later = parse_wind_config({'turbulence': 'none', 'gust': [{'rise_s': 1.0, 'speed_m_s': 1.0},
                                                              {'start_s': 2.0, 'rise_s': 1.0}]},
                              time_offset_s=20.0, base=cfg)
    assert later.speed_m_s == 3.0 and later.w20_m_s == 0.0
    assert [g.start_s for g in later.gusts] == [5.0, 20.0, 22.0]
    assert parse_wind_config(None) == WindConfig()
    assert parse_wind_config({'turbulence': 'light', 'turbulence_w20_m_s': 4.0}).w20_m_s == 4.0
    for bad, key in [({'sped_m_s': 3}, 'sped_m_s'), ({'speed_m_s': -1}, 'speed_m_s'),
                     ({'turbulence': 'strong'}, 'turbulence'), ({'speed_m_s': 'x'}, 'speed_m_s'),
                     ({'gust': {'rise_s': 0.0}}, 'rise_s'), ({'gust': {'size': 1}}, 'size'),
                     ({'seed': 1.5}, 'seed'), ({'update_rate_hz': 0}, 'update_rate_hz')]:
        with pytest.raises(ValueError, match=key):
            parse_wind_config(bad)
    with pytest.raises(ValueError, match='mapping'):
        parse_wind_config([1, 2])


def _wind_series(n_ticks):
    cfg = WindConfig(speed_m_s=2.0, direction_deg=30.0, turbulence='moderate', seed=3,
                     gusts=(GustConfig(start_s=0.05, rise_s=0.05, speed_m_s=3.0,
                                       vertical_m_s=-1.0),))
    m = WindModel(cfg)
    return [m.update(k * 0.01, (0.0, 0.0, 1.0), (0.5, 0.0, 0.0)) for k in range(n_ticks)]


def test_numba_matches_numpy_with_time_varying_wind():
    params = VehicleParams()
    fast, ref, calm = (Plant(params, backend=b) for b in ('numba', 'numpy', 'numba'))
    x0 = fast.initial_state((0.0, 0.0, 1.0), yaw_rad=0.3, rotors_at_hover=True,
                            velocity_m_s=(0.5, 0.0, 0.0), roll_rad=0.05)
    winds = _wind_series(15)
    rng = np.random.default_rng(4)
    u_h = fast.trim.voltage_v
    xa = xb = xc = x0
    for k in range(150):                      # 1 kHz plant, wind set every 10 steps
        if k % 10 == 0:
            fast.set_wind(winds[k // 10])
            ref.set_wind(winds[k // 10])
        u = u_h + rng.uniform(-0.5, 0.5, 4)
        xa, xb, xc = fast.step(xa, u, 1e-3), ref.step(xb, u, 1e-3), calm.step(xc, u, 1e-3)
    np.testing.assert_allclose(xa, xb, rtol=1e-9, atol=1e-12)
    assert np.abs(xa[3:6] - xc[3:6]).max() > 1e-3        # the wind acted
    assert max(np.abs(w).max() for w in winds) > 2.0
    with pytest.raises(ValueError, match='wind'):
        fast.set_wind((0.0, np.inf, 0.0))


def test_a_wind_change_in_flight_modifies_the_wind_in_force():
    """Environment.change_wind (a scenario's wind entry; plant_sim and the batch twin alike):
    from calm air a model starts (the calm configuration's seed); the keys given change, the
    others keep their values; gusts start relative to the change; the turbulence carries on."""
    from quad_plant.core.environment import Environment
    from quad_plant.core.wind import GustConfig, WindConfig
    p = Plant(VehicleParams())
    env = Environment(p, 0.001, calm_wind=WindConfig(seed=7))
    assert env.wind is None and env.wind_div == 0
    s = np.zeros(25)
    s[2], s[6] = 5.0, 1.0
    cfg = env.change_wind({'speed_m_s': 3.0, 'direction_deg': 90.0,
                           'gust': {'start_s': 1.0, 'rise_s': 0.5, 'speed_m_s': 2.0}}, 10.0)
    assert env.wind is not None and env.wind_div == 10 and cfg.seed == 7
    assert cfg.gusts == (GustConfig(start_s=11.0, rise_s=0.5, speed_m_s=2.0),)
    assert env.wind_tick(10_000, 10.0, s)
    np.testing.assert_allclose(env.wind_now_w_m_s, [-3.0, 0.0, 0.0], atol=1e-12)
    cfg2 = env.change_wind({'turbulence': 'light'}, 12.0)
    assert (cfg2.speed_m_s, cfg2.direction_deg, cfg2.gusts) == (3.0, 90.0, cfg.gusts)
    assert cfg2.turbulence == 'light' and env.wind.config is cfg2
    with pytest.raises(ValueError, match='turbulence'):
        env.change_wind({'turbulence': 'strong'}, 13.0)
    assert env.wind.config is cfg2                       # a refused change changes nothing
