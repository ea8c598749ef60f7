"""The numba kernel and the numpy reference compute the same plant; the kernel is deterministic."""
import numpy as np
import pytest

from quad_plant.core.params import Effects, VehicleParams
from quad_plant.core.plant import Plant

DT = 1e-3


def _run(plant, x, n, seed):
    rng = np.random.default_rng(seed)
    u_h = plant.trim.voltage_v
    for _ in range(n):
        x = plant.step(x, u_h + rng.uniform(-1.5, 1.5, 4), DT)
    return x


@pytest.mark.parametrize('config, effects', [('x', Effects()), ('+', Effects()),
                                             ('x', Effects.none())])
def test_numba_matches_numpy(config, effects):
    params = VehicleParams(configuration=config)
    kw = dict(effects=effects, rotor_scale=(1.03, 0.98, 1.0, 1.01), wind_w_m_s=(1.0, -0.5, 0.2))
    fast, ref = Plant(params, backend='numba', **kw), Plant(params, backend='numpy', **kw)
    x0 = fast.initial_state((0.2, -0.1, 0.25), yaw_rad=0.4, rotors_at_hover=True,
                            velocity_m_s=(1.2, -0.6, -0.9), roll_rad=0.15, pitch_rad=-0.1,
                            omega_b_rad_s=(0.5, -0.4, 0.3))
    a, b = _run(fast, x0, 150, 1), _run(ref, x0, 150, 1)
    assert np.abs(a - x0).max() > 0.1                       # something happened
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    oa, ob = fast.outputs(a, np.full(4, 5.0)), ref.outputs(a, np.full(4, 5.0))
    for name in ('thrust_n', 'current_a', 'specific_force_b_m_s2', 'torque_b_nm', 'v_ind_m_s'):
        np.testing.assert_allclose(getattr(oa, name), getattr(ob, name), rtol=1e-9, atol=1e-13)


def test_numba_is_deterministic():
    params = VehicleParams()
    p1, p2 = Plant(params), Plant(params)
    x0 = p1.initial_state((0, 0, 1.0), rotors_at_hover=True, velocity_m_s=(0.5, 0, -0.3))
    np.testing.assert_array_equal(_run(p1, x0, 300, 7), _run(p2, x0, 300, 7))
    held = p1.step_n(x0, np.full(4, 5.5), DT, 200)
    x = x0
    for _ in range(200):
        x = p1.step(x, np.full(4, 5.5), DT)
    np.testing.assert_array_equal(held, x)


def test_bad_backend_and_rotor_scale_refused():
    with pytest.raises(ValueError, match='backend'):
        Plant(VehicleParams(), backend='cuda')
    with pytest.raises(ValueError, match='rotor_scale'):
        Plant(VehicleParams(), rotor_scale=(1.0, 1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match='wind'):
        Plant(VehicleParams(), wind_w_m_s=(np.nan, 0.0, 0.0))
