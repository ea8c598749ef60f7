"""Sweep throughput (quad_navigation.core.sweep): the same sweep in one process, on the local
process pool and on a Dask LocalCluster; wall time, runs per minute, speed-up, and that the
three tables are identical.

The sweep: ``--runs`` 1 m x steps of ``--duration`` s sim time (the ``step`` scenario) over a
grid of rotor-1 thrust scales, OS4, warm caches (design and mixer table on disk, numba kernel
compiled).

    python benchmarks/bench_sweep.py [--runs 8] [--duration 5] [--workers 2] [--no-dask]
"""
import argparse
import os
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=8)
    ap.add_argument('--duration', type=float, default=5.0)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--no-dask', action='store_true')
    a = ap.parse_args()
    from quad_navigation.core import sweep as sw
    vals = tuple(round(1.0 + 0.002 * k, 12) for k in range(a.runs))
    spec = sw.SweepSpec(scenario='step', fixed=(('scenario.duration_s', a.duration),),
                        grid=(sw.Axis(('rotor_scale.1',), vals),))
    sw.run_one((0, spec, spec.points()[0]))          # warm the caches in this process
    print(f'{a.runs} runs x {a.duration:g} s sim; load before {os.getloadavg()[0]:.1f}; '
          f'{os.cpu_count()} cores')
    results = {}
    for name, kw in (('serial (1 process)', dict(engine='local', workers=1)),
                     (f'local pool ({a.workers} processes)', dict(engine='local',
                                                                 workers=a.workers))):
        r = sw.run_sweep(spec, progress=False, **kw)
        results[name] = r
    if not a.no_dask:
        from distributed import Client, LocalCluster
        t0 = time.perf_counter()
        with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            t_up = time.perf_counter() - t0
            r = sw.run_sweep(spec, engine='dask', scheduler=client, progress=False)
        results[f'dask LocalCluster ({a.workers} workers; +{t_up:.1f} s cluster start)'] = r
    base = next(iter(results.values()))
    for name, r in results.items():
        ok = r.table.same_as(base.table)
        per = sum(r.run_wall_s) / len(r.run_wall_s)
        print(f'{name}: wall {r.wall_s:.1f} s, {60.0 * a.runs / r.wall_s:.1f} runs/min, '
              f'{base.wall_s / r.wall_s:.2f}x serial; {per:.2f} s per run in a worker; '
              f'table {"identical" if ok else "DIFFERS"}; '
              f'{a.runs * a.duration / r.wall_s:.1f}x real time overall')
    print(f'load after {os.getloadavg()[0]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
