"""The README's main command: run a graph, then summarise, score and plot the recorded bag.

``python -m quad_msgs_tools.fly [--graph FILE] [graph options]``: runs
``quad_msgs_tools.graph`` (the graph file names the driver: the scenario player or a demo),
then ``quad-bag info`` / ``metrics`` / ``plot`` on the bag it recorded, and prints where
everything is.
"""
import argparse
import datetime
from pathlib import Path
import subprocess
import sys

from quad_msgs_tools import graph

DEFAULT_GRAPH = graph.WS / 'config' / 'graph.yaml'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='fly', description=__doc__.splitlines()[0])
    ap.add_argument('--graph', default=str(DEFAULT_GRAPH))
    ap.add_argument('--run-dir')
    args, rest = ap.parse_known_args(argv)
    spec = graph.load_graph(Path(args.graph))
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    run_dir = Path(args.run_dir) if args.run_dir else \
        graph.WS / 'bags' / f'{spec.get("name", Path(args.graph).stem)}_{stamp}'
    code = graph.run(['--graph', args.graph, '--run-dir', str(run_dir), *rest])
    bag = run_dir / 'bag'
    if not (bag / 'metadata.yaml').exists():
        print(f'ERROR: no bag was recorded in {run_dir} (graph exit {code})', file=sys.stderr)
        return code or 1
    cli = [sys.executable, '-m', 'quad_msgs_tools.bag.cli']
    steps = [('info', [*cli, '-q', 'info', str(bag)], run_dir / 'info.txt'),
             ('metrics', [*cli, '-q', 'metrics', str(bag), '--json', '-o',
                          str(run_dir / 'metrics.json')], None),
             ('metrics', [*cli, '-q', 'metrics', str(bag)], run_dir / 'metrics.txt'),
             ('plot', [*cli, '-q', 'plot', str(bag), '-o', str(run_dir / 'plots')],
              run_dir / 'plot.txt')]
    for name, cmd, out in steps:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if out is not None:
            out.write_text(res.stdout + res.stderr)
        if res.returncode != 0:
            print(f'ERROR: quad-bag {name} failed: {res.stderr.strip()}', file=sys.stderr)
            code = code or res.returncode
    print(f'bag:     {bag}')
    print(f'logs:    {run_dir}/*.log')
    print(f'metrics: {run_dir / "metrics.txt"} (and metrics.json)')
    print(f'plots:   {run_dir / "plots"}')
    summary = _summary(run_dir / 'metrics.json')
    if summary:
        print('summary: ' + summary)
    return code


def _summary(path: Path) -> str:
    """One line: duration, modes flown, waypoint reach, energy, final mode."""
    import json
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        return ''
    modes = []
    for tr in m.get('transitions', []):
        if tr.get('topic') == 'mode':
            name = str(tr.get('to')).split(':')[0]
            if not modes or modes[-1] != name:
                modes.append(name)
    reach = [p['min_dist_m'] for w in m.get('waypoints', []) for p in w.get('points', [])]
    o = m.get('overall', {})
    parts = [f'{m.get("duration_s", 0.0):.1f} s sim', ' -> '.join(modes) or 'no mode']
    if reach:
        parts.append(f'{len(reach)} waypoints, worst reach {max(reach):.2f} m')
    if 'electrical_energy_j' in o:
        parts.append(f'{o["electrical_energy_j"]:.0f} J electrical')
    return '; '.join(parts)


if __name__ == '__main__':
    sys.exit(main())
