"""Shared pieces of the paper's experiments: set-up, metrics, checks, figures, output files.

Every experiment or table module has ``run(...) -> ExperimentResult`` (pure computation, used by
the tests), ``figures(res)`` (matplotlib figures, name -> Figure) and ``main()`` (writes
``experiments/out/<name>/``: PNG figures, ``metrics.md``, ``metrics.json``; prints the table;
exit status 1 if an acceptance check fails). A figure-only module (``figNN_*``) has
``figures(res=None)`` and ``main()``. ``python -m experiments all`` runs every module and writes
the generated tables into docs/experiments.md (see :func:`update_docs`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import functools
import json
import math
import os
from pathlib import Path
import re
import sys
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

os.environ.setdefault('NUMBA_CACHE_DIR', str(Path(__file__).resolve().parents[1] / '.venv'
                                             / 'numba_cache'))

from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402 (after the cache dir)

OUT_DIR = Path(__file__).resolve().parent / 'out'
DOCS_PATH = Path(__file__).resolve().parents[1] / 'docs' / 'experiments.md'
DEG = math.pi / 180.0
SQUARE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


@functools.lru_cache(maxsize=None)
def os4():
    """(params, design) of the OS4 set, computed once per process."""
    from quad_plant.core.params import os4_params
    from quad_control.core.design import cached_design
    p = os4_params()
    return p, cached_design(p)


# ------------------------------------------------------------------ the world flown in
@dataclass(frozen=True)
class World:
    """The world an experiment's flights fly in (issue 11): the paper's (no wind, the
    controllers read the exact state) or one with wind, turbulence, the default sensor models
    and the state estimator between them and the layers -- the same models plant_sim and the
    state_estimator node run (quad_plant.core.environment).

    Attributes:
        name: what the tables call it.
        turbulence: MIL-F-8785C category ('none', 'light', 'moderate', 'severe').
        wind_speed_m_s, wind_direction_deg: the steady wind (blowing FROM, clockwise from
            north).
        seed: seed of the turbulence and of the sensor noise (each flight: the same seed).
    """

    name: str
    turbulence: str = 'none'
    wind_speed_m_s: float = 0.0
    wind_direction_deg: float = 0.0
    seed: int = 1

    def runner_kwargs(self) -> Dict[str, Any]:
        """BatchRunner keywords of one flight: a fresh wind field, sensor suite and filter."""
        from quad_navigation.core.estimator import EstimatorConfig, StateEstimator
        from quad_plant.core.sensors import SensorSuiteConfig
        from quad_plant.core.wind import WindConfig
        sensors = SensorSuiteConfig(seed=self.seed)
        wind = WindConfig(speed_m_s=self.wind_speed_m_s, direction_deg=self.wind_direction_deg,
                          turbulence=self.turbulence, seed=self.seed)
        return {'wind': None if wind.is_calm else wind, 'sensors': sensors,
                'estimator': StateEstimator(EstimatorConfig.from_sensors(sensors))}


#: calm air, the default sensors and the estimator: what the sensors and the filter alone cost
SENSORS_CALM = World('calm air, default sensors, estimator')
#: light turbulence (MIL-F-8785C, W20 = 15 kt) with the default sensors and the estimator
LIGHT_TURBULENCE = World('light turbulence, default sensors, estimator', turbulence='light')
_WORLD: Optional[World] = None


def world_kwargs() -> Dict[str, Any]:
    """The MissionRunner/BatchRunner keywords of the world being flown ({} for the paper's)."""
    return {} if _WORLD is None else _WORLD.runner_kwargs()


class in_world:
    """``with in_world(LIGHT_TURBULENCE): e1.run()``: the experiments' flights fly in that world
    (when the world changes, their per-process flight caches are emptied on the way in and out,
    so a clean flight is never served as a realistic one or the other way round)."""

    def __init__(self, world: Optional[World]) -> None:
        self.world = world

    @staticmethod
    def _clear_flight_caches() -> None:
        for name, mod in list(sys.modules.items()):
            if not name.startswith('experiments.') or mod is None:
                continue
            for obj in vars(mod).values():
                if callable(getattr(obj, 'cache_clear', None)) and obj is not os4:
                    obj.cache_clear()

    def __enter__(self) -> Optional[World]:
        global _WORLD
        self.before, _WORLD = _WORLD, self.world
        if self.world != self.before:
            self._clear_flight_caches()
        return self.world

    def __exit__(self, *exc) -> None:
        global _WORLD
        _WORLD = self.before
        if self.world != self.before:
            self._clear_flight_caches()


@dataclass
class Check:
    """One acceptance criterion: name, criterion text, measured text, passed."""

    name: str
    criterion: str
    measured: str
    passed: bool


@dataclass
class ExperimentResult:
    """What run() returns: metrics (table rows), checks, and the raw logs for the figures."""

    name: str
    columns: List[str]
    rows: List[List[Any]]
    checks: List[Check]
    data: Dict[str, Any] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)
    tables: List[Any] = field(default_factory=list)   # further (title, columns, rows)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def failed(self) -> List[Check]:
        return [c for c in self.checks if not c.passed]


