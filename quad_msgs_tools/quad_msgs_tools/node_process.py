"""Node processes started and stopped by PID: the command line of a node (``node_argv``), a node
in its own process with its output in a log (``NodeProcess``), bounded polling (``wait_until``)
and CPU burners for a loaded machine. Used by the graph runner's fault harness, the
benchmarks and the tests.

Every wait has a deadline; every process started here is stopped (SIGINT, then SIGTERM, then
SIGKILL of that PID only).
"""
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any, Callable, Sequence

from quad_msgs_tools.paths import config_dir

CONFIG_DIR = config_dir()


def node_argv(module: str, *, params_files: Sequence[Path | str] = (),
              params: dict[str, Any] | None = None, namespace: str = '/quad',
              use_sim_time: bool = True, extra: Sequence[str] = (),
              node_name: str = '') -> list[str]:
    """The command line of ``python -m module --ros-args ...`` with params files and overrides
    (``node_name``: the node's name, remapped with ``__node``; '' = the module's default)."""
    argv = [sys.executable, '-m', module, *extra, '--ros-args', '-r', f'__ns:={namespace}']
    if node_name:
        argv += ['-r', f'__node:={node_name}']
    for f in params_files:
        argv += ['--params-file', str(f)]
    argv += ['-p', f'use_sim_time:={"true" if use_sim_time else "false"}']
    for k, v in (params or {}).items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, (list, tuple)):
            v = '[' + ','.join(repr(float(x)) if isinstance(x, float) else str(x)
                               for x in v) + ']'
        argv += ['-p', f'{k}:={v}']
    return argv


class NodeProcess:
    """A node started as its own process, output to a log file, stopped by its PID."""

    def __init__(self, argv: Sequence[str], log_path: Path, env: dict[str, str] | None = None):
        self.argv = list(argv)
        self.log_path = Path(log_path)
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.proc: subprocess.Popen | None = None
        self._log = None

    def start(self) -> 'NodeProcess':
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, 'w')  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=self.env, stdin=subprocess.DEVNULL)
        return self

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout_sec: float = 10.0) -> int | None:
        """Stop the process with ``sig``; escalate to SIGTERM then SIGKILL. Returns its code."""
        if self.proc is None:
            return None
        for s, t in ((sig, timeout_sec), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.kill(self.proc.pid, s)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=t)
            except subprocess.TimeoutExpired:
                continue
        code = self.proc.poll()
        if self._log is not None:
            self._log.close()
            self._log = None
        return code

    def output(self) -> str:
        try:
            return self.log_path.read_text(errors='replace')
        except FileNotFoundError:
            return ''


def wait_until(pred: Callable[[], bool], timeout_sec: float, period_sec: float = 0.02) -> bool:
    """Poll ``pred`` until it is true or ``timeout_sec`` (wall clock) passes."""
    deadline = time.monotonic() + timeout_sec
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period_sec)
    return bool(pred())


class CpuBurners:
    """``n`` child processes that each keep one core busy (a loaded machine), stopped by PID.

    Usage::

        with CpuBurners(2):
            ...   # everything here competes with two busy loops
    """

    def __init__(self, n: int = 2) -> None:
        self.n = int(n)
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> 'CpuBurners':
        for _ in range(self.n):
            self.procs.append(subprocess.Popen(
                [sys.executable, '-c', 'while True:\n    pass'], stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        return self

    def __exit__(self, *exc) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
        self.procs.clear()
