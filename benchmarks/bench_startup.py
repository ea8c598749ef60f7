"""Start-up time of the README's main command: wall time from ``fly.sh`` to sim t = 0.

Runs ``ros2_ws/scripts/fly.sh`` (the default graph) with cold caches (empty numba and design
caches, a new user's first run) and then warm caches (the same cache folders, second run),
``--repeat`` times each; for each run it records the wall time until the runner says
"sim time starts" (every node configured and active, the recorder and the scenario ready) and
the configure time of each node, then stops the run with SIGINT (the flight itself is not
measured here).

    python benchmarks/bench_startup.py [--repeat 2] [--json benchmarks/out/startup.json]

Targets (issue 8): warm start to t = 0 under 10 s, cold under 90 s on a 2-core machine.
"""
import argparse
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
FLY = REPO / 'ros2_ws' / 'scripts' / 'fly.sh'
ACTIVE = re.compile(r'all (\d+) managed nodes active after ([\d.]+) s \(configure: (.*)\)')


def one_run(env: dict, timeout_s: float = 600.0) -> dict:
    t0 = time.monotonic()
    proc = subprocess.Popen(['bash', str(FLY)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=False)
    result = {'ok': False}
    try:
        for line in proc.stdout:
            if time.monotonic() - t0 > timeout_s:
                break
            m = ACTIVE.search(line)
            if m:
                result['to_sim_t0_s'] = time.monotonic() - t0
                result['runner_bring_up_s'] = float(m.group(2))
                result['configure_s'] = {k: float(v.rstrip(' s')) for k, v in
                                         (part.rsplit(' ', 2)[0:2] for part in
                                          m.group(3).split(', '))}
                result['ok'] = True
                break
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            proc.kill()
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=2)
    ap.add_argument('--json', default=str(REPO / 'benchmarks' / 'out' / 'startup.json'))
    args = ap.parse_args()
    load = os.getloadavg()
    out = {'load_before': load, 'cold': [], 'warm': []}
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ)
            env['NUMBA_CACHE_DIR'] = str(Path(tmp) / 'numba')
            env['QUAD_CACHE_DIR'] = str(Path(tmp) / 'design')
            env['ROS_DOMAIN_ID'] = str(80 + len(out['cold']))
            out['cold'].append(one_run(env))
            out['warm'].append(one_run(env))
    for kind in ('cold', 'warm'):
        runs = [r for r in out[kind] if r.get('ok')]
        times = sorted(r['to_sim_t0_s'] for r in runs)
        print(f'{kind}: fly.sh -> sim t = 0 in ' +
              (', '.join(f'{t:.1f} s' for t in times) if times else 'FAILED'))
        for r in runs:
            print('   configure: ' + ', '.join(f'{k} {v:.1f} s'
                                                for k, v in r['configure_s'].items()))
    print(f'load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}')
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))
    return 0 if all(r.get('ok') for k in ('cold', 'warm') for r in out[k]) else 1


if __name__ == '__main__':
    sys.exit(main())