#: Values smaller than this are printed as "< 1e-05": they are round-off (a y excursion of a
#: pure x manoeuvre), and printing them would tie the generated docs to the floating-point
#: details of one machine.
ROUND_OFF = 1e-5


def fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return str(v)
        if v != 0.0 and abs(v) < ROUND_OFF:
            return f'< {ROUND_OFF:.0e}'
        return f'{v:.3g}' if abs(v) < 1e-2 and v != 0.0 else f'{v:.2f}'
    if isinstance(v, (np.bool_, bool)):
        return str(bool(v))
    return str(v)


def _cell(v: Any) -> str:
    return fmt(v).replace('|', '\\|')


def _table(columns, rows) -> List[str]:
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for r in rows:
        lines.append('| ' + ' | '.join(_cell(v) for v in r) + ' |')
    return lines


def markdown(res: ExperimentResult) -> str:
    lines = [f'### {res.name}', ''] + _table(res.columns, res.rows)
    for title, columns, rows in res.tables:
        lines += ['', f'{title}', ''] + _table(columns, rows)
    if not res.checks:
        lines += ['', '(no acceptance checks: a report)']
    else:
        lines += ['', '| check | criterion | measured | result |', '|---|---|---|---|']
    for c in res.checks:
        lines.append(f'| {_cell(c.name)} | {_cell(c.criterion)} | {_cell(c.measured)} | '
                     f'{"PASS" if c.passed else "**FAIL**"} |')
    if res.notes:
        lines.append('')
        lines += [f'- {n}' for n in res.notes]
    return '\n'.join(lines) + '\n'


def _jsonable(v: Any) -> Any:
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def save_figures(name: str, figures: Dict[str, Any]) -> Path:
    """Write the figures as experiments/out/<name>/<figure>.png and close them."""
    import matplotlib.pyplot as plt
    out = OUT_DIR / name
    out.mkdir(parents=True, exist_ok=True)
    for fname, fig in figures.items():
        fig.savefig(out / f'{fname}.png', dpi=110, bbox_inches='tight')
        plt.close(fig)
    return out


def write_outputs(res: ExperimentResult, figures: Dict[str, Any]) -> int:
    """Write figures (name -> matplotlib Figure), metrics.md/json; print; return exit code."""
    out = save_figures(res.name, figures)
    md = markdown(res)
    (out / 'metrics.md').write_text(md)
    js = {'name': res.name, 'columns': res.columns,
          'rows': [[_jsonable(v) for v in r] for r in res.rows],
          'tables': [{'title': t, 'columns': c, 'rows': [[_jsonable(v) for v in r] for r in rr]}
                     for t, c, rr in res.tables],
          'checks': [{'name': c.name, 'criterion': c.criterion, 'measured': c.measured,
                      'passed': bool(c.passed)} for c in res.checks],
          'notes': res.notes, 'passed': bool(res.passed)}
    (out / 'metrics.json').write_text(json.dumps(js, indent=2))
    print(md)
    print(f'figures and tables in {out}')
    if not res.passed:
        print('ACCEPTANCE FAILED: ' + ', '.join(c.name for c in res.failed()))
        return 1
    return 0


