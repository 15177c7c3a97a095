"""A Foxglove WebSocket client for the tests, built on libraries no one here wrote.

The WebSocket is the `websockets` package (pinned), speaking the subprotocol the SDK's server
offers (`foxglove.sdk.v1` in foxglove-sdk 0.30; the older `foxglove.websocket.v1` is also
offered to the server); protobuf payloads are decoded by `google.protobuf` from the schema the
server advertises (a FileDescriptorSet), JSON payloads by `json`. Binary server messages follow
the Foxglove WebSocket protocol: opcode 0x01 = message data: u32 subscription id, u64 log time
[ns], payload (little endian).

`FoxgloveClient(url)` runs its own asyncio loop in a thread: `channels()` lists the advertised
channels, `subscribe(topic)` subscribes, `messages(topic)` gives (log_time_ns, decoded) in
arrival order; `drop()` closes the TCP connection without a WebSocket close (a client that
vanishes).
"""
from __future__ import annotations

import asyncio
import base64
import json
import struct
import threading
import time
from typing import Any, Dict, List, Tuple

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02


def _protobuf_class(schema_name: str, schema_b64: str):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decode_sdk_message(obj):
    """A foxglove SDK message object as a protobuf message (through its own schema)."""
    schema = obj.get_schema()
    cls = _protobuf_class(schema.name, base64.b64encode(schema.data).decode('ascii'))
    return cls.FromString(obj.encode())


class FoxgloveClient:
    """See the module docstring. Everything is on loopback in the tests."""

    def __init__(self, url: str, connect_timeout_s: float = 20.0) -> None:
        self.url = url
        self.server_info: Dict[str, Any] = {}
        self._channels: Dict[int, Dict[str, Any]] = {}
        self._subs: Dict[int, int] = {}          # subscription id -> channel id
        self._decoders: Dict[int, Any] = {}      # channel id -> callable(bytes)
        self._received: Dict[str, List[Tuple[int, Any]]] = {}
        self.time_ns: List[int] = []
        self.errors: List[str] = []
        self._lock = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._ws = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._ready.wait(connect_timeout_s) or self._ws is None:
            raise ConnectionError(f'could not connect to {url}: {self.errors}')

    # --- the loop ---------------------------------------------------------------------------
    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._main())

    async def _main(self) -> None:
        import websockets

        try:
            async with websockets.connect(self.url, subprotocols=SUBPROTOCOLS,
                                          max_size=None) as ws:
                self._ws = ws
                self.subprotocol = ws.subprotocol
                self._ready.set()
                async for frame in ws:
                    self._on_frame(frame)
        except Exception as exc:  # noqa: BLE001 - the test reads self.errors
            self.errors.append(f'{type(exc).__name__}: {exc}')
        finally:
            self._ready.set()

    def _on_frame(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get('op')
            if op == 'serverInfo':
                self.server_info = msg
            elif op == 'advertise':
                with self._lock:
                    for ch in msg['channels']:
                        self._channels[ch['id']] = ch
            elif op == 'unadvertise':
                with self._lock:
                    for cid in msg['channelIds']:
                        self._channels.pop(cid, None)
            return
        opcode = frame[0]
        if opcode == OP_TIME:
            self.time_ns.append(struct.unpack_from('<Q', frame, 1)[0])
        elif opcode == OP_MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
            payload = bytes(frame[13:])
            with self._lock:
                cid = self._subs.get(sub_id)
                ch = self._channels.get(cid)
            if ch is None:
                return
            decoded = self._decoder(cid, ch)(payload)
            with self._lock:
                self._received.setdefault(ch['topic'], []).append((log_time, decoded))

    def _decoder(self, cid: int, ch: Dict[str, Any]):
        if cid not in self._decoders:
            if ch['encoding'] == 'protobuf':
                cls = _protobuf_class(ch['schemaName'], ch['schema'])
                self._decoders[cid] = cls.FromString
            elif ch['encoding'] == 'json':
                self._decoders[cid] = lambda b: json.loads(b.decode('utf-8'))
            else:
                self._decoders[cid] = lambda b: b
        return self._decoders[cid]

    # --- the test's side ----------------------------------------------------------------------
    def channels(self) -> Dict[str, Dict[str, Any]]:
        """Advertised channels by topic."""
        with self._lock:
            return {ch['topic']: dict(ch) for ch in self._channels.values()}

    def wait_for_channel(self, topic: str, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if topic in self.channels():
                return True
            time.sleep(0.05)
        return False

    def subscribe(self, topic: str) -> int:
        """Subscribe to ``topic`` (must be advertised); returns the subscription id."""
        ch = self.channels()[topic]
        with self._lock:
            sub_id = len(self._subs) + 1
            self._subs[sub_id] = ch['id']
        text = json.dumps({'op': 'subscribe',
                           'subscriptions': [{'id': sub_id, 'channelId': ch['id']}]})
        asyncio.run_coroutine_threadsafe(self._ws.send(text), self._loop).result(10)
        return sub_id

    def messages(self, topic: str) -> List[Tuple[int, Any]]:
        with self._lock:
            return list(self._received.get(topic, []))

    def drop(self) -> None:
        """Vanish: close the TCP connection without the WebSocket closing handshake."""
        self._loop.call_soon_threadsafe(self._ws.transport.abort)
        self._thread.join(10)

    def close(self) -> None:
        """Close with the WebSocket handshake; abort the connection if the server is slow."""
        if self._ws is not None and self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop)
            self._thread.join(5)
            if self._thread.is_alive():
                self.drop()
