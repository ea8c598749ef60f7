"""Scripted stick profiles (ROS-free): key frames from YAML or CSV, sampled against a clock.

A profile is a list of rows (key frames: from ``t`` seconds these axes/buttons apply, in the
layout of ``layout.py``), played ``step`` or ``linear``, and what happens after its end:
``neutral`` (sticks centred, the node warns), ``hold`` (the last row) or ``loop``. YAML: see
``parse_profile_yaml``; CSV: see ``parse_profile_csv``. Every refusal is an ``InputError`` naming
the file and, where there is one, the row and its line.
"""
import csv
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Iterator, Sequence

from quad_msgs_tools.operator.joystick.layout import (AXIS_NAMES, BUTTON_NAMES, JoyFrame, N_AXES,
                                                      N_BUTTONS, NEUTRAL)
from quad_msgs_tools.operator.mission_io import (as_number, InputError, mapping_child, read_text,
                                                 sequence_lines, yaml_load_with_lines)

PROFILE_END = ('neutral', 'hold', 'loop')
PROFILE_INTERPOLATION = ('step', 'linear')


@dataclass(frozen=True)
class ProfileRow:
    """A key frame: from ``t_s`` (seconds since the profile start) these axes/buttons apply."""

    t_s: float
    axes: tuple[float, ...]
    buttons: tuple[int, ...]
    line: int = 0


@dataclass(frozen=True)
class Profile:
    """A scripted joystick profile.

    ``interpolation``: ``step`` holds each row until the next; ``linear`` ramps the axes (buttons
    always step). After ``duration_s`` (default: the last row's time) the profile ``end``s:
    ``neutral`` centres the sticks (and the node warns), ``hold`` keeps the last row, ``loop``
    starts again.
    """

    rows: tuple[ProfileRow, ...]
    interpolation: str = 'step'
    end: str = 'neutral'
    duration_s: float | None = None
    source: str = ''

    @property
    def end_s(self) -> float:
        return self.duration_s if self.duration_s is not None else self.rows[-1].t_s

    def sample(self, t_s: float) -> tuple[JoyFrame, bool]:
        """The frame at ``t_s`` seconds since start and whether the profile is over."""
        end = self.end_s
        if t_s < 0.0:
            return NEUTRAL, False
        if self.end == 'loop' and end > 0.0:
            t_s = math.fmod(t_s, end)
        elif t_s > end:
            if self.end == 'hold':
                last = self.rows[-1]
                return JoyFrame(last.axes, last.buttons), True
            return NEUTRAL, True
        rows = self.rows
        k = 0
        for i, row in enumerate(rows):
            if row.t_s <= t_s:
                k = i
            else:
                break
        if t_s < rows[0].t_s:
            return NEUTRAL, False
        cur = rows[k]
        if self.interpolation == 'linear' and k + 1 < len(rows):
            nxt = rows[k + 1]
            w = (t_s - cur.t_s) / (nxt.t_s - cur.t_s)
            axes = tuple(a + w * (b - a) for a, b in zip(cur.axes, nxt.axes))
            return JoyFrame(axes, cur.buttons), False
        return JoyFrame(cur.axes, cur.buttons), False


def _pad(values: Sequence[Any], n: int, what: str, fill: Any) -> list[Any]:
    if len(values) > n:
        raise InputError(f'{len(values)} {what}, at most {n}')
    return list(values) + [fill] * (n - len(values))


