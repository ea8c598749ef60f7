"""The figure scripts (experiments/fig*.py, flip_loop.py, the experiments' figures()): every
figure has a title naming the paper figure or table it reproduces, and every axes says what it
plots with a unit. Reuses the flights the experiment tests fly (cached per process); the
figures are built, not rendered to PNG (``python -m experiments all`` does that).
"""
import re

import pytest

from experiments.__main__ import NAMES, table_modules

pytestmark = pytest.mark.slow

UNIT = re.compile(r'\[[^\]]+\]')


def test_the_command_line_knows_every_script():
    import importlib
    import pathlib
    here = pathlib.Path(importlib.import_module('experiments').__file__).parent
    scripts = sorted(p.stem for p in here.glob('*.py')
                     if re.match(r'(e\d|fig\d\d|table\d|flip|realism)', p.stem))
    assert sorted(NAMES) == scripts
    assert set(table_modules()) >= {'e1_timetable', 'e2_search_pattern', 'e3_imbalance',
                                    'e4_flip', 'fig09_altitude_leg', 'table2_limits',
                                    'table3_bryson', 'realism'}


@pytest.mark.parametrize('name', [n for n in NAMES if n.startswith(('fig', 'flip'))])
def test_figure_titles_labels_and_units(name):
    import importlib
    import matplotlib.pyplot as plt
    mod = importlib.import_module(f'experiments.{name}')
    res = mod.run() if hasattr(mod, 'run') else None
    figs = mod.figures(res)
    assert figs
    try:
        for fname, fig in figs.items():
            title = fig.get_suptitle()
            assert mod.FIGURE in title, f'{fname}: title {title!r} does not name {mod.FIGURE}'
            has_xlabel = False
            for ax in fig.axes:
                if ax.get_label() == '<colorbar>':
                    continue
                is3d = ax.name == '3d'
                labels = [ax.get_xlabel(), ax.get_ylabel()] + ([ax.get_zlabel()] if is3d else [])
                for lab in labels:
                    if lab:
                        assert UNIT.search(lab), f'{fname}: label {lab!r} has no [unit]'
                if is3d:
                    assert sum(bool(lab) for lab in labels) >= 2, f'{fname}: 3D axes {labels}'
                else:
                    assert ax.get_ylabel(), f'{fname}: an axes has no y label'
                has_xlabel |= bool(ax.get_xlabel())
                assert ax.get_legend() is not None or is3d or fig.legends, \
                    f'{fname}: an axes has no legend'
            assert has_xlabel, f'{fname}: no x label'
    finally:
        for fig in figs.values():
            plt.close(fig)
