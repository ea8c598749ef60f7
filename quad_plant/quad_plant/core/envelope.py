"""Physical plausibility bounds of a vehicle state, in one place.

A state message outside these bounds is not a vehicle state (a corrupt or forged message, a
diverged estimator): every node refuses it like a NaN, counts it and says why, and holds its
last good input. The flight envelope (where a reference or a goal may lie) is a different,
operator-facing limit (the nodes' ``envelope.*`` parameters).

Pure Python; never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

__all__ = ['StateBounds', 'STATE_BOUNDS', 'check_state', 'check_stamp', 'STAMP_TOLERANCE_S']


@dataclass(frozen=True)
class StateBounds:
    """Bounds no real state of this class of vehicle exceeds [PROP].

    Attributes:
        position_m: largest |x|, |y|, |z| [m] (1 km: far beyond any flight area).
        speed_m_s: largest |v| [m/s] (a 0.5 kg quadrotor tops out near 20 m/s).
        rate_rad_s: largest |omega| component [rad/s] (a flip peaks near 13 rad/s).
        quaternion_norm_tol: largest | |q| - 1 | of an orientation (the publishers normalise).
    """

    position_m: float = 1000.0
    speed_m_s: float = 50.0
    rate_rad_s: float = 60.0
    quaternion_norm_tol: float = 0.01


STATE_BOUNDS = StateBounds()


def check_state(position_m: Optional[Sequence[float]] = None,
                velocity_m_s: Optional[Sequence[float]] = None,
                rate_rad_s: Optional[Sequence[float]] = None,
                bounds: StateBounds = STATE_BOUNDS) -> None:
    """Refuse a state outside the plausibility bounds (or not finite).

    Raises:
        ValueError: naming what is out of bounds.
    """
    if position_m is not None:
        p = _finite('position', position_m)
        if max(abs(v) for v in p) > bounds.position_m:
            raise ValueError(f'position {p} beyond the {bounds.position_m:g} m plausibility '
                             'bound')
    if velocity_m_s is not None:
        v = _finite('velocity', velocity_m_s)
        speed = math.sqrt(sum(x * x for x in v))
        if speed > bounds.speed_m_s:
            raise ValueError(f'speed {speed:.3g} m/s beyond the {bounds.speed_m_s:g} m/s '
                             'plausibility bound')
    if rate_rad_s is not None:
        w = _finite('angular velocity', rate_rad_s)
        if max(abs(x) for x in w) > bounds.rate_rad_s:
            raise ValueError(f'angular velocity {w} beyond the {bounds.rate_rad_s:g} rad/s '
                             'plausibility bound')


def _finite(what: str, values: Sequence[float]) -> list[float]:
    """``values`` as floats, or ValueError '<what> is not finite'."""
    out = [float(v) for v in values]
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f'{what} is not finite')
    return out


#: a state message stamped farther than this from the receiver's clock is not a current state
#: [s] (generous: a node on a loaded machine may lag its clock by a few hundred ms)
STAMP_TOLERANCE_S = 2.0


def check_stamp(stamp_s: float, now_s: float, tolerance_s: float = STAMP_TOLERANCE_S) -> None:
    """Refuse a state stamped far from the receiver's clock (both sim time) [s]. A receiver
    without a clock yet (now_s == 0: no /clock received) checks nothing.

    Raises:
        ValueError: naming the offset.
    """
    if now_s <= 0.0:
        return
    if not math.isfinite(stamp_s) or abs(stamp_s - now_s) > tolerance_s:
        raise ValueError(f'stamp {stamp_s:.3f} s is {stamp_s - now_s:+.3g} s from the clock '
                         f'({now_s:.3f} s; tolerance {tolerance_s:g} s)')
