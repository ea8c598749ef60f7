"""Scenario timetables (ROS-free): load, validate, and order the operator requests to play.

A scenario file is YAML::

    name: table1_timetable
    time_offset_s: 15.0     # entries' t count from this sim time (default 0): room for a set-up
    end_after_s: 20.0       # the player ends this long after the last entry (default 5)
    setup:                  # optional, t in seconds of sim time since the start, < time_offset_s
      - {t: 0.0, request: takeoff, required: true}
    entries:                # t in seconds since time_offset_s
      - {t: 0.0, request: goal, x: 0.0, y: 0.0, z: 5.0, yaw_deg: 0}
      - {t: 130.0, request: flip, required: true}

Requests and their arguments (every entry also takes ``t``, ``required`` (default false) and a
free-text ``note``):

=================  ==============================================================================
goal               ``x, y, z`` [m], ``yaw_deg`` or ``yaw`` [rad] (default 0): a PoseStamped on
                   ``goal_pose``
mission            ``points: [[x, y, z(, yaw_deg)], ...]`` or ``file: waypoints.yaml|.csv``;
                   ``execute`` (default true) calls ``execute_mission`` once the plan is published
takeoff, land,     std_srvs/Trigger calls of the executive's services of the same name
flip, failsafe
mode               ``mode: position | fly_by_wire``: calls ``set_mode_position`` /
                   ``set_mode_fly_by_wire``
joystick_profile   ``file: profiles/x.yaml`` (or inline ``rows``, see joystick.profile): the player
                   plays it on ``/joy`` from this entry's time
wind               the world changes, not a request: any of ``speed_m_s, direction_deg``
                   (blowing FROM, clockwise from north), ``turbulence`` (none|light|moderate|
                   severe), ``turbulence_w20_m_s``, ``gust`` (a mapping or a list: ``start_s``
                   relative to the entry, ``rise_s``, ``hold_s``, ``speed_m_s``,
                   ``direction_deg``, ``vertical_m_s``), ``seed``; the keys given modify the wind
                   in force (quad_plant.core.wind.parse_wind_config). The player sets plant_sim's
                   ``wind.update`` parameter; the batch twin calls ``BatchRunner.change_wind``
=================  ==============================================================================

Relative file names are resolved against the scenario file's folder. ``start`` is the first sim
time the player sees (the plant's /clock); every ``t`` is sim time, so accelerated runs keep the
timetable.
"""
from dataclasses import dataclass, field
import json
import math
from pathlib import Path
from typing import Any

from quad_msgs_tools import topics
from quad_plant.core.wind import parse_wind_config, WIND_KEYS
from quad_msgs_tools.operator.joystick import load_profile, parse_profile_yaml, Profile
from quad_msgs_tools.operator.mission_io import (as_number, Envelope, InputError, Limits,
                                                 load_waypoints, mapping_child, read_text,
                                                 sequence_lines, validate_goal, validate_points,
                                                 Waypoint, yaml_load_with_lines)

REQUESTS = ('goal', 'mission', 'takeoff', 'land', 'flip', 'failsafe', 'mode', 'joystick_profile',
            'wind')
MODES = {'position': topics.SRV_SET_MODE_POSITION,
         'fly_by_wire': topics.SRV_SET_MODE_FLY_BY_WIRE}
TRIGGER_SERVICES = {'takeoff': topics.SRV_TAKEOFF, 'land': topics.SRV_LAND,
                    'flip': topics.SRV_FLIP, 'failsafe': topics.SRV_FAILSAFE}
_COMMON_KEYS = {'t', 'request', 'required', 'note'}
_ARGS = {
    'goal': {'x', 'y', 'z', 'yaw_deg', 'yaw'},
    'mission': {'points', 'file', 'execute', 'retry_for_s'},
    'takeoff': {'retry_for_s'}, 'land': {'retry_for_s'}, 'flip': {'retry_for_s'},
    'failsafe': {'retry_for_s'},
    'mode': {'mode', 'retry_for_s'},
    'joystick_profile': {'file', 'rows', 'interpolation', 'end', 'duration_s'},
    'wind': set(WIND_KEYS) - {'update_rate_hz'},    # the filters' rate is fixed in flight
}


@dataclass(frozen=True)
class Entry:
    """One validated request of the timetable.

    ``t_s`` is absolute: seconds of sim time since the player started (offset applied).
    ``service`` is the Trigger service to call ('' if none); ``goal``/``points``/``profile`` carry
    the validated payload of goal, mission and joystick_profile requests.
    """

    label: str                 # e.g. 'entry 3 (line 12)': how logs and errors name it
    t_s: float
    request: str
    required: bool = False
    note: str = ''
    service: str = ''
    goal: Waypoint | None = None
    points: tuple[Waypoint, ...] = ()
    execute: bool = True
    profile: Profile | None = None
    mode: str = ''
    retry_for_s: float = 0.0   # a refused service call is repeated for this long (sim time)
    wind_json: str = ''        # a wind entry: its keys (quad_plant.core.wind.WIND_KEYS), JSON

    @property
    def wind_block(self) -> dict:
        """A wind entry's mapping (the keys it changes; its gusts start at the entry)."""
        return json.loads(self.wind_json) if self.wind_json else {}

    def describe(self) -> str:
        if self.request == 'goal' and self.goal is not None:
            g = self.goal
            return (f'goal ({g.x:g}, {g.y:g}, {g.z:g}) yaw {math.degrees(g.yaw_rad):.1f} deg')
        if self.request == 'mission':
            return (f'mission of {len(self.points)} waypoints'
                    + (' + execute_mission' if self.execute else ''))
        if self.request == 'mode':
            return f'mode {self.mode} ({self.service})'
        if self.request == 'joystick_profile' and self.profile is not None:
            return f'joystick profile {self.profile.source} ({self.profile.end_s:g} s)'
        if self.request == 'wind':
            return f'wind {self.wind_json}'
        return self.request


