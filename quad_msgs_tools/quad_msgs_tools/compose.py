"""Compose several nodes in one process on one executor (Python's composition).

``python -m quad_msgs_tools.compose --namespace /quad --node MODULE NAME SPEC ...`` where SPEC
is a YAML mapping ``{files: [params.yaml, ...], params: {name: value}}``. Each node module
exposes ``NODE_CLASS``, a Node subclass whose ``__init__(**node_kwargs)`` forwards the keyword
arguments to ``Node.__init__``. A node with a ``run(executor)`` method (plant_sim, which paces
simulation time) drives the shared executor; otherwise the executor spins. Managed nodes with
``autostart`` (the default) configure and activate at once; with ``autostart:=false`` the graph
runner's lifecycle manager drives them through their lifecycle services (the same sequence as
for separate processes). The process ends when every managed node is shut down (or on a signal).
"""
import argparse
import importlib

import yaml

from quad_msgs_tools.lifecycle import all_finalized
from quad_msgs_tools.process import run_node, spin_until_stopped


def _cli_args(namespace: str, name: str, spec: dict) -> list[str]:
    args = ['--ros-args', '-r', f'__ns:={namespace}', '-r', f'__node:={name}']
    for f in spec.get('files', []):
        args += ['--params-file', str(f)]
    for k, v in (spec.get('params') or {}).items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            v = '[' + ','.join(str(x) for x in v) + ']'
        args += ['-p', f'{k}:={v}']
    return args


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='compose')
    ap.add_argument('--namespace', default='/quad')
    ap.add_argument('--node', nargs=3, action='append', default=[],
                    metavar=('MODULE', 'NAME', 'SPEC'))
    args = ap.parse_args(argv)

    def make_nodes() -> list:
        nodes = []
        try:
            for module, name, spec in args.node:
                cls = importlib.import_module(module).NODE_CLASS
                nodes.append(cls(cli_args=_cli_args(args.namespace, name,
                                                    yaml.safe_load(spec) or {})))
        except BaseException:
            for n in nodes:           # the ones made before the refusal
                n.destroy_node()
            raise
        return nodes

    return run_node(make_nodes, args=[], spin=_drive)


def _drive(nodes: list, executor) -> None:
    """The plant (a node with ``run``) paces the shared executor; else it spins."""
    driver = next((n for n in nodes if hasattr(n, 'run')), None)
    if driver is None:
        spin_until_stopped(executor, until=lambda: all_finalized(nodes))
        return
    if hasattr(driver, 'min_callbacks_per_frame'):
        # One executor serves every node: when the plant falls behind it must still serve
        # about two callbacks per node per frame (imu/odom/clock/timers), or the executive's
        # timers and services starve while the 500 Hz loop runs on.
        driver.min_callbacks_per_frame = max(driver.min_callbacks_per_frame, 2 * len(nodes))
    driver.run(executor)


if __name__ == '__main__':
    raise SystemExit(main())
