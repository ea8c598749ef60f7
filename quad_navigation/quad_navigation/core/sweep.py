"""Parameter sweeps: many batch-twin flights over a grid or a Monte Carlo set, one table.

A sweep is a :class:`SweepSpec`: a scenario (what each run flies), a vehicle file, parameters
set in every run (``fixed``), grid axes (their Cartesian product, the first axis slowest) and
Monte Carlo draws (``samples`` draws per grid point, from one seeded generator). Each run is one
:class:`quad_navigation.core.batch_mission.MissionRunner` flight -- the node graph's twin, the
same cores as the nodes -- and gives one row of metrics. The rows, in run order, are a tidy
table (one row per run, one column per parameter and per metric): :class:`SweepTable`, written
as CSV (every float as its exact ``repr``, so a table read back compares equal) or Parquet when
pyarrow is installed, plus a plot (:func:`plot_sweep`).

Parameters (dotted names; a grid axis may set several names to the same value, e.g. rotors 1
and 2 of the E3 imbalance)::

    vehicle.<field>          a VehicleParams field, applied as a vehicle-file override (the
                             file's validation applies: a refused value fails that run); the
                             plant, the mixer and the design all use the run's vehicle, as in
                             the node graph (a new vehicle costs one design, cached on disk)
    design.<field>           a DesignTargets field: the controller is designed again for the
                             run (cached on disk by content, quad_control.core.design_cache)
    gains.<layer>.<field>    a gain of the derived design, layer angle / height / position,
                             replaced after the design (e.g. gains.position.k_p_rad_per_m)
    rotor_scale.<i>          plant thrust scale of rotor i = 1..4 (MODEL_SPEC 4.3; the mixer
                             does not compensate, as in E3)
    wind.<field>             a quad_plant.core.wind.WindConfig field (speed_m_s, direction_deg,
                             turbulence, turbulence_w20_m_s, seed, ...); any wind.* makes wind on
    runner.<kwarg>           a BatchRunner keyword (backend, plant_rate_hz, tilt_compensation..)
    navigation.<field>       a NavigationConfig field (v_max_m_s, a_max_m_s2, lqt weights...)
    scenario.<option>        an option of the scenario (see its ``defaults``)

Scenarios (:class:`Scenario`; :data:`SCENARIOS` has the built-in ones, ``quad-sweep`` adds
scenario files): ``step`` (hover, one goal request: a position step), ``square`` (E2/E3's
LQT + plan on the 5 m square at 5 m, handover to position hold, the same construction as
``experiments/e2_search_pattern.fly``).

Metrics of every run (:func:`flight_metrics`, over the scenario's window [t0, t1]):

- ``tracking_rms_m``: RMS of the 3-D distance to the reference: x, y against the navigation
  layer's reference where it gives one (the LQT reference during a mission), else against the
  position reference; z against the position reference.
- ``overshoot_m`` / ``overshoot_pct``: how far the vehicle passes beyond the final position
  reference along the direction from the start position to it (0 if it never does); in % of
  that distance (NaN when the distance is under 1 cm).
- ``final_error_m``: distance to the final position reference at the last sample.
- ``energy_j``: electrical energy the four motors drew over the window (plant counters).
- ``E_u_deg2_s``: integral of (u_x^2 + u_y^2) dt of the commanded tilt [deg^2 s] (MODEL_SPEC
  9.3, as experiments/common.energy_deg2_s); ``sat_pct``: % of samples at the 8 deg clamp;
  ``max_tilt_deg``: largest actual tilt.
- ``crash`` / ``crash_t_s``: a non-finite state, a ground contact faster than
  :data:`CRASH_SPEED_M_S`, or a tilt beyond 90 deg outside a flip (LOOPING), the first time.

plus the scenario's own metrics (``square``: x / y RMS against the plan up to the handover,
the plateau before it and the end value, as E3). A run that raises (a refused parameter, a
mission that does not start, ...) is a row with ``status`` ``error`` and the exception in
``error``, its metrics NaN: the sweep goes on.

Engines (:func:`run_sweep`): ``local``, a process pool (all cores by default; workers forked
from a fork server that has loaded the twin and the plant kernel, so they start warm; one
worker: in this process), and ``dask``, the tasks on a Dask distributed cluster
(``scheduler``: its address, or a ``distributed.Client``); the workers need this project
installed (its virtual environment). Both run the same :func:`run_one` on the same task list and
sort the rows by run index, and a run depends only on its task: the same sweep gives the same
table on either engine (tests/unit/quad_navigation/test_sweep.py). The progress bar (tqdm, runs
done, ETA) goes to stderr. Timings are kept out of the table (:attr:`SweepResult.run_wall_s`).

Units: SI, angles in rad unless a name says deg. Never imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
import itertools
import math
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # the layers' tilt clamp (Table 2)

__all__ = ['Axis', 'Draw', 'SweepSpec', 'RunSetup', 'Flight', 'Scenario', 'StepScenario',
           'SquareScenario', 'MissionNotStarted', 'SCENARIOS', 'build_setup', 'flight_metrics',
           'run_one', 'SweepTable', 'SweepResult', 'run_sweep', 'plot_sweep', 'describe',
           'METRICS', 'NAMESPACES', 'CRASH_SPEED_M_S', 'TILT_LIMIT_DEG']

NAMESPACES = ('vehicle', 'design', 'gains', 'rotor_scale', 'wind', 'runner', 'navigation',
              'scenario')
#: the metrics every run has, in table order
METRICS = ('tracking_rms_m', 'overshoot_m', 'overshoot_pct', 'final_error_m', 'energy_j',
           'E_u_deg2_s', 'sat_pct', 'max_tilt_deg', 'crash', 'crash_t_s')
CRASH_SPEED_M_S = 1.0   # a ground contact faster than this is a crash [m/s] [PROP]
STATUS_COLUMNS = ('run', 'status', 'error')


# ------------------------------------------------------------------------------ the spec
@dataclass(frozen=True)
class Axis:
    """One grid axis: every name is set to each value in turn (names set together)."""

    names: Tuple[str, ...]
    values: Tuple[Any, ...]

    @staticmethod
    def linspace(names, lo: float, hi: float, n: int) -> 'Axis':
        """n values from lo to hi inclusive (rounded to 12 digits, so 0.85:1.15:31 gives
        1.0 exactly, not 0.9999999999999999)."""
        vals = tuple(float(round(v, 12)) for v in np.linspace(lo, hi, int(n)))
        return Axis(_names(names), vals)


@dataclass(frozen=True)
class Draw:
    """One Monte Carlo parameter: kind 'uniform' (lo, hi), 'normal' (mean, sd), 'choice'
    (values...) or 'integers' (lo, hi exclusive: seeds); names set together."""

    names: Tuple[str, ...]
    kind: str
    args: Tuple[Any, ...]

    def sample(self, rng: np.random.Generator) -> Any:
        if self.kind == 'uniform':
            return float(rng.uniform(float(self.args[0]), float(self.args[1])))
        if self.kind == 'normal':
            return float(rng.normal(float(self.args[0]), float(self.args[1])))
        if self.kind == 'choice':
            return self.args[int(rng.integers(len(self.args)))]
        if self.kind == 'integers':
            return int(rng.integers(int(self.args[0]), int(self.args[1])))
        raise ValueError(f'draw {self.names}: kind must be uniform, normal, choice or integers, '
                         f'got {self.kind!r}')


def _names(names) -> Tuple[str, ...]:
    out = (names,) if isinstance(names, str) else tuple(names)
    for n in out:
        ns = n.split('.', 1)[0]
        if ns not in NAMESPACES or '.' not in n:
            raise ValueError(f'parameter {n!r}: must be <namespace>.<name> with namespace one '
                             f'of {", ".join(NAMESPACES)}')
    return out


@dataclass(frozen=True)
class SweepSpec:
    """What to fly: scenario, vehicle, fixed parameters, grid axes, Monte Carlo draws.

    Attributes:
        scenario: a :data:`SCENARIOS` name or a :class:`Scenario` (picklable: the engines send
            it to their workers).
        vehicle: vehicle file name or path (quad_plant.core.vehicle_file).
        fixed: (name, value) pairs set in every run.
        grid: grid axes (Cartesian product, the first axis slowest).
        monte_carlo: draws, ``samples`` per grid point (none: the grid alone).
        samples: Monte Carlo draws per grid point.
        seed: seed of the Monte Carlo generator (np.random.default_rng).
    """

    scenario: Any = 'step'
    vehicle: str = 'os4'
    fixed: Tuple[Tuple[str, Any], ...] = ()
    grid: Tuple[Axis, ...] = ()
    monte_carlo: Tuple[Draw, ...] = ()
    samples: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for n, _ in self.fixed:
            _names(n)
        for a in self.grid:
            _names(a.names)
        for d in self.monte_carlo:
            _names(d.names)
        if self.monte_carlo and self.samples < 1:
            raise ValueError('monte_carlo draws need samples >= 1')

    @property
    def parameter_columns(self) -> List[str]:
        """The varied parameters, in table order (grid axes, then draws)."""
        cols: List[str] = []
        for group in [a.names for a in self.grid] + [d.names for d in self.monte_carlo]:
            cols += [n for n in group if n not in cols]
        return cols

    def points(self) -> List[Dict[str, Any]]:
        """The runs' varied parameters, in run order (deterministic: the draws are made here,
        in this order, from default_rng(seed))."""
        grid = [dict()] if not self.grid else [
            {n: v for a, v in zip(self.grid, combo) for n in a.names}
            for combo in itertools.product(*[a.values for a in self.grid])]
        if not self.monte_carlo:
            return grid
        rng = np.random.default_rng(self.seed)
        out = []
        for g in grid:
            for k in range(self.samples):
                p = dict(g)
                p['sample'] = k
                for d in self.monte_carlo:
                    v = d.sample(rng)
                    for n in d.names:
                        p[n] = v
                out.append(p)
        return out

    def scenario_object(self) -> 'Scenario':
        if isinstance(self.scenario, str):
            if self.scenario not in SCENARIOS:
                raise ValueError(f'scenario {self.scenario!r}: not one of {sorted(SCENARIOS)}')
            return SCENARIOS[self.scenario]
        return self.scenario


# ------------------------------------------------------------------------------ one run
@dataclass
class RunSetup:
    """Everything one run flies with, built from the parameters (:func:`build_setup`)."""

    params: Any
    design: Any
    rotor_scale: Tuple[float, float, float, float]
    runner_kwargs: Dict[str, Any]
    navigation: Dict[str, Any]
    options: Dict[str, Any]


@dataclass
class Flight:
    """A flown run: the MissionRunner, the metric window [t0_s, t1_s], the scenario's metrics."""

    runner: Any
    t0_s: float
    t1_s: float
    extra: Dict[str, float] = field(default_factory=dict)