def _row(t: Any, axes: Any, buttons: Any, line: int) -> ProfileRow:
    ts = as_number(t, 't')
    if ts < 0.0:
        raise InputError(f't={ts:g} is negative')
    if axes is None:
        axes = []
    if buttons is None:
        buttons = []
    if not isinstance(axes, (list, tuple)):
        raise InputError(f'axes {axes!r} is not a list')
    if not isinstance(buttons, (list, tuple)):
        raise InputError(f'buttons {buttons!r} is not a list')
    ax = []
    for i, a in enumerate(_pad(axes, N_AXES, 'axes', 0.0)):
        v = as_number(a, f'axes[{i}]')
        if not -1.0 <= v <= 1.0:
            raise InputError(f'axes[{i}]={v:g} ({AXIS_NAMES[i]}) is outside [-1, 1]')
        ax.append(v)
    bt = []
    for i, b in enumerate(_pad(buttons, N_BUTTONS, 'buttons', 0)):
        if isinstance(b, bool):
            b = int(b)
        if isinstance(b, str) or b not in (0, 1):
            raise InputError(f'buttons[{i}]={b!r} ({BUTTON_NAMES[i]}) is not 0 or 1')
        bt.append(int(b))
    return ProfileRow(ts, tuple(ax), tuple(bt), line)


def _finish_profile(rows: list[ProfileRow], source: str, interpolation: str, end: str,
                    duration: Any) -> Profile:
    if not rows:
        raise InputError(f'{source}: the profile has no rows')
    for i in range(1, len(rows)):
        if rows[i].t_s <= rows[i - 1].t_s:
            raise InputError(f'{source}: row {i + 1}' + (f' (line {rows[i].line})'
                                                         if rows[i].line else '')
                             + f': t={rows[i].t_s:g} is not after the previous row '
                               f't={rows[i - 1].t_s:g}')
    if interpolation not in PROFILE_INTERPOLATION:
        raise InputError(f"{source}: interpolation '{interpolation}' is not one of "
                         f'{list(PROFILE_INTERPOLATION)}')
    if end not in PROFILE_END:
        raise InputError(f"{source}: end '{end}' is not one of {list(PROFILE_END)}")
    dur = None
    if duration is not None:
        try:
            dur = as_number(duration, 'duration_s')
        except InputError as exc:
            raise InputError(f'{source}: {exc}') from None
        if dur < rows[-1].t_s:
            raise InputError(f'{source}: duration_s={dur:g} is before the last row '
                             f't={rows[-1].t_s:g}')
    return Profile(tuple(rows), interpolation, end, dur, source)


def parse_profile_yaml(text: str, source: str) -> Profile:
    """A profile from YAML::

        interpolation: step        # or linear
        end: neutral               # or hold, loop
        duration_s: 6.0            # optional; default: the last row's t
        rows:
          - {t: 0.0, axes: [0, 0, 0, 0], buttons: [0, 0, 0, 0]}
          - [1.0, [0, 0.5, 0, 0], [0, 0, 0, 0]]   # the same as a list: t, axes, buttons
    """
    data, node = yaml_load_with_lines(text, source)
    if isinstance(data, list):
        data, node = {'rows': data}, None
    if not isinstance(data, dict) or 'rows' not in data:
        raise InputError(f'{source}: a profile needs a "rows" list')
    unknown = sorted(set(map(str, data)) - {'rows', 'interpolation', 'end', 'duration_s', 'name',
                                            'description'})
    if unknown:
        raise InputError(f'{source}: unknown key(s) {unknown}')
    items = data['rows']
    if not isinstance(items, list):
        raise InputError(f'{source}: rows must be a list')
    seq = mapping_child(node, 'rows') if node is not None else None
    lines = sequence_lines(seq, len(items))
    rows = []
    for i, item in enumerate(items):
        name = f'{source}: row {i + 1}' + (f' (line {lines[i]})' if lines[i] else '')
        try:
            if isinstance(item, dict):
                bad = sorted(set(map(str, item)) - {'t', 'axes', 'buttons'})
                if bad:
                    raise InputError(f'unknown key(s) {bad} (expected t, axes, buttons)')
                if 't' not in item:
                    raise InputError('missing t')
                rows.append(_row(item['t'], item.get('axes'), item.get('buttons'), lines[i]))
            elif isinstance(item, list) and 1 <= len(item) <= 3:
                rows.append(_row(item[0], item[1] if len(item) > 1 else None,
                                 item[2] if len(item) > 2 else None, lines[i]))
            else:
                raise InputError(f'{item!r} is not a row ({{t, axes, buttons}} or '
                                 f'[t, axes, buttons])')
        except InputError as exc:
            raise InputError(f'{name}: {exc}') from None
    return _finish_profile(rows, source, str(data.get('interpolation', 'step')),
                           str(data.get('end', 'neutral')), data.get('duration_s'))


