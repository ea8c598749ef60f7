"""Shared pieces of the paper's experiments (E1-E4): set-up, metrics, checks, output files.

Every experiment module has ``run(...) -> ExperimentResult`` (pure computation, used by the
tests) and ``main()`` (writes ``experiments/out/<name>/`` : PNG figures, ``metrics.md``,
``metrics.json``; prints the table; exit status 1 if an acceptance check fails).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import functools
import json
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Sequence

import numpy as np

os.environ.setdefault('NUMBA_CACHE_DIR', str(Path(__file__).resolve().parents[1] / '.venv'
                                             / 'numba_cache'))

OUT_DIR = Path(__file__).resolve().parent / 'out'
DEG = math.pi / 180.0
TILT_LIMIT_DEG = 8.0
SQUARE = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])


@functools.lru_cache(maxsize=None)
def os4():
    """(params, design) of the OS4 set, computed once per process."""
    from quad_plant.core.params import os4_params
    from quad_control.core.design import cached_design
    p = os4_params()
    return p, cached_design(p)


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

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def failed(self) -> List[Check]:
        return [c for c in self.checks if not c.passed]


def fmt(v: Any) -> str:
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f'{v:.3g}' if abs(v) < 1e-2 and v != 0.0 else f'{v:.2f}'
    return str(v)


def _cell(v: Any) -> str:
    return fmt(v).replace('|', '\\|')


def markdown(res: ExperimentResult) -> str:
    lines = [f'### {res.name}', '', '| ' + ' | '.join(res.columns) + ' |',
             '|' + '---|' * len(res.columns)]
    for r in res.rows:
        lines.append('| ' + ' | '.join(_cell(v) for v in r) + ' |')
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


def write_outputs(res: ExperimentResult, figures: Dict[str, Any]) -> int:
    """Write figures (name -> matplotlib Figure), metrics.md/json; print; return exit code."""
    out = OUT_DIR / res.name
    out.mkdir(parents=True, exist_ok=True)
    for name, fig in figures.items():
        fig.savefig(out / f'{name}.png', dpi=110)
    md = markdown(res)
    (out / 'metrics.md').write_text(md)
    js = {'name': res.name, 'columns': res.columns,
          'rows': [[_jsonable(v) for v in r] for r in res.rows],
          'checks': [{'name': c.name, 'criterion': c.criterion, 'measured': c.measured,
                      'passed': c.passed} for c in res.checks],
          'notes': res.notes, 'passed': res.passed}
    (out / 'metrics.json').write_text(json.dumps(js, indent=2))
    print(md)
    print(f'figures and tables in {out}')
    if not res.passed:
        print('ACCEPTANCE FAILED: ' + ', '.join(c.name for c in res.failed()))
        return 1
    return 0


def figure(nrows: int = 1, ncols: int = 1, **kw):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt.subplots(nrows, ncols, **kw)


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
