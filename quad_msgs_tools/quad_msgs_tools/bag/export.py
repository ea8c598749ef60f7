"""CSV export: one file per topic, one row per message, fields flattened (no rclpy).

Columns: ``t_ns`` (bag timestamp), ``t_s`` (seconds since the bag start), then the message fields
with dotted names (``pose.pose.position.x``). Arrays of numbers up to ``MAX_EXPAND`` long are
spread over ``name.0``, ``name.1`` ...; longer arrays, string arrays and arrays of messages
(e.g. ``nav_msgs/Path.poses``, ``DiagnosticArray.status``) go into one JSON cell.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path
import re
from typing import Any, Sequence

import numpy as np

from quad_msgs_tools.bag.common import BagError, Progress
from quad_msgs_tools.bag.load import read_raw

MAX_EXPAND = 16


def _is_msg(v: Any) -> bool:
    return hasattr(v, '__dataclass_fields__')


def _jsonable(v: Any) -> Any:
    if _is_msg(v):
        return {k: _jsonable(getattr(v, k)) for k in v.__dataclass_fields__}
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, bytes):
        return list(v)
    return v


def flatten(msg: Any, prefix: str = '', out: dict[str, Any] | None = None) -> dict[str, Any]:
    """A message (rosbags dataclass) as ``{dotted.name: scalar or JSON text}``."""
    out = {} if out is None else out
    for name in msg.__dataclass_fields__:
        if name == '__msgtype__':
            continue
        v = getattr(msg, name)
        key = f'{prefix}{name}'
        if _is_msg(v):
            flatten(v, key + '.', out)
        elif isinstance(v, np.ndarray) and v.ndim == 1 and v.size <= MAX_EXPAND:
            for i, x in enumerate(v.tolist()):
                out[f'{key}.{i}'] = x
        elif isinstance(v, (list, tuple, np.ndarray, bytes)):
            items = v.tolist() if isinstance(v, np.ndarray) else v
            if (isinstance(items, (list, tuple)) and len(items) <= MAX_EXPAND
                    and all(isinstance(x, (int, float, bool)) for x in items)):
                for i, x in enumerate(items):
                    out[f'{key}.{i}'] = x
            else:
                out[key] = json.dumps(_jsonable(v), separators=(',', ':'))
        else:
            out[key] = v.item() if isinstance(v, (np.floating, np.integer)) else v
    return out


def topic_filename(topic: str) -> str:
    """``/quad/height/state`` -> ``quad_height_state.csv``."""
    return re.sub(r'[^A-Za-z0-9]+', '_', topic).strip('_') + '.csv'


def export_csv(bag: Path | str, out_dir: Path | str, topics: Sequence[str] = (),
               progress: bool = True) -> dict[str, Path]:
    """Write one CSV per topic into ``out_dir``. Returns topic -> file.

    Raises:
        BagError: not a readable bag, or a requested topic is not in it.
    """
    bag, out_dir = Path(bag), Path(out_dir)
    reader = read_raw(bag, topics)
    try:
        conns = [c for c in reader.connections if not topics or c.topic in topics]
        rows: dict[str, list[dict[str, Any]]] = {}
        start = reader.start_time if reader.message_count else 0
        total = sum(c.msgcount for c in conns)
        prog = Progress(f'export {bag.name}', total, enabled=progress)
        for k, (conn, t_ns, raw) in enumerate(reader.messages(connections=conns)):
            if k % 2000 == 0:
                prog.update(k)
            msg = reader.deserialize(raw, conn.msgtype)
            row = {'t_ns': t_ns, 't_s': f'{(t_ns - start) * 1e-9:.9f}'}
            row.update(flatten(msg))
            rows.setdefault(conn.topic, []).append(row)
        prog.done()
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - corrupt data surfaces while decoding
        raise BagError(f'{bag}: cannot read bag: {type(exc).__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else ""}') from None
    finally:
        reader.close()
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    for topic, trs in rows.items():
        cols: dict[str, None] = {}
        for r in trs:
            for k in r:
                cols.setdefault(k, None)
        path = out_dir / topic_filename(topic)
        with open(path, 'w', newline='', encoding='utf8') as fh:
            w = csv.DictWriter(fh, fieldnames=list(cols), restval='')
            w.writeheader()
            w.writerows(trs)
        files[topic] = path
    return files
