"""Node parameters: typed declarations with descriptors, refusal at start, the flight envelope.

Nodes stay thin: they declare their parameters through ``declare_parameters`` (a typed default,
a description, a range or choices, read-only where it must be) and copy them once into a core
config. A refused value raises ``ConfigError`` naming the parameter; the process then exits
with code 2 (quad_msgs_tools.process.run_node). ``ENVELOPE_PARAMS``: the one flight envelope
(quad_msgs_tools.core.flight_envelope) as ``envelope.*`` parameters.
"""
from dataclasses import dataclass
import math
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node

from quad_msgs_tools.core.flight_envelope import Envelope, PARAM_PREFIX as ENVELOPE_PREFIX

class ConfigError(ValueError):
    """A parameter value was refused at start; the message names the parameter."""


@dataclass(frozen=True)
class Param:
    """A node parameter: name, typed default, description and optional range/choices."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    choices: Sequence[str] | None = None
    check: Callable[[Any], str] | None = None   # a further check: '' or why the value is refused


def declare_parameters(node: Node, specs: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter with a descriptor and return their values, validated.

    Ranges are put in the descriptor (so rclpy refuses a bad runtime set) and checked again on
    the start-up values (a params-file override). A later set that violates a range, a choice or
    finiteness is refused with a reason.

    Raises:
        ConfigError: a value is of the wrong type, out of range, not finite or not a choice.
    """
    values: dict[str, Any] = {}
    by_name = {p.name: p for p in specs}
    for p in specs:
        desc = ParameterDescriptor(description=p.description, read_only=p.read_only)
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, float) and (p.min is not None or p.max is not None):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(p.min if p.min is not None else -1e308),
                to_value=float(p.max if p.max is not None else 1e308), step=0.0)]
        elif isinstance(p.default, int) and (p.min is not None or p.max is not None):
            desc.integer_range = [IntegerRange(
                from_value=int(p.min if p.min is not None else -(2 ** 62)),
                to_value=int(p.max if p.max is not None else 2 ** 62), step=0)]
        try:
            value = node.declare_parameter(p.name, p.default, desc).value
        except Exception as exc:  # rclpy raises several types: name the parameter in every case
            raise ConfigError(f"parameter '{p.name}': {type(exc).__name__}: {exc}") from None
        reason = _check(p, value)
        if reason:
            raise ConfigError(f"parameter '{p.name}': {reason}")
        values[p.name] = value

    def on_set(params) -> SetParametersResult:
        for prm in params:
            spec = by_name.get(prm.name)
            if spec is None:
                continue
            reason = _check(spec, prm.value)
            if reason:
                return SetParametersResult(successful=False,
                                           reason=f"parameter '{prm.name}': {reason}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def _check(p: Param, value: Any) -> str:
    vals = value if isinstance(value, (list, tuple)) else [value]
    for v in vals:
        if isinstance(v, float) and not math.isfinite(v):
            return f'{v} is not a finite number'
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if p.min is not None and v < p.min:
                return f'{v} is below the minimum {p.min}'
            if p.max is not None and v > p.max:
                return f'{v} is above the maximum {p.max}'
    if p.choices is not None and value not in p.choices:
        return f"'{value}' is not one of {list(p.choices)}"
    if p.check is not None:
        return p.check(value)
    return ''


_ENVELOPE_TEXT = {'x_min_m': 'lowest x', 'x_max_m': 'highest x', 'y_min_m': 'lowest y',
                  'y_max_m': 'highest y', 'z_min_m': 'lowest z (above ground)',
                  'z_max_m': 'highest z'}


#: the flight envelope as node parameters (quad_msgs_tools.core.flight_envelope: the definition)
ENVELOPE_PARAMS = tuple(
    Param(ENVELOPE_PREFIX + name, float(getattr(Envelope(), name)),
          f'flight envelope: {_ENVELOPE_TEXT[name]} of a position request [m] (world)',
          min=0.0 if name.startswith('z') else -1e4, max=1e4, read_only=True)
    for name in Envelope.names())


def envelope_from_params(values: dict[str, Any]) -> Envelope:
    """The envelope of declared ``envelope.*`` parameter values.

    Raises:
        ConfigError: bounds that do not make a box (the message names the parameters).
    """
    try:
        return Envelope.from_values(values)
    except ValueError as exc:
        raise ConfigError(f"parameters 'envelope.*': {exc}") from None
