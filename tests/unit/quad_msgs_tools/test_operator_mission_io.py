"""Waypoint / goal validation without DDS: every refusal names the file, the point and its line."""
import math

import pytest

from quad_msgs_tools.operator.mission_io import (Envelope, InputError, Limits, load_goal,
                                                 load_waypoints, parse_points_arg,
                                                 parse_waypoints_csv, parse_waypoints_yaml,
                                                 validate_goal, Waypoint)

ENV = Envelope()

GOOD_YAML = """\
# the E2 search pattern
waypoints:
  - [0.0, 0.0, 5.0]
  - [5.0, 0.0, 5.0, 90]
  - {x: 5.0, y: 5.0, z: 5.0, yaw_deg: 180}
  - {x: 0.0, y: 5.0, z: 5.0, yaw: 0.5}
"""


def test_valid_yaml_points_in_order_with_yaw():
    pts = parse_waypoints_yaml(GOOD_YAML, 'w.yaml', ENV)
    assert [(p.x, p.y, p.z) for p in pts] == [(0, 0, 5), (5, 0, 5), (5, 5, 5), (0, 5, 5)]
    assert [p.yaw_rad for p in pts] == pytest.approx([0.0, math.pi / 2, math.pi, 0.5])


def test_bare_list_and_csv_with_and_without_header():
    assert len(parse_waypoints_yaml('- [0, 0, 1]\n- [1, 0, 1]\n', 'w', ENV)) == 2
    csv = '# mission\nx,y,z,yaw_deg\n0,0,5,0\n\n5,0,5,90  # corner\n'
    pts = parse_waypoints_csv(csv, 'w.csv', ENV)
    assert pts[1] == Waypoint(5.0, 0.0, 5.0, pytest.approx(math.pi / 2))
    assert parse_waypoints_csv('0,0,5\n1,1,5\n', 'w.csv', ENV)[1].y == 1.0
    assert parse_waypoints_csv('z,x,y\n5,1,2\n', 'w.csv', ENV)[0] == Waypoint(1.0, 2.0, 5.0)


@pytest.mark.parametrize('text, match', [
    # the brief's example: point 3, line 7
    ('# header\n\nwaypoints:\n  - [0, 0, 5]\n  - [1, 0, 5]\n\n  - [2, 0, -1.0]\n',
     r'^w.yaml: point 3 \(line 7\): z=-1 is below the envelope minimum 0.3$'),
    ('waypoints:\n  - [0, 0, 5]\n  - [.nan, 0, 5]\n',
     r'point 2 \(line 3\): x=nan is not a finite'),
    ('waypoints:\n  - [0, 0, 5]\n  - [0, .inf, 5]\n',
     r'point 2 \(line 3\): y=inf is not a finite'),
    ('waypoints:\n  - [0, 0, 5]\n  - [0, 11, 5]\n', r'point 2 \(line 3\): y=11 is above the '
                                                    r'envelope maximum 10'),
    ('waypoints:\n  - [0, 0, 12]\n', r'point 1 \(line 2\): z=12 is above'),
    ('waypoints:\n  - [0, 0]\n', r'point 1 \(line 2\): expected 3 or 4 numbers'),
    ('waypoints:\n  - [0, zero, 5]\n', r"point 1 \(line 2\): y='zero' is not a number"),
    ('waypoints:\n  - [0, 0, 5]\n  - {x: 1, y: 0}\n', r'point 2 \(line 3\): missing z'),
    ('waypoints:\n  - {x: 1, y: 0, z: 2, w: 1}\n',
     r"point 1 \(line 2\): unknown key\(s\) \['w'\]"),
    ('waypoints:\n  - [0, 0, 5]\n  - [0, 0, 5]\n', r'point 2 \(line 3\): 0 m from point 1'),
    ('waypoints:\n  - [0, 0, 5\n', r'^w.yaml: line \d+: malformed YAML'),
    ('waypoints: 3\n', r'waypoints must be a list'),
    ('waypoints: []\n', r'w.yaml: no waypoints'),
    ('points:\n  - [0, 0, 5]\n', r"unknown top-level key\(s\) \['points'\]"),
    ('waypoints:\n  - [true, 0, 5]\n', r'x=True is not a number'),
])
def test_yaml_refusals_name_the_entry(text, match):
    with pytest.raises(InputError, match=match):
        parse_waypoints_yaml(text, 'w.yaml', ENV)