class Scenario:
    """What each run flies. Subclasses set ``name``, ``defaults`` (the scenario.* options),
    ``extra_metrics`` (the names of their own metrics, for the table) and ``fly``."""

    name = 'scenario'
    defaults: Dict[str, Any] = {}
    extra_metrics: Tuple[str, ...] = ()

    def fly(self, setup: RunSetup) -> Flight:   # pragma: no cover - abstract
        raise NotImplementedError

    def runner(self, setup: RunSetup, timetable, navigation_defaults: Optional[dict] = None,
               **kw: Any):
        """A MissionRunner of the setup (vehicle, design, rotor scale, runner keywords and
        navigation config) with the scenario's timetable and keywords."""
        from .batch_mission import MissionRunner  # noqa: PLC0415
        from .navigation_controller import NavigationConfig  # noqa: PLC0415
        nav = dict(navigation_defaults or {})
        nav.update(setup.navigation)
        cfg = NavigationConfig(**_coerce_fields(NavigationConfig, nav))
        kwargs = dict(setup.runner_kwargs)
        kwargs.update(kw)
        return MissionRunner(setup.params, timetable, design=setup.design,
                             rotor_scale=setup.rotor_scale, navigation_config=cfg, **kwargs)


class MissionNotStarted(RuntimeError):
    """A scenario's mission was never accepted (the run's outcome, reported in its row)."""


