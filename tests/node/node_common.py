"""Helpers shared by the node tests (not a test module)."""
from contextlib import contextmanager
import signal

from quad_msgs_tools.node_process import NodeProcess
from quad_msgs_tools.probe import RosProbe


@contextmanager
def stopped_cleanly(proc: NodeProcess, sig: int = signal.SIGINT):
    """On leaving, the node process ``proc`` is stopped by its PID with ``sig`` (also when the
    body failed); a body that passed must leave a node that exits with code 0."""
    try:
        yield proc
    finally:
        code = proc.stop(sig)
    assert code == 0, proc.output()


@contextmanager
def probe_beside(proc: NodeProcess, name: str):
    """A RosProbe named ``name`` beside the node process ``proc`` under test: the probe is closed,
    then ``proc`` stopped with SIGINT and its exit code 0 checked (:func:`stopped_cleanly`)."""
    with stopped_cleanly(proc), RosProbe(name) as probe:
        yield probe
