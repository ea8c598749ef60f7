"""The shipped Foxglove layout, generated from the topic names (never edited by hand).

``python -m quad_msgs_tools.live.layout`` writes ``ros2_ws/config/foxglove_layout.json``;
``--check`` exits 1 if the file differs from what this module builds (the unit tests run it).

The layout (Foxglove's exported-layout JSON: ``configById`` + a ``layout`` split tree) is for
both data sources. Its plots, the mode panels and the diagnostics read ROS topics that a bag
records and that live_view forwards under the same names (``/quad/odom``, ``/quad/mode``,
``/diagnostics``, ...), so they work live and on an opened bag alike. The 3D panel shows the
live-only scene of live_view (vehicle with rotors, trail, references, wind) and the bag's own
odom, planned_path, waypoints and position_ref, so a bag shows the flight too (without the
vehicle model). Attitude is read from the quaternions with Foxglove's ``.@rpy`` and
``.@degrees`` message-path functions.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import re
import sys
from typing import Any

from quad_msgs_tools import topics as T
from quad_msgs_tools.live import channels as C

REPO = Path(__file__).resolve().parents[3]
LAYOUT_FILE = REPO / 'ros2_ws' / 'config' / 'foxglove_layout.json'

MEASURED = '#4e98e2'
REFERENCE = '#f5774d'
TRACKED = '#3ca03c'     # trajectory_ref: the reference layer 4 tracks (issue 14)
ROTORS = ('#e34948', '#4fb34f', '#4e98e2', '#d08c2a')


def _series(path: str, label: str, color: str) -> dict[str, Any]:
    return {'value': path, 'enabled': True, 'timestampMethod': 'receiveTime',
            'label': label, 'color': color}


def _plot(title: str, series: list[dict[str, Any]]) -> dict[str, Any]:
    return {'foxglovePanelTitle': title, 'paths': series, 'showXAxisLabels': True,
            'showYAxisLabels': True, 'showLegend': True, 'legendDisplay': 'floating',
            'showPlotValuesInLegend': True, 'isSynced': True, 'xAxisVal': 'timestamp',
            'sidebarDimension': 240, 'followingViewWidth': 30}


def _split(direction: str, first, second, percent: float) -> dict[str, Any]:
    return {'direction': direction, 'first': first, 'second': second,
            'splitPercentage': percent}


def build_layout(namespace: str = T.NAMESPACE) -> dict[str, Any]:
    """The layout for a graph under ``namespace`` (topic names from topics.py and channels.py)."""
    def t(name: str) -> str:
        return C.absolute(name, namespace)

    odom, ref, traj = t(T.ODOM), t(T.POSITION_REF), t(T.TRAJECTORY_REF)
    att, motors, mode = t(T.ATTITUDE_CMD), t(T.MOTOR_CMD), t(T.MODE)
    configs: dict[str, Any] = {}
    configs['3D!quad'] = {
        'foxglovePanelTitle': 'vehicle (live: model, trail, references; bag: odom, path)',
        'cameraState': {'distance': 9.0, 'perspective': True, 'phi': 55.0, 'thetaOffset': 35.0,
                        'target': [0.0, 0.0, 1.0], 'targetOffset': [0.0, 0.0, 0.0],
                        'targetOrientation': [0.0, 0.0, 0.0, 1.0], 'fovy': 45.0,
                        'near': 0.01, 'far': 500.0},
        'followMode': 'follow-none', 'followTf': T.WORLD_FRAME,
        'scene': {'enableStats': False, 'transforms': {'showLabel': True, 'axisScale': 0.4}},
        'transforms': {},
        'topics': {
            t(C.SCENE): {'visible': True},
            odom: {'visible': True},
            t(T.PLANNED_PATH): {'visible': True},
            t(T.WAYPOINTS): {'visible': True},
            ref: {'visible': True},
            traj: {'visible': True},
        },
        'layers': {'grid': {'visible': True, 'frameId': T.WORLD_FRAME, 'size': 20,
                            'divisions': 20, 'lineWidth': 1, 'color': '#248eff40',
                            'position': [0.0, 0.0, 0.0], 'rotation': [0.0, 0.0, 0.0],
                            'layerId': 'foxglove.Grid', 'order': 1}},
        'imageMode': {},
    }
    for axis in ('x', 'y', 'z'):
        configs[f'Plot!{axis}'] = _plot(f'{axis} [m]: odom vs position_ref and trajectory_ref', [
            _series(f'{odom}.pose.pose.position.{axis}', f'{axis} odom', MEASURED),
            _series(f'{ref}.pose.position.{axis}', f'{axis} goal (position_ref)', REFERENCE),
            _series(f'{traj}.pose.pose.position.{axis}', f'{axis} trajectory_ref', TRACKED)])
    configs['Plot!attitude'] = _plot('roll, pitch [deg]: odom vs attitude_cmd', [
        _series(f'{odom}.pose.pose.orientation.@rpy.roll.@degrees', 'roll', '#4e98e2'),
        _series(f'{att}.quaternion.@rpy.roll.@degrees', 'roll cmd', '#9fc9f3'),
        _series(f'{odom}.pose.pose.orientation.@rpy.pitch.@degrees', 'pitch', '#e34948'),
        _series(f'{att}.quaternion.@rpy.pitch.@degrees', 'pitch cmd', '#f2a5a4')])
    configs['Plot!yaw'] = _plot('yaw [deg]: odom vs position_ref', [
        _series(f'{odom}.pose.pose.orientation.@rpy.yaw.@degrees', 'yaw odom', MEASURED),
        _series(f'{ref}.pose.orientation.@rpy.yaw.@degrees', 'yaw reference', REFERENCE)])
    configs['Plot!motors'] = _plot('motor voltages [V] (motor_cmd)', [
        _series(f'{motors}.effort[{i}]', f'rotor {i + 1}', ROTORS[i]) for i in range(4)])
    configs['StateTransitions!modes'] = {
        'foxglovePanelTitle': 'mode and layer states',
        'paths': [{'value': f'{mode}.data', 'timestampMethod': 'receiveTime',
                   'label': 'mode'}] + [
            {'value': f'{t(T.state_topic(layer))}.data', 'timestampMethod': 'receiveTime',
             'label': f'{layer} state'} for layer in ('height', 'navigation', 'looping')],
        'isSynced': True, 'showPoints': True}
    configs['RawMessages!mode'] = {
        'foxglovePanelTitle': 'mode now', 'topicPath': f'{mode}.data', 'diffEnabled': False,
        'diffMethod': 'custom', 'diffTopicPath': '', 'showFullMessageForDiff': False,
        'expansion': 'all'}
    configs['DiagnosticSummary!quad'] = {
        'foxglovePanelTitle': 'diagnostics', 'minLevel': 0, 'pinnedIds': [],
        'hardwareIdFilter': '', 'topicToRender': T.DIAGNOSTICS, 'sortByLevel': True}

    status = _split('column', 'RawMessages!mode', 'DiagnosticSummary!quad', 22)
    left = _split('column', '3D!quad', _split('row', 'StateTransitions!modes', status, 55), 62)
    xyz = _split('column', 'Plot!x', _split('column', 'Plot!y', 'Plot!z', 50), 33)
    angles = _split('column', 'Plot!attitude', _split('column', 'Plot!yaw', 'Plot!motors', 50),
                    33)
    right = _split('column', xyz, angles, 50)
    return {'configById': configs, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1.0}, 'layout': _split('row', left, right, 55)}


def layout_text(namespace: str = T.NAMESPACE) -> str:
    """The layout file's text (sorted keys, 2-space indent, final newline)."""
    return json.dumps(build_layout(namespace), indent=2, sort_keys=True) + '\n'


