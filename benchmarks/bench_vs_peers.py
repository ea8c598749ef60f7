"""This project against a peer simulator, side by side in one run (issue 12): RotorPy.

Three figures, each measured for both in fresh interpreter processes, alternating (ours, peer,
ours, peer, ...) so that a machine whose load changes treats both alike; the best (least) of
``--repeat`` runs is the cost, the ranges are printed too:

1. one plant step called from Python: our ``Plant.step`` (numba kernel, blade-element rotors,
   inflow, ground effect, drag, DC motors; dt 1 ms) against RotorPy's ``Multirotor.step``
   (its default Crazyflie model with its aerodynamics, dt 1 ms); ours also as ``step_n``;
2. a closed-loop flight of 10 s of sim time, CPU time in the process: our BatchRunner (plant
   1 kHz, angle layer 500 Hz, height and position 100 Hz) on a 1 m position step, against
   RotorPy's ``Environment`` with its SE3 controller on a hover at (1, 0, 1) m from the origin
   (its ``sim_rate`` 100 Hz: plant and controller both at 100 Hz, as RotorPy runs by default);
3. the whole process of that 10 s flight, wall time (imports, construction, flight): what a
   user waits for.

    python benchmarks/bench_vs_peers.py [--with-rotorpy] [--repeat 3] [--json FILE]

RotorPy (``rotorpy==3.0.0``, pinned) is installed, on the first ``--with-rotorpy`` run, into a
virtual environment of its own under ``.venv/peers/rotorpy`` (never into the project's); without
the flag, or when that install fails, the peer is skipped with a line saying so and only our
figures are printed.
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parents[1]
PEER_VENV = REPO / '.venv' / 'peers' / 'rotorpy'
ROTORPY = 'rotorpy==3.0.0'

OURS_STEP = r'''
import json, time, numpy as np
from quad_plant.core.params import Effects, os4_params
from quad_plant.core.plant import Plant
p = Plant(os4_params(), Effects(), backend='numba')
x0 = p.initial_state((0.0, 0.0, 2.0), rotors_at_hover=True, velocity_m_s=(1.0, 0.0, 0.0))
u = np.array([5.3, 5.2, 5.3, 5.2])
x = p.step(x0, u, 1e-3); p.step_n(x0, u, 1e-3, 2)
n = 20000
t0 = time.perf_counter()
for _ in range(n):
    x = p.step(x, u, 1e-3)
t1 = time.perf_counter()
p.step_n(x0, u, 1e-3, n)
t2 = time.perf_counter()
print(json.dumps({'step_us': (t1 - t0) / n * 1e6, 'step_n_us': (t2 - t1) / n * 1e6}))
'''

PEER_STEP = r'''
import json, time, numpy as np
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.vehicles.crazyflie_params import quad_params
v = Multirotor(quad_params)
s = dict(v.initial_state)
s['x'] = np.array([0.0, 0.0, 2.0]); s['v'] = np.array([1.0, 0.0, 0.0])
c = {'cmd_motor_speeds': np.array([1800.0, 1790.0, 1800.0, 1790.0])}
s = v.step(s, c, 1e-3)
n = 1000
t0 = time.perf_counter()
for _ in range(n):
    s = v.step(s, c, 1e-3)
print(json.dumps({'step_us': (time.perf_counter() - t0) / n * 1e6}))
'''

OURS_FLIGHT = r'''
import json, time, resource
t0 = time.perf_counter()
from quad_plant.core.vehicle_file import load_vehicle
from quad_control.core.batch import BatchRunner
r = BatchRunner(load_vehicle('os4').params)
r.set_position_ref(1.0, 0.0, 1.0, 0.0)
c0 = time.process_time()
r.run(10.0)
c1 = time.process_time()
print(json.dumps({'flight_cpu_s': c1 - c0, 'x_end_m': float(r.state[0]),
                  'in_process_s': time.perf_counter() - t0}))
'''

PEER_FLIGHT = r'''
import json, time
t0 = time.perf_counter()
import numpy as np
from rotorpy.environments import Environment
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.vehicles.crazyflie_params import quad_params
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.trajectories.hover_traj import HoverTraj
env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                  trajectory=HoverTraj(x0=np.array([1.0, 0.0, 1.0])), sim_rate=100)
c0 = time.process_time()
res = env.run(t_final=10.0, plot=False, animate_bool=False, verbose=False)
c1 = time.process_time()
print(json.dumps({'flight_cpu_s': c1 - c0, 'x_end_m': float(res['state']['x'][-1][0]),
                  'in_process_s': time.perf_counter() - t0}))
'''


def _run(python: str, code: str, env: dict) -> dict:
    t0 = time.perf_counter()
    out = subprocess.run([python, '-c', code], env=env, capture_output=True, text=True,
                         timeout=600)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    d = json.loads(out.stdout.strip().splitlines()[-1])
    d['wall_s'] = wall
    return d


def peer_python(install: bool) -> tuple[str | None, str]:
    """RotorPy's interpreter (installed on demand), or None and the reason."""
    py = PEER_VENV / 'bin' / 'python'
    if not install:
        return None, 'skipped (pass --with-rotorpy to install it into .venv/peers/rotorpy)'
    if not py.exists() or subprocess.run([str(py), '-c', 'import rotorpy'],
                                         capture_output=True).returncode != 0:
        print(f'[peers] installing {ROTORPY} into {PEER_VENV} (first run only)', flush=True)
        try:
            subprocess.run([sys.executable, '-m', 'venv', str(PEER_VENV)], check=True)
            subprocess.run([str(py), '-m', 'pip', 'install', '-q', ROTORPY], check=True,
                           timeout=900)
        except (subprocess.SubprocessError, OSError) as exc:
            return None, f'skipped: the install of {ROTORPY} failed ({exc})'
    return str(py), ROTORPY


