"""The flight envelope: one definition (quad_msgs_tools.core.flight_envelope) for all nodes.

The operator tools, the executive, navigation and the layers used to declare it seven times
under two naming schemes with two different z minima; these tests hold it to one place.
"""
from pathlib import Path
import re

import pytest

from quad_msgs_tools import graph
from quad_msgs_tools.core.flight_envelope import Envelope
from quad_msgs_tools.params import ConfigError, envelope_from_params, ENVELOPE_PARAMS

REPO = Path(__file__).resolve().parents[3]


def test_defaults_and_the_refusal_wording():
    e = Envelope()
    assert (e.x_min_m, e.x_max_m, e.y_min_m, e.y_max_m, e.z_min_m, e.z_max_m) == \
        (-10.0, 10.0, -10.0, 10.0, 0.3, 10.0)
    assert e.violation(0.0, 0.0, 2.0) == ''
    assert e.violation(0.0, 0.0, 0.1) == 'z=0.1 is below the envelope minimum 0.3'
    assert e.violation(-10.5, 0.0, 2.0) == 'x=-10.5 is below the envelope minimum -10'
    assert e.violation(0.0, 10.01, 2.0) == 'y=10.01 is above the envelope maximum 10'
    assert e.violation(0.0, 0.0, float('nan')) == 'z=nan is not finite'
    # a control layer's reference may descend to the ground (landing), not below it
    assert e.violation(0.0, 0.0, 0.0, to_ground=True) == ''
    assert e.violation(0.0, 0.0, -0.01, to_ground=True) == \
        'z=-0.01 is below the envelope minimum 0'
    with pytest.raises(ValueError, match='z=11 is above the envelope maximum 10'):
        e.check(0.0, 0.0, 11.0)


@pytest.mark.parametrize('kw, why', [({'x_min_m': 3.0, 'x_max_m': 2.0}, 'minimum 3 must be below'),
                                     ({'z_min_m': -1.0}, 'below the ground'),
                                     ({'y_max_m': float('inf')}, 'must be below')])
def test_bounds_that_are_not_a_box_are_refused(kw, why):
    with pytest.raises(ValueError, match=why):
        Envelope(**kw)


def test_node_parameters_are_the_dataclass_fields_with_its_defaults():
    assert [p.name for p in ENVELOPE_PARAMS] == [f'envelope.{n}' for n in Envelope.names()]
    assert {p.name: p.default for p in ENVELOPE_PARAMS} == \
        {f'envelope.{n}': getattr(Envelope(), n) for n in Envelope.names()}
    e = envelope_from_params({'envelope.x_max_m': 5.25, 'envelope.z_min_m': 0.5})
    assert (e.x_max_m, e.z_min_m, e.x_min_m) == (5.25, 0.5, -10.0)
    with pytest.raises(ConfigError, match=r"parameters 'envelope\.\*'"):
        envelope_from_params({'envelope.z_min_m': 20.0})


def test_graph_file_block_reaches_every_node_that_checks_positions(tmp_path):
    spec = graph.load_graph(REPO / 'ros2_ws' / 'config' / 'graph.yaml')
    spec['envelope'] = {'x_min_m': -5.25, 'x_max_m': 5.25}
    spec['_envelope'] = graph.resolve_envelope(spec)
    graph.prepare(spec, {})
    got = {n['name']: n['_managed_set'].get('envelope.x_max_m') for n in spec['nodes']}
    for name in ('height_controller', 'position_controller', 'navigation', 'executive',
                 'scenario'):
        assert got[name] == 5.25, (name, got)
    assert got['plant_sim'] is None and got['recorder'] is None
    bad = dict(spec, envelope={'x_max': 5.0})
    with pytest.raises(graph.GraphError, match='unknown field.*x_max'):
        graph.resolve_envelope(bad)
    with pytest.raises(graph.GraphError, match='minimum 6 must be below maximum 5'):
        graph.resolve_envelope(dict(spec, envelope={'x_min_m': 6.0, 'x_max_m': 5.0}))


def test_one_definition_in_code_and_none_in_the_config_files():
    """No module declares an envelope parameter or bound of its own; no config file sets one."""
    own = []
    for p in REPO.glob('quad_*/quad_*/**/*.py'):
        text = p.read_text()
        if re.search(r"Param\(\s*'envelope", text) or re.search(r'\bxy_max_m\b', text):
            own.append(str(p.relative_to(REPO)))
    assert own == [], own
    for p in (REPO / 'ros2_ws' / 'config').glob('*.yaml'):
        for line in p.read_text().splitlines():
            assert not re.match(r'\s+envelope[._]\w+\s*:', line), (p.name, line)
