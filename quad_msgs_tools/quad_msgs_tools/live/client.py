"""A small Foxglove WebSocket client (no GUI): check a live view from a terminal or a test.

``python -m quad_msgs_tools.live.client [ws://127.0.0.1:8765] [--seconds 5]`` connects, subscribes
to every advertised channel and prints, per channel, its schema, the messages received and their
rate; it exits 1 if it cannot connect or nothing arrives. The node tests use ``FoxgloveClient``
to assert what live_view serves.

Protocol: the Foxglove WebSocket protocol v1 under the subprotocol name ``foxglove.sdk.v1``
(JSON ``serverInfo``/``advertise``/``subscribe``; binary op 1 = message data: uint32 subscription
id, uint64 log time [ns], payload; op 2 = server time: uint64 [ns]). Payloads decode with
``decode``: ``cdr`` channels with the rosbags Jazzy typestore, ``protobuf`` channels from the
FileDescriptorSet the channel advertises.
"""
from __future__ import annotations

import argparse
import base64
import json
import re
import struct
import sys
import threading
import time
from typing import Any, Callable

SUBPROTOCOL = 'foxglove.sdk.v1'


class FoxgloveClient:
    """Connects, subscribes to every advertised channel ``want(topic)`` accepts, records.

    Attributes:
        channels: channel id -> the advertised channel (topic, encoding, schemaName, ...).
        messages: topic -> [(log_time_ns, payload, wall_time_s)], in arrival order.
        server_times: [(server_time_ns, wall_time_s)] from the ``time`` op.
        server_info: the serverInfo message.
        statuses: the status messages the server sent (errors and warnings).
    """

    def __init__(self, url: str, want: Callable[[str], bool] = lambda _t: True):
        self.url = url
        self.want = want
        self.channels: dict[int, dict[str, Any]] = {}
        self.messages: dict[str, list[tuple[int, bytes, float]]] = {}
        self.server_times: list[tuple[int, float]] = []
        self.server_info: dict[str, Any] = {}
        self.statuses: list[dict[str, Any]] = []
        self._retries = 0
        self._lock = threading.Lock()
        self._ws = None
        self._cm = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        self.error: str = ''

    def connect(self, timeout_s: float = 10.0) -> 'FoxgloveClient':
        """Connect (retrying until ``timeout_s``) and start the reader thread.

        Raises:
            ConnectionError: no connection within ``timeout_s``.
        """
        from websockets.sync.client import connect
        deadline = time.monotonic() + timeout_s
        last = None
        while time.monotonic() < deadline:
            try:
                self._cm = connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=2.0,
                                   max_size=None)
                self._ws = self._cm.__enter__()
                break
            except (OSError, TimeoutError) as exc:
                last = exc
                time.sleep(0.1)
            except Exception as exc:  # noqa: BLE001 - handshake refusals name their cause
                last = exc
                time.sleep(0.1)
        if self._ws is None:
            raise ConnectionError(f'cannot connect to {self.url}: {last}')
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._ws is not None:
            try:
                self._cm.__exit__(None, None, None)
            except Exception:  # noqa: BLE001
                pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def __enter__(self) -> 'FoxgloveClient':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                try:
                    m = self._ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(m, str):
                    self._on_text(json.loads(m))
                else:
                    self._on_binary(m, time.monotonic())
        except Exception as exc:  # noqa: BLE001 - connection closed: reported, not raised
            if not self._stop.is_set():
                self.error = f'{type(exc).__name__}: {exc}'

    def _on_text(self, msg: dict[str, Any]) -> None:
        op = msg.get('op')
        if op == 'serverInfo':
            self.server_info = msg
        elif op == 'advertise':
            subs = []
            with self._lock:
                for ch in msg['channels']:
                    self.channels[ch['id']] = ch
                    if self.want(ch['topic']):
                        subs.append({'id': ch['id'], 'channelId': ch['id']})
            if subs:
                self._ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        elif op == 'status':
            self.statuses.append(msg)
            # foxglove-sdk 0.30 sends an advertisement before it records the channel for the
            # client, so a quick subscribe can be refused as 'Unknown channel ID: N' although N
            # was advertised (connected_client.rs, advertise_channels). Ask again.
            m = re.fullmatch(r'Unknown channel ID: (\d+)', str(msg.get('message', '')))
            if m and int(m.group(1)) in self.channels and self._retries < 100:
                self._retries += 1
                cid = int(m.group(1))
                time.sleep(0.02)
                self._ws.send(json.dumps({'op': 'subscribe',
                                          'subscriptions': [{'id': cid, 'channelId': cid}]}))
        elif op == 'unadvertise':
            with self._lock:
                for cid in msg.get('channelIds', []):
                    self.channels.pop(cid, None)

    def _on_binary(self, data: bytes, wall_s: float) -> None:
        if data[0] == 1:
            sub_id, log_ns = struct.unpack_from('<IQ', data, 1)
            ch = self.channels.get(sub_id)
            if ch is not None:
                with self._lock:
                    self.messages.setdefault(ch['topic'], []).append((log_ns, data[13:], wall_s))
        elif data[0] == 2:
            (t_ns,) = struct.unpack_from('<Q', data, 1)
            self.server_times.append((t_ns, wall_s))

    # -- reading ---------------------------------------------------------------------------

    def topics(self) -> dict[str, dict[str, Any]]:
        """Advertised channels by topic."""
        with self._lock:
            return {c['topic']: c for c in self.channels.values()}

    def received(self, topic: str) -> list[tuple[int, bytes, float]]:
        """A copy of what arrived on ``topic``."""
        with self._lock:
            return list(self.messages.get(topic, []))

    def count(self, topic: str) -> int:
        with self._lock:
            return len(self.messages.get(topic, []))

    def decode(self, topic: str, payload: bytes) -> Any:
        """The message: a rosbags dataclass (cdr) or a protobuf message (protobuf)."""
        ch = self.topics()[topic]
        dec = self._decoders.get(ch['id'])
        if dec is None:
            dec = self._decoders[ch['id']] = _decoder(ch)
        return dec(payload)


