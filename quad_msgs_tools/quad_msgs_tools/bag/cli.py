"""quad-bag: inspect, analyse, plot, export and recover rosbag2 bags (no ros2 CLI needed).

Usage::

    quad-bag info BAG [--json] [--fast]
    quad-bag metrics BAG [--json] [-o FILE] [--tilt-limit-deg 8] [--u-max-v 12]
    quad-bag plot BAG [BAG ...] [-o DIR] [--xy-compare] [--labels A,B,...]
    quad-bag export BAG [-o DIR] [--topics T1,T2]
    quad-bag recover BAG [--force] [--discard-damaged]

Exit codes: 0 done, 1 the bag could not be read/written (one ``ERROR: ...`` line on stderr,
never a traceback), 2 bad command line. Progress of long work goes to stderr (``--quiet``).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG


def _default_plot_dir(bag: Path) -> Path:
    return bag.parent / f'{bag.name}_plots'


def cmd_info(args) -> int:
    from quad_msgs_tools.bag.load import bag_info
    from quad_msgs_tools.bag.report import format_info
    info = bag_info(Path(args.bag), verify=not args.fast, progress=not args.quiet)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


def cmd_metrics(args) -> int:
    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag.metrics import flight_metrics
    from quad_msgs_tools.bag.report import format_metrics
    flight = load_flight(Path(args.bag), progress=not args.quiet)
    m = flight_metrics(flight, u_max_v=args.u_max_v, tilt_limit_deg=args.tilt_limit_deg)
    text = json.dumps(m.as_dict(), indent=2) if args.json else format_metrics(m)
    if args.output:
        Path(args.output).write_text(text + '\n', encoding='utf8')
        print(f'wrote {args.output}', file=sys.stderr)
    else:
        print(text)
    return 0


def cmd_plot(args) -> int:
    from quad_msgs_tools.bag.load import load_flight
    from quad_msgs_tools.bag import plot
    bags = [Path(b) for b in args.bags]
    flights = [load_flight(b, progress=not args.quiet) for b in bags]
    out_dir = Path(args.output) if args.output else _default_plot_dir(bags[0])
    written = []
    if args.xy_compare:
        labels = args.labels.split(',') if args.labels else None
        if labels and len(labels) != len(bags):
            print(f'ERROR: --labels has {len(labels)} names for {len(bags)} bags',
                  file=sys.stderr)
            return 2
        written.append(plot.plot_xy_compare(flights, out_dir / 'xy_compare.png', labels))
    else:
        for b, f in zip(bags, flights):
            d = out_dir if len(bags) == 1 else (
                Path(args.output) / b.name if args.output else _default_plot_dir(b))
            written += plot.plot_flight(f, d)
    for p in written:
        print(p)
    return 0


def cmd_export(args) -> int:
    from quad_msgs_tools.bag.export import export_csv
    bag = Path(args.bag)
    out = Path(args.output) if args.output else bag.parent / f'{bag.name}_csv'
    topics = [t for t in (args.topics or '').split(',') if t]
    files = export_csv(bag, out, topics, progress=not args.quiet)
    for topic, p in files.items():
        print(f'{topic} -> {p}')
    return 0


def cmd_recover(args) -> int:
    from quad_msgs_tools.bag.recover import recover_bag
    rep = recover_bag(Path(args.bag), keep_damaged=not args.discard_damaged, force=args.force,
                      progress=not args.quiet)
    for line in rep.lines():
        print(line)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='quad-bag', description=__doc__.split('\n')[0])
    p.add_argument('-q', '--quiet', action='store_true', help='no progress lines on stderr')
    sub = p.add_subparsers(dest='command', required=True)

    s = sub.add_parser('info', help='topics, types, counts, duration, rates')
    s.add_argument('bag')
    s.add_argument('--json', action='store_true')
    s.add_argument('--fast', action='store_true',
                   help='summary only: do not read every message to verify the storage')
    s.set_defaults(func=cmd_info)

    s = sub.add_parser('metrics', help='tracking, energy, saturation, waypoints, transitions')
    s.add_argument('bag')
    s.add_argument('--json', action='store_true')
    s.add_argument('-o', '--output', help='write to this file instead of stdout')
    s.add_argument('--tilt-limit-deg', type=float, default=TILT_LIMIT_DEG,
                   help=f'tilt command counted as saturated at this angle (default '
                        f'{TILT_LIMIT_DEG:g}, Table 2)')
    s.add_argument('--u-max-v', type=float, default=12.0, help='motor voltage limit (12)')
    s.set_defaults(func=cmd_metrics)

    s = sub.add_parser('plot', help='PNG figures (3D path, states, controls, XY comparison)')
    s.add_argument('bags', nargs='+')
    s.add_argument('-o', '--output', help='output folder (default: <bag>_plots next to it)')
    s.add_argument('--xy-compare', action='store_true', help='overlay the XY paths of the bags')
    s.add_argument('--labels', help='comma-separated legend labels for --xy-compare')
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser('export', help='CSV per topic with flattened fields')
    s.add_argument('bag')
    s.add_argument('-o', '--output', help='output folder (default: <bag>_csv next to it)')
    s.add_argument('--topics', help='comma-separated topics (default: all)')
    s.set_defaults(func=cmd_export)

    s = sub.add_parser('recover', help='rebuild a valid bag from what a killed recorder left')
    s.add_argument('bag')
    s.add_argument('--force', action='store_true', help='rebuild even a closed bag')
    s.add_argument('--discard-damaged', action='store_true',
                   help='delete the damaged storage file instead of keeping <file>.damaged')
    s.set_defaults(func=cmd_recover)
    return p


def run(argv: list[str] | None = None) -> int:
    """Parse and run a command; returns the exit code (errors as one ERROR line)."""
    from quad_msgs_tools.bag.common import BagError
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BagError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('ERROR: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `quad-bag metrics BAG | head`
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # noqa: BLE001 - the CLI boundary: never a traceback
        text = str(exc).strip().splitlines()
        print(f'ERROR: {type(exc).__name__}: {text[0] if text else ""}', file=sys.stderr)
        return 1


def main() -> None:
    sys.exit(run())


if __name__ == '__main__':
    main()
