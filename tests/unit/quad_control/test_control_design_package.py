"""The design package (quad_control.core.design): its ZOH, its one step_info, its cache key.

- the position plant's ZOH (``scipy.signal.cont2discrete``, 'zoh') equals the matrix-exponential
  formula it replaced (written out here as the oracle) on the matrices the design uses;
- every reported rise time, overshoot and settling time goes through ``loops.step_info``;
- the design cache hashes the package's files (its key sees a change in any of them);
- importing the package does not import scipy or python-control (a cached start never pays
  them), and ``python -m quad_control.core.design`` is the CLI.
"""
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from quad_control.core import design as D

DESIGN_DIR = Path(D.__file__).parent
CONTROL_SRC = DESIGN_DIR.parents[1]    # quad_control/quad_control


def _zoh_expm(a, b, dt_s):
    """The former discretisation: expm of [[A dt, B dt], [0, 0]]."""
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * dt_s
    m[:n, n] = b * dt_s
    e = expm(m)
    return e[:n, :n], e[:n, n]


@pytest.mark.parametrize('which', ['os4_design', 'hummingbird_design'])
@pytest.mark.parametrize('dt_s', [0.01, 1e-3])
def test_zoh_equals_the_expm_formula_on_the_design_plants(request, which, dt_s):
    d = request.getfixturevalue(which)
    gains = [(d.angle.k_rate_pitch_v_per_rad_s, d.angle.k_angle_pitch_per_s)]
    gains += [(d.angle.k_rate_pitch_v_per_rad_s * f, d.angle.k_angle_pitch_per_s)
              for f in (0.5, 2.0)]
    for ag in gains:
        a, b = D.position_plant(d.models, ag)
        ad, bd = D.position_discrete_plant(d.models, ag, dt_s)
        ad0, bd0 = _zoh_expm(a, b, dt_s)
        assert ad.shape == (5, 5) and bd.shape == (5,)
        assert np.max(np.abs(ad - ad0)) <= 1e-12 and np.max(np.abs(bd - bd0)) <= 1e-12


def test_the_reported_metrics_have_one_step_info():
    calls = {p.relative_to(CONTROL_SRC).as_posix()
             for p in CONTROL_SRC.rglob('*.py') if 'control.step_info(' in p.read_text()}
    assert calls == {'core/design/loops.py'}


def test_step_info_takes_a_transfer_function_or_a_state_space():
    num, den = D.angle_closed_loop_tf(30.0, 0.05, 0.2, 5.0, 1.0)
    a, b, c = D.angle_closed_loop(30.0, 0.05, 0.2, 5.0, 1.0)
    tf, ss = D.step_info((num, den), 5.0), D.step_info((a, b, c), 5.0)
    assert tf.rise_time_s == pytest.approx(ss.rise_time_s, abs=1e-3)
    assert tf.overshoot_pct == pytest.approx(ss.overshoot_pct, abs=1e-3)


def test_the_cache_key_reads_every_file_of_the_design_package(monkeypatch):
    from quad_control.core import design_cache
    read = []
    real = Path.read_bytes
    monkeypatch.setattr(Path, 'read_bytes', lambda self: read.append(self.resolve()) or real(self))
    monkeypatch.setattr(design_cache, '_SOURCE_DIGEST', None)
    design_cache.source_digest()
    files = {p.resolve() for p in DESIGN_DIR.glob('*.py')}
    assert {'loops.py', 'models.py', 'layers.py', 'report.py'} <= {p.name for p in files}
    assert files <= set(read)


def test_import_pays_no_scipy_and_the_cli_runs():
    probe = ('import sys, quad_control.core.design; '
             'print(sorted(m for m in ("scipy", "control") if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]'
    cli = subprocess.run([sys.executable, '-m', 'quad_control.core.design', '--help'],
                         capture_output=True, text=True, check=True).stdout
    assert 'usage: python -m quad_control.core.design' in cli and '--vehicle' in cli
