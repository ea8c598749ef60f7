"""Helpers shared by the node tests (not a test module)."""
from contextlib import contextmanager
import signal

from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess
from quad_msgs_tools.probe import RosProbe


def start_node(name: str, module: str, logs, env: dict, files, **params) -> NodeProcess:
    """Start ``module`` as a node process logging to ``logs/<name>.log``, with the config
    ``files`` (ros2_ws/config) and ``params``; every node but the plant on sim time."""
    argv = node_argv(module, params_files=[CONFIG_DIR / f for f in files], params=params,
                     use_sim_time=(module != 'quad_plant.plant_node'))
    return NodeProcess(argv, logs / f'{name}.log', env=env).start()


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