class StepScenario(Scenario):
    """Hover at (0, 0, z0_m), one goal request at t_step_s to (x_m, y_m, z0_m + dz_m,
    yaw_deg) (the executive sequences z -> xy -> yaw), flown to duration_s."""

    name = 'step'
    defaults = {'x_m': 1.0, 'y_m': 0.0, 'dz_m': 0.0, 'yaw_deg': 0.0, 'z0_m': 1.0,
                't_step_s': 1.0, 'duration_s': 10.0}

    def fly(self, setup: RunSetup) -> Flight:
        from . import batch_mission as bm  # noqa: PLC0415
        o = setup.options
        z0 = float(o['z0_m'])
        tt = [bm.goal(float(o['t_step_s']), float(o['x_m']), float(o['y_m']),
                      z0 + float(o['dz_m']), math.radians(float(o['yaw_deg'])))]
        m = self.runner(setup, tt, initial_position_m=(0.0, 0.0, z0))
        m.run_until(float(o['duration_s']))
        return Flight(m, float(o['t_step_s']), m.t_s)


class SquareScenario(Scenario):
    """E2 / E3's LQT + plan: hover at (0, 0, z_m), the 5 m square sent as a mission at
    start_s (retried until HOVER), the Ho-Cook plan (a_max), handover to position hold, flown
    hold_s beyond the end of the LQT horizon. The construction of
    experiments/e2_search_pattern.fly('LQT+plan', extra_s=hold_s), so its runs are E3's."""

    name = 'square'
    defaults = {'z_m': 5.0, 'a_max': 0.5, 'start_s': 1.0, 'hold_s': 5.0, 'variant': 'LQT',
                'plateau_s': 1.0}
    extra_metrics = ('x_rms_m', 'y_rms_m', 'x_plateau_m', 'y_plateau_m', 'x_end_m', 'y_end_m',
                     'handover_s')
    SQUARE = ((0.0, 0.0), (5.0, 0.0), (5.0, 5.0), (0.0, 5.0))

    def fly(self, setup: RunSetup) -> Flight:
        from . import batch_mission as bm  # noqa: PLC0415
        from .mission import MissionVariant  # noqa: PLC0415
        o = setup.options
        wp = np.array(self.SQUARE)
        variant = MissionVariant(str(o['variant']))
        kw = {'a_max': float(o['a_max'])} if variant is MissionVariant.LQT else {}
        entry = bm.mission(float(o['start_s']), wp, variant, handover=True, **kw)
        # E2's rule: every case flies the same reference from the first waypoint
        m = self.runner(setup, [entry], navigation_defaults={'prepend_tolerance_m': 10.0},
                        initial_position_m=(float(wp[0, 0]), float(wp[0, 1]), float(o['z_m'])))
        m.run_until(float(o['start_s']) + 0.5)
        while m.tracker is None and m.t_s < 10.0:
            m.run(0.1)
        if not m.missions:
            why = [e[4] for e in m.events if e[2] == 'MISSION_EXECUTE' and not e[3]]
            raise MissionNotStarted('the mission did not start within 10 s' +
                                    (f'; the executive refused it: {why[-1]}' if why else ''))
        t0, plan = m.missions[0]
        t1 = t0 + plan.duration_s + 0.02
        m.run_until(t1 + float(o['hold_s']))
        return Flight(m, t0, t1, self._extra(m, t0, plan, wp[-1], float(o['plateau_s'])))

    @staticmethod
    def _extra(m, t0: float, plan, final, plateau_s: float) -> Dict[str, float]:
        b = m.runner.log()
        t = b.t_s
        t_h = t0 + plan.handover_s
        j = (t >= t0 - 1e-9) & (t <= t_h + 1e-9)
        ref = plan.lqt.reference
        k = np.clip(np.round((t[j] - t0) / plan.lqt.ts_s).astype(int), 0, ref.shape[0] - 1)
        p = b.position_m[:, :2]
        e = p[j] - ref[k]
        jp = (t >= t_h - plateau_s - 1e-9) & (t <= t_h - 1e-6 + 1e-9)
        return {'x_rms_m': float(np.sqrt(np.mean(e[:, 0] ** 2))),
                'y_rms_m': float(np.sqrt(np.mean(e[:, 1] ** 2))),
                'x_plateau_m': float(np.mean(p[jp, 0] - final[0])),
                'y_plateau_m': float(np.mean(p[jp, 1] - final[1])),
                'x_end_m': float(p[-1, 0] - final[0]), 'y_end_m': float(p[-1, 1] - final[1]),
                'handover_s': float(plan.handover_s)}


