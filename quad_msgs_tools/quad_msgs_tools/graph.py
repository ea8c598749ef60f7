"""Start the node graph from a shell: one process per node (default) or the flight nodes composed.

``python -m quad_msgs_tools.graph --graph ros2_ws/config/graph.yaml [--scenario FILE] ...``

The graph file lists the nodes (module, parameter files, use_sim_time) and names the *driver*:
the process whose end ends the run (the scenario player, or a demo). The runner

- starts every node as its own process with ``--ros-args -r __ns:=/quad --params-file ...``
  (or, with ``--composed``, every flight node in one process on one executor; the recorder and
  the driver stay separate processes so the bag is closed last and the run has an end);
- writes one log per node under the run folder, next to the bag;
- stops every process it started, by PID (SIGINT, then SIGTERM, then SIGKILL), on Ctrl-C,
  SIGTERM or when the driver ends, stopping the recorder last;
- exits 0 only if the driver succeeded and no node died on the way (it names the ones that did).
"""
import argparse
import datetime
import os
from pathlib import Path
import signal
import sys
import time

import yaml

from quad_msgs_tools.testing import NodeProcess, node_argv

REPO = Path(__file__).resolve().parents[2]
WS = REPO / 'ros2_ws'


class GraphError(RuntimeError):
    """The graph file or the command line is invalid."""


def load_graph(path: Path) -> dict:
    """Read and check a graph file (see ros2_ws/config/graph.yaml)."""
    try:
        spec = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f'{path}: {exc}') from None
    if not isinstance(spec, dict) or not isinstance(spec.get('nodes'), list):
        raise GraphError(f'{path}: needs a "nodes" list')
    names = set()
    for i, n in enumerate(spec['nodes']):
        if not isinstance(n, dict) or 'name' not in n or 'module' not in n:
            raise GraphError(f'{path}: node {i} needs "name" and "module"')
        if n['name'] in names:
            raise GraphError(f'{path}: node name {n["name"]!r} appears twice')
        names.add(n['name'])
    if spec.get('driver') not in names:
        raise GraphError(f'{path}: "driver" must name one of the nodes {sorted(names)}')
    return spec


def _params_files(node: dict) -> list[Path]:
    out = []
    for f in node.get('params', []):
        p = Path(f)
        out.append(p if p.is_absolute() else WS / 'config' / p)
    return out


def _node_params(n: dict, overrides: dict[str, dict], run_dir: Path) -> dict:
    params = dict(n.get('set', {}))
    params.update(overrides.get(n['name'], {}))
    return {k: v.format(run_dir=run_dir, ws=WS) if isinstance(v, str) else v
            for k, v in params.items()}


def build_processes(spec: dict, run_dir: Path, overrides: dict[str, dict], env: dict,
                    composed: bool) -> list[tuple[dict, NodeProcess]]:
    """The processes of a run, in start order, as (node spec, NodeProcess) pairs."""
    ns = spec.get('namespace', '/quad')
    procs = []
    flight = [n for n in spec['nodes'] if not n.get('standalone', False)]
    for n in spec['nodes']:
        if composed and n in flight:
            continue
        params = _node_params(n, overrides, run_dir)
        argv = node_argv(n['module'], params_files=_params_files(n), params=params,
                         namespace=ns, use_sim_time=n.get('use_sim_time', True),
                         extra=[str(a).format(run_dir=run_dir, ws=WS) for a in n.get('args', [])])
        procs.append((n, NodeProcess(argv, run_dir / f'{n["name"]}.log', env=env)))
    if composed and flight:
        argv = [sys.executable, '-m', 'quad_msgs_tools.compose', '--namespace', ns]
        for n in flight:
            params = _node_params(n, overrides, run_dir)
            params['use_sim_time'] = n.get('use_sim_time', True)
            argv += ['--node', n['module'], n['name'], yaml.safe_dump(
                {'files': [str(f) for f in _params_files(n)], 'params': params},
                default_flow_style=True).strip()]
        # start it where the first flight node stood, so the recorder still starts first
        first = spec['nodes'].index(flight[0])
        at = sum(1 for n in spec['nodes'][:first] if n not in flight)
        procs.insert(at, ({'name': 'composed', 'module': 'quad_msgs_tools.compose'},
                          NodeProcess(argv, run_dir / 'composed.log', env=env)))
    return procs


