"""Turn what a killed recorder left on disk into a valid rosbag2 bag again (no rclpy).

What is on disk after a SIGKILL (see ``record.BagWriter``):

- MCAP: the header and every chunk closed by the last flush(es), as complete records, then maybe
  a partial record; no summary, no footer, no metadata.yaml. ``salvage_mcap`` scans the records
  in order, keeps every complete chunk (schemas, channels, messages) and stops at the first
  incomplete or invalid record.
- sqlite3: the database with every committed transaction (sqlite rolls back the hot journal of
  the one in progress when the file is opened), no metadata.yaml.

``recover_bag`` reads the salvaged connections and messages and writes them again with rosbags'
Writer into a fresh bag (summary, footer, metadata.yaml), then swaps it in place: the damaged
storage file is kept as ``<file>.damaged`` unless ``keep_damaged=False``. The journal (if any)
supplies the QoS, definitions and hashes of connections and the count at the last flush, so the
report says how much was lost.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
import shutil
import sqlite3
import struct
import zlib
from typing import Iterator

from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos

from quad_msgs_tools.bag.common import BagError, JOURNAL_NAME, Progress, storage_file
from quad_msgs_tools.bag.record import BAG_VERSION, jazzy_typestore

MCAP_MAGIC = b'\x89MCAP0\r\n'
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')


@dataclass
class SalvagedConnection:
    """One topic found on disk."""

    id: int
    topic: str
    msgtype: str
    qos: list[Qos]
    msgdef: str
    msgdef_format: str = 'ros2msg'
    digest: str = ''


@dataclass
class Salvage:
    """Everything readable from a damaged bag: connections and (conn id, t_ns, bytes) messages."""

    storage: str
    file: Path
    connections: dict[int, SalvagedConnection] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    bytes_used: int = 0
    bytes_total: int = 0
    stop_reason: str = ''


@dataclass
class RecoverReport:
    """What ``recover_bag`` did."""

    bag: Path
    storage: str
    messages: int
    topics: int
    start_ns: int | None
    end_ns: int | None
    journal_count: int | None
    journal_t_max_ns: int | None
    stop_reason: str
    backup: Path | None

    def lines(self) -> list[str]:
        dur = ((self.end_ns - self.start_ns) * 1e-9
               if self.start_ns is not None and self.end_ns is not None else 0.0)
        out = [f'recovered {self.bag} ({self.storage}): {self.messages} messages on '
               f'{self.topics} topics, {dur:.3f} s']
        if self.journal_count is not None:
            out.append(f'journal: {self.journal_count} messages at the last flush')
        if self.stop_reason:
            out.append(f'scan stopped: {self.stop_reason}')
        if self.backup is not None:
            out.append(f'damaged file kept as {self.backup}')
        return out


# -- journal --------------------------------------------------------------------------------

def read_journal(bag: Path) -> dict:
    """Parse the sidecar journal (tolerates a torn last line). Empty dict if there is none."""
    path = bag / JOURNAL_NAME
    if not path.exists():
        return {}
    out: dict = {'connections': {}, 'flushes': []}
    for line in path.read_text(encoding='utf8', errors='replace').splitlines():
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line torn by the kill
        kind = obj.get('kind')
        if kind == 'header':
            out['header'] = obj
        elif kind == 'connection':
            out['connections'][int(obj['id'])] = obj
        elif kind == 'flush':
            out['flushes'].append(obj)
    return out


# -- MCAP -----------------------------------------------------------------------------------

def _str(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    if pos + n > len(buf):
        raise ValueError('string past end of record')
    return bytes(buf[pos:pos + n]).decode(), pos + n


def _parse_records(buf: memoryview, salvage: Salvage, schemas: dict[int, tuple[str, str, str]],
                   channels: dict[int, tuple[int, str, dict]]) -> None:
    """Parse schema/channel/message records of a byte run (chunk content or top level)."""
    pos = 0
    n = len(buf)
    while pos + 9 <= n:
        op = buf[pos]
        (length,) = _U64.unpack_from(buf, pos + 1)
        start = pos + 9
        end = start + length
        if end > n:
            raise ValueError('record past end of chunk')
        rec = buf[start:end]
        if op == 0x03:
            (sid,) = _U16.unpack_from(rec, 0)
            name, p = _str(rec, 2)
            enc, p = _str(rec, p)
            data, p = _str(rec, p)
            schemas[sid] = (name, enc, data)
        elif op == 0x04:
            (cid,) = _U16.unpack_from(rec, 0)
            (sid,) = _U16.unpack_from(rec, 2)
            topic, p = _str(rec, 4)
            _enc, p = _str(rec, p)
            (mlen,) = _U32.unpack_from(rec, p)
            p += 4
            meta: dict[str, str] = {}
            mend = p + mlen
            while p < mend:
                k, p = _str(rec, p)
                v, p = _str(rec, p)
                meta[k] = v
            channels[cid] = (sid, topic, meta)
        elif op == 0x05:
            (cid,) = _U16.unpack_from(rec, 0)
            (log_time,) = _U64.unpack_from(rec, 6)
            salvage.messages.append((cid, log_time, bytes(rec[22:])))
        pos = end


def salvage_mcap(file: Path) -> Salvage:
    """Read every complete record of a (possibly truncated) MCAP file.

    Raises:
        BagError: not an MCAP file.
    """
    data = memoryview(file.read_bytes())
    salvage = Salvage('mcap', file, bytes_total=len(data))
    if bytes(data[:8]) != MCAP_MAGIC:
        raise BagError(f'{file}: not an MCAP file (bad magic)')
    schemas: dict[int, tuple[str, str, str]] = {}
    channels: dict[int, tuple[int, str, dict]] = {}
    pos = 8
    n = len(data)
    while True:
        if pos + 9 > n:
            if pos != n:
                salvage.stop_reason = f'truncated record header at byte {pos}'
            else:
                salvage.stop_reason = 'end of file without footer'
            break
        op = data[pos]
        (length,) = _U64.unpack_from(data, pos + 1)
        start = pos + 9
        end = start + length
        if op == 0 or op > 0x0F:
            salvage.stop_reason = f'invalid record opcode 0x{op:02x} at byte {pos}'
            break
        if end > n:
            salvage.stop_reason = f'truncated record (opcode 0x{op:02x}) at byte {pos}'
            break
        rec = data[start:end]
        if op == 0x02:  # footer: the file was complete
            salvage.stop_reason = ''
            pos = end
            break
        n_msgs = len(salvage.messages)
        try:
            if op == 0x06:
                (crc,) = _U32.unpack_from(rec, 24)
                p = 8 + 8 + 8 + 4
                compression, p = _str(rec, p)
                (clen,) = _U64.unpack_from(rec, p)
                p += 8
                body = rec[p:p + clen]
                if len(body) != clen:
                    raise ValueError('chunk body past end of record')
                if compression == 'zstd':
                    try:
                        from compression import zstd  # type: ignore[import-not-found]
                    except ImportError:
                        from backports import zstd  # type: ignore[no-redef]
                    body = memoryview(zstd.decompress(bytes(body)))
                elif compression == 'lz4':
                    import lz4.frame  # type: ignore[import-not-found]
                    body = memoryview(lz4.frame.decompress(bytes(body)))
                elif compression:
                    raise ValueError(f'unsupported chunk compression {compression!r}')
                if crc and zlib.crc32(body) != crc:
                    raise ValueError('chunk checksum mismatch')
                _parse_records(body, salvage, schemas, channels)
            elif op in (0x03, 0x04, 0x05):
                _parse_records(data[pos:end], salvage, schemas, channels)
        except (ValueError, struct.error, UnicodeDecodeError) as exc:
            del salvage.messages[n_msgs:]  # drop a chunk that does not parse completely
            salvage.stop_reason = f'invalid record (opcode 0x{op:02x}) at byte {pos}: {exc}'
            break
        pos = end
    salvage.bytes_used = pos
    for cid, (sid, topic, meta) in channels.items():
        name, enc, msgdef = schemas.get(sid, ('', '', ''))
        qos_text = meta.get('offered_qos_profiles', '')
        try:
            qos = parse_qos(qos_text) if qos_text else []
        except Exception:  # noqa: BLE001 - a bad QoS string must not stop the recovery
            qos = []
        salvage.connections[cid] = SalvagedConnection(cid, topic, name, qos, msgdef,
                                                      enc or 'ros2msg')
    return salvage


# -- sqlite3 --------------------------------------------------------------------------------

def salvage_sqlite3(file: Path) -> Salvage:
    """Read the committed topics, definitions and messages of a rosbag2 sqlite3 file.

    Raises:
        BagError: not an sqlite3 database, or not a rosbag2 one.
    """
    salvage = Salvage('sqlite3', file, bytes_total=file.stat().st_size)
    try:
        conn = sqlite3.connect(f'file:{file}', uri=True)  # read-write: rolls back a hot journal
        try:
            defs = {}
            try:
                for typ, enc, text in conn.execute(
                        'SELECT topic_type, encoding, encoded_message_definition '
                        'FROM message_definitions'):
                    defs[typ] = (enc, text)
            except sqlite3.OperationalError:
                pass  # schema < 4: no definitions table
            for row in conn.execute('SELECT id, name, type, offered_qos_profiles FROM topics'):
                cid, topic, typ, qos_text = row
                try:
                    qos = parse_qos(qos_text) if qos_text else []
                except Exception:  # noqa: BLE001
                    qos = []
                enc, text = defs.get(typ, ('ros2msg', ''))
                salvage.connections[int(cid)] = SalvagedConnection(int(cid), topic, typ, qos,
                                                                   text, enc)
            for cid, t_ns, data in conn.execute(
                    'SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
                salvage.messages.append((int(cid), int(t_ns), bytes(data)))
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        raise BagError(f'{file}: not a readable rosbag2 sqlite3 file ({exc})') from None
    salvage.bytes_used = salvage.bytes_total
    return salvage


# -- rebuild --------------------------------------------------------------------------------

def salvage_bag(bag: Path) -> tuple[Salvage, dict]:
    """Salvage a bag folder's storage file and merge in what its journal knows.

    Raises:
        BagError: no storage file, or unreadable.
    """
    found = storage_file(bag)
    if found is None:
        raise BagError(f'{bag}: no .mcap or .db3 file to recover')
    storage, file = found
    salvage = salvage_mcap(file) if storage == 'mcap' else salvage_sqlite3(file)
    journal = read_journal(bag)
    ts = jazzy_typestore()
    for cid, jc in journal.get('connections', {}).items():
        c = salvage.connections.get(cid)
        if c is None:
            continue  # registered but never flushed with a message: nothing to keep
        if not c.qos and jc.get('qos'):
            try:
                c.qos = parse_qos(jc['qos'])
            except Exception:  # noqa: BLE001
                pass
        if not c.msgdef and jc.get('msgdef'):
            c.msgdef = jc['msgdef']
        c.digest = c.digest or jc.get('digest', '')
    for c in salvage.connections.values():
        if not c.digest or not c.msgdef:
            try:
                if not c.msgdef:
                    c.msgdef, _ = ts.generate_msgdef(c.msgtype, ros_version=2)
                    c.msgdef_format = 'ros2msg'
                if not c.digest:
                    c.digest = ts.hash_rihs01(c.msgtype)
            except Exception:  # noqa: BLE001
                raise BagError(f'{bag}: type {c.msgtype} of {c.topic} has no definition '
                               f'on disk nor in the Jazzy typestore') from None
    return salvage, journal


def write_bag(out: Path, salvage: Salvage, progress: bool = False) -> int:
    """Write the salvaged connections/messages as a new bag at ``out``; returns the count."""
    plugin = StoragePlugin.MCAP if salvage.storage == 'mcap' else StoragePlugin.SQLITE3
    used = {cid for cid, _, _ in salvage.messages}
    written = 0
    prog = Progress('recover: writing', len(salvage.messages), enabled=progress)
    with Writer(out, version=BAG_VERSION, storage_plugin=plugin) as writer:
        conns = {}
        for cid in sorted(salvage.connections):
            c = salvage.connections[cid]
            if cid not in used:
                continue
            msgdef = c.msgdef
            conns[cid] = writer.add_connection(c.topic, c.msgtype, msgdef=msgdef,
                                               rihs01=c.digest, offered_qos_profiles=c.qos)
        for cid, t_ns, data in salvage.messages:
            conn = conns.get(cid)
            if conn is None:
                continue  # a message of a channel whose record was lost
            writer.write(conn, t_ns, data)
            written += 1
            if written % 5000 == 0:
                prog.update(written)
    prog.done()
    return written


def recover_bag(bag: Path | str, keep_damaged: bool = True, force: bool = False,
                progress: bool = False) -> RecoverReport:
    """Rebuild a valid bag in place from what is on disk.

    Args:
        bag: the bag folder.
        keep_damaged: keep the old storage file as ``<file>.damaged``.
        force: rebuild even if metadata.yaml exists (the bag looks closed).

    Raises:
        BagError: nothing to recover, or the folder is not a bag.
    """
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f'{bag}: not a bag folder')
    if (bag / 'metadata.yaml').exists() and not (bag / JOURNAL_NAME).exists() and not force:
        raise BagError(f'{bag}: bag is already closed (metadata.yaml present); '
                       f'use --force to rebuild anyway')
    salvage, journal = salvage_bag(bag)
    if not salvage.messages and not salvage.connections:
        raise BagError(f'{bag}: nothing recoverable in {salvage.file.name} '
                       f'({salvage.stop_reason or "no data"})')
    tmp_root = bag.parent / f'.{bag.name}.recovering'
    if tmp_root.exists():
        shutil.rmtree(tmp_root)
    tmp_root.mkdir()
    try:
        tmp_bag = tmp_root / bag.name
        written = write_bag(tmp_bag, salvage, progress=progress)
        new_file = next(p for p in tmp_bag.iterdir() if p.name != 'metadata.yaml')
        backup = salvage.file.with_name(salvage.file.name + '.damaged')
        if backup.exists():
            backup.unlink()
        salvage.file.rename(backup)
        for extra in salvage.file.parent.glob(salvage.file.name + '-journal'):
            extra.unlink()  # an sqlite hot journal, already rolled back
        shutil.move(str(new_file), str(bag / new_file.name))
        shutil.move(str(tmp_bag / 'metadata.yaml'), str(bag / 'metadata.yaml'))
        if not keep_damaged:
            backup.unlink()
            backup = None
        jpath = bag / JOURNAL_NAME
        if jpath.exists():
            jpath.unlink()
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    times = [t for _, t, _ in salvage.messages]
    flushes = journal.get('flushes', [])
    return RecoverReport(
        bag=bag, storage=salvage.storage, messages=written,
        topics=len({salvage.connections[c].topic for c, _, _ in salvage.messages
                    if c in salvage.connections}),
        start_ns=min(times) if times else None, end_ns=max(times) if times else None,
        journal_count=flushes[-1]['count'] if flushes else None,
        journal_t_max_ns=flushes[-1].get('t_max_ns') if flushes else None,
        stop_reason=salvage.stop_reason, backup=backup)


def iter_salvaged(salvage: Salvage) -> Iterator[tuple[str, int, bytes]]:
    """(topic, t_ns, bytes) of every salvaged message, in file order."""
    for cid, t_ns, data in salvage.messages:
        c = salvage.connections.get(cid)
        if c is not None:
            yield c.topic, t_ns, data
