"""Brent's bracketing root finder without scipy (so that the plant, its trim and the batch
runner start without importing scipy.optimize, 0.5-1.2 s).

:func:`brentq` is a line-by-line transcription of scipy's ``brentq`` (``scipy/optimize/Zeros/
brentq.c``, Brent 1973, inverse quadratic interpolation / secant / bisection) in Python floats,
with the same arguments and stopping rule, so it returns the same root bit for bit
(tests/unit/quad_plant/test_plant_roots.py compares them). Pure Python; never imports ROS.
"""
import math

__all__ = ['brentq']

_RTOL_DEFAULT = 4.0 * 2.220446049250313e-16     # scipy's default rtol (4 eps)


def brentq(f, a: float, b: float, xtol: float = 2e-12, rtol: float = _RTOL_DEFAULT,
           maxiter: int = 100) -> float:
    """A root of f in [a, b] (f(a), f(b) of opposite signs), as scipy.optimize.brentq.

    Raises:
        ValueError: f(a) and f(b) have the same sign, or bad tolerances.
        RuntimeError: no convergence in maxiter iterations.
    """
    if xtol <= 0.0:
        raise ValueError(f'xtol too small ({xtol:g} <= 0)')
    if rtol < _RTOL_DEFAULT:
        raise ValueError(f'rtol too small ({rtol:g} < {_RTOL_DEFAULT:g})')
    xpre, xcur = float(a), float(b)
    xblk = fblk = spre = scur = 0.0
    fpre = float(f(xpre))
    fcur = float(f(xcur))
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError('f(a) and f(b) must have different signs')
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and \
                math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:          # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:                     # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur           # good short step
                scur = stry
            else:                     # bisect
                spre = sbis
                scur = sbis
        else:                         # bisect
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = float(f(xcur))
    raise RuntimeError(f'brentq: no convergence in {maxiter} iterations')
