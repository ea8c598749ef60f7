"""Crash-safe rosbag2 writing on top of rosbags' Writer (no rclpy here).

rosbags writes ``metadata.yaml`` only on close, keeps the current MCAP chunk (up to 1 MiB) in
memory and holds one sqlite3 transaction until close, so a killed recorder would lose everything
since the start. ``BagWriter`` adds two things:

1. ``flush()`` (the recorder calls it every ``flush_period_s``, default 0.5 s): MCAP closes the
   pending chunk, flushes the file and ``fsync``s it; sqlite3 commits the transaction. After a
   flush everything written so far is on disk as complete MCAP chunk records / committed rows.
2. A sidecar journal ``quad_bag_journal.jsonl`` in the bag folder (JSON lines, fsynced): a header
   (storage, file, version), one line per connection (topic, type, QoS, message definition,
   hash) and one line per flush (bytes durable, message counts, time span). ``recover`` uses it
   to rebuild the bag and to report what was lost. A clean ``close()`` writes metadata.yaml and
   removes the journal, so a closed bag is a plain rosbag2 bag.

Message bytes are written unchanged (CDR as received).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import time
from typing import Sequence

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import get_typestore, Stores

from quad_msgs_tools.bag.common import BagError, JOURNAL_NAME

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
BAG_VERSION = 9  # what Jazzy's rosbag2 writes


def jazzy_typestore():
    """The rosbags typestore of ROS 2 Jazzy (message definitions and RIHS01 hashes)."""
    return get_typestore(Stores.ROS2_JAZZY)


class BagWriter:
    """A rosbag2 writer that can be flushed to disk and leaves a recovery journal.

    Args:
        path: the bag folder to create (must not exist).
        storage: ``'mcap'`` (default) or ``'sqlite3'``.
        fsync: fsync the storage file and the journal on every flush (power-cut safety).
        typestore: where message definitions come from (default: Jazzy).

    Raises:
        BagError: the folder exists, or the storage is unknown.
    """

    def __init__(self, path: Path | str, storage: str = 'mcap', fsync: bool = True,
                 typestore=None) -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown storage '{storage}' (use one of {sorted(STORAGES)})")
        self.path = Path(path)
        self.storage = storage
        self.fsync = fsync
        self.typestore = typestore or jazzy_typestore()
        if self.path.exists():
            raise BagError(f'{self.path} exists already, not overwriting')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        try:
            self._writer.open()
        except Exception as exc:  # noqa: BLE001 - one message for the user
            raise BagError(f'{self.path}: cannot create bag: {exc}') from None
        self.connections: dict[str, Connection] = {}
        self.counts: dict[int, int] = {}
        self.total = 0
        self._flushed_total = 0
        self.t_min_ns: int | None = None
        self.t_max_ns: int | None = None
        self.closed = False
        self._journal = open(self.path / JOURNAL_NAME, 'a', encoding='utf8')  # noqa: SIM115
        self._journal_line({'kind': 'header', 'format': 1, 'storage': storage,
                            'file': self._writer.storage.path.name, 'version': BAG_VERSION,
                            'created_unix_s': time.time()}, sync=True)

    # -- writing ---------------------------------------------------------------------------

    def add_connection(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> Connection:
        """Register a topic (its type's definition and hash from the typestore).

        Raises:
            BagError: the type is unknown to the typestore, or the topic is already registered.
        """
        if topic in self.connections:
            raise BagError(f'{topic}: already recorded')
        try:
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            digest = self.typestore.hash_rihs01(msgtype)
        except Exception:  # noqa: BLE001 - rosbags raises several types for unknown types
            raise BagError(f'{topic}: message type {msgtype} is not in the Jazzy typestore'
                           ) from None
        conn = self._writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=digest,
                                           offered_qos_profiles=list(qos))
        self.connections[topic] = conn
        self.counts[conn.id] = 0
        self._journal_line({'kind': 'connection', 'id': conn.id, 'topic': topic,
                            'type': msgtype, 'qos': dump_qos_v9(list(qos)), 'digest': digest,
                            'msgdef': msgdef, 'msgdef_format': 'ros2msg'}, sync=True)
        return conn

    def write(self, conn: Connection, t_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized message (bytes unchanged) with its bag timestamp [ns]."""
        self._writer.write(conn, int(t_ns), data)
        self.counts[conn.id] += 1
        self.total += 1
        if self.t_min_ns is None or t_ns < self.t_min_ns:
            self.t_min_ns = int(t_ns)
        if self.t_max_ns is None or t_ns > self.t_max_ns:
            self.t_max_ns = int(t_ns)

    def flush(self) -> None:
        """Make everything written so far durable (chunk close / commit, fsync, journal line)."""
        if self.closed:
            return
        st = self._writer.storage
        offset = 0
        if self.storage == 'mcap':
            if st.chunk.bio.tell():
                st.close_chunk()
            st.bio.flush()
            if self.fsync:
                os.fsync(st.bio.fileno())
            offset = st.bio.tell()
        else:
            st.conn.commit()
        if self.total == self._flushed_total and offset == getattr(self, '_last_offset', -1):
            return
        self._last_offset = offset
        self._flushed_total = self.total
        self._journal_line({'kind': 'flush', 'offset': offset, 'count': self.total,
                            'counts': {str(k): v for k, v in self.counts.items()},
                            't_min_ns': self.t_min_ns, 't_max_ns': self.t_max_ns,
                            'unix_s': time.time()}, sync=self.fsync)

    def close(self) -> None:
        """Close cleanly: storage summary/footer, metadata.yaml; the journal is removed."""
        if self.closed:
            return
        self.closed = True
        self._writer.close()
        self._journal.close()
        try:
            (self.path / JOURNAL_NAME).unlink()
        except FileNotFoundError:
            pass

    def _journal_line(self, obj: dict, sync: bool) -> None:
        self._journal.write(json.dumps(obj, separators=(',', ':')) + '\n')
        self._journal.flush()
        if sync and self.fsync:
            os.fsync(self._journal.fileno())

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