SCENARIOS: Dict[str, Scenario] = {s.name: s for s in (StepScenario(), SquareScenario())}


def _coerce_fields(cls, values: Dict[str, Any]) -> Dict[str, Any]:
    """Check names against a dataclass's fields; tuples for tuple-valued defaults."""
    known = {f.name: f for f in fields(cls)}
    out = {}
    for k, v in values.items():
        if k not in known:
            raise ValueError(f'{cls.__name__} has no field {k!r} (fields: {", ".join(known)})')
        out[k] = tuple(v) if isinstance(v, list) else v
    return out


def build_setup(spec: SweepSpec, point: Dict[str, Any]) -> RunSetup:
    """The RunSetup of one run: the fixed parameters, then the point's (point wins)."""
    from quad_control.core.design_cache import cached_design  # noqa: PLC0415
    from quad_control.core.design import DesignTargets  # noqa: PLC0415
    from quad_plant.core.vehicle_file import load_vehicle  # noqa: PLC0415
    values: Dict[str, Any] = dict(spec.fixed)
    values.update({k: v for k, v in point.items() if k != 'sample'})
    by_ns: Dict[str, Dict[str, Any]] = {ns: {} for ns in NAMESPACES}
    for name, v in values.items():
        ns, rest = name.split('.', 1)
        by_ns[ns][rest] = v
    params = load_vehicle(spec.vehicle, overrides=by_ns['vehicle']).params
    targets = DesignTargets(**_coerce_fields(DesignTargets, by_ns['design'])) \
        if by_ns['design'] else None
    design = cached_design(params, targets)
    gains: Dict[str, Dict[str, Any]] = {}
    for k, v in by_ns['gains'].items():
        layer, _, fname = k.partition('.')
        if layer not in ('angle', 'height', 'position') or not fname:
            raise ValueError(f'gains.{k}: need gains.<angle|height|position>.<field>')
        gains.setdefault(layer, {})[fname] = v
    for layer, vals in gains.items():
        g = getattr(design, layer)
        design = replace(design, **{layer: replace(g, **_coerce_fields(type(g), vals))})
    scale = [1.0, 1.0, 1.0, 1.0]
    for k, v in by_ns['rotor_scale'].items():
        if k not in ('1', '2', '3', '4'):
            raise ValueError(f'rotor_scale.{k}: rotors are 1..4')
        scale[int(k) - 1] = float(v)
    runner_kwargs = dict(by_ns['runner'])
    if by_ns['wind']:
        from quad_plant.core.wind import WindConfig  # noqa: PLC0415
        runner_kwargs['wind'] = WindConfig(**_coerce_fields(WindConfig, by_ns['wind']))
    scen = spec.scenario_object()
    options = dict(scen.defaults)
    for k, v in by_ns['scenario'].items():
        if k not in options:
            raise ValueError(f'scenario.{k}: {scen.name} has the options '
                             f'{", ".join(sorted(options))}')
        options[k] = v
    return RunSetup(params, design, tuple(scale), runner_kwargs, by_ns['navigation'], options)


