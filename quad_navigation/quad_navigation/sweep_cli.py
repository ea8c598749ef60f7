"""quad-sweep: a grid or Monte Carlo sweep of batch-twin flights, a table and a plot.

Every run is one flight of the node graph's twin (quad_navigation.core.batch_mission) with the
metric set of quad_navigation.core.sweep (tracking RMS, overshoot, energy, E_u, crash, ...).
Parameters are dotted names (vehicle.*, design.*, gains.<layer>.*, rotor_scale.<i>, wind.*,
runner.*, navigation.*, scenario.*; see quad_navigation.core.sweep)::

    quad-sweep --scenario step --grid vehicle.mass_kg=0.45:0.65:5 --out mass.csv
    quad-sweep --scenario square --grid rotor_scale.1,rotor_scale.2=0.85:1.15:31
    quad-sweep --scenario step --set wind.speed_m_s=3 --set wind.turbulence=light \\
               --mc wind.seed=integers:0:1000000 --samples 200 --seed 7
    quad-sweep --scenario ros2_ws/scenarios/default_mission.yaml \\
               --grid design.angle_rise_time_s=0.2,0.3
    quad-sweep ... --engine dask --scheduler tcp://10.0.0.5:8786

Grid values: ``lo:hi:n`` (n values, both ends included) or ``v1,v2,...``; names joined by
commas are set together. Monte Carlo: ``uniform:lo:hi``, ``normal:mean:sd``,
``choice:a,b,...``, ``integers:lo:hi`` (hi excluded), ``--samples`` draws per grid point.
Scenarios: ``step``, ``square`` or a scenario file (YAML, as the scenario player's; flown from
the ground, LANDED, as in the node graph).

Writes the table (CSV; ``.parquet`` needs pyarrow) and a PNG plot beside it; prints a summary.
Exit status 0 when the sweep ran (failed runs are rows of the table), 2 on bad arguments.

Parameters: the command line above; ``--help`` lists every option.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any, List, Optional, Sequence, Tuple

from quad_navigation.core import sweep as sw


class FileScenario(sw.Scenario):
    """A scenario file (quad_msgs_tools.operator.scenario) flown from the ground (LANDED at
    the origin), to the player's end (``duration_s``: another end). Metric window: from the
    first entry to the end."""

    name = 'file'
    defaults = {'duration_s': None}

    def __init__(self, path: str) -> None:
        self.path = str(Path(path).resolve())
        self.name = Path(path).stem

    def fly(self, setup: sw.RunSetup) -> sw.Flight:
        from quad_msgs_tools.operator.scenario import load_scenario  # noqa: PLC0415
        from quad_navigation.core import batch_mission as bm  # noqa: PLC0415
        from quad_navigation.core.executive import Mode  # noqa: PLC0415
        sc = load_scenario(self.path)
        tt, joy = bm.timetable_from_scenario(sc)
        m = self.runner(setup, tt, joystick=joy, initial_position_m=(0.0, 0.0, 0.0),
                        initial_mode=Mode.LANDED)
        end = setup.options['duration_s']
        m.run_until(float(sc.end_s if end is None else end))
        t0 = min((e.t_s for e in tt), default=0.0)
        return sw.Flight(m, t0, m.t_s)


def parse_value(text: str) -> Any:
    """'3' -> 3, '0.5' -> 0.5, 'true' -> True, 'none' -> None, else the string."""
    low = text.strip().lower()
    if low in ('true', 'false'):
        return low == 'true'
    if low in ('none', 'null'):
        return None
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text.strip()


def _split(arg: str, what: str) -> Tuple[Tuple[str, ...], str]:
    names, eq, rhs = arg.partition('=')
    if not eq or not names or not rhs:
        raise ValueError(f'{what} {arg!r}: need NAME[,NAME...]=VALUES')
    return tuple(n.strip() for n in names.split(',')), rhs.strip()


def parse_grid(arg: str) -> sw.Axis:
    """'a,b=lo:hi:n' or 'a=v1,v2,...' -> Axis."""
    names, rhs = _split(arg, '--grid')
    parts = rhs.split(':')
    if len(parts) == 3 and ',' not in rhs:
        lo, hi, n = parts
        return sw.Axis.linspace(names, float(lo), float(hi), int(n))
    return sw.Axis(sw._names(names), tuple(parse_value(v) for v in rhs.split(',')))


def parse_draw(arg: str) -> sw.Draw:
    """'a=uniform:lo:hi' | 'a=normal:mu:sd' | 'a=choice:x,y' | 'a=integers:lo:hi' -> Draw."""
    names, rhs = _split(arg, '--mc')
    kind, _, rest = rhs.partition(':')
    if kind == 'choice':
        args = tuple(parse_value(v) for v in rest.split(','))
    else:
        args = tuple(parse_value(v) for v in rest.split(':'))
        if len(args) != 2:
            raise ValueError(f'--mc {arg!r}: {kind} needs two numbers')
    d = sw.Draw(sw._names(names), kind, args)
    if kind not in ('uniform', 'normal', 'choice', 'integers'):
        raise ValueError(f'--mc {arg!r}: kind uniform, normal, choice or integers')
    return d


def scenario_from_arg(text: str) -> Any:
    """A built-in scenario name or a scenario file."""
    if text in sw.SCENARIOS:
        return text
    p = Path(text)
    if p.suffix in ('.yaml', '.yml'):
        if not p.is_file():
            raise ValueError(f'--scenario {text}: no such file')
        return FileScenario(str(p))
    raise ValueError(f'--scenario {text!r}: one of {", ".join(sw.SCENARIOS)} or a .yaml file')


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='quad-sweep', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scenario', default='step', help='step, square or a scenario .yaml')
    ap.add_argument('--vehicle', default='os4', help='vehicle file name or path')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='a parameter set in every run (repeatable)')
    ap.add_argument('--grid', action='append', default=[], metavar='NAMES=VALUES',
                    help='a grid axis: lo:hi:n or v1,v2,... (repeatable: Cartesian product)')
    ap.add_argument('--mc', action='append', default=[], metavar='NAMES=DIST',
                    help='a Monte Carlo parameter (repeatable)')
    ap.add_argument('--samples', type=int, default=0, help='Monte Carlo draws per grid point')
    ap.add_argument('--seed', type=int, default=0, help='Monte Carlo seed')
    ap.add_argument('--engine', choices=('local', 'dask'), default='local')
    ap.add_argument('--workers', type=int, default=None,
                    help='local processes (default: all cores; 1: this process)')
    ap.add_argument('--scheduler', default=None, help="dask: the scheduler's address")
    ap.add_argument('--out', default='sweep.csv', help='table: .csv, or .parquet (pyarrow)')
    ap.add_argument('--plot', default=None, help='PNG plot (default: beside the table)')
    ap.add_argument('--no-plot', action='store_true')
    ap.add_argument('--metrics', default='tracking_rms_m,overshoot_m,energy_j,E_u_deg2_s',
                    help='metrics in the plot (comma-separated)')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    ap.add_argument('--dry-run', action='store_true', help='print the runs, fly nothing')
    return ap


def spec_from_args(a: argparse.Namespace) -> sw.SweepSpec:
    fixed = []
    for s in a.set:
        names, rhs = _split(s, '--set')
        fixed += [(n, parse_value(rhs)) for n in sw._names(names)]
    draws = tuple(parse_draw(s) for s in a.mc)
    return sw.SweepSpec(scenario=scenario_from_arg(a.scenario), vehicle=a.vehicle,
                        fixed=tuple(fixed), grid=tuple(parse_grid(g) for g in a.grid),
                        monte_carlo=draws, samples=a.samples if draws else 0, seed=a.seed)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        spec = spec_from_args(a)
        if a.engine == 'dask' and not a.scheduler:
            raise ValueError('--engine dask needs --scheduler ADDRESS')
        if a.out.endswith('.parquet'):
            import importlib.util  # noqa: PLC0415
            if importlib.util.find_spec('pyarrow') is None:
                raise ValueError('--out *.parquet needs pyarrow (not installed): use .csv')
    except ValueError as e:
        print(f'quad-sweep: {e}', file=sys.stderr)
        return 2
    points = spec.points()
    if a.dry_run:
        for i, p in enumerate(points):
            print(i, json.dumps(p))
        return 0
    print(f'quad-sweep: {len(points)} runs of {spec.scenario_object().name} on '
          f'{spec.vehicle}, engine {a.engine}', file=sys.stderr)
    res = sw.run_sweep(spec, engine=a.engine, workers=a.workers, scheduler=a.scheduler,
                       progress=not a.no_progress)
    out = res.table.write(a.out)
    meta = {'scenario': spec.scenario_object().name, 'vehicle': spec.vehicle,
            'fixed': [list(f) for f in spec.fixed], 'grid': [list(g) for g in a.grid],
            'monte_carlo': a.mc, 'samples': spec.samples, 'seed': spec.seed,
            'engine': res.engine, 'workers': res.workers, 'wall_s': res.wall_s,
            'run_wall_s': [None if not math.isfinite(w) else w for w in res.run_wall_s]}
    Path(out).with_suffix('.json').write_text(json.dumps(meta, indent=1))
    print(f'table: {out} ({len(res.table.rows)} rows); timings: '
          f'{Path(out).with_suffix(".json")}')
    if not a.no_plot:
        png = a.plot or str(Path(out).with_suffix('.png'))
        mets: List[str] = [m for m in a.metrics.split(',') if m]
        sw.plot_sweep(res.table, png, metrics=mets)
        print(f'plot: {png}')
    for r in res.failed:
        print(f'run {r["run"]} failed: {r["error"]}')
    print(sw.describe(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