def experiment_main(run, figures) -> int:
    """main() of an experiment or table module: run() it, write its figures(res) and tables
    (:func:`write_outputs`); the exit code (1 if an acceptance check fails)."""
    res = run()
    return write_outputs(res, figures(res))


def figure(nrows: int = 1, ncols: int = 1, **kw):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt.subplots(nrows, ncols, **kw)


def figure3d(ncols: int = 1, figsize=(10, 8)):
    """A figure with ncols 3D axes side by side."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=figsize)
    axs = [fig.add_subplot(1, ncols, i + 1, projection='3d') for i in range(ncols)]
    return fig, axs


def legend_outside(ax, **kw) -> None:
    """Legend to the right of the axes, so it never covers data."""
    kw.setdefault('fontsize', 8)
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def finish(fig, title: str) -> None:
    """Title naming the paper's figure, and a layout that keeps outside legends on the page."""
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()


# ------------------------------------------------------------------ progress
def progress_bar(total: float, desc: str, unit: str = 's'):
    """A tqdm bar on stderr (hidden when stderr is not a terminal, e.g. under pytest)."""
    from tqdm import tqdm
    return tqdm(total=round(total, 2), desc=desc, unit=unit, leave=False, disable=None,
                file=sys.stderr, bar_format='{l_bar}{bar}| {n:.0f}/{total:.0f} sim-s '
                '[{elapsed}<{remaining}]')


def run_mission(m, t_end_s: float, desc: str, chunk_s: float = 1.0) -> None:
    """Advance a MissionRunner to t_end_s in chunks with a progress bar (same result as one
    run_until: the runner steps whole 10 ms navigation ticks either way)."""
    t_start = m.t_s
    with progress_bar(max(t_end_s - t_start, 0.0), desc) as bar:
        while m.t_s < t_end_s - 1e-9:
            m.run_until(min(m.t_s + chunk_s, t_end_s))
            bar.update(round(m.t_s - t_start, 2) - bar.n)


def electrical_energy_j(blog) -> np.ndarray:
    """(N,) electrical energy drawn by the four motors since the start [J] (plant counter)."""
    return np.sum(blog.state[:, 17:21], axis=1)


# ------------------------------------------------------------------ generated docs
def _block_marks(name: str):
    return (f'<!-- BEGIN GENERATED {name}: `python -m experiments all` writes this block -->',
            f'<!-- END GENERATED {name} -->')


def docs_fragment(res: ExperimentResult) -> str:
    """The markdown that docs/experiments.md holds for this result (between the marks)."""
    return markdown(res)


def read_docs_block(name: str, path: Path = DOCS_PATH) -> Optional[str]:
    """The generated block `name` of docs/experiments.md (None if the marks are missing)."""
    begin, end = _block_marks(name)
    text = path.read_text()
    m = re.search(re.escape(begin) + r'\n(.*?)' + re.escape(end), text, re.S)
    return None if m is None else m.group(1)


def update_docs(results: Sequence[ExperimentResult], path: Path = DOCS_PATH) -> List[str]:
    """Rewrite the generated blocks of docs/experiments.md from these results.

    Returns:
        names of the blocks whose content changed.

    Raises:
        KeyError: a result has no block (the marks must be placed in the docs by hand once).
    """
    text = path.read_text()
    changed = []
    for res in results:
        begin, end = _block_marks(res.name)
        pat = re.compile(re.escape(begin) + r'\n(.*?)' + re.escape(end), re.S)
        m = pat.search(text)
        if m is None:
            raise KeyError(f'{path} has no generated block for {res.name}: add the lines\n'
                           f'{begin}\n{end}')
        new = docs_fragment(res)
        if m.group(1) != new:
            changed.append(res.name)
            text = text[:m.start(1)] + new + text[m.end(1):]
    path.write_text(text)
    return changed