def _stat(runs: list[dict], key: str) -> tuple[float, float, float]:
    v = sorted(r[key] for r in runs)
    return v[0], statistics.median(v), v[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--with-rotorpy', action='store_true')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json')
    args = ap.parse_args()
    env = dict(os.environ)
    env.setdefault('NUMBA_CACHE_DIR', str(REPO / '.venv' / 'numba_cache'))
    peer, why = peer_python(args.with_rotorpy)
    ours = {'step': [], 'flight': []}
    theirs = {'step': [], 'flight': []}
    for _ in range(args.repeat):           # alternate: a load change hits both alike
        ours['step'].append(_run(sys.executable, OURS_STEP, env))
        if peer:
            theirs['step'].append(_run(peer, PEER_STEP, env))
        ours['flight'].append(_run(sys.executable, OURS_FLIGHT, env))
        if peer:
            theirs['flight'].append(_run(peer, PEER_FLIGHT, env))

    def line(what, o, t, unit, better_low=True):
        s = f'{what:52s} ours {o[0]:9.2f} ({o[0]:.2f}-{o[2]:.2f}) {unit}'
        if t:
            ratio = t[0] / o[0] if better_low else o[0] / t[0]
            s += f' | RotorPy {t[0]:9.2f} ({t[0]:.2f}-{t[2]:.2f}) {unit} | ours {ratio:.1f}x faster'
        print(s)
    print(f'peer: {why}')
    line('plant step from Python [us]', _stat(ours['step'], 'step_us'),
         _stat(theirs['step'], 'step_us') if peer else None, 'us')
    o = _stat(ours['step'], 'step_n_us')
    print(f'{"plant step inside step_n (ours only) [us]":52s} ours {o[0]:9.2f} '
          f'({o[0]:.2f}-{o[2]:.2f}) us')
    rtf_o = [{'rtf': 10.0 / r['flight_cpu_s']} for r in ours['flight']]
    rtf_t = [{'rtf': 10.0 / r['flight_cpu_s']} for r in theirs['flight']]
    o, t = _stat(rtf_o, 'rtf'), (_stat(rtf_t, 'rtf') if peer else None)
    s = f'{"closed loop, 10 s sim, x real time (CPU)":52s} ours {o[2]:9.1f} ({o[0]:.1f}-{o[2]:.1f})x'
    if t:
        s += f' | RotorPy {t[2]:9.1f} ({t[0]:.1f}-{t[2]:.1f})x | ours {o[2] / t[2]:.1f}x faster'
    print(s)
    line('whole process, 10 s flight, wall [s]', _stat(ours['flight'], 'wall_s'),
         _stat(theirs['flight'], 'wall_s') if peer else None, 's')
    with open('/proc/loadavg') as f:
        load = ' '.join(f.read().split()[:3])
    print(f'load average: {load}')
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({'ours': ours, 'rotorpy': theirs, 'peer': why,
                                               'load': load}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
