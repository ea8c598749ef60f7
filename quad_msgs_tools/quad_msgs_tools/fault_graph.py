"""The whole graph hovering, for fault injection: the fault tests and benchmarks/bench_faults.py.

:class:`FaultGraph` brings up ros2_ws/config/graph.yaml through the graph runner's own bring-up
(quad_msgs_tools.graph.GraphRun: the same processes, parameters, lifecycle order and sim-time
release as ``fly.sh``), without the scenario player, with the plant airborne at 3 m (rotors at
hover, real time, lockstep): the executive starts from that state (POSITION:HOLD at 3 m,
ExecutiveController.resume). A probe node records what an operator sees: odom, ``mode``,
/diagnostics, the enables. Nodes are killed, frozen (SIGSTOP/SIGCONT) and restarted by their
PID; every process is stopped by :meth:`close`, also when a test fails.

Sim time comes from the plant's odom stamps as the probe receives them (a few ms behind the
plant's clock at most: latencies measured from it are upper bounds).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import signal
import time
from typing import Any, Callable

from quad_msgs_tools import graph, qos, topics
from quad_msgs_tools.node_process import NodeProcess
from quad_msgs_tools.probe import RosProbe

#: the flight nodes of the default graph, by the names the executive supervises
NODES = ('plant_sim', 'angle_controller', 'angle_controller_standby', 'height_controller',
         'position_controller', 'navigation', 'looping', 'executive')
#: the control layers' state streams: a restarted layer is ready once it says 'receiving <it>'
STATE_STREAM = {'angle_controller': 'imu', 'angle_controller_standby': 'imu',
                'height_controller': 'odom', 'position_controller': 'odom'}


@dataclass
class DiagEvent:
    """One /diagnostics status as the probe received it."""

    wall_s: float
    sim_s: float            # the probe's sim time when it arrived
    name: str
    level: int
    message: str
    values: dict[str, str]


class FaultGraph:
    """See the module docstring.

    Args:
        run_dir: the run folder (logs, the bag).
        hover_z_m: the plant's start height [m].
        overrides: extra ``--set`` style overrides {node: {param: value}}.
        startup_timeout_s: wall-clock limit of the bring-up.
    """

    def __init__(self, run_dir: Path, hover_z_m: float = 3.0,
                 overrides: dict[str, dict] | None = None,
                 startup_timeout_s: float = 300.0) -> None:
        spec = graph.load_graph(graph.WS / 'config' / 'graph.yaml')
        spec['nodes'] = [n for n in spec['nodes'] if n['name'] != 'scenario']
        spec['driver'] = 'recorder'
        spec['live_view'] = False
        ov: dict[str, dict] = {
            'plant_sim': {'initial.position_m': [0.0, 0.0, float(hover_z_m)],
                          'initial.rotors_at_hover': True, 'real_time_factor': 1.0,
                          'lockstep': True},
            'recorder': {'bag_path': str(Path(run_dir) / 'bag')}}
        for node, params in (overrides or {}).items():
            ov.setdefault(node, {}).update(params)
        graph.check_overrides(spec, ov)
        vehicle = graph.resolve_vehicle(spec, ov, None)
        from quad_plant.core.vehicle_file import dump_vehicle
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        vfile = run_dir / 'vehicle.yaml'
        vfile.write_text(dump_vehicle(vehicle))
        spec['_vehicle_file'] = str(vfile)
        self.run_dir = run_dir
        self.hover_z_m = float(hover_z_m)
        self.gr = graph.GraphRun(spec, run_dir, ov, False, startup_timeout_s, 3600.0)
        self.probe: RosProbe | None = None
        self.track: list[tuple[float, float, float, float, float, float, float]] = []
        self.modes: list[tuple[float, float, str]] = []       # (wall, sim, label)
        self.diags: list[DiagEvent] = []
        self.enables: list[tuple[float, str, bool]] = []      # (sim, layer, value)
        self.sim_s = 0.0
        self.restarts = 0
        self.closed = False
        self._pubs: list = []

    # --- bring-up and teardown ----------------------------------------------------------------
    def start(self) -> 'FaultGraph':
        for _, p in self.gr.procs:
            p.start()
        cause = self.gr.bring_up()
        if cause:
            raise RuntimeError(f'the graph did not come up: {cause}')
        self._probe()
        ok = self.spin_until(lambda: self.mode.startswith('POSITION') and self.sim_s > 2.0,
                             timeout_s=120.0)
        if not ok:
            raise RuntimeError(f'no hover: mode {self.mode!r} at {self.sim_s:.2f} s sim')
        return self

    def _probe(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from std_msgs.msg import Bool, String
        import numpy as np
        from quad_msgs_tools.convert import euler_from_quat, quat_from_msg, stamp_to_ns
        from quad_plant.core.rotation import quat_rotate
        self.probe = probe = RosProbe('fault_probe')
        ns = self.gr.ns

        def on_odom(m):
            if m.header.frame_id == 'fuzz':       # a test's own fuzz, not the vehicle
                return
            self.sim_s = stamp_to_ns(m.header.stamp) * 1e-9
            p, v = m.pose.pose.position, m.twist.twist.linear
            q = quat_from_msg(m.pose.pose.orientation)
            r, pt, _ = euler_from_quat(q)
            vz = float(quat_rotate(np.asarray(q), np.array([v.x, v.y, v.z]))[2])  # world
            self.track.append((self.sim_s, p.x, p.y, p.z, vz, r, pt))

        def on_mode(m):
            self.modes.append((time.monotonic(), self.sim_s, m.data))

        def on_diag(arr):
            now = time.monotonic()
            for s in arr.status:
                self.diags.append(DiagEvent(now, self.sim_s, s.name, s.level[0]
                                            if isinstance(s.level, bytes) else int(s.level),
                                            s.message, {k.key: k.value for k in s.values}))
        n = probe.node
        n.create_subscription(Odometry, f'{ns}/{topics.ODOM}', on_odom, qos.SENSOR)
        n.create_subscription(String, f'{ns}/{topics.MODE}', on_mode, qos.LATCHED)
        n.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag, qos.DIAGNOSTICS)
        for layer in ('angle', 'height', 'position'):
            n.create_subscription(Bool, f'{ns}/{topics.enable_topic(layer)}',
                                  lambda m, layer=layer: self.enables.append(
                                      (self.sim_s, layer, bool(m.data))), qos.LATCHED)

    def close(self) -> list[str]:
        """Stop everything (lifecycle shutdown, then every process by PID); notes."""
        if self.closed:
            return []
        self.closed = True
        if self.probe is not None:
            self.probe.close()
            self.probe = None
        return self.gr.shutdown()

    # --- what is seen ---------------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return self.modes[-1][2] if self.modes else ''

    @property
    def z(self) -> float:
        return self.track[-1][3] if self.track else math.nan

    def spin(self, wall_s: float) -> None:
        self.probe.spin_for(wall_s)

    def spin_until(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        return self.probe.spin_until(pred, timeout_s)

    def wait_sim(self, dt_s: float, timeout_s: float | None = None) -> bool:
        """Spin until sim time advanced by dt_s (deadline: 20 x dt_s + 30 s of wall time)."""
        t_end = self.sim_s + dt_s
        return self.spin_until(lambda: self.sim_s >= t_end,
                               timeout_s if timeout_s is not None else 20.0 * dt_s + 30.0)

    def window(self, t0: float, t1: float = math.inf):
        """The track samples with t0 <= t_sim < t1: rows (t, x, y, z, vz, roll, pitch)."""
        return [r for r in self.track if t0 <= r[0] < t1]

    def find_diag(self, pred: Callable[[DiagEvent], bool], after_wall: float = 0.0):
        return [d for d in self.diags if d.wall_s >= after_wall and pred(d)]

    def losses(self, node: str, after_wall: float = 0.0) -> list[DiagEvent]:
        """The executive's supervision reports that ``node`` (a Supervised value) is lost."""
        return self.find_diag(lambda d: d.name.endswith('executive: supervision') and
                              d.values.get('node') == node and 'lost' in d.message,
                              after_wall)

    # --- faults ---------------------------------------------------------------------------------
    def process(self, name: str) -> NodeProcess:
        return self.gr.by_node[name][1]

    def kill(self, name: str, sig: int = signal.SIGKILL) -> tuple[float, float]:
        """Kill node ``name`` by its PID; (sim, wall) time of the kill."""
        p = self.process(name)
        t = (self.sim_s, time.monotonic())
        os.kill(p.pid, sig)
        if sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGINT):
            p.proc.wait(timeout=30.0)
        return t

    def freeze(self, name: str, wall_s: float) -> tuple[float, float]:
        """SIGSTOP node ``name`` for wall_s of wall time (the probe spins meanwhile), then
        SIGCONT; (sim, wall) time of the stop."""
        return self.freeze_until(name, lambda: False, wall_s)

    def freeze_until(self, name: str, done: Callable[[], bool],
                     timeout_s: float) -> tuple[float, float]:
        """SIGSTOP node ``name`` until ``done()`` (the probe spins meanwhile; at most
        ``timeout_s`` of wall time), then SIGCONT; (sim, wall) time of the stop. A freeze that
        must outlast a response defined in sim time ends on that response, not on a wall-clock
        guess a loaded machine can make too short."""
        p = self.process(name)
        t = (self.sim_s, time.monotonic())
        os.kill(p.pid, signal.SIGSTOP)
        try:
            self.spin_until(done, timeout_s)
        finally:
            os.kill(p.pid, signal.SIGCONT)
        return t

    def restart(self, name: str, timeout_s: float = 120.0) -> tuple[float, float]:
        """Start node ``name`` again (same command line, autostart: it configures and activates
        itself) and wait until its lifecycle is active and, for a control layer, until it says
        it receives its state stream (its subscription can match the plant's stream seconds
        after it is active: a take-off asked before then is aborted for a lost layer, seen in
        CI); (sim, wall) time it was ready."""
        from quad_msgs_tools.probe import lifecycle_state
        t_start = time.monotonic()
        n, old = self.gr.by_node[name]
        self.restarts += 1
        argv = list(old.argv) + ['-p', 'autostart:=true']
        p = NodeProcess(argv, old.log_path.with_name(f'{name}.restart{self.restarts}.log'),
                        env=old.env).start()
        self.gr.by_node[name] = (n, p)
        self.gr.procs = [(m, p if m is n else q) for m, q in self.gr.procs]
        full = f'{self.gr.ns}/{name}'
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not p.alive():
                raise RuntimeError(f'{name} exited on restart: {p.output()[-1500:]}')
            if lifecycle_state(self.probe, full, timeout_sec=2.0) == 'active':
                stream = STATE_STREAM.get(name)
                if stream is None or self.spin_until(lambda: self.find_diag(
                        lambda d: d.name.endswith(f'{name}: {stream}') and
                        d.message == f'receiving {stream}', t_start),
                        max(0.0, deadline - time.monotonic())):
                    return (self.sim_s, time.monotonic())
                raise RuntimeError(f'{name} active but no {stream} within {timeout_s:g} s of '
                                   'its restart')
            self.spin(0.1)
        raise RuntimeError(f'{name} not active {timeout_s:g} s after its restart')

    def alive(self) -> dict[str, bool]:
        return {name: self.process(name).alive() for name in NODES}

    # --- operator --------------------------------------------------------------------------------
    def call(self, service: str, timeout_s: float = 30.0) -> tuple[bool, str]:
        """Call one of the executive's std_srvs/Trigger services."""
        from std_srvs.srv import Trigger
        cli = self.probe.node.create_client(Trigger, f'{self.gr.ns}/{service}')
        try:
            if not self.spin_until(cli.service_is_ready, timeout_s):
                return False, f'{service}: no service'
            fut = cli.call_async(Trigger.Request())
            if not self.spin_until(fut.done, timeout_s) or fut.result() is None:
                return False, f'{service}: no answer'
            return bool(fut.result().success), fut.result().message
        finally:
            self.probe.node.destroy_client(cli)

    def publisher(self, msg_type, topic: str, qos_profile, wait_s: float = 30.0):
        """A probe publisher on ``topic`` (relative names in the graph's namespace), after its
        subscribers are discovered (deadline ``wait_s``)."""
        name = topic if topic.startswith('/') else f'{self.gr.ns}/{topic}'
        pub = self.probe.node.create_publisher(msg_type, name, qos_profile)
        self._pubs.append(pub)
        self.probe.wait_for_subscribers(pub, wait_s)
        return pub

    def drop_publisher(self, pub) -> None:
        self.probe.node.destroy_publisher(pub)
        self._pubs.remove(pub)


def bag_diagnostics(bag: Path) -> list[tuple[str, str, dict[str, Any]]]:
    """The /diagnostics statuses recorded in a bag: (name, message, values)."""
    from quad_msgs_tools.bag.load import read_raw
    reader = read_raw(bag)
    out = []
    try:
        conns = [c for c in reader.connections if c.topic == topics.DIAGNOSTICS]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            for s in msg.status:
                out.append((s.name, s.message, {k.key: k.value for k in s.values}))
    finally:
        reader.close()
    return out
