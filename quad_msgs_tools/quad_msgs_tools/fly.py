"""The README's main command: run a graph, then summarise, score and plot the recorded bag.

``python -m quad_msgs_tools.fly [--graph FILE] [--scenario FILE] [graph options]``: runs
``quad_msgs_tools.graph`` (the graph file names the driver: the scenario player or a demo;
``--scenario`` flies another timetable with the same graph), then ``quad-bag info`` /
``metrics`` / ``plot`` on the bag it recorded, and prints where everything is and a one-line
summary. A failed or partial run still gets its summary (missing values shown as ``-``), and
the command exits non-zero with the first real cause on its last line.
"""
import argparse
import datetime
import json
from pathlib import Path
import subprocess
import sys

from quad_msgs_tools import graph, paths

DEFAULT_GRAPH = graph.WS / 'config' / 'graph.yaml'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='fly', description=__doc__.splitlines()[0])
    ap.add_argument('--graph', default=str(DEFAULT_GRAPH))
    ap.add_argument('--run-dir')
    ap.add_argument('--scenario')
    args, rest = ap.parse_known_args(argv)
    try:
        spec = graph.load_graph(Path(args.graph))
        name = spec.get('name', Path(args.graph).stem)
        if args.scenario:
            name = graph.resolve_scenario(args.scenario, spec['_envelope']).stem
    except graph.GraphError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    run_dir = Path(args.run_dir) if args.run_dir else paths.bags_dir() / f'{name}_{stamp}'
    gargs = ['--graph', args.graph, '--run-dir', str(run_dir), *rest]
    if args.scenario:
        gargs += ['--scenario', args.scenario]
    result = graph.run_graph(gargs)
    if result.code == 2:      # refused before anything started
        return 2
    code, cause = result.code, result.cause
    bag = run_dir / 'bag'
    if (bag / 'metadata.yaml').exists():
        cli = [sys.executable, '-m', 'quad_msgs_tools.bag.cli']
        steps = [('info', [*cli, '-q', 'info', str(bag)], run_dir / 'info.txt'),
                 ('metrics', [*cli, '-q', 'metrics', str(bag), '--json', '-o',
                              str(run_dir / 'metrics.json')], None),
                 ('metrics', [*cli, '-q', 'metrics', str(bag)], run_dir / 'metrics.txt'),
                 ('plot', [*cli, '-q', 'plot', str(bag), '-o', str(run_dir / 'plots')],
                  run_dir / 'plot.txt')]
        for step, cmd, out in steps:
            res = subprocess.run(cmd, capture_output=True, text=True)
            if out is not None:
                out.write_text(res.stdout + res.stderr)
            if res.returncode != 0:
                err = res.stderr.strip().splitlines()
                msg = f'quad-bag {step} failed: {err[-1] if err else res.returncode}'
                print(f'ERROR: {msg}', file=sys.stderr)
                if not code:
                    code, cause = res.returncode, msg
        print(f'bag:     {bag}')
        print(f'logs:    {run_dir}/*.log')
        print(f'metrics: {run_dir / "metrics.txt"} (and metrics.json)')
        print(f'plots:   {run_dir / "plots"}')
    else:
        print(f'bag:     none recorded in {run_dir}')
        print(f'logs:    {run_dir}/*.log')
        if not code:
            code, cause = 1, f'no bag was recorded in {run_dir}'
    print('summary: ' + summary(run_dir / 'metrics.json', complete=code == 0))
    if code:
        print(f'ERROR: {cause or "the run failed"}', file=sys.stderr)
    return code


def _fmt(v, spec: str, unit: str = '') -> str:
    """A number formatted with ``spec``, or '-' when it is missing."""
    if v is None:
        return '-'
    try:
        return f'{float(v):{spec}}{unit}'
    except (TypeError, ValueError):
        return '-'


def summary(path: Path, complete: bool = True) -> str:
    """One line: duration, modes flown, waypoint reach, energy; '-' where a value is missing."""
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        m = {}
    modes = []
    for tr in m.get('transitions', []) or []:
        if tr.get('topic') == 'mode':
            name = str(tr.get('to')).split(':')[0]
            if not modes or modes[-1] != name:
                modes.append(name)
    reach = [p.get('min_dist_m') for w in (m.get('waypoints') or [])
             for p in (w.get('points') or [])]
    reach = [r for r in reach if r is not None]
    o = m.get('overall') or {}
    parts = [f'{_fmt(m.get("duration_s"), ".1f", " s")} sim',
             ' -> '.join(modes) or 'no mode',
             f'{len(reach)} waypoints, worst reach {_fmt(max(reach) if reach else None, ".2f", " m")}',
             f'{_fmt(o.get("electrical_energy_j"), ".0f", " J")} electrical']
    if not complete:
        parts.append('INCOMPLETE run')
    return '; '.join(parts)


if __name__ == '__main__':
    sys.exit(main())
