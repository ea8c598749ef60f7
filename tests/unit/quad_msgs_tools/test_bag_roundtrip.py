"""BagWriter write -> read back (rosbags Reader), both storages; crash + recover without ROS."""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap

import pytest
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from quad_msgs_tools.bag.common import BagError, JOURNAL_NAME
from quad_msgs_tools.bag.recover import recover_bag, salvage_mcap
from quad_msgs_tools.bag.synth import SyntheticBag

STORAGES = ['mcap', 'sqlite3']


def _write_flight(path: Path, storage: str, n: int = 300) -> dict[str, list[tuple[int, bytes]]]:
    with SyntheticBag(path, storage=storage) as bag:
        bag.string('mode', 1_000, 'POSITION')
        for k in range(n):
            t = 1_000_000_000 + k * 10_000_000
            bag.odom(t, (0.01 * k, -0.5, 5.0), rpy=(0.0, 0.01, 0.1 * k))
            bag.joints('motor_cmd', t + 1, [6.0 + 0.001 * k, 6.0, 6.0, 6.0])
        bag.path('waypoints', 1_500_000_000, [(0, 0, 5), (5, 0, 5), (5, 5, 5)])
        bag.diagnostics(2_000_000_000, '/quad/plant', {'energy_j': 12.5})
        return bag.raw


def _read_back(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(path) as r:
        for conn, t, data in r.messages():
            out.setdefault(conn.topic, []).append((t, bytes(data)))
    return out


@pytest.mark.parametrize('storage', STORAGES)
def test_roundtrip_byte_identical(tmp_path, storage):
    bag = tmp_path / 'flight'
    written = _write_flight(bag, storage)
    assert (bag / 'metadata.yaml').exists()
    assert not (bag / JOURNAL_NAME).exists(), 'a clean close removes the journal'
    read = _read_back(bag)
    assert set(read) == set(written)
    for topic in written:
        assert sorted(read[topic]) == sorted(written[topic]), topic
    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())
    meta = meta['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == storage
    assert meta['version'] == 9
    with Reader(bag) as r:
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert qos['/quad/mode'][0].durability == QosDurability.TRANSIENT_LOCAL
    assert qos['/quad/odom'][0].durability == QosDurability.VOLATILE


def test_writer_refuses_existing_path(tmp_path):
    (tmp_path / 'x').mkdir()
    with pytest.raises(BagError, match='exists'):
        SyntheticBag(tmp_path / 'x')


CRASHER = textwrap.dedent('''
    import os, signal, sys
    from quad_msgs_tools.bag.synth import SyntheticBag
    bag = SyntheticBag(sys.argv[1], storage=sys.argv[2], fsync=True)
    for k in range(400):
        bag.odom(1_000_000_000 + k * 10_000_000, (k, 0.0, 0.0))
        if k == 299:
            bag.writer.flush()
    os.kill(os.getpid(), signal.SIGKILL)  # 100 messages written after the last flush
''')


@pytest.mark.parametrize('storage', STORAGES)
def test_sigkill_then_recover(tmp_path, storage):
    bag = tmp_path / 'crash'
    proc = subprocess.run([sys.executable, '-c', CRASHER, str(bag), storage],
                          capture_output=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    journal = [json.loads(x) for x in (bag / JOURNAL_NAME).read_text().splitlines()]
    assert journal[-1]['kind'] == 'flush' and journal[-1]['count'] == 300
    rep = recover_bag(bag)
    assert rep.messages == 300, rep.lines()
    assert rep.journal_count == 300
    read = _read_back(bag)['/quad/odom']
    assert [t for t, _ in read] == [1_000_000_000 + k * 10_000_000 for k in range(300)]
    assert not (bag / JOURNAL_NAME).exists()
    assert rep.backup is not None and rep.backup.exists()
    with pytest.raises(BagError, match='already closed'):
        recover_bag(bag)


def test_recover_truncated_mcap_at_every_cut_is_a_prefix(tmp_path):
    """Cutting a flushed MCAP anywhere yields a prefix of the messages, never an exception."""
    bag = tmp_path / 'full'
    with SyntheticBag(bag) as b:
        for k in range(120):
            b.odom(k * 10_000_000, (k, 0.0, 0.0))
            if k % 20 == 19:
                b.writer.flush()  # 6 chunks
    data = next(bag.glob('*.mcap')).read_bytes()
    full = [t for _, t, _ in salvage_mcap(next(bag.glob('*.mcap'))).messages]
    assert len(full) == 120
    prev = -1
    for cut in range(8, len(data), max(1, len(data) // 97)):
        f = tmp_path / 'cut.mcap'
        f.write_bytes(data[:cut])
        got = [t for _, t, _ in salvage_mcap(f).messages]
        assert got == full[:len(got)]
        assert len(got) >= prev  # longer files never recover less
        prev = len(got)


def test_recover_refuses_non_bag(tmp_path):
    with pytest.raises(BagError):
        recover_bag(tmp_path / 'missing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap or .db3'):
        recover_bag(tmp_path / 'empty')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk.mcap').write_bytes(os.urandom(1000))
    with pytest.raises(BagError, match='not an MCAP'):
        recover_bag(junk)