def _csv_records(text: str, source: str) -> Iterator[tuple[int, list[str]]]:
    """(line, stripped fields) of each record, read with the ``csv`` module.

    ``#`` starts a comment to the end of its line and blank lines are skipped. A record is one
    line: a quoted field that runs on to the next line, and bad quoting, are refused.
    """
    reader = csv.reader([raw.split('#', 1)[0].strip() for raw in text.splitlines()],
                        skipinitialspace=True, strict=True)
    start = 1
    try:
        for fields in reader:
            if reader.line_num != start:
                raise InputError(f'{source}: line {start}: a quoted field runs on past the end '
                                 f'of the line')
            if fields:
                yield start, [f.strip() for f in fields]
            start = reader.line_num + 1
    except csv.Error as exc:
        raise InputError(f'{source}: line {start}: malformed CSV ({exc})') from None


def parse_profile_csv(text: str, source: str, interpolation: str = 'step',
                      end: str = 'neutral') -> Profile:
    """A profile from CSV: a header ``time_s,roll,pitch,yaw,throttle,takeoff,land,flip,mode``
    (any subset of the axis/button names, or ``a0..a3``/``b0..b3``), then one row per key frame.

    Read with the ``csv`` module (fields may be quoted); ``#`` starts a comment, blank lines are
    skipped.
    """
    header: list[str] | None = None
    rows: list[ProfileRow] = []
    aliases = {**{n: ('a', i) for i, n in enumerate(AXIS_NAMES)},
               **{f'a{i}': ('a', i) for i in range(N_AXES)},
               **{n: ('b', i) for i, n in enumerate(BUTTON_NAMES)},
               **{f'b{i}': ('b', i) for i in range(N_BUTTONS)}}
    for n, fields in _csv_records(text, source):
        if header is None:
            header = [f.lower() for f in fields]
            bad = [h for h in header[1:] if h not in aliases]
            if header[0] not in ('time_s', 't') or bad or len(set(header)) != len(header):
                raise InputError(f'{source}: line {n}: header must start with time_s and name '
                                 f'columns from {AXIS_NAMES + BUTTON_NAMES}'
                                 + (f' (unknown: {bad})' if bad else ''))
            continue
        name = f'{source}: row {len(rows) + 1} (line {n})'
        try:
            if len(fields) != len(header):
                raise InputError(f'expected {len(header)} columns, got {len(fields)}')
            vals: list[Any] = []
            for f in fields:
                try:
                    vals.append(float(f))
                except ValueError:
                    vals.append(f)
            axes: list[Any] = [0.0] * N_AXES
            buttons: list[Any] = [0] * N_BUTTONS
            for h, v in zip(header[1:], vals[1:]):
                kind, idx = aliases[h]
                if kind == 'a':
                    axes[idx] = v
                else:
                    buttons[idx] = int(v) if isinstance(v, float) and v.is_integer() else v
            rows.append(_row(vals[0], axes, buttons, n))
        except InputError as exc:
            raise InputError(f'{name}: {exc}') from None
    if header is None:
        raise InputError(f'{source}: empty profile')
    return _finish_profile(rows, source, interpolation, end, None)


def load_profile(path: str | Path) -> Profile:
    """A profile from a ``.csv`` or YAML file."""
    text = read_text(path)
    if str(path).lower().endswith('.csv'):
        return parse_profile_csv(text, str(path))
    return parse_profile_yaml(text, str(path))
