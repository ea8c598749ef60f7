"""The flight envelope: the box (world frame, ENU) every position request of the graph lies in.

One definition for the whole stack: the operator tools (goal, waypoints, scenario files), the
navigation node (waypoints), the executive (goals) and the height and position layers
(references) all take it from here, as the node parameters ``envelope.x_min_m`` ...
``envelope.z_max_m`` (quad_msgs_tools.params.ENVELOPE_PARAMS, defaults from this class). A
graph file's ``envelope:`` block sets them for every node of the run at once (the graph runner
passes it to each node that declares them).

The defaults follow the paper's 5.25 m manoeuvres (Table 2) with margin: |x|, |y| <= 10 m and
0.3 m <= z <= 10 m. A request below ``z_min_m`` is refused, except that a control layer also
takes references down to the ground (z = 0: a landing descends to it).

This is an operator-facing limit; the physical plausibility of a state message is another
check (quad_plant.core.envelope). Pure Python; never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
import math
from typing import Any, Mapping

__all__ = ['Envelope', 'PARAM_PREFIX']

#: the node parameters are ``PARAM_PREFIX + field name`` (``envelope.z_min_m``)
PARAM_PREFIX = 'envelope.'


@dataclass(frozen=True)
class Envelope:
    """The flight envelope [m]; see the module docstring."""

    x_min_m: float = -10.0
    x_max_m: float = 10.0
    y_min_m: float = -10.0
    y_max_m: float = 10.0
    z_min_m: float = 0.3
    z_max_m: float = 10.0

    def __post_init__(self) -> None:
        for axis in 'xyz':
            lo, hi = self.bounds(axis)
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
                raise ValueError(f'envelope {axis}: minimum {lo:g} must be below maximum {hi:g}')
        if self.z_min_m < 0.0:
            raise ValueError(f'envelope z: minimum {self.z_min_m:g} is below the ground (0 m)')

    def bounds(self, axis: str) -> tuple[float, float]:
        """(min, max) of one axis ('x', 'y' or 'z') [m]."""
        return getattr(self, f'{axis}_min_m'), getattr(self, f'{axis}_max_m')

    def violation(self, x: float, y: float, z: float, to_ground: bool = False) -> str:
        """'' if (x, y, z) is inside, else the reason, e.g. ``z=-1 is below the envelope
        minimum 0.3``. ``to_ground``: z may go down to 0 (a control layer's reference)."""
        for axis, v in (('x', x), ('y', y), ('z', z)):
            lo, hi = self.bounds(axis)
            if axis == 'z' and to_ground:
                lo = 0.0
            if not math.isfinite(v):
                return f'{axis}={v} is not finite'
            if v < lo:
                return f'{axis}={v:g} is below the envelope minimum {lo:g}'
            if v > hi:
                return f'{axis}={v:g} is above the envelope maximum {hi:g}'
        return ''

    def check(self, x: float, y: float, z: float, to_ground: bool = False) -> None:
        """Raise ValueError (the reason of :meth:`violation`) if (x, y, z) is outside."""
        why = self.violation(x, y, z, to_ground)
        if why:
            raise ValueError(why)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The field names, in order (x_min_m, x_max_m, ..., z_max_m)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_values(cls, values: Mapping[str, Any], prefix: str = PARAM_PREFIX) -> 'Envelope':
        """From a mapping of ``prefix + field`` to value; missing fields keep their default.

        Raises:
            ValueError: a value that is not a number, or bounds that do not make a box.
        """
        kw = {}
        for name in cls.names():
            if prefix + name in values:
                try:
                    kw[name] = float(values[prefix + name])
                except (TypeError, ValueError):
                    raise ValueError(f'{prefix}{name}: {values[prefix + name]!r} is not a '
                                     'number') from None
        return cls(**kw)
