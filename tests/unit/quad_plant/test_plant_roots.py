"""quad_plant.core.roots.brentq is scipy's brentq bit for bit (so the trim, and everything
derived from it, is unchanged without importing scipy): random smooth functions at three
tolerance settings, and the trim's own motor-torque balance over the 481-point voltage grid."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq

from quad_plant.core import layout as L, trim
from quad_plant.core.roots import brentq

TOLS = ((2e-12, 4 * np.finfo(float).eps), (1e-14, 1e-15), (1e-10, 1e-12))


def test_random_functions_give_scipys_root_bit_for_bit():
    rng = np.random.default_rng(1)
    n = 0
    for a, b, c in rng.uniform(0.1, 3.0, (300, 3)):
        def f(x, a=a, b=b, c=c):
            return math.tanh(a * x - b) + c * x ** 3 - 0.1
        for xtol, rtol in TOLS:
            assert brentq(f, -5.0, 5.0, xtol, rtol) == scipy_brentq(f, -5.0, 5.0, xtol=xtol,
                                                                     rtol=rtol)
            n += 1
    assert n == 900


def test_the_trims_torque_balance_gives_scipys_root(os4):
    pf = L.pack_parameters(os4)
    kemf = os4.back_emf_v_s_per_rad
    for u in np.linspace(0.05, os4.u_max_v, 481):
        def f(w, u=u):
            return trim._motor_residual(pf, w, u)
        ours = brentq(f, 0.0, u / kemf, trim._XTOL, 1e-15)
        assert ours == scipy_brentq(f, 0.0, u / kemf, xtol=trim._XTOL, rtol=1e-15)


def test_refuses_what_scipy_refuses():
    with pytest.raises(ValueError, match='signs'):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match='rtol'):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-20)
    with pytest.raises(RuntimeError):
        brentq(lambda x: math.exp(x) - 2.0, 0.0, 1.0, xtol=1e-300, maxiter=2)
    with pytest.raises(RuntimeError):
        scipy_brentq(lambda x: math.exp(x) - 2.0, 0.0, 1.0, xtol=1e-300, maxiter=2)
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0