# -- reading a layout back (for its checks) ----------------------------------------------

_PATH_KEYS = ('value', 'topicPath', 'topicToRender', 'path')


def panel_ids(tree) -> list[str]:
    """The panel ids in a layout split tree."""
    if isinstance(tree, str):
        return [tree]
    return panel_ids(tree['first']) + panel_ids(tree['second'])


def topic_of(path: str) -> str:
    """The topic of a message path (``/quad/odom.pose.pose.position.x`` -> ``/quad/odom``)."""
    m = re.match(r'^(/[A-Za-z0-9_/]+)', path)
    return m.group(1) if m else ''


def topics_by_panel(layout: dict[str, Any]) -> dict[str, set[str]]:
    """Every topic each panel names: message paths and the 3D panel's topic settings."""
    out: dict[str, set[str]] = {}

    def walk(node, found: set[str]) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if k in _PATH_KEYS and isinstance(v, str) and v.startswith('/'):
                    found.add(topic_of(v))
                walk(v, found)
        elif isinstance(node, list):
            for v in node:
                walk(v, found)

    for pid, cfg in layout['configById'].items():
        found: set[str] = set()
        walk(cfg, found)
        found.update(k for k in cfg.get('topics', {}) if k.startswith('/'))
        out[pid] = found
    return out


