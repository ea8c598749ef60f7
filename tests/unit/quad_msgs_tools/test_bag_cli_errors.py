"""Damaged, truncated and non-bag paths: one ``ERROR: ...`` line and a non-zero exit, never a
traceback, for info/metrics/plot/export (and recover where it applies)."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from quad_msgs_tools.bag.cli import run
from quad_msgs_tools.bag.synth import SyntheticBag

COMMANDS = ['info', 'metrics', 'plot', 'export']


def _good(path, storage):
    with SyntheticBag(path, storage=storage) as b:
        b.string('mode', 0, 'POSITION')
        for k in range(2000):
            b.odom(k * 10_000_000, (0.01 * k, 0.0, 5.0))
            b.pose('position_ref', k * 10_000_000, (0.0, 0.0, 5.0))
            if k % 100 == 99:
                b.writer.flush()
    return path


def _storage_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _truncate(bag):
    f = _storage_file(bag)
    data = f.read_bytes()
    f.write_bytes(data[:len(data) // 2])


def _garble(bag):
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    n = len(data)
    rng = np.random.default_rng(7)
    data[n // 4: 3 * n // 4] = rng.integers(0, 256, 3 * n // 4 - n // 4, dtype=np.uint8).tobytes()
    f.write_bytes(bytes(data))


def _empty_file(bag):
    _storage_file(bag).write_bytes(b'')


def _bad_metadata(bag):
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [not, a, mapping\n')


def _no_metadata(bag):
    (bag / 'metadata.yaml').unlink()


DAMAGE = {'truncated': _truncate, 'garbled': _garble, 'empty_file': _empty_file,
          'bad_metadata': _bad_metadata, 'unclosed': _no_metadata}


@pytest.fixture(scope='module')
def good_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('good')
    return {s: _good(root / s, s) for s in ('mcap', 'sqlite3')}


def _check_error(capsys, argv):
    code = run(argv)
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert code != 0, f'{argv} exited 0'
    assert len(lines) == 1 and lines[0].startswith('ERROR: '), err
    assert 'Traceback' not in err
    return lines[0]


@pytest.mark.parametrize('damage', sorted(DAMAGE))
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_damaged_bag_gives_one_error_line(tmp_path, capsys, good_bags, storage, damage):
    bag = tmp_path / 'bag'
    shutil.copytree(good_bags[storage], bag)
    DAMAGE[damage](bag)
    for cmd in COMMANDS:
        line = _check_error(capsys, ['-q', cmd, str(bag)] + (
            ['-o', str(tmp_path / f'out_{cmd}')] if cmd in ('plot', 'export') else []))
        assert str(bag) in line
        if damage == 'unclosed':
            assert 'quad-bag recover' in line


@pytest.mark.parametrize('kind', ['missing', 'plain_file', 'empty_dir', 'random_dir'])
def test_not_a_bag(tmp_path, capsys, kind):
    path = tmp_path / kind
    if kind == 'plain_file':
        path.write_text('hello\n')
    elif kind == 'empty_dir':
        path.mkdir()
    elif kind == 'random_dir':
        path.mkdir()
        (path / 'notes.txt').write_text('x')
    for cmd in COMMANDS + ['recover']:
        _check_error(capsys, ['-q', cmd, str(path)])


def test_recover_repairs_truncated_closed_bag(tmp_path, capsys, good_bags):
    bag = tmp_path / 'bag'
    shutil.copytree(good_bags['mcap'], bag)
    _truncate(bag)
    _check_error(capsys, ['-q', 'recover', str(bag)])  # metadata.yaml present: refuses
    assert run(['-q', 'recover', '--force', str(bag)]) == 0
    assert run(['-q', 'info', str(bag)]) == 0


def test_console_entry_point_no_traceback(tmp_path, good_bags):
    """The real process: exit code 1 and a single ERROR line on stderr."""
    bag = tmp_path / 'bag'
    shutil.copytree(good_bags['mcap'], bag)
    _truncate(bag)
    for cmd in ('metrics', 'info'):
        p = subprocess.run([sys.executable, '-m', 'quad_msgs_tools.bag.cli', '-q', cmd, str(bag)],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 1, p
        assert p.stderr.strip().count('\n') == 0 and p.stderr.startswith('ERROR: '), p.stderr
