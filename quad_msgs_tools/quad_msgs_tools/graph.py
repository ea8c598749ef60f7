"""Start the node graph from a shell and manage its lifecycle: one process per node (default) or
the flight nodes composed in one process.

``python -m quad_msgs_tools.graph [--graph FILE] [--scenario FILE] [--set NODE.PARAM=VALUE] ...``

The graph file (ros2_ws/config/graph.yaml) lists the nodes (module, parameter files, per-node
``set``, ``use_sim_time``) and names the *driver*: the process whose end ends the run (the
scenario player, or a demo). The runner is the graph's lifecycle manager (the model is Nav2's
managed bring-up):

1. it checks everything it can before starting anything: the graph file, every ``--set`` key
   against the parameters the node declares (an unknown node or parameter is an error naming
   it), the ``--scenario`` file (it must exist and validate); a bad input exits 2;
2. it starts every process (the recorder first; the managed flight nodes -- the modules whose
   ``NODE_CLASS`` is a quad_msgs_tools.lifecycle.ManagedNode -- with ``autostart:=false``,
   the plant with ``hold_sim_time:=true``, the scenario player with the managed nodes in
   ``wait_for_nodes``); with ``--composed`` the flight nodes share one process and executor;
3. it configures every managed node at once (each does its slow work in parallel: numba
   compile, controller design or its cache, planner set-up) and prints what each is doing
   while it waits; it activates them one by one in the order of the graph file (plant, angle,
   height, position, navigation, looping, executive); it waits for the standalone nodes marked
   ``wait_ready: true`` (recorder, scenario) to report ``ready``; only then it lets sim time
   start (the plant held t = 0 until then). All of this within ``--startup-timeout`` (default
   300 s of wall time), naming the slowest node on a time-out;
4. while the run goes it prints a progress line (sim time / scenario end, mode, real-time
   factor), updated in place on a terminal and as plain lines in a log;
5. on stop (the driver ended, Ctrl-C, SIGTERM, a node died) it shuts the managed nodes down
   through their lifecycle in reverse order, then stops every process it started by PID
   (SIGINT, then SIGTERM, then SIGKILL), the recorder last;
6. it exits 0 only if the driver succeeded and no node died, and says on one line the first
   real cause otherwise: a node that never became ready is reported as such, with the phase it
   was in and the end of its log.

Each node's log goes to ``<run dir>/<node>.log``, next to the bag.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import datetime
import importlib
import os
from pathlib import Path
import signal
import sys
import time

import yaml

from quad_msgs_tools import paths
from quad_msgs_tools.core.flight_envelope import Envelope, PARAM_PREFIX as ENVELOPE_PREFIX
from quad_msgs_tools.node_process import node_argv, NodeProcess

WS = paths.workspace_dir()    # config/ and scenarios/: the source tree's ros2_ws or share/
COMMON_PARAMS = ('use_sim_time',)
#: a request to start sim time unanswered this long [s, wall] is sent again
RESEND_S = 5.0
VEHICLE_KEY = 'vehicle'    # --set vehicle.FIELD=VALUE overrides a field of the run's vehicle
DEFAULT_STARTUP_TIMEOUT_S = 300.0


class GraphError(RuntimeError):
    """The graph file or the command line is invalid."""


@dataclass
class RunResult:
    """How a run ended: exit code, the first real cause ('' on success), the run folder."""

    code: int
    cause: str = ''
    run_dir: Path | None = None
    notes: list[str] = field(default_factory=list)


def load_graph(path: Path) -> dict:
    """Read and check a graph file (see ros2_ws/config/graph.yaml)."""
    try:
        spec = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f'{path}: {exc}') from None
    if not isinstance(spec, dict) or not isinstance(spec.get('nodes'), list):
        raise GraphError(f'{path}: needs a "nodes" list')
    names = set()
    for i, n in enumerate(spec['nodes']):
        if not isinstance(n, dict) or 'name' not in n or 'module' not in n:
            raise GraphError(f'{path}: node {i} needs "name" and "module"')
        if n['name'] in names:
            raise GraphError(f'{path}: node name {n["name"]!r} appears twice')
        names.add(n['name'])
    if spec.get('driver') not in names:
        raise GraphError(f'{path}: "driver" must name one of the nodes {sorted(names)}')
    spec['_envelope'] = resolve_envelope(spec, path)
    return spec


def resolve_envelope(spec: dict, path: Path | str = 'graph file') -> Envelope:
    """The run's one flight envelope: the graph file's ``envelope:`` block (fields of
    quad_msgs_tools.core.flight_envelope.Envelope, e.g. ``{x_max_m: 5.25}``) over its defaults.

    Raises:
        GraphError: an unknown field or bounds that do not make a box (named).
    """
    block = spec.get('envelope') or {}
    if not isinstance(block, dict):
        raise GraphError(f'{path}: "envelope" must be a mapping of {", ".join(Envelope.names())}')
    unknown = sorted(set(block) - set(Envelope.names()))
    if unknown:
        raise GraphError(f'{path}: envelope: unknown field(s) {", ".join(unknown)} (fields: '
                         f'{", ".join(Envelope.names())})')
    try:
        return Envelope.from_values(block, prefix='')
    except ValueError as exc:
        raise GraphError(f'{path}: envelope: {exc}') from None


def node_class(module: str):
    """The module's NODE_CLASS (None if it has none)."""
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise GraphError(f'cannot import node module {module!r}: {exc}') from None
    return getattr(mod, 'NODE_CLASS', None), mod