# ------------------------------------------------------------------------------ metrics
def flight_metrics(flight: Flight) -> Dict[str, Any]:
    """The metric set of a flown run over [t0_s, t1_s] (see the module docstring)."""
    m = flight.runner
    b = m.runner.log()
    lg = m.log()
    t = b.t_s
    j = (t >= flight.t0_s - 1e-9) & (t <= flight.t1_s + 1e-9)
    s = b.state
    n = min(len(t), len(lg.t_s))
    ref_xy = b.position_ref[:, :2].copy()
    nav_ref = np.full_like(ref_xy, np.nan)
    nav_ref[:n] = lg.reference_xy[:n]
    use = np.all(np.isfinite(nav_ref), axis=1)
    ref_xy[use] = nav_ref[use]
    p = s[:, 0:3]
    err = np.column_stack([p[:, :2] - ref_xy, p[:, 2] - b.position_ref[:, 2]])
    tt, pj = t[j], p[j]
    target = b.position_ref[j][-1, :3]
    d = target - pj[0]
    dist = float(np.linalg.norm(d))
    if dist >= 0.01:
        over = float(max(0.0, np.max((pj - target) @ (d / dist))))
        over_pct = 100.0 * over / dist
    else:                   # no step to overshoot (a hover): see tracking_rms_m
        over, over_pct = 0.0, math.nan
    e_el = np.sum(s[:, 17:21], axis=1)
    u = np.degrees(b.attitude_ref_rad[j, :2])
    q = s[:, 6:10]
    cos_tilt = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)
    tilt_deg = np.degrees(np.arccos(np.clip(cos_tilt, -1.0, 1.0)))
    crash_t = _crash_time(t, s, cos_tilt, lg.mode[:n])
    return {
        'tracking_rms_m': float(np.sqrt(np.mean(np.sum(err[j] ** 2, axis=1)))),
        'overshoot_m': over, 'overshoot_pct': over_pct,
        'final_error_m': float(np.linalg.norm(pj[-1] - target)),
        'energy_j': float(e_el[j][-1] - e_el[j][0]),
        'E_u_deg2_s': float(np.trapezoid(np.sum(u ** 2, axis=1), tt)),
        'sat_pct': 100.0 * float(np.mean(np.max(np.abs(u), axis=1) >= TILT_LIMIT_DEG - 1e-6)),
        'max_tilt_deg': float(np.max(tilt_deg[j])),
        'crash': crash_t is not None,
        'crash_t_s': math.nan if crash_t is None else crash_t,
    }


