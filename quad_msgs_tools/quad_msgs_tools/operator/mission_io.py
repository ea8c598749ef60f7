"""Waypoint and goal input: YAML / CSV files and command-line strings, validated (ROS-free).

Every refusal raises ``InputError`` whose message names the file, the entry and its line, e.g.
``waypoints.yaml: point 3 (line 7): z=-1.0 is below the envelope minimum 0.3``.

Waypoint files (positions in the ``world`` frame, ENU, metres; yaw optional, degrees, default 0):

YAML -- a list, or a mapping with a ``waypoints`` list; each point ``[x, y, z]``,
``[x, y, z, yaw_deg]`` or ``{x: .., y: .., z: .., yaw_deg: ..}`` (``yaw`` [rad] also accepted)::

    waypoints:
      - [0.0, 0.0, 5.0]
      - {x: 5.0, y: 0.0, z: 5.0, yaw_deg: 90}

CSV -- one point per row, ``#`` comments and blank lines ignored, an optional header naming the
columns (``x,y,z`` and optionally ``yaw_deg``); without a header they are x, y, z[, yaw_deg].

Command line -- ``"x,y,z[,yaw_deg];x,y,z[,yaw_deg];..."``.
"""
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

from quad_msgs_tools.core.flight_envelope import Envelope  # noqa: F401 - the operator's envelope


class InputError(ValueError):
    """An operator input file or argument was refused; the message names the bad entry."""


@dataclass(frozen=True)
class Waypoint:
    """A position request: x, y, z [m] in ``world`` (ENU) and yaw [rad]."""

    x: float
    y: float
    z: float
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class Limits:
    """What a waypoint list must satisfy besides the envelope."""

    max_points: int = 100
    min_spacing_m: float = 0.01  # consecutive points closer than this are refused (no zero leg)


# -------------------------------------------------------------------------------------------------
# YAML with line numbers

def yaml_load_with_lines(text: str, source: str) -> tuple[Any, Any]:
    """Parse YAML, returning (data, node) where node carries line marks (``start_mark.line``).

    Raises:
        InputError: malformed YAML, with the line of the problem.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f'line {mark.line + 1}: ' if mark is not None else ''
        problem = exc.problem or exc.context or 'syntax error'
        raise InputError(f'{source}: {where}malformed YAML: {problem}') from None
    except yaml.YAMLError as exc:
        raise InputError(f'{source}: malformed YAML: {exc}') from None
    return data, node


def node_line(node: Any) -> int:
    """1-based line of a composed YAML node (0 if unknown)."""
    mark = getattr(node, 'start_mark', None)
    return mark.line + 1 if mark is not None else 0


def mapping_child(node: Any, key: str) -> Any:
    """The value node of ``key`` in a composed YAML mapping node (None if absent)."""
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if getattr(k, 'value', None) == key:
                return v
    return None


def sequence_lines(node: Any, n: int) -> list[int]:
    """Line of each item of a composed YAML sequence node (zeros if not a sequence)."""
    if isinstance(node, yaml.SequenceNode):
        lines = [node_line(item) for item in node.value]
        return lines + [0] * (n - len(lines))
    return [0] * n


def read_text(path: str | Path) -> str:
    """A file's text, or InputError naming the file."""
    try:
        return Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f'{path}: cannot read: {exc}') from None


def where(source: str, kind: str, index: int, line: int) -> str:
    """``source: point 3 (line 7)`` -- the name of an entry in error messages (index 1-based)."""
    return f'{source}: {kind} {index}' + (f' (line {line})' if line else '')