@dataclass(frozen=True)
class Scenario:
    """A validated timetable, entries in play order."""

    name: str
    source: str
    entries: tuple[Entry, ...]
    time_offset_s: float = 0.0
    end_after_s: float = 5.0
    description: str = ''

    @property
    def end_s(self) -> float:
        """Sim time since start at which the player ends (last entry + end_after_s)."""
        last = self.entries[-1].t_s if self.entries else 0.0
        if self.entries and self.entries[-1].profile is not None:
            last += self.entries[-1].profile.end_s
        return last + self.end_after_s

    def services(self) -> set[str]:
        return {e.service for e in self.entries if e.service}


def _nonneg(data: dict, key: str, default: float, source: str) -> float:
    if key not in data:
        return default
    try:
        v = as_number(data[key], key)
    except InputError as exc:
        raise InputError(f'{source}: {exc}') from None
    if v < 0.0:
        raise InputError(f'{source}: {key}={v:g} is negative')
    return v


def _resolve(base: Path, name: Any, label: str) -> Path:
    if not isinstance(name, str) or not name:
        raise InputError(f'{label}: file {name!r} is not a file name')
    p = Path(name).expanduser()
    if not p.is_absolute():
        p = base / p
    if not p.is_file():
        raise InputError(f'{label}: file {name} not found (looked for {p})')
    return p


def _entry(item: Any, label: str, t_offset: float, base: Path, envelope: Envelope,
           limits: Limits) -> Entry:
    if not isinstance(item, dict):
        raise InputError(f'{label}: {item!r} is not a mapping {{t, request, ...}}')
    if 'request' not in item:
        raise InputError(f'{label}: missing request (one of {list(REQUESTS)})')
    req = item['request']
    if req not in REQUESTS:
        raise InputError(f"{label}: request '{req}' is not one of {list(REQUESTS)}")
    unknown = sorted(set(map(str, item)) - _COMMON_KEYS - _ARGS[req])
    if unknown:
        raise InputError(f"{label}: unknown key(s) {unknown} for request '{req}' "
                         f'(allowed: {sorted(_ARGS[req]) or "none"})')
    if 't' not in item:
        raise InputError(f'{label}: missing t')
    try:
        t = as_number(item['t'], 't')
    except InputError as exc:
        raise InputError(f'{label}: {exc}') from None
    if t < 0.0:
        raise InputError(f'{label}: t={t:g} is negative')
    required = item.get('required', False)
    if not isinstance(required, bool):
        raise InputError(f'{label}: required={required!r} is not true or false')
    retry = _nonneg(item, 'retry_for_s', 0.0, label)
    common = dict(label=label, t_s=t + t_offset, request=req, required=required,
                  note=str(item.get('note', '')), retry_for_s=retry)

    if req == 'goal':
        missing = [k for k in ('x', 'y', 'z') if k not in item]
        if missing:
            raise InputError(f'{label}: goal is missing {", ".join(missing)}')
        if 'yaw' in item and 'yaw_deg' in item:
            raise InputError(f'{label}: give yaw_deg or yaw, not both')
        try:
            yaw = (as_number(item['yaw'], 'yaw') if 'yaw' in item
                   else math.radians(as_number(item.get('yaw_deg', 0.0), 'yaw_deg')))
        except InputError as exc:
            raise InputError(f'{label}: {exc}') from None
        goal = validate_goal(item['x'], item['y'], item['z'], yaw, envelope, label)
        return Entry(**common, goal=goal)
    if req == 'mission':
        if ('points' in item) == ('file' in item):
            raise InputError(f'{label}: a mission needs exactly one of points or file')
        execute = item.get('execute', True)
        if not isinstance(execute, bool):
            raise InputError(f'{label}: execute={execute!r} is not true or false')
        if 'file' in item:
            points = load_waypoints(_resolve(base, item['file'], label), envelope, limits)
        else:
            pts = item['points']
            if not isinstance(pts, list):
                raise InputError(f'{label}: points must be a list of [x, y, z(, yaw_deg)]')
            points = validate_points(pts, [0] * len(pts), label, envelope, limits)
        return Entry(**common, points=tuple(points), execute=execute,
                     service=topics.SRV_EXECUTE_MISSION if execute else '')
    if req == 'mode':
        mode = item.get('mode')
        if mode not in MODES:
            raise InputError(f"{label}: mode '{mode}' is not one of {list(MODES)}")
        return Entry(**common, mode=mode, service=MODES[mode])
    if req == 'joystick_profile':
        if ('file' in item) == ('rows' in item):
            raise InputError(f'{label}: a joystick_profile needs exactly one of file or rows')
        if 'file' in item:
            extra = sorted({'interpolation', 'end', 'duration_s'} & set(item))
            if extra:
                raise InputError(f'{label}: {extra} belong in the profile file')
            profile = load_profile(_resolve(base, item['file'], label))
        else:
            import yaml
            inline = {k: item[k] for k in ('rows', 'interpolation', 'end', 'duration_s')
                      if k in item}
            profile = parse_profile_yaml(yaml.safe_dump(inline), f'{label} (inline profile)')
        return Entry(**common, profile=profile)
    if req == 'wind':
        block = {k: v for k, v in item.items() if k in _ARGS['wind']}
        if not block:
            raise InputError(f'{label}: a wind entry needs at least one of '
                             f'{sorted(_ARGS["wind"])}')
        try:                        # validated as plant_sim will apply it (on calm air)
            parse_wind_config(block, time_offset_s=t + t_offset)
            text = json.dumps(block, sort_keys=True)
        except (ValueError, TypeError) as exc:
            raise InputError(f'{label}: {exc}') from None
        return Entry(**common, wind_json=text)
    return Entry(**common, service=TRIGGER_SERVICES[req])


