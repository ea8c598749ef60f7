"""The closed-form axial inflow (rotor.axial_inflow, kernel.axial_inflow_nb) as the start of the
converged inflow solves: it is the fixed point of v = F(v) (the momentum + blade-element
equations, evaluated by the reference F), the solves that start from it give today's answers
within 1e-9 m/s over a grid of rotor speeds, climb / descent speeds and both descent settings
(numpy reference and numba kernel), in fewer evaluations of F; VRS / WBS stays with the
iteration, and fixed-budget solves (the RK4 step) are unchanged.
"""
import numpy as np
import pytest

from quad_plant.core import kernel, layout as L, rotor as R
from quad_plant.core.rotor import SLOPE_EVERY

OMEGAS = (3.0, 20.0, 60.0, 150.0, 300.0, 450.0, 600.0, 800.0, 1000.0, 1200.0)
V_C = tuple(np.round(np.linspace(-12.0, 12.0, 49), 12))
CONVERGED = ((200, 1e-14), (500, 1e-13), (200, 1e-12))   # trim, rotor_loads, Plant.outputs


@pytest.fixture(scope='module')
def pf(os4):
    return L.pack_parameters(os4)


def _grid():
    for om in OMEGAS:
        for vc in V_C:
            for descent in (True, False):
                yield om, float(vc), descent


def test_closed_form_is_the_fixed_point(pf):
    n = 0
    for om, vc, descent in _grid():
        v = R.axial_inflow(pf, om, vc, descent)
        if v > 0.0:
            n += 1
            f = R._inflow_target(pf, om, vc, 0.0, v, descent)
            assert abs(f - v) <= 1e-11 * max(1.0, v), (om, vc, descent, v, f)
            assert kernel.axial_inflow_nb(pf, om, vc, descent) == pytest.approx(v, abs=1e-13)
    assert n > 0.6 * len(list(_grid()))
    # hover and climb at flight rotor speeds always have it
    assert all(R.axial_inflow(pf, om, vc, True) > 0.0 for om in (300.0, 600.0, 1000.0)
               for vc in (-1.0, 0.0, 2.6, 5.0))


def test_vrs_and_wbs_stay_with_the_iteration(pf):
    # descent faster than v_h0 (V_c / v_h0 < -1): the Johnson correction acts, no closed form
    assert R.axial_inflow(pf, 600.0, -12.0, True) == -1.0
    assert R.axial_inflow(pf, 600.0, -12.0, False) > 0.0      # off: the normal-state root


@pytest.mark.parametrize('n_iter,tol', CONVERGED)
def test_solves_give_todays_answer_within_1e_9(pf, n_iter, tol):
    worst_np = worst_nb = 0.0
    for om, vc, descent in _grid():
        warm = 0.08 * om * pf[L.RADIUS]
        today, _ = R.solve_inflow(pf, om, vc, 0.0, warm, descent, n_iter, tol,
                                  axial_start=False)
        new, _ = R.solve_inflow(pf, om, vc, 0.0, warm, descent, n_iter, tol)
        nb = kernel.rotor_loads_nb(pf, om, vc, 0.0, warm, descent, n_iter, tol, -1.0,
                                   SLOPE_EVERY)[4]
        worst_np = max(worst_np, abs(new - today))
        worst_nb = max(worst_nb, abs(nb - today))
    assert worst_np <= 1e-9 and worst_nb <= 1e-9, (worst_np, worst_nb)


def test_fewer_evaluations_of_f_in_hover(pf, monkeypatch):
    calls = []
    real = R._inflow_target
    monkeypatch.setattr(R, '_inflow_target', lambda *a: calls.append(1) or real(*a))
    out = {}
    for start in (False, True):
        calls.clear()
        R.solve_inflow(pf, 600.0, 0.0, 0.0, 0.08 * 600.0 * pf[L.RADIUS], True, 200, 1e-14,
                       axial_start=start)
        out[start] = len(calls)
    assert out[True] * 2 <= out[False], out


def test_in_plane_flight_and_fixed_budgets_are_unchanged(pf):
    for om, vc in ((600.0, 0.0), (300.0, -1.0), (900.0, 2.0)):
        for vh, tol in ((0.5, 1e-12), (0.0, 0.0)):
            a = R.solve_inflow(pf, om, vc, vh, 2.0, True, 4 if tol == 0.0 else 200, tol,
                               axial_start=False)
            b = R.solve_inflow(pf, om, vc, vh, 2.0, True, 4 if tol == 0.0 else 200, tol)
            assert a == b
