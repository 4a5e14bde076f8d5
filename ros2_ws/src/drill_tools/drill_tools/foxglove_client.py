"""A minimal Foxglove WebSocket client (subprotocol ``foxglove.sdk.v1``), for tests and benchmarks.

What the Foxglove app does when it connects to ``live``, written with ``websockets``
only, so the server is checked by something that is not the SDK that serves it:
read ``serverInfo`` and ``advertise``, subscribe to channels, decode message data,
advertise a client channel and publish on it.
"""
from __future__ import annotations

import json
import re
import struct
import threading
import time
from collections import defaultdict
from typing import Any

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02
CLIENT_OP_MESSAGE_DATA = 0x01


class FoxgloveClient:
    """Connects to ``url`` and collects what the server sends on a background thread.

    Attributes
    ----------
    server_info : dict or None
    channels : dict
        Channel id -> advertised channel (``topic``, ``encoding``, ``schemaName``, ``schema``).
    messages : dict
        Topic -> list of (log time [ns], decoded JSON).
    statuses : list of dict
        Status messages (``level``, ``message``).
    times : list of int
        Server times [ns] (``time`` capability).
    """

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        from websockets.sync.client import connect
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None)
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}
        self.messages: dict[str, list[tuple[int, Any]]] = defaultdict(list)
        self.statuses: list[dict] = []
        self.times: list[int] = []
        self._subs: dict[int, str] = {}
        self._next_id = 1
        self._lock = threading.RLock()
        self._closed = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed
        try:
            for frame in self.ws:
                with self._lock:
                    if isinstance(frame, str):
                        self._on_text(json.loads(frame))
                    elif frame[0] == OP_MESSAGE_DATA:
                        sub, log_time = struct.unpack_from("<IQ", frame, 1)
                        topic = self._subs.get(sub)
                        if topic is not None:
                            self.messages[topic].append((log_time, json.loads(frame[13:])))
                    elif frame[0] == OP_TIME:
                        self.times.append(struct.unpack_from("<Q", frame, 1)[0])
        except (ConnectionClosed, OSError):
            pass

    def _on_text(self, msg: dict) -> None:
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for ch in msg["channels"]:
                self.channels[ch["id"]] = ch
        elif op == "unadvertise":
            for cid in msg["channelIds"]:
                self.channels.pop(cid, None)
        elif op == "status":
            self.statuses.append(msg)

    def wait_for(self, predicate, timeout: float = 10.0, what: str = "condition") -> None:
        """Wait until ``predicate()`` (called under the lock) is true."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if predicate():
                    return
            time.sleep(0.01)
        raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")

    def topics(self) -> dict[str, dict]:
        """Advertised topic -> channel."""
        with self._lock:
            return {ch["topic"]: ch for ch in self.channels.values()}

    def subscribe(self, topics: list[str]) -> None:
        """Subscribe to the advertised channels of ``topics``."""
        by_topic = self.topics()
        subs = []
        with self._lock:
            for topic in topics:
                sid, self._next_id = self._next_id, self._next_id + 1
                self._subs[sid] = topic
                subs.append({"id": sid, "channelId": by_topic[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def received(self, topic: str) -> list[tuple[int, Any]]:
        """(log time [ns], decoded message) of every message received on ``topic`` so far."""
        with self._lock:
            return list(self.messages[topic])

    def stream_publishers(self, stream: str) -> int:
        """What ``live`` last said of ``stream`` on ``/drill/live/streams``: the publishers its
        reader is matched to (0 while it does not read the stream). Subscribe to that channel."""
        said = [m for _, m in self.received("/drill/live/streams") if m["stream"] == stream]
        return said[-1]["publishers"] if said and said[-1]["reading"] else 0

    def advertise(self, topic: str, schema_name: str = "", encoding: str = "json") -> int:
        """Advertise a client channel; return its id."""
        with self._lock:
            cid, self._next_id = self._next_id, self._next_id + 1
        self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": cid, "topic": topic, "encoding": encoding, "schemaName": schema_name}]}))
        return cid

    def publish(self, channel_id: int, payload: bytes | dict) -> None:
        """Send client message data on an advertised client channel."""
        data = json.dumps(payload).encode() if isinstance(payload, dict) else payload
        self.ws.send(struct.pack("<BI", CLIENT_OP_MESSAGE_DATA, channel_id) + data)

    def close(self) -> None:
        """Close the WebSocket (once)."""
        if not self._closed:
            self._closed = True
            self.ws.close()
            self._thread.join(5)


#: the line ``live`` logs once its server listens
LIVE_URL = re.compile(r"Foxglove WebSocket server on (ws://\S+)")


def wait_for_live_url(read_log, proc=None, timeout: float = 30.0) -> str:
    """The URL a starting ``live`` process logs (``read_log()`` returns its log so far)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = LIVE_URL.search(read_log())
        if found:
            return found.group(1)
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"live exited with code {proc.returncode}: {read_log()[-500:]}")
        time.sleep(0.05)
    raise TimeoutError(f"live did not log its URL within {timeout:g} s")