def parse_scenario(text: str, source: str, base_dir: str | Path | None = None,
                   envelope: Envelope = Envelope(), limits: Limits = Limits()) -> Scenario:
    """Validate a scenario's YAML text.

    Raises:
        InputError: naming the bad entry, e.g. ``s.yaml: entry 3 (line 12): request 'fly' ...``.
    """
    base = Path(base_dir) if base_dir is not None else Path(source).resolve().parent
    data, node = yaml_load_with_lines(text, source)
    if not isinstance(data, dict):
        raise InputError(f'{source}: a scenario is a mapping with an "entries" list')
    unknown = sorted(set(map(str, data)) - {'name', 'description', 'time_offset_s',
                                            'end_after_s', 'setup', 'entries'})
    if unknown:
        raise InputError(f'{source}: unknown top-level key(s) {unknown}')
    if 'entries' not in data:
        raise InputError(f'{source}: no "entries" list')
    offset = _nonneg(data, 'time_offset_s', 0.0, source)
    end_after = _nonneg(data, 'end_after_s', 5.0, source)
    out: list[Entry] = []
    for section, kind, t_off in (('setup', 'setup', 0.0), ('entries', 'entry', offset)):
        items = data.get(section) or []
        if not isinstance(items, list):
            raise InputError(f'{source}: {section} must be a list')
        lines = sequence_lines(mapping_child(node, section), len(items))
        prev_t = -math.inf
        for i, item in enumerate(items):
            label = f'{source}: {kind} {i + 1}' + (f' (line {lines[i]})' if lines[i] else '')
            e = _entry(item, label, t_off, base, envelope, limits)
            if e.t_s < prev_t:
                raise InputError(f'{label}: t={e.t_s - t_off:g} is before the previous '
                                 f'{kind} (t={prev_t - t_off:g}); entries must be in time order')
            if section == 'setup' and offset > 0.0 and e.t_s >= offset:
                raise InputError(f'{label}: t={e.t_s:g} is not before time_offset_s={offset:g} '
                                 f'(setup entries come before the timetable)')
            prev_t = e.t_s
            out.append(e)
    if not out:
        raise InputError(f'{source}: the scenario has no entries')
    return Scenario(name=str(data.get('name', Path(source).stem)), source=source,
                    entries=tuple(out), time_offset_s=offset, end_after_s=end_after,
                    description=str(data.get('description', '')))


def load_scenario(path: str | Path, envelope: Envelope = Envelope(),
                  limits: Limits = Limits()) -> Scenario:
    """A scenario from a YAML file (relative file names resolved against its folder)."""
    p = Path(path)
    return parse_scenario(read_text(p), str(path), p.resolve().parent, envelope, limits)


@dataclass
class Timetable:
    """Play-order bookkeeping (ROS-free): which entry is due at sim time ``t_s`` since start."""

    scenario: Scenario
    next_index: int = 0
    results: list[tuple[Entry, bool, str]] = field(default_factory=list)

    def due(self, t_s: float) -> Entry | None:
        """The next entry if its time has come (the caller marks it done with ``done``)."""
        if self.next_index < len(self.scenario.entries):
            e = self.scenario.entries[self.next_index]
            if t_s >= e.t_s:
                return e
        return None

    def done(self, entry: Entry, success: bool, message: str) -> None:
        self.results.append((entry, success, message))
        self.next_index += 1

    @property
    def finished(self) -> bool:
        return self.next_index >= len(self.scenario.entries)

    def failed_required(self) -> list[tuple[Entry, bool, str]]:
        return [r for r in self.results if r[0].required and not r[1]]