def resolve_path(path: str, msgtype: str, typestore) -> str:
    """Check a message path's fields against a ROS type; return what it points to.

    Understands ``field``, ``field[i]`` and the ``.@rpy`` (on a geometry_msgs Quaternion, then
    ``.roll|pitch|yaw``) and ``.@degrees`` functions the layout uses.

    Raises:
        ValueError: a field the type does not have, an index into a non-array, an unknown
            function or ``@rpy`` on something else than a Quaternion.
    """
    parts = path[len(topic_of(path)):].lstrip('.').split('.') if '.' in path else []
    cur: tuple = ('name', msgtype)
    i = 0
    while i < len(parts):
        part = parts[i]
        if part == '@rpy':
            if cur != ('name', 'geometry_msgs/msg/Quaternion'):
                raise ValueError(f'{path}: @rpy needs a Quaternion, not {cur[1]}')
            if i + 1 >= len(parts) or parts[i + 1] not in ('roll', 'pitch', 'yaw'):
                raise ValueError(f'{path}: @rpy must be followed by roll, pitch or yaw')
            cur = ('base', 'float64')
            i += 2
            continue
        if part == '@degrees':
            if cur[0] != 'base':
                raise ValueError(f'{path}: @degrees needs a number')
            i += 1
            continue
        if part.startswith('@'):
            raise ValueError(f'{path}: unknown function {part}')
        m = re.fullmatch(r'([A-Za-z_][A-Za-z0-9_]*)(\[(\d+)\])?', part)
        if not m or cur[0] != 'name':
            raise ValueError(f'{path}: cannot read {part!r} from {cur[1]}')
        fields = dict(typestore.fielddefs[cur[1]][1])
        if m.group(1) not in fields:
            raise ValueError(f'{path}: {cur[1]} has no field {m.group(1)!r} '
                             f'(fields: {sorted(fields)})')
        kind, detail = fields[m.group(1)]
        if m.group(2):
            if int(kind) not in (3, 4):  # Nodetype.ARRAY, Nodetype.SEQUENCE
                raise ValueError(f'{path}: {m.group(1)} is not an array')
            kind, detail = detail[0]
        cur = ('name', detail) if int(kind) == 2 else (
            ('base', detail[0]) if int(kind) == 1 else ('array', str(detail)))
        i += 1
    return cur[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m quad_msgs_tools.live.layout',
                                 description=__doc__.splitlines()[0])
    ap.add_argument('-o', '--output', default=str(LAYOUT_FILE))
    ap.add_argument('--check', action='store_true',
                    help='exit 1 if the file differs from the generated layout')
    args = ap.parse_args(argv)
    text = layout_text()
    out = Path(args.output)
    if args.check:
        have = out.read_text(encoding='utf8') if out.exists() else ''
        if have != text:
            print(f'ERROR: {out} is not the generated layout; run '
                  f'python -m quad_msgs_tools.live.layout', file=sys.stderr)
            return 1
        print(f'{out}: up to date')
        return 0
    out.write_text(text, encoding='utf8')
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
