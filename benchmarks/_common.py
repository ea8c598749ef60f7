"""Helpers shared by the node-graph benchmarks (not a benchmark): run them as
``python benchmarks/<bench>.py``, this folder is then on the import path."""
from contextlib import contextmanager
import os
import signal

from domain_coordinator import domain_id

from quad_msgs_tools.node_process import CONFIG_DIR, node_argv, NodeProcess

LAYERS = ('angle', 'height', 'position')


@contextmanager
def own_ros_domain():
    """Localhost discovery on a ROS domain no other coordinated run uses (domain_coordinator),
    for this process and every node it starts; the domain is given back on leaving."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with domain_id() as d:
        os.environ['ROS_DOMAIN_ID'] = str(d)
        yield d


@contextmanager
def node_processes():
    """A list for the node processes a case starts; on leaving (also on an error) every one
    started is stopped with SIGINT, the last started first."""
    procs: list[NodeProcess] = []
    try:
        yield procs
    finally:
        for p in reversed(procs):
            p.stop(signal.SIGINT)


def start_plant_and_layers(procs: list, name: str, log_dir, plant_params: dict,
                           layers=LAYERS, layer_params: dict | None = None) -> None:
    """Start plant_sim (plant.yaml with ``plant_params``, wall time) and the control ``layers``
    (control.yaml, enabled at start, with ``layer_params``), each appended to ``procs`` as it
    starts; logs ``<log_dir>/<name>_plant.log`` and ``<name>_<layer>.log``."""
    argv = node_argv('quad_plant.plant_node', params_files=[CONFIG_DIR / 'plant.yaml'],
                     params=plant_params, use_sim_time=False)
    procs.append(NodeProcess(argv, log_dir / f'{name}_plant.log').start())
    for layer in layers:
        argv = node_argv(f'quad_control.{layer}_node', params_files=[CONFIG_DIR / 'control.yaml'],
                         params={'enabled_at_start': True, **(layer_params or {})})
        procs.append(NodeProcess(argv, log_dir / f'{name}_{layer}.log').start())
