"""Paper Fig. 11: y(t) of the square search pattern (E2) for the three variants (plus the
plan inside the Table 2 workspace). Run: .venv/bin/python -m experiments fig11_y
"""
from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.plots import e2_axis_figure, save_main  # noqa: E402

NAME = 'fig11_y'
TITLE = ('Fig. 11: y(t) on the square search pattern (E2) -- POS, LQT*, LQT + plan')
FIGURE = 'Fig. 11'


def figures(res=None):
    return {NAME: e2_axis_figure(1, TITLE)}


def main() -> int:
    return save_main('e2_search_pattern', figures())


if __name__ == '__main__':
    sys.exit(main())