def _crash_time(t, s, cos_tilt, modes) -> Optional[float]:
    bad = ~np.all(np.isfinite(s), axis=1)
    z, vz = s[:, 2], s[:, 5]
    touch = np.zeros_like(bad)
    touch[1:] = (z[1:] <= 1e-6) & (z[:-1] > 1e-6) & (vz[:-1] < -CRASH_SPEED_M_S)
    looping = np.zeros_like(bad)
    looping[:len(modes)] = modes == 'LOOPING'
    flipped = (cos_tilt < 0.0) & ~looping
    hit = np.flatnonzero(bad | touch | flipped)
    return float(t[hit[0]]) if hit.size else None


def _nan_metrics(scen: Scenario) -> Dict[str, Any]:
    out: Dict[str, Any] = {k: math.nan for k in METRICS + tuple(scen.extra_metrics)}
    out['crash'] = False
    return out


def run_one(task: Tuple[int, SweepSpec, Dict[str, Any]]) -> Tuple[Dict[str, Any], float]:
    """Fly one run: (index, spec, point) -> (table row, wall seconds). Never raises: a run
    that fails is a row with status 'error' and the exception."""
    index, spec, point = task
    w0 = time.perf_counter()
    scen = spec.scenario_object()
    row: Dict[str, Any] = {'run': index}
    row.update(point)
    try:
        setup = build_setup(spec, point)
        flight = scen.fly(setup)
        mets = flight_metrics(flight)
        for k in scen.extra_metrics:
            mets[k] = flight.extra.get(k, math.nan)
        row.update(status='ok', error='')
    except Exception as e:  # noqa: BLE001 - a failed run is a row, not the end of the sweep
        mets = _nan_metrics(scen)
        msg = ' '.join(str(e).split())
        row.update(status='error', error=f'{type(e).__name__}: {msg}'[:300])
    row.update(mets)
    return row, time.perf_counter() - w0


# ------------------------------------------------------------------------------ the table
def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return str(v)


def _parse(text: str) -> Any:
    if text in ('True', 'False'):
        return text == 'True'
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


