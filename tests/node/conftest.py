"""Fixtures of the node tests (tests/node/): ``probe``, a RosProbe for one test.

node_common.py holds the helpers the test modules import; its asserts are rewritten by pytest as
the test modules' are (registered here, before any of them imports it).
"""
import pytest

pytest.register_assert_rewrite('node_common')


@pytest.fixture
def probe(request):
    """A RosProbe on a private context for the test, named after its module (test_bag_replay:
    bag_replay_probe), closed after the test."""
    from quad_msgs_tools.probe import RosProbe
    name = request.module.__name__.rpartition('.')[2].removeprefix('test_')
    with RosProbe(f'{name}_probe') as p:
        yield p