def _parse_overrides(items: list[str]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not param:
            raise GraphError(f'--set {item!r}: expected NODE.PARAM=VALUE')
        out.setdefault(node, {})[param] = yaml.safe_load(value)
    return out


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='run_graph', description=__doc__.splitlines()[0])
    ap.add_argument('--graph', default=str(WS / 'config' / 'graph.yaml'))
    ap.add_argument('--run-dir', help='output folder (default ros2_ws/bags/<graph>_<time>)')
    ap.add_argument('--composed', action='store_true',
                    help='flight nodes in one process with one executor')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter of one node (repeatable)')
    ap.add_argument('--timeout', type=float, default=3600.0,
                    help='wall-clock limit of the whole run [s]')
    args = ap.parse_args(argv)
    try:
        spec = load_graph(Path(args.graph))
        overrides = _parse_overrides(args.set)
    except GraphError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    run_dir = Path(args.run_dir) if args.run_dir else \
        WS / 'bags' / f'{spec.get("name", Path(args.graph).stem)}_{stamp}'
    run_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
    env.setdefault('ROS_LOG_DIR', str(run_dir / 'ros_log'))
    procs = build_processes(spec, run_dir, overrides, env, args.composed)
    stop_requested = {'sig': None}

    def on_signal(signum, _frame):
        stop_requested['sig'] = signum
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    driver = next(p for n, p in procs if n['name'] == spec['driver'])
    died: list[str] = []
    print(f'[graph] run folder {run_dir}', file=sys.stderr)
    try:
        for n, p in procs:
            p.start()
            print(f'[graph] started {n["name"]} (pid {p.pid})', file=sys.stderr)
        deadline = time.monotonic() + args.timeout
        while stop_requested['sig'] is None and time.monotonic() < deadline:
            if not driver.alive():
                break
            for n, p in procs:
                if p is not driver and not p.alive() and n['name'] not in died:
                    died.append(n['name'])
                    print(f'[graph] {n["name"]} died (exit {p.proc.returncode}); see '
                          f'{p.log_path}', file=sys.stderr)
            if died and spec.get('stop_on_death', True):
                break
            time.sleep(0.1)
        timed_out = time.monotonic() >= deadline
    finally:
        # stop in reverse start order, the recorder (first started) last
        codes = {}
        for n, p in reversed(procs):
            if p is driver and not p.alive():
                codes[n['name']] = p.proc.returncode
                continue
            was_alive = p.alive()
            codes[n['name']] = p.stop(signal.SIGINT, timeout_sec=10.0)
            if was_alive and codes[n['name']] not in (0, None) and n['name'] not in died:
                died.append(f'{n["name"]} (exit {codes[n["name"]]} on stop)')
        for s, h in old.items():
            signal.signal(s, h)
    driver_code = codes.get(spec['driver'])
    if stop_requested['sig'] is not None:
        print('[graph] stopped on request', file=sys.stderr)
        return 130
    if timed_out:
        print(f'[graph] ERROR: the run exceeded {args.timeout:g} s', file=sys.stderr)
        return 1
    if died:
        print(f'[graph] ERROR: node(s) died: {", ".join(died)}', file=sys.stderr)
        return 1
    if driver_code != 0:
        print(f'[graph] ERROR: {spec["driver"]} exited with {driver_code}', file=sys.stderr)
        return 1
    print(f'[graph] done: {run_dir}', file=sys.stderr)
    return 0


def main() -> None:
    sys.exit(run())


if __name__ == '__main__':
    main()