@dataclass
class SweepTable:
    """A tidy table: one row per run (run order), columns = run, status, error, parameters,
    metrics."""

    columns: List[str]
    rows: List[Dict[str, Any]]

    def column(self, name: str) -> np.ndarray:
        return np.array([r.get(name) for r in self.rows])

    def ok(self) -> 'SweepTable':
        return SweepTable(self.columns, [r for r in self.rows if r['status'] == 'ok'])

    def to_csv(self, path) -> None:
        import csv  # noqa: PLC0415
        with open(path, 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow([_fmt(r.get(c, '')) for c in self.columns])

    @staticmethod
    def from_csv(path) -> 'SweepTable':
        import csv  # noqa: PLC0415
        with open(path, newline='') as f:
            rd = csv.reader(f)
            cols = next(rd)
            rows = [{c: (v if c == 'error' else _parse(v)) for c, v in zip(cols, r)} for r in rd]
        return SweepTable(cols, rows)

    def to_parquet(self, path) -> None:
        """Parquet (needs pyarrow, not a project dependency)."""
        import pyarrow as pa  # noqa: PLC0415
        import pyarrow.parquet as pq  # noqa: PLC0415
        pq.write_table(pa.table({c: [r.get(c) for r in self.rows] for c in self.columns}),
                       str(path))

    def write(self, path) -> str:
        """CSV, or Parquet for a .parquet path; returns the path written."""
        path = str(path)
        if path.endswith('.parquet'):
            self.to_parquet(path)
        else:
            self.to_csv(path)
        return path

    def same_as(self, other: 'SweepTable') -> bool:
        """Equal columns and cells (NaN equals NaN)."""
        if self.columns != other.columns or len(self.rows) != len(other.rows):
            return False
        for a, b in zip(self.rows, other.rows):
            for c in self.columns:
                x, y = a.get(c), b.get(c)
                if isinstance(x, float) and isinstance(y, float) and math.isnan(x) \
                        and math.isnan(y):
                    continue
                if x != y:
                    return False
        return True


@dataclass
class SweepResult:
    """A finished sweep: the table, the engine, wall time, per-run wall time (run order)."""

    table: SweepTable
    engine: str
    workers: int
    wall_s: float
    run_wall_s: List[float]

    @property
    def failed(self) -> List[Dict[str, Any]]:
        return [r for r in self.table.rows if r['status'] != 'ok']


def _columns(spec: SweepSpec) -> List[str]:
    scen = spec.scenario_object()
    pcols = spec.parameter_columns
    if spec.monte_carlo:
        pcols = ['sample'] + pcols
    return list(STATUS_COLUMNS) + pcols + list(METRICS) + list(scen.extra_metrics)


def _bar(total: int, progress: bool, desc: str):
    from tqdm import tqdm  # noqa: PLC0415
    return tqdm(total=total, desc=desc, unit='run', disable=not progress, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def _local(tasks, workers: int, on_done: Callable) -> None:
    if workers <= 1:
        for task in tasks:
            on_done(task[0], *run_one(task))
        return
    import concurrent.futures as cf  # noqa: PLC0415
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context()) as ex:
        futs = {ex.submit(run_one, task): task for task in tasks}
        for fut in cf.as_completed(futs):
            task = futs[fut]
            try:
                on_done(task[0], *fut.result())
            except Exception as e:  # noqa: BLE001 - a dead worker: the run failed
                on_done(task[0], *_lost(task, e))


def _pool_context():
    """The pool's start method: a fork server that has imported the twin and loaded the
    plant kernel (quad_navigation.core.sweep_worker), so workers fork warm and single-threaded;
    spawn where there is no fork server (not POSIX)."""
    import multiprocessing as mp  # noqa: PLC0415
    try:
        ctx = mp.get_context('forkserver')
    except ValueError:
        return mp.get_context('spawn')
    ctx.set_forkserver_preload(['quad_navigation.core.sweep_worker'])
    return ctx


def _dask(tasks, scheduler: Any, on_done: Callable) -> int:
    from distributed import Client, as_completed  # noqa: PLC0415
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        n_workers = len(client.scheduler_info().get('workers', {}))
        futs = client.map(run_one, tasks, pure=False)
        index = {f.key: t for f, t in zip(futs, tasks)}
        for fut in as_completed(futs):
            task = index[fut.key]
            try:
                on_done(task[0], *fut.result())
            except Exception as e:  # noqa: BLE001 - a killed worker, a lost task
                on_done(task[0], *_lost(task, e))
            fut.release()
        return n_workers
    finally:
        if own:
            client.close()


def _lost(task, exc: Exception) -> Tuple[Dict[str, Any], float]:
    index, spec, point = task
    row: Dict[str, Any] = {'run': index}
    row.update(point)
    row.update(status='error', error=f'{type(exc).__name__}: worker lost ({exc})'[:300])
    row.update(_nan_metrics(spec.scenario_object()))
    return row, math.nan


def run_sweep(spec: SweepSpec, engine: str = 'local', workers: Optional[int] = None,
              scheduler: Any = None, progress: bool = True) -> SweepResult:
    """Fly every run of the spec and return the table (rows in run order).

    Args:
        spec: the sweep.
        engine: 'local' (a process pool) or 'dask' (a Dask distributed cluster).
        workers: local processes (default: all cores; 1: in this process).
        scheduler: for 'dask': the scheduler address ('tcp://host:8786') or a
            distributed.Client.
        progress: show the tqdm bar (runs done, ETA) on stderr.
    """
    spec.scenario_object()          # an unknown scenario fails here, not in every run
    points = spec.points()
    tasks = [(i, spec, p) for i, p in enumerate(points)]
    rows: List[Optional[Dict[str, Any]]] = [None] * len(tasks)
    walls = [math.nan] * len(tasks)
    w0 = time.perf_counter()
    bar = _bar(len(tasks), progress, f'sweep {spec.scenario_object().name}')
    n_failed = [0]

    def on_done(i: int, row: Dict[str, Any], wall: float) -> None:
        rows[i] = row
        walls[i] = wall
        n_failed[0] += row['status'] != 'ok'
        bar.set_postfix(failed=n_failed[0], refresh=False)
        bar.update(1)

    try:
        if engine == 'local':
            n = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
            _local(tasks, n, on_done)
        elif engine == 'dask':
            if scheduler is None:
                raise ValueError("engine 'dask' needs a scheduler address")
            n = _dask(tasks, scheduler, on_done)
        else:
            raise ValueError(f"engine: 'local' or 'dask', got {engine!r}")
    finally:
        bar.close()
    table = SweepTable(_columns(spec), [r for r in rows if r is not None])
    return SweepResult(table, engine, n, time.perf_counter() - w0, walls)


# ------------------------------------------------------------------------------ the plot
def plot_sweep(table: SweepTable, path, parameters: Optional[Sequence[str]] = None,
               metrics: Sequence[str] = ('tracking_rms_m', 'overshoot_m', 'energy_j',
                                         'E_u_deg2_s'), title: str = ''):
    """Each metric against the first varied parameter (a line per value of the second, if
    any); failed runs and crashes marked. Writes path (PNG) and returns the figure."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415
    params = list(parameters) if parameters else [
        c for c in table.columns if c.split('.', 1)[0] in NAMESPACES and '.' in c]
    varied = [c for c in params if len({_key(r.get(c)) for r in table.rows}) > 1]
    x = varied[0] if varied else 'run'
    group = varied[1] if len(varied) > 1 else None
    fig, axs = plt.subplots(len(metrics), 1, figsize=(8, 2.3 * len(metrics)), sharex=True,
                            squeeze=False)
    groups = sorted({_key(r.get(group)) for r in table.rows}, key=str) if group else [None]
    xval = _axis_values([r.get(x) for r in table.rows])
    for ax, met in zip(axs[:, 0], metrics):
        for gi, g in enumerate(groups):
            rr = [r for r in table.rows if group is None or _key(r.get(group)) == g]
            ok = [r for r in rr if r['status'] == 'ok']
            xs = np.array([xval(r[x]) for r in ok]) if ok else np.zeros(0)
            ys = np.array([float(r[met]) for r in ok]) if ok else np.zeros(0)
            order = np.argsort(xs, kind='stable')
            style = '.-' if not table.rows or 'sample' not in table.columns else '.'
            ax.plot(xs[order], ys[order], style, color=f'C{gi % 10}', ms=4, lw=1.0,
                    label=f'{group} = {g}' if group else None)
            cr = [r for r in ok if r.get('crash')]
            if cr:
                ax.plot([xval(r[x]) for r in cr], [float(r[met]) for r in cr], 'kx', ms=7,
                        label='crash' if gi == 0 else None)
            bad = [r for r in rr if r['status'] != 'ok']
            if bad:
                ax.plot([xval(r[x]) for r in bad], [0.0] * len(bad), 'rv', ms=6,
                        label='failed run' if gi == 0 else None)
        ax.set_ylabel(met, fontsize=8)
        ax.grid(True)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc='best')
    axs[-1, 0].set_xlabel(x)
    if getattr(xval, 'labels', None):
        axs[-1, 0].set_xticks(range(len(xval.labels)), xval.labels)
    n_bad = sum(r['status'] != 'ok' for r in table.rows)
    fig.suptitle(title or f'sweep: {len(table.rows)} runs, {n_bad} failed', fontsize=10)
    fig.tight_layout()
    fig.savefig(str(path), dpi=110)
    return fig


def _axis_values(values: Sequence[Any]) -> Callable[[Any], float]:
    """x position of a parameter value: the number itself, or the index of a category
    (strings such as a turbulence class; the function then has ``labels``)."""
    try:
        [float(v) for v in values]
        return float
    except (TypeError, ValueError):
        labels = sorted({str(v) for v in values})

        def pos(v: Any) -> float:
            return float(labels.index(str(v)))
        pos.labels = labels  # type: ignore[attr-defined]
        return pos


def _key(v: Any) -> Any:
    return 'nan' if isinstance(v, float) and math.isnan(v) else v


def describe(result: SweepResult) -> str:
    """One summary line of a finished sweep (runs, failed, crashes, wall, per run)."""
    rows = result.table.rows
    walls = [w for w in result.run_wall_s if isinstance(w, float) and math.isfinite(w)]
    per = (sum(walls) / len(walls)) if walls else math.nan
    crashes = sum(bool(r.get('crash')) for r in rows)
    return (f'{len(rows)} runs, {len(result.failed)} failed, {crashes} crashed; '
            f'engine {result.engine} ({result.workers} workers), wall {result.wall_s:.1f} s, '
            f'{per:.2f} s per run in a worker')