def test_too_many_points_names_the_first_extra():
    text = 'waypoints:\n' + ''.join(f'  - [{i * 0.1:.1f}, 0, 5]\n' for i in range(6))
    with pytest.raises(InputError, match=r'6 points, more than the maximum 5 '
                                         r'\(the first extra is point 6, line 7\)'):
        parse_waypoints_yaml(text, 'w.yaml', ENV, Limits(max_points=5))
    assert len(parse_waypoints_yaml(text, 'w.yaml', ENV, Limits(max_points=6))) == 6


@pytest.mark.parametrize('text, match', [
    ('x,y,z\n0,0,5\n1,0,nan\n', r'^w.csv: point 2 \(line 3\): z=nan is not a finite number$'),
    ('x,y,z\n0,0,5\n1,0\n', r'point 2 \(line 3\): expected 3 columns'),
    ('0,0,5\n# c\n1,0,5,0,7\n', r'point 2 \(line 3\): expected 3 or 4 numbers'),
    ('x,y,height\n0,0,5\n', r'line 1: header'),
    ('0,0,5\n-20,0,5\n', r'point 2 \(line 2\): x=-20 is below the envelope minimum -10'),
    ('0,0,5\n1,abc,5\n', r"point 2 \(line 2\): y='abc' is not a number"),
    ('# only comments\n', r'no waypoints'),
])
def test_csv_refusals_name_the_entry(text, match):
    with pytest.raises(InputError, match=match):
        parse_waypoints_csv(text, 'w.csv', ENV)


def test_files_dispatch_by_extension_and_missing_file(tmp_path):
    (tmp_path / 'w.csv').write_text('0,0,5\n1,0,5\n')
    (tmp_path / 'w.yml').write_text('- [0, 0, 5]\n')
    assert len(load_waypoints(tmp_path / 'w.csv', ENV)) == 2
    assert len(load_waypoints(tmp_path / 'w.yml', ENV)) == 1
    with pytest.raises(InputError, match='cannot read'):
        load_waypoints(tmp_path / 'nope.yaml', ENV)


def test_points_argument_and_custom_envelope():
    pts = parse_points_arg('0,0,5; 5,0,5,90;', ENV)
    assert len(pts) == 2 and pts[1].yaw_rad == pytest.approx(math.pi / 2)
    with pytest.raises(InputError, match=r'^--points: point 2: z=0.1 is below'):
        parse_points_arg('0,0,5;1,0,0.1', ENV)
    small = Envelope(-2.0, 2.0, -2.0, 2.0, 0.5, 3.0)
    with pytest.raises(InputError, match=r'point 1: x=2.5 is above the envelope maximum 2'):
        parse_points_arg('2.5,0,1', small)
    with pytest.raises(ValueError, match='minimum'):
        Envelope(z_min_m=5.0, z_max_m=1.0)


def test_goal_validation(tmp_path):
    assert validate_goal(1, 2, 3, 0.5, ENV) == Waypoint(1.0, 2.0, 3.0, 0.5)
    with pytest.raises(InputError, match=r'^goal: z=0 is below the envelope minimum 0.3$'):
        validate_goal(0, 0, 0, 0, ENV)
    with pytest.raises(InputError, match=r'goal: yaw=nan is not a finite'):
        validate_goal(0, 0, 1, float('nan'), ENV)
    f = tmp_path / 'g.yaml'
    f.write_text('{x: 1, y: 2, z: 3, yaw_deg: 90}\n')
    assert load_goal(f, ENV).yaw_rad == pytest.approx(math.pi / 2)
    f.write_text('{x: 1, y: 2}\n')
    with pytest.raises(InputError, match=r'g.yaml: missing z'):
        load_goal(f, ENV)
