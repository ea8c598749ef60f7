"""Speed of a whole flight over DDS: the README's main command, measured as a user runs it.

Runs ``ros2_ws/scripts/fly.sh`` (the default graph: plant in lockstep, asked 3x real time; or
``--composed``) ``--repeat`` times and reports per run: the wall time of the command, the
plant's achieved real-time factor and its state->motor loop latency (p50/p99, from its last
health status in the bag), the recorder's drops, the standby's takeovers (spurious when the
primary never stopped), and the CPU share of every process of the graph over a window of the
flight (``/proc/<pid>/stat``, sampled ``--window`` seconds after sim time started).

    python benchmarks/bench_flight.py [--repeat 1] [--window 15] [--composed]
                                      [--json benchmarks/out/flight.json]
"""
import argparse
import json
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import threading
import time

REPO = Path(__file__).resolve().parents[1]
FLY = REPO / 'ros2_ws' / 'scripts' / 'fly.sh'
HZ = os.sysconf('SC_CLK_TCK')


def _cpu_ticks(pids: dict[str, int]) -> dict[str, int]:
    out = {}
    for name, pid in pids.items():
        try:
            st = Path(f'/proc/{pid}/stat').read_text()
        except OSError:
            continue
        f = st[st.rindex(')') + 2:].split()
        out[name] = int(f[11]) + int(f[12])
    return out


def _plant_status(bag: Path) -> dict:
    from rosbags.highlevel import AnyReader
    last = {}
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic == '/diagnostics']
        for c, _t, raw in r.messages(connections=conns):
            for s in r.deserialize(raw, c.msgtype).status:
                vals = {kv.key: kv.value for kv in s.values}
                if 'latency_p50_ms' in vals:
                    last = vals
    return last


def one_run(run_dir: Path, env: dict, window_s: float, composed: bool) -> dict:
    argv = ['bash', str(FLY), '--run-dir', str(run_dir)] + (['--composed'] if composed else [])
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    pids: dict[str, int] = {}
    cpu: dict[str, float] = {}
    lines = []

    def sample():
        a = _cpu_ticks(pids)
        ta = time.monotonic()
        time.sleep(window_s)
        b = _cpu_ticks(pids)
        dt = time.monotonic() - ta
        cpu.update({n: 100.0 * (b[n] - a[n]) / HZ / dt for n in b if n in a})
    sampler = None
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r'started (\S+) \(pid (\d+)\)', line)
        if m:
            pids[m.group(1)] = int(m.group(2))
        if 'sim time starts' in line and sampler is None:
            sampler = threading.Thread(target=sample, daemon=True)
            sampler.start()
    proc.wait()
    wall = time.monotonic() - t0
    if sampler is not None:
        sampler.join(timeout=window_s + 5.0)
    out = {'rc': proc.returncode, 'wall_s': round(wall, 1), 'cpu_pct': {
        k: round(v, 1) for k, v in sorted(cpu.items(), key=lambda kv: -kv[1])}}
    out['cpu_total_pct'] = round(sum(cpu.values()), 1)
    st = _plant_status(run_dir / 'bag') if (run_dir / 'bag').exists() else {}
    for k in ('sim_time_s', 'achieved_rtf', 'latency_p50_ms', 'latency_p99_ms'):
        if k in st:
            out[k] = float(st[k])
    rec = (run_dir / 'recorder.log').read_text() if (run_dir / 'recorder.log').exists() else ''
    m = re.search(r'closed .*: (\d+) messages, dropped (\d+)', rec)
    if m:
        out['recorded'], out['dropped'] = int(m.group(1)), int(m.group(2))
    logs = ''.join(p.read_text() for p in run_dir.glob('*.log'))
    out['standby_takeovers'] = logs.count('the standby takes command')
    out['summary'] = next((ln.strip() for ln in reversed(lines) if ln.startswith('summary:')), '')
    if proc.returncode != 0:       # say why: the run's folder goes with the temporary one
        out['why'] = [ln.strip() for ln in lines if 'ERROR' in ln][-3:] or \
            [ln.strip() for ln in lines[-5:]]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--window', type=float, default=15.0, help='CPU sample window [s, wall]')
    ap.add_argument('--composed', action='store_true')
    ap.add_argument('--json')
    args = ap.parse_args()
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(40 + os.getpid() % 50))
    runs = []
    with tempfile.TemporaryDirectory(prefix='bench_flight_') as tmp:
        for i in range(args.repeat):
            r = one_run(Path(tmp) / f'run{i}', env, args.window, args.composed)
            runs.append(r)
            print(json.dumps(r), flush=True)
    with open('/proc/loadavg') as f:
        load = f.read().split()[:3]
    print(f'load average after the runs: {" ".join(load)}')
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({'runs': runs, 'load': load}, indent=1))
    return 0 if all(r['rc'] == 0 for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