def as_number(value: Any, name: str) -> float:
    """A finite float from a YAML/CSV value, or a reason (InputError without location)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f'{name}={value!r} is not a number')
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f'{name}={v} is not a finite number')
    return v


# -------------------------------------------------------------------------------------------------
# Waypoints

_POINT_KEYS = ('x', 'y', 'z')


def _point_from_item(item: Any) -> Waypoint:
    """One YAML/CSV item -> Waypoint (InputError with the reason only)."""
    if isinstance(item, dict):
        unknown = sorted(set(map(str, item)) - {'x', 'y', 'z', 'yaw_deg', 'yaw'})
        if unknown:
            raise InputError(f'unknown key(s) {unknown} (expected x, y, z and optionally yaw_deg)')
        missing = [k for k in _POINT_KEYS if k not in item]
        if missing:
            raise InputError(f'missing {", ".join(missing)}')
        if 'yaw_deg' in item and 'yaw' in item:
            raise InputError('give yaw_deg or yaw, not both')
        x, y, z = (as_number(item[k], k) for k in _POINT_KEYS)
        if 'yaw' in item:
            yaw = as_number(item['yaw'], 'yaw')
        else:
            yaw = math.radians(as_number(item.get('yaw_deg', 0.0), 'yaw_deg'))
        return Waypoint(x, y, z, yaw)
    if isinstance(item, (list, tuple)):
        if len(item) not in (3, 4):
            raise InputError(f'expected 3 or 4 numbers (x, y, z[, yaw_deg]), got {len(item)}')
        x, y, z = (as_number(v, k) for v, k in zip(item[:3], _POINT_KEYS))
        yaw = math.radians(as_number(item[3], 'yaw_deg')) if len(item) == 4 else 0.0
        return Waypoint(x, y, z, yaw)
    raise InputError(f'{item!r} is not a point (a list [x, y, z(, yaw_deg)] or a mapping)')


def validate_points(items: Sequence[Any], lines: Sequence[int], source: str,
                    envelope: Envelope, limits: Limits = Limits(),
                    kind: str = 'point') -> list[Waypoint]:
    """Validate raw point items (lists or mappings) into waypoints.

    Raises:
        InputError: naming the first bad entry (1-based index and line).
    """
    if len(items) == 0:
        raise InputError(f'{source}: no waypoints')
    if len(items) > limits.max_points:
        extra_line = lines[limits.max_points] if len(lines) > limits.max_points else 0
        raise InputError(f'{source}: {len(items)} points, more than the maximum '
                         f'{limits.max_points} (the first extra is {kind} {limits.max_points + 1}'
                         + (f', line {extra_line})' if extra_line else ')'))
    points: list[Waypoint] = []
    for i, item in enumerate(items):
        name = where(source, kind, i + 1, lines[i] if i < len(lines) else 0)
        try:
            wp = _point_from_item(item)
        except InputError as exc:
            raise InputError(f'{name}: {exc}') from None
        reason = envelope.violation(wp.x, wp.y, wp.z)
        if reason:
            raise InputError(f'{name}: {reason}')
        if points:
            prev = points[-1]
            d = math.dist((prev.x, prev.y, prev.z), (wp.x, wp.y, wp.z))
            if d < limits.min_spacing_m:
                raise InputError(f'{name}: {d:.3g} m from {kind} {i}, closer than the minimum '
                                 f'spacing {limits.min_spacing_m:g} m (a zero-length leg)')
        points.append(wp)
    return points


def parse_waypoints_yaml(text: str, source: str, envelope: Envelope,
                         limits: Limits = Limits()) -> list[Waypoint]:
    """Waypoints from YAML text (a list, or a mapping with ``waypoints``)."""
    data, node = yaml_load_with_lines(text, source)
    if isinstance(data, dict):
        unknown = sorted(set(map(str, data)) - {'waypoints', 'frame_id', 'name', 'description'})
        if unknown:
            raise InputError(f'{source}: unknown top-level key(s) {unknown} '
                             f'(expected waypoints)')
        if 'waypoints' not in data:
            raise InputError(f'{source}: no "waypoints" list')
        frame = data.get('frame_id', 'world')
        if frame != 'world':
            raise InputError(f"{source}: frame_id '{frame}' is not 'world'")
        items, seq = data['waypoints'], mapping_child(node, 'waypoints')
    else:
        items, seq = data, node
    if items is None:
        items = []
    if not isinstance(items, list):
        raise InputError(f'{source}: waypoints must be a list, not {type(items).__name__}')
    return validate_points(items, sequence_lines(seq, len(items)), source, envelope, limits)


def parse_waypoints_csv(text: str, source: str, envelope: Envelope,
                        limits: Limits = Limits()) -> list[Waypoint]:
    """Waypoints from CSV text (optional header x,y,z[,yaw_deg])."""
    items: list[Any] = []
    lines: list[int] = []
    header: list[str] | None = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        fields = [f.strip() for f in line.split(',')]
        if header is None and not items and not _is_number(fields[0]):
            header = [f.lower() for f in fields]
            bad = [h for h in header if h not in ('x', 'y', 'z', 'yaw_deg')]
            if bad or not all(k in header for k in _POINT_KEYS) or len(set(header)) != len(header):
                raise InputError(f'{source}: line {n}: header {fields} must name x, y, z and '
                                 f'optionally yaw_deg, each once')
            continue
        values: list[Any] = []
        for f in fields:
            values.append(float(f) if _is_number(f) else f)
        if header is not None:
            if len(values) != len(header):
                items.append(_CsvBadRow(f'expected {len(header)} columns ({",".join(header)}), '
                                        f'got {len(values)}'))
            else:
                items.append(dict(zip(header, values)))
        else:
            items.append(values)
        lines.append(n)
    for i, item in enumerate(items):
        if isinstance(item, _CsvBadRow):
            raise InputError(f'{where(source, "point", i + 1, lines[i])}: {item.reason}')
    return validate_points(items, lines, source, envelope, limits)


class _CsvBadRow:
    def __init__(self, reason: str) -> None:
        self.reason = reason


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def load_waypoints(path: str | Path, envelope: Envelope,
                   limits: Limits = Limits()) -> list[Waypoint]:
    """Waypoints from a ``.csv`` file, or a YAML file (any other extension)."""
    text = read_text(path)
    if str(path).lower().endswith('.csv'):
        return parse_waypoints_csv(text, str(path), envelope, limits)
    return parse_waypoints_yaml(text, str(path), envelope, limits)


def parse_points_arg(arg: str, envelope: Envelope, limits: Limits = Limits(),
                     source: str = '--points') -> list[Waypoint]:
    """Waypoints from ``"x,y,z[,yaw_deg];..."`` (the command line)."""
    items: list[Any] = []
    for chunk in [c.strip() for c in arg.split(';')]:
        if not chunk:
            continue
        items.append([float(f) if _is_number(f.strip()) else f.strip() for f in chunk.split(',')])
    return validate_points(items, [0] * len(items), source, envelope, limits)


# -------------------------------------------------------------------------------------------------
# Goal poses

def validate_goal(x: Any, y: Any, z: Any, yaw_rad: Any, envelope: Envelope,
                  source: str = 'goal') -> Waypoint:
    """One goal pose, validated (finite, inside the envelope)."""
    try:
        wp = Waypoint(as_number(x, 'x'), as_number(y, 'y'), as_number(z, 'z'),
                      as_number(yaw_rad, 'yaw'))
    except InputError as exc:
        raise InputError(f'{source}: {exc}') from None
    reason = envelope.violation(wp.x, wp.y, wp.z)
    if reason:
        raise InputError(f'{source}: {reason}')
    return wp


def load_goal(path: str | Path, envelope: Envelope) -> Waypoint:
    """A goal from a YAML file ``{x, y, z, yaw_deg}`` (or ``yaw`` [rad])."""
    source = str(path)
    data, _ = yaml_load_with_lines(read_text(path), source)
    if isinstance(data, dict) and 'goal' in data:
        data = data['goal']
    try:
        wp = _point_from_item(data)
    except InputError as exc:
        raise InputError(f'{source}: {exc}') from None
    return validate_goal(wp.x, wp.y, wp.z, wp.yaw_rad, envelope, source)


def format_points(points: Iterable[Waypoint]) -> str:
    """A compact human-readable list, e.g. ``(0, 0, 5, 0 deg) -> (5, 0, 5, 90 deg)``."""
    return ' -> '.join(f'({p.x:g}, {p.y:g}, {p.z:g}, {math.degrees(p.yaw_rad):.0f} deg)'
                       for p in points)
