"""Paper Fig. 14: the y control signal u_y (commanded tilt) of the three E2 variants, with the
Table 2 clamp. Run: .venv/bin/python -m experiments fig14_uy
"""
from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.plots import e2_control_figure, save_main  # noqa: E402

NAME = 'fig14_uy'
TITLE = ('Fig. 14: control signal u_y (minus the commanded roll) on the square search '
         'pattern (E2)')
FIGURE = 'Fig. 14'


def figures(res=None):
    return {NAME: e2_control_figure(1, TITLE)}


def main() -> int:
    return save_main('e2_search_pattern', figures())


if __name__ == '__main__':
    sys.exit(main())