def _decoder(ch: dict[str, Any]) -> Callable[[bytes], Any]:
    enc = ch['encoding']
    if enc == 'cdr':
        from quad_msgs_tools.bag.record import jazzy_typestore
        ts = jazzy_typestore()
        name = ch['schemaName']
        return lambda data: ts.deserialize_cdr(data, name)
    if enc == 'protobuf':
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch['schema']))
        pool = descriptor_pool.DescriptorPool()
        pending = list(fds.file)
        while pending:  # add files after their dependencies
            added = [f for f in pending if all(_has_file(pool, d) for d in f.dependency)]
            if not added:
                raise ValueError(f'{ch["topic"]}: unresolvable protobuf schema')
            for f in added:
                pool.Add(f)
                pending.remove(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(ch['schemaName']))
        return cls.FromString
    if enc == 'json':
        return lambda data: json.loads(data)
    raise ValueError(f'{ch["topic"]}: no decoder for encoding {enc!r}')


def _has_file(pool, name: str) -> bool:
    try:
        pool.FindFileByName(name)
        return True
    except KeyError:
        return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m quad_msgs_tools.live.client',
                                 description=__doc__.splitlines()[0])
    ap.add_argument('url', nargs='?', default='ws://127.0.0.1:8765')
    ap.add_argument('--seconds', type=float, default=5.0, help='how long to listen [s]')
    args = ap.parse_args(argv)
    client = FoxgloveClient(args.url)
    try:
        client.connect(timeout_s=5.0)
    except ConnectionError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 1
    with client:
        time.sleep(args.seconds)
        info = client.server_info
        print(f'{args.url}: {info.get("name", "?")} '
              f'({info.get("metadata", {}).get("fg-library", "?")}), '
              f'capabilities {info.get("capabilities", [])}')
        chans = client.topics()
        width = max([len(t) for t in chans] + [5])
        total = 0
        for topic in sorted(chans):
            n = client.count(topic)
            total += n
            print(f'{topic:<{width}}  {chans[topic]["schemaName"]:<36} '
                  f'{chans[topic]["encoding"]:<8} {n:>6} msgs {n / args.seconds:>7.1f} Hz')
        if client.server_times:
            print(f'server time {client.server_times[-1][0] * 1e-9:.3f} s')
    if total == 0:
        print('ERROR: no message arrived', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
