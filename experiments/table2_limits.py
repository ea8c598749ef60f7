"""Paper Table 2: the limits (position 5.25 m, speed 2 m/s, tilt 8 deg) against what the E2
runs plan and fly. The position limit is read as the workspace |x|, |y| <= 5.25 m ([PROP],
MODEL_SPEC 8.4); the planner enforces it when asked (prepare_mission(workspace_limit_m)), as
in the "LQT + plan, Table 2 workspace" run. The bound itself is asserted in E2 (check T2a).

Run:  .venv/bin/python -m experiments table2_limits
"""
from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.common import ExperimentResult, experiment_main  # noqa: E402
from quad_msgs_tools.core.limits import TILT_LIMIT_DEG  # noqa: E402

NAME = 'table2_limits'
FIGURE = 'Table 2'


def run() -> ExperimentResult:
    from experiments import e2_search_pattern as e2
    fl = e2.flights()
    mets = {v: e2.metrics(*fl[v]) for v in e2.ALL_VARIANTS}
    cols = ['limit', 'Table 2'] + [f'{e2.LABELS[v]}' for v in e2.ALL_VARIANTS]
    rows = [
        ['position: reference max |x|, |y| [m]', e2.WORKSPACE_LIMIT_M]
        + ['(steps to the waypoints)' if v == 'POS' else mets[v]['ref_abs_max']
           for v in e2.ALL_VARIANTS],
        ['position: flown max |x|, |y| [m]', e2.WORKSPACE_LIMIT_M]
        + [mets[v]['pos_abs_max'] for v in e2.ALL_VARIANTS],
        ['speed: reference peak [m/s]', e2.SPEED_LIMIT_M_S]
        + ['' if v == 'POS' else mets[v]['ref_speed_max'] for v in e2.ALL_VARIANTS],
        ['speed: flown peak [m/s]', e2.SPEED_LIMIT_M_S]
        + [mets[v]['v_peak'] for v in e2.ALL_VARIANTS],
        ['tilt: peak commanded |u| [deg] (clamped)', TILT_LIMIT_DEG]
        + [mets[v]['u_abs_max'] for v in e2.ALL_VARIANTS],
        ['tilt: time at the clamp [%]', '']
        + [mets[v]['sat_pct'] for v in e2.ALL_VARIANTS],
    ]
    notes = ['The speed limit is met by the planner\'s time scaling (v_max = 2 m/s) for the '
             'plans, and by the LQT* reference by construction (2 m/s legs); the flown peak '
             'of POS is not limited by anything but the 8 deg clamp.',
             'Uniform time scaling cannot bring a plan into the workspace (it changes the '
             'timing, not the path): the planner inserts chord midpoints instead and refuses '
             'the mission with the reason if 6 rounds are not enough.']
    return ExperimentResult(NAME, cols, rows, [], data={'metrics': mets}, notes=notes)


def figures(res=None):
    return {}


def main() -> int:
    return experiment_main(run, figures)


if __name__ == '__main__':
    sys.exit(main())