def is_managed(module: str) -> bool:
    """True when the module's node is a managed (lifecycle) node."""
    from quad_msgs_tools.lifecycle import ManagedNode
    cls, _ = node_class(module)
    return isinstance(cls, type) and issubclass(cls, ManagedNode)


def declared_parameters(module: str) -> set[str] | None:
    """The parameter names a node module declares (None when it does not say)."""
    cls, mod = node_class(module)
    specs = None
    if cls is not None and hasattr(cls, 'params_spec'):
        specs = cls.params_spec()
    elif hasattr(mod, 'PARAMS'):
        specs = mod.PARAMS
    if specs is None:
        return None
    names = {p.name for p in specs} | set(COMMON_PARAMS)
    if is_managed(module):
        names.add('autostart')
    return names


def _params_files(node: dict, run_dir: Path | None = None) -> list[Path]:
    """The node's parameter files. With ``params_of: OTHER`` (a second instance of a node,
    e.g. the standby angle layer) OTHER's sections of those files are used: a copy with the
    sections renamed to this node is written to ``<run dir>/params/`` (one source of truth,
    the instances never drift apart)."""
    out = []
    for f in node.get('params', []):
        p = Path(f)
        out.append(p if p.is_absolute() else WS / 'config' / p)
    other = node.get('params_of')
    if not other or run_dir is None:
        return out
    renamed = []
    for p in out:
        data = yaml.safe_load(p.read_text()) or {}
        sections = {}
        for key, value in data.items():
            head, _, name = str(key).rpartition('/')
            if name == other:
                sections[f'{head}/{node["name"]}' if head else node['name']] = value
        if not sections:
            raise GraphError(f'{p}: no section for {other!r} (params_of of {node["name"]})')
        q = run_dir / 'params' / f'{node["name"]}.{p.name}'
        q.parent.mkdir(parents=True, exist_ok=True)
        q.write_text(yaml.safe_dump(sections, default_flow_style=False))
        renamed.append(q)
    return renamed


def _node_params(n: dict, overrides: dict[str, dict], run_dir: Path) -> dict:
    params = dict(n.get('set', {}))
    params.update(n.get('_managed_set', {}))
    params.update(overrides.get(n['name'], {}))
    return {k: v.format(run_dir=run_dir, ws=WS) if isinstance(v, str) else v
            for k, v in params.items()}


