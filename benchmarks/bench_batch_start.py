"""End-to-end wall time of a 10 s batch flight in a fresh ``python -c`` process (issue 12).

Each run is a new interpreter that imports the batch runner, loads the vehicle file, builds a
BatchRunner (design and mixer table from the caches) and flies a 1 m position step for 10 s of
sim time. Printed: the wall time of the whole process (what a user waits for) and the child's
own split: imports, BatchRunner() (design + mixer table + plant kernel), the flight, and the
child's CPU time (user + sys, from getrusage): on a loaded machine the wall time includes
waiting for a core, and the CPU time is what the wall time is on an idle one.

    python benchmarks/bench_batch_start.py [--repeat 5] [--cold]

``--cold`` also runs with an empty design cache (QUAD_CACHE_DIR in a temporary folder; the
numba cache stays warm): the design is derived again, and the mixer table computed.
Target (issue 12): < 1.5 s wall warm.
"""
import argparse
import json
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile
import time

CHILD = r'''
import time, json
t0 = time.perf_counter()
from quad_plant.core.vehicle_file import load_vehicle
from quad_control.core.batch import BatchRunner
t1 = time.perf_counter()
p = load_vehicle('os4').params
r = BatchRunner(p)
t2 = time.perf_counter()
r.set_position_ref(1.0, 0.0, 1.0, 0.0)
r.run(10.0)
t3 = time.perf_counter()
print(json.dumps({'imports_s': t1 - t0, 'construct_s': t2 - t1, 'flight_s': t3 - t2,
                  'x_end_m': float(r.state[0])}))
'''


def one(env: dict) -> dict:
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    out = subprocess.run([sys.executable, '-c', CHILD], env=env, capture_output=True,
                         text=True, check=True)
    wall = time.perf_counter() - w0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    d = json.loads(out.stdout.strip().splitlines()[-1])
    d['wall_s'] = wall
    # CPU time of the child (user + sys): what the wall time is on an idle core
    d['cpu_s'] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return d


def summary(name: str, runs: list) -> None:
    def rng(k: str) -> str:
        v = sorted(r[k] for r in runs)
        return f'{statistics.median(v):.2f} s (range {v[0]:.2f}-{v[-1]:.2f})'
    print(f'{name}: wall {rng("wall_s")}, CPU {rng("cpu_s")}; imports {rng("imports_s")}, BatchRunner() '
          f'{rng("construct_s")}, 10 s flight {rng("flight_s")}')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--cold', action='store_true', help='also with an empty design cache')
    a = ap.parse_args()
    env = dict(os.environ)
    print(f'load before: {os.getloadavg()[0]:.1f}; python {sys.version.split()[0]}')
    one(env)                                    # fill the caches
    warm = [one(env) for _ in range(a.repeat)]
    summary('warm', warm)
    if a.cold:
        cold = []
        for _ in range(max(1, a.repeat // 2)):
            with tempfile.TemporaryDirectory() as tmp:
                e = dict(env)
                e['QUAD_CACHE_DIR'] = str(Path(tmp))
                cold.append(one(e))
        summary('cold design cache', cold)
    print(f'load after: {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
