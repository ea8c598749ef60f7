"""Paper Fig. 12: the xy plane of the square search pattern (E2), the three variants, the
plans and the Table 2 workspace limit. Run: .venv/bin/python -m experiments fig12_xy
"""
from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ''):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from experiments.plots import e2_xy_figure, save_main  # noqa: E402

NAME = 'fig12_xy'
TITLE = ('Fig. 12: xy paths on the square search pattern (E2) with the Table 2 workspace')
FIGURE = 'Fig. 12'


def figures(res=None):
    return {NAME: e2_xy_figure(TITLE)}


def main() -> int:
    return save_main('e2_search_pattern', figures())


if __name__ == '__main__':
    sys.exit(main())