def _parse_overrides(items: list[str]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or not param:
            raise GraphError(f'--set {item!r}: expected NODE.PARAM=VALUE')
        out.setdefault(node, {})[param] = yaml.safe_load(value)
    return out


def check_overrides(spec: dict, overrides: dict[str, dict]) -> None:
    """Every ``--set NODE.PARAM`` names a node of the graph and a parameter it declares."""
    by_name = {n['name']: n for n in spec['nodes']}
    for node, params in overrides.items():
        if node == VEHICLE_KEY:
            continue                  # vehicle.FIELD: checked with the vehicle file
        if node not in by_name:
            raise GraphError(f'--set {node}.{next(iter(params))}: no node {node!r} in the graph '
                             f'(nodes: {", ".join(by_name)})')
        names = declared_parameters(by_name[node]['module'])
        if names is None:
            continue
        for param in params:
            if param not in names:
                raise GraphError(f'--set {node}.{param}: {node} has no parameter {param!r}')


def resolve_scenario(path_str: str, envelope: Envelope | None = None) -> Path:
    """The scenario file of ``--scenario`` (as given, else under ros2_ws/scenarios/), validated.

    Raises:
        GraphError: it does not exist or does not validate (the message names the entry).
    """
    from quad_msgs_tools.operator._common import resolve_operator_file
    from quad_msgs_tools.operator.mission_io import InputError, Limits
    from quad_msgs_tools.operator.scenario import load_scenario
    p = Path(resolve_operator_file(path_str))
    if not p.is_file():
        raise GraphError(f'--scenario {path_str}: no such file (looked in the working '
                         f'directory and {WS / "scenarios"})')
    try:
        load_scenario(str(p), envelope or Envelope(), Limits(100, 0.01))
    except InputError as exc:
        raise GraphError(f'--scenario {path_str}: {exc}') from None
    return p.resolve()


def resolve_vehicle(spec: dict, overrides: dict[str, dict], vehicle: str | None):
    """The run's one vehicle: ``--vehicle`` or the graph file's ``vehicle`` (default os4), with
    the graph file's ``vehicle_overrides`` and ``--set vehicle.FIELD=VALUE`` on top.

    Raises:
        GraphError: the file is missing or invalid, or an override is refused (named).
    """
    from quad_plant.core.vehicle_file import load_vehicle, VehicleFileError
    name = vehicle or spec.get('vehicle') or ''
    over = dict(spec.get('vehicle_overrides') or {})
    over.update(overrides.get(VEHICLE_KEY, {}))
    try:
        return load_vehicle(name or None, over)
    except VehicleFileError as exc:
        raise GraphError(str(exc)) from None


#: the node a graph file's ``live_view: true`` (or --live-view) adds: the Foxglove view, optional
#: (its end never ends a flight), standalone (never in the flight process)
LIVE_VIEW_NODE = {'name': 'live_view', 'module': 'quad_msgs_tools.live_view_node',
                  'standalone': True, 'optional': True, 'params': ['live_view.yaml']}


def add_live_view(spec: dict) -> None:
    """Add the live view node when the graph file (or the command line) asks for it."""
    if spec.get('live_view') and not any(n['name'] == 'live_view' for n in spec['nodes']):
        spec['nodes'].append(dict(LIVE_VIEW_NODE))


#: the node a graph file's ``estimator: ekf`` (or --estimator ekf) adds after the plant: the
#: error-state EKF between the plant's sensor models and the controllers (issue 11)
ESTIMATOR_NODE = {'name': 'state_estimator', 'module': 'quad_navigation.state_estimator_node',
                  'params': ['navigation.yaml']}
ESTIMATOR_CHOICES = ('truth', 'ekf')
#: the graph file's ``sensors:`` block: the plant's sensor models and the filter's tuning
SENSOR_KEYS = {'position': 'mocap', 'height': 'baro', 'seed': 0}


def add_estimator(spec: dict, path: Path | str = 'graph file') -> None:
    """``estimator: ekf``: the plant runs its sensor models (``sensors.enabled``; the truth goes
    to ground_truth/odom) and the state estimator, added right after the plant, publishes the
    imu and odom every controller reads; the ``sensors:`` block (position mocap|gnss, height
    baro|none, seed) goes to both. ``truth`` (the default): the controllers read the plant's
    exact state, as before.

    Raises:
        GraphError: an unknown estimator or sensors entry (named).
    """
    kind = spec.get('estimator') or 'truth'
    if kind not in ESTIMATOR_CHOICES:
        raise GraphError(f'{path}: estimator: must be one of {", ".join(ESTIMATOR_CHOICES)}, '
                         f'got {kind!r}')
    block = spec.get('sensors') or {}
    if not isinstance(block, dict) or set(block) - set(SENSOR_KEYS):
        raise GraphError(f'{path}: sensors: a mapping of {", ".join(SENSOR_KEYS)}, got '
                         f'{block!r}')
    if kind != 'ekf':
        return
    from quad_plant.core.sensors import sensor_suite_config
    values = {**SENSOR_KEYS, **block}
    try:
        sensor_suite_config(values['position'], values['height'], values['seed'])
    except ValueError as exc:
        raise GraphError(f'{path}: {exc}') from None
    names = [n['name'] for n in spec['nodes']]
    if 'plant_sim' not in names:
        raise GraphError(f'{path}: estimator: ekf needs a plant_sim node')
    if 'state_estimator' not in names:
        spec['nodes'].insert(names.index('plant_sim') + 1, dict(ESTIMATOR_NODE))
    for n in spec['nodes']:
        if n['name'] == 'plant_sim':
            n['set'] = {**n.get('set', {}), 'sensors.enabled': True,
                        **{f'sensors.{k}': v for k, v in values.items()}}
        elif n['name'] == 'state_estimator':
            n['set'] = {**n.get('set', {}), 'sensors.position': values['position'],
                        'sensors.height': values['height']}


def prepare(spec: dict, overrides: dict[str, dict]) -> tuple[list[str], list[str]]:
    """Mark managed nodes (autostart false, hold_sim_time, wait_for_nodes); return the managed
    names in activation order and the standalone nodes the run waits to be ready."""
    managed = [n['name'] for n in spec['nodes'] if is_managed(n['module'])]
    waits = [n['name'] for n in spec['nodes'] if n.get('wait_ready')]
    for n in spec['nodes']:
        names = declared_parameters(n['module']) or set()
        extra = {}
        if n['name'] in managed:
            extra['autostart'] = False
        if 'hold_sim_time' in names and n['name'] in managed:
            extra['hold_sim_time'] = True
        if 'wait_for_nodes' in names and managed:
            extra['wait_for_nodes'] = list(managed)
        if 'vehicle_file' in names and spec.get('_vehicle_file'):
            extra['vehicle_file'] = spec['_vehicle_file']
        if spec.get('envelope'):          # the graph's one envelope, to every node that has it
            env = spec.get('_envelope') or resolve_envelope(spec)
            for field_name in Envelope.names():
                if ENVELOPE_PREFIX + field_name in names:
                    extra[ENVELOPE_PREFIX + field_name] = float(getattr(env, field_name))
        n['_managed_set'] = extra
    return managed, waits


def build_processes(spec: dict, run_dir: Path, overrides: dict[str, dict], env: dict,
                    composed: bool) -> list[tuple[dict, NodeProcess]]:
    """The processes of a run, in start order, as (node spec, NodeProcess) pairs."""
    ns = spec.get('namespace', '/quad')
    procs = []
    flight = [n for n in spec['nodes'] if not n.get('standalone', False)]
    for n in spec['nodes']:
        if composed and n in flight:
            continue
        params = _node_params(n, overrides, run_dir)
        argv = node_argv(n['module'], params_files=_params_files(n, run_dir), params=params,
                         namespace=ns, use_sim_time=n.get('use_sim_time', True),
                         node_name=n['name'],
                         extra=[str(a).format(run_dir=run_dir, ws=WS) for a in n.get('args', [])])
        procs.append((n, NodeProcess(argv, run_dir / f'{n["name"]}.log', env=env)))
    if composed and flight:
        argv = [sys.executable, '-m', 'quad_msgs_tools.compose', '--namespace', ns]
        for n in flight:
            params = _node_params(n, overrides, run_dir)
            params['use_sim_time'] = n.get('use_sim_time', True)
            argv += ['--node', n['module'], n['name'], yaml.safe_dump(
                {'files': [str(f) for f in _params_files(n, run_dir)], 'params': params},
                default_flow_style=True).strip()]
        # start it where the first flight node stood, so the recorder still starts first
        first = spec['nodes'].index(flight[0])
        at = sum(1 for n in spec['nodes'][:first] if n not in flight)
        procs.insert(at, ({'name': 'composed', 'module': 'quad_msgs_tools.compose',
                           'members': [n['name'] for n in flight]},
                          NodeProcess(argv, run_dir / 'composed.log', env=env)))
    return procs


def _log_tail(p: NodeProcess) -> str:
    """The most telling line of a node's log: its last ERROR line, else its last line."""
    text = [ln.strip() for ln in p.output().splitlines() if ln.strip()]
    errors = [ln for ln in text if 'ERROR' in ln or 'Error' in ln or 'Traceback' in ln]
    line = (errors or text or ['(empty log)'])[-1]
    return line[-300:]


class Progress:
    """Progress lines: in place on a terminal, plain lines (every ``period_s``) in a log."""

    def __init__(self, stream=sys.stderr, period_s: float = 10.0) -> None:
        self.stream = stream
        self.tty = hasattr(stream, 'isatty') and stream.isatty()
        self.period_s = 1.0 if self.tty else period_s
        self._next = 0.0
        self._last = 0.0
        self._key: str | None = None
        self._open = False

    def line(self, text: str, force: bool = False, changed: str | None = None) -> None:
        """Show ``text`` if the period passed (or, with ``changed``, when that key changed and
        at least 2 s passed)."""
        now = time.monotonic()
        fresh = changed is not None and changed != self._key and now >= self._last + 2.0
        if not force and now < self._next and not fresh:
            return
        self._key = changed
        self._last = now
        self._next = now + self.period_s
        if self.tty:
            self.stream.write('\r\x1b[2K' + text)
            self._open = True
        else:
            self.stream.write(text + '\n')
        self.stream.flush()

    def say(self, text: str) -> None:
        """A normal line (ends an in-place progress line first)."""
        if self._open:
            self.stream.write('\n')
            self._open = False
        self.stream.write(text + '\n')
        self.stream.flush()


class GraphRun:
    """One run of a graph: processes, the lifecycle manager, the monitor, the stop."""

    def __init__(self, spec: dict, run_dir: Path, overrides: dict[str, dict], composed: bool,
                 startup_timeout_s: float, run_timeout_s: float) -> None:
        self.spec = spec
        self.run_dir = run_dir
        self.composed = composed
        self.startup_timeout_s = startup_timeout_s
        self.run_timeout_s = run_timeout_s
        self.ns = spec.get('namespace', '/quad')
        self.managed, self.waits = prepare(spec, overrides)
        env = dict(os.environ)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
        env.setdefault('ROS_LOG_DIR', str(run_dir / 'ros_log'))
        self.env = env
        self.procs = build_processes(spec, run_dir, overrides, env, composed)
        self.by_node = {}
        for n, p in self.procs:
            for member in n.get('members', [n['name']]):
                self.by_node[member] = (n, p)
        self.driver = self.by_node[spec['driver']][1]
        self.progress = Progress()
        self.stop_sig: int | None = None
        self.died: list[str] = []
        self.optional_lost: list[str] = []
        self.mgr = None
        self.context = None
        self.t0 = time.monotonic()
        self.scenario_end_s: float | None = None

    # --- helpers ----------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self.progress.say(f'[graph] {text}')

    def _dead_process(self) -> tuple[str, NodeProcess] | None:
        for n, p in self.procs:
            if not p.alive() and p is not self.driver:
                if n.get('optional'):
                    if n['name'] not in self.optional_lost:
                        self.optional_lost.append(n['name'])
                        self.say(f'note: {n["name"]} (optional) ended with '
                                 f'{p.proc.returncode}; the flight goes on ({_log_tail(p)})')
                    continue
                return n['name'], p
        return None

    def _wait_slice(self, mgr, slice_s: float, phase: str) -> str | None:
        """Serve the lifecycle manager for one slice: '' if the runner is being stopped, the
        reason if a process died (``phase`` says when), else None (go on waiting)."""
        mgr.spin(slice_s)
        if self.stop_sig is not None:
            return ''
        return self._check_alive(phase) or None

    def _check_alive(self, during: str) -> str:
        """'' or the cause when a process ended while it should run."""
        dead = self._dead_process()
        if dead is None and not self.driver.alive():
            dead = (self.spec['driver'], self.driver)
        if dead is None:
            return ''
        name, p = dead
        return (f'{name} exited with {p.proc.returncode} {during}; see {p.log_path} '
                f'({_log_tail(p)})')

    # --- bring-up -----------------------------------------------------------------------------
    def bring_up(self) -> str:
        """Configure, activate, wait for ready, release sim time. '' on success, else the cause."""
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions
        from quad_msgs_tools.lifecycle_manager import LifecycleManager
        self.context = Context()
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.mgr = mgr = LifecycleManager(self.context, self.ns, self.managed, self.waits)
        deadline = self.t0 + self.startup_timeout_s
        # 1. lifecycle services reachable
        while True:
            if self.stop_sig is not None:
                return ''
            why = self._check_alive('while starting')
            if why:
                return why
            missing = mgr.services_ready()
            if not missing:
                break
            if time.monotonic() > deadline:
                return (f'{", ".join(missing)} never offered its lifecycle services within '
                        f'{self.startup_timeout_s:g} s (process started: see its log)')
            mgr.spin(0.1)
        # 2. configure all at once
        self.say(f'configuring {len(self.managed)} managed nodes in parallel: '
                 f'{", ".join(self.managed)}')
        for n in self.managed:
            mgr.request(n, 'configure')
        waiting = set(self.managed)
        while waiting:
            halt = self._wait_slice(mgr, 0.1, 'while configuring')
            if halt is not None:
                return halt
            for n in sorted(waiting):
                ok = mgr.result(n)
                if ok is None:
                    continue
                waiting.discard(n)
                st = mgr.nodes[n]
                if not ok:
                    return (f'{n} refused to configure: {st.error or "see " + str(self._log(n))}')
                self.say(f'{n} configured in {st.configure_s or 0.0:.1f} s')
            now = time.monotonic()
            if now > deadline:
                slow = sorted(waiting, key=lambda x: mgr.nodes[x].t_configure_start or now)
                parts = [f'{x} ({mgr.nodes[x].phase or "configuring"})' for x in slow]
                return (f'{", ".join(parts)} did not finish configuring within '
                        f'{self.startup_timeout_s:g} s')
            if waiting:
                busy = '; '.join(f'{x} {mgr.nodes[x].phase or "configuring"}'
                                 for x in sorted(waiting))
                self.progress.line(f'[graph] configuring {now - self.t0:5.0f} s: {busy}',
                                   changed=busy)
        # 3. activate in order
        for n in self.managed:
            mgr.request(n, 'activate')
            while True:
                halt = self._wait_slice(mgr, 0.05, 'while activating')
                if halt is not None:
                    return halt
                ok = mgr.result(n)
                if ok is not None:
                    break
                if time.monotonic() > deadline:
                    return f'{n} did not activate within {self.startup_timeout_s:g} s'
            if not ok:
                return f'{n} refused to activate: {mgr.nodes[n].error or "see its log"}'
        # 4. standalone tools ready
        while not all(mgr.ready.values()):
            halt = self._wait_slice(mgr, 0.1, 'before it was ready')
            if halt is not None:
                return halt
            if time.monotonic() > deadline:
                late = [n for n, r in mgr.ready.items() if not r]
                tails = '; '.join(f'{n}: {_log_tail(self.by_node[n][1])}' for n in late
                                  if n in self.by_node)
                return (f'{", ".join(late)} did not report ready within '
                        f'{self.startup_timeout_s:g} s ({tails})')
            self.progress.line(f'[graph] waiting for {", ".join(n for n, r in mgr.ready.items() if not r)} '
                               'to be ready')
        sc = mgr.ready_values.get(self.spec['driver'], {})
        try:
            self.scenario_end_s = float(sc['end_s']) if 'end_s' in sc else None
        except ValueError:
            self.scenario_end_s = None
        # 5. sim time starts
        clock_nodes = [n for n in self.managed
                       if 'hold_sim_time' in (declared_parameters(self.by_module(n)) or ())]
        for n in clock_nodes:
            fut, asked = None, 0.0
            while fut is None or not fut.done():
                if fut is None or time.monotonic() > asked + RESEND_S:
                    # (again after RESEND_S without an answer: releasing the hold twice is
                    # harmless, a lost request or answer must not stall the start)
                    fut = mgr.set_bool_parameter(n, 'hold_sim_time', False) or fut
                    asked = time.monotonic() if fut is not None else asked
                mgr.spin(0.05)
                if time.monotonic() > deadline:
                    return (f'{n}: its set_parameters service never came up' if fut is None
                            else f'{n} did not answer the request to start sim time')
            res = fut.result()
            if res is None or not all(r.successful for r in res.results):
                return f'{n} refused to start sim time'
        times = ', '.join(f'{n} {mgr.nodes[n].configure_s or 0.0:.1f} s' for n in self.managed)
        self.say(f'all {len(self.managed)} managed nodes active after '
                 f'{time.monotonic() - self.t0:.1f} s (configure: {times}); sim time starts')
        return ''

    def by_module(self, name: str) -> str:
        return next(n['module'] for n in self.spec['nodes'] if n['name'] == name)

    def _log(self, name: str) -> Path:
        return self.by_node[name][1].log_path

    # --- the run -------------------------------------------------------------------------------
    def monitor(self) -> str:
        """Until the driver ends: '' when it did, else the cause (a node died, time-out)."""
        deadline = time.monotonic() + self.run_timeout_s
        while self.stop_sig is None:
            if not self.driver.alive():
                return ''
            dead = self._dead_process()
            if dead is not None:
                name, p = dead
                self.died.append(name)
                return (f'{name} died during the run (exit {p.proc.returncode}); see '
                        f'{p.log_path} ({_log_tail(p)})')
            if time.monotonic() > deadline:
                return f'the run exceeded {self.run_timeout_s:g} s of wall time'
            self.mgr.spin(0.1)
            self._progress_line()
        return ''

    def _progress_line(self) -> None:
        m = self.mgr
        sim = '-' if m.sim_time_s is None else f'{m.sim_time_s:6.1f}'
        end = '' if self.scenario_end_s is None else f' / {self.scenario_end_s:g}'
        rtf = '-' if m.achieved_rtf is None or m.achieved_rtf != m.achieved_rtf \
            else f'{m.achieved_rtf:.1f}x'
        self.progress.line(f'[graph] sim {sim}{end} s  mode {m.mode or "-"}  rtf {rtf}')

    # --- the stop ------------------------------------------------------------------------------
    def shutdown(self) -> list[str]:
        """Lifecycle shutdown in reverse order, then stop every process by PID. Notes."""
        notes = []
        mgr = self.mgr
        if mgr is not None:
            for n in reversed(self.managed):
                _, p = self.by_node[n]
                if not p.alive() or mgr.nodes[n].state in ('not started', 'finalized'):
                    continue
                mgr.cancel(n)
                mgr.request(n, 'shutdown')
                end = time.monotonic() + 5.0
                while time.monotonic() < end and mgr.result(n) is None and p.alive():
                    mgr.spin(0.05)
            mgr.close()
        if self.context is not None:
            import rclpy
            rclpy.try_shutdown(context=self.context)
        for n, p in reversed(self.procs):
            was_alive = p.alive()
            if p is self.driver and not was_alive:
                continue
            code = p.stop(signal.SIGINT, timeout_sec=10.0)
            if was_alive and code not in (0, None, -signal.SIGINT):
                notes.append(f'{n["name"]} did not stop cleanly (exit {code})')
        return notes


def run_graph(argv: list[str] | None = None) -> RunResult:
    """Parse the command line, run the graph, and say how it ended (see the module docstring)."""
    ap = argparse.ArgumentParser(prog='run_graph', description=__doc__.splitlines()[0])
    ap.add_argument('--graph', default=str(WS / 'config' / 'graph.yaml'))
    ap.add_argument('--scenario', help='fly this scenario file (replaces the graph\'s)')
    ap.add_argument('--live-view', action='store_true',
                    help='serve the flight live to Foxglove (ws://127.0.0.1:8765; the graph '
                         'file\'s live_view: true does the same)')
    ap.add_argument('--vehicle', help='the vehicle file (a name such as os4 or a path; '
                    'replaces the graph file\'s "vehicle"); --set vehicle.FIELD=VALUE '
                    'overrides one of its fields')
    ap.add_argument('--estimator', choices=ESTIMATOR_CHOICES,
                    help='ekf: fly on the state estimator and the plant\'s sensor models; '
                         'truth: on the exact state (replaces the graph file\'s "estimator")')
    ap.add_argument('--run-dir', help='output folder (default ros2_ws/bags/<name>_<time>)')
    ap.add_argument('--composed', action='store_true',
                    help='flight nodes in one process with one executor')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override a parameter of one node (repeatable)')
    ap.add_argument('--startup-timeout', type=float, default=None,
                    help=f'wall-clock limit of the bring-up [s] (default '
                         f'{DEFAULT_STARTUP_TIMEOUT_S:g}, or the graph file\'s '
                         'startup_timeout_s)')
    ap.add_argument('--timeout', type=float, default=3600.0,
                    help='wall-clock limit of the run after the bring-up [s]')
    args = ap.parse_args(argv)
    try:
        spec = load_graph(Path(args.graph))
        if args.live_view:
            spec['live_view'] = True
        add_live_view(spec)
        if args.estimator:
            spec['estimator'] = args.estimator
        add_estimator(spec, args.graph)
        overrides = _parse_overrides(args.set)
        if args.scenario:
            path = resolve_scenario(args.scenario, spec['_envelope'])
            overrides.setdefault(spec['driver'], {})['scenario_file'] = str(path)
            spec['name'] = path.stem
        check_overrides(spec, overrides)
        vehicle = resolve_vehicle(spec, overrides, args.vehicle)
    except GraphError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return RunResult(2, str(exc))
    stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
    run_dir = Path(args.run_dir) if args.run_dir else \
        paths.bags_dir() / f'{spec.get("name", Path(args.graph).stem)}_{stamp}'
    run_dir.mkdir(parents=True, exist_ok=True)
    from quad_plant.core.vehicle_file import dump_vehicle
    vfile = run_dir / 'vehicle.yaml'        # the exact vehicle flown, next to the bag
    vfile.write_text(dump_vehicle(vehicle))
    spec['_vehicle_file'] = str(vfile)
    startup = args.startup_timeout if args.startup_timeout is not None else \
        float(spec.get('startup_timeout_s', DEFAULT_STARTUP_TIMEOUT_S))
    gr = GraphRun(spec, run_dir, overrides, args.composed, startup, args.timeout)

    def on_signal(signum, _frame):
        gr.stop_sig = signum
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    gr.say(f'run folder {run_dir}')
    gr.say(f'vehicle {vehicle.name} ({vehicle.path}, hash {vehicle.hash}) -> {vfile}')
    cause = ''
    try:
        for n, p in gr.procs:
            p.start()
            gr.say(f'started {n["name"]} (pid {p.pid})')
        cause = gr.bring_up()
        if any(n['name'] == 'live_view' for n in spec['nodes']):
            lv = overrides.get('live_view', {})
            gr.say(f'live view: ws://{lv.get("host", "127.0.0.1")}:{lv.get("port", 8765)} -- '
                   'open it in Foxglove (Open connection -> Foxglove WebSocket), layout '
                   f'{WS / "config" / "foxglove_layout.json"}')
        if not cause and gr.stop_sig is None:
            cause = gr.monitor()
    finally:
        notes = gr.shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    for note in notes:
        gr.say(f'note: {note}')
    if gr.stop_sig is not None:
        gr.say('stopped on request')
        return RunResult(130, 'stopped on request', run_dir, notes)
    if cause:
        gr.say(f'ERROR: {cause}')
        return RunResult(1, cause, run_dir, notes)
    driver_code = gr.driver.proc.returncode if gr.driver.proc is not None else None
    if driver_code != 0:
        cause = (f'{spec["driver"]} exited with {driver_code}; see {gr.driver.log_path} '
                 f'({_log_tail(gr.driver)})')
        gr.say(f'ERROR: {cause}')
        return RunResult(1, cause, run_dir, notes)
    gr.say(f'done: {run_dir}')
    return RunResult(0, '', run_dir, notes)


def run(argv: list[str] | None = None) -> int:
    """The CLI: run_graph's exit code."""
    return run_graph(argv).code


def main() -> None:
    sys.exit(run())


if __name__ == '__main__':
    main()