# ------------------------------------------------------------------ metrics
def window(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return (t >= t0 - 1e-9) & (t <= t1 + 1e-9)


def tilt_cmd_deg(blog) -> np.ndarray:
    """(N, 2) commanded tilt seen by the angle layer [deg] (roll, pitch refs); the norm equals
    the norm of the world-frame (u_x, u_y) because the yaw rotation preserves it."""
    return np.degrees(blog.attitude_ref_rad[:, :2])


def energy_deg2_s(t: np.ndarray, u_deg: np.ndarray) -> float:
    """E_u = integral of (u_x^2 + u_y^2) dt [deg^2 s] (MODEL_SPEC 9.3)."""
    return float(np.trapezoid(np.sum(u_deg ** 2, axis=1), t))


def saturated_fraction(u_deg: np.ndarray, limit_deg: float = TILT_LIMIT_DEG) -> np.ndarray:
    """(N,) bool: a tilt command is at the clamp."""
    return np.max(np.abs(u_deg), axis=1) >= limit_deg - 1e-6


def min_distance(points: np.ndarray, target: Sequence[float]) -> float:
    return float(np.min(np.linalg.norm(points - np.asarray(target)[None, :], axis=1)))


def settle_time(t: np.ndarray, err: np.ndarray, tol: float, t0: float) -> float:
    """First time after t0 from which |err| stays below tol, minus t0 (nan if never)."""
    i = t >= t0 - 1e-9
    tt, ee = t[i], np.abs(err[i])
    bad = np.where(ee > tol)[0]
    if bad.size == 0:
        return 0.0
    if bad[-1] == ee.size - 1:
        return math.nan
    return float(tt[bad[-1] + 1] - t0)


def lqt_tracking_error(m, t0: float) -> np.ndarray:
    """(N, 2) xy position minus the LQT reference over the LQT part of a planned mission: the
    log samples from the mission start t0 to the handover to position hold, each against the
    reference sample of its LQT step (m: a MissionRunner flown by e2_search_pattern.fly)."""
    b = m.runner.log()
    plan = m.missions[0][1]
    j = window(b.t_s, t0, t0 + plan.handover_s)
    ref = plan.lqt.reference
    k = np.clip(np.round((b.t_s[j] - t0) / plan.lqt.ts_s).astype(int), 0, ref.shape[0] - 1)
    return b.position_m[j, :2] - ref[k]


def loop_metrics(blog, nlog, t_flip: float, home: Sequence[float]) -> Dict[str, float]:
    """Flip metrics: loop angles, extremes, recovery time (within 0.2 m of home)."""
    t = blog.t_s
    wy = blog.state[:, 11]
    spin = [e[0] for e in nlog.events if e[2] == 'SPIN_STARTED']
    lev = [e[0] for e in nlog.events if e[2] in ('LEVELED',)]
    cs = [e[0] for e in nlog.events if e[1] == 'looping' and e[2] == 'STATE' and
          e[4] == 'CONTROL_ACTIVATION']
    out: Dict[str, float] = {'spin_t_s': spin[0] if spin else math.nan,
                             'leveled_t_s': lev[0] if lev else math.nan}
    if spin and lev:
        j = window(t, spin[0], lev[0])
        out['loop_deg'] = math.degrees(float(np.trapezoid(wy[j], t[j])))
    else:
        out['loop_deg'] = math.nan
    if spin and cs:
        j = window(t, spin[0], cs[0])
        out['open_loop_deg'] = math.degrees(float(np.trapezoid(wy[j], t[j])))
    else:
        out['open_loop_deg'] = math.nan
    i = t >= t_flip - 1e-9
    p = blog.position_m
    out['peak_omega_y'] = float(np.max(wy[i]))
    out['z_min'] = float(np.min(p[i, 2]))
    out['z_max'] = float(np.max(p[i, 2]))
    out['x_exc'] = float(np.max(np.abs(p[i, 0] - home[0])))
    out['y_exc'] = float(np.max(np.abs(p[i, 1] - home[1])))
    d = np.linalg.norm(p - np.asarray(home)[None, :], axis=1)
    out['recovery_s'] = settle_time(t, d, 0.2, t_flip)
    out['pitch_at_activation_deg'] = (float(np.degrees(np.interp(cs[0], t, blog.euler_rad[:, 1])))
                                      if cs else math.nan)
    return out
