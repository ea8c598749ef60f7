"""Test helpers: real node processes cleaned up by PID, and bounded waits on a private context.

Every wait has a deadline; every process started here is stopped (SIGINT, then SIGTERM, then
SIGKILL of that PID only) even when the test fails.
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


class RosProbe:
    """An in-test rclpy node on a private Context with a background-free bounded spin.

    Usage::

        with RosProbe('probe') as probe:
            msgs = probe.collect(Odometry, '/quad/odom', qos.SENSOR)
            probe.spin_until(lambda: len(msgs) > 10, timeout_sec=20)
    """

    def __init__(self, name: str = 'test_probe', use_sim_time: bool = False):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            name, context=self.context,
            parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> 'RosProbe':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        finally:
            self._rclpy.try_shutdown(context=self.context)

    def collect(self, msg_type, topic: str, qos_profile, keep: list | None = None) -> list:
        """Subscribe and append every message (with its receive time) to the returned list."""
        out: list = [] if keep is None else keep
        self.node.create_subscription(msg_type, topic, out.append, qos_profile)
        return out

    def spin_for(self, duration_sec: float) -> None:
        end = time.monotonic() + duration_sec
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, pred: Callable[[], bool], timeout_sec: float) -> bool:
        deadline = time.monotonic() + timeout_sec
        while time.monotonic() < deadline:
            if pred():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(pred())

    def wait_for_subscribers(self, publisher, timeout_sec: float, count: int = 1) -> bool:
        return self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout_sec)


def lifecycle_transition(probe: 'RosProbe', node: str, label: str | int,
                         timeout_sec: float = 60.0) -> bool | None:
    """Ask managed ``node`` (a full name, e.g. '/quad/plant_sim') for a transition by label
    ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown') or by id (an int, as the
    graph's lifecycle manager asks: lifecycle_msgs/Transition); its success, or None when the
    service or the answer did not come within ``timeout_sec``."""
    from lifecycle_msgs.srv import ChangeState
    cli = probe.node.create_client(ChangeState, f'{node}/change_state')
    try:
        if not probe.spin_until(cli.service_is_ready, timeout_sec):
            return None
        req = ChangeState.Request()
        if isinstance(label, int):
            req.transition.id = label
        else:
            req.transition.label = label
        fut = cli.call_async(req)
        if not probe.spin_until(fut.done, timeout_sec):
            return None
        return bool(fut.result().success) if fut.result() is not None else None
    finally:
        probe.node.destroy_client(cli)


def lifecycle_state(probe: 'RosProbe', node: str, timeout_sec: float = 30.0) -> str | None:
    """The lifecycle state label of managed ``node`` (None if it does not answer in time)."""
    from lifecycle_msgs.srv import GetState
    cli = probe.node.create_client(GetState, f'{node}/get_state')
    try:
        if not probe.spin_until(cli.service_is_ready, timeout_sec):
            return None
        fut = cli.call_async(GetState.Request())
        if not probe.spin_until(fut.done, timeout_sec):
            return None
        return fut.result().current_state.label if fut.result() is not None else None
    finally:
        probe.node.destroy_client(cli)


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
