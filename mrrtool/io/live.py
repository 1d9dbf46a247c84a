"""A live Foxglove WebSocket server as a message source (``detect-faults ws://HOST:PORT --follow``).

The protocol is the one of foxglove_bridge and of the ``foxglove-sdk`` package (subprotocols
``foxglove.sdk.v1`` / ``foxglove.websocket.v1``): the server advertises its channels (topic,
message encoding, schema name, schema), the client subscribes to some, and each message arrives
as a binary frame (opcode 1, u32 subscription id, u64 log time in ns, the serialized message).
``LiveSource`` subscribes to the channels whose schema carries a joint signal
(``sensor_msgs/msg/JointState``, ``std_msgs/msg/Float64MultiArray``) or whose topic the user
mapped, decodes CDR through the advertised ``ros2msg`` / ``ros2idl`` definition, and, when the
server goes away or is not up yet, connects again with a growing back-off (``BACKOFF_S``). It
needs the ``websockets`` package (``pip install 'mrrtool[live]'``).
"""

from __future__ import annotations

import base64
import json
import struct
import time
from typing import Any

from ..errors import BadInput, UsageError
from .follow import Reopened, Status
from .follow_messages import Channel, Messages, add_message, normalize_type
from .signals import JOINT_STATE, MULTI_ARRAY
from .typestore import ros2_decoder

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
BACKOFF_S = (0.1, 5.0)  # first wait before connecting again, and the longest (doubling in between)
OPEN_TIMEOUT_S = 3.0
DRAIN_S = 0.02  # frames already there are taken together for at most this long, then analysed
SCHEMA_FORMATS = {"ros2msg": "MSG", "ros2idl": "IDL"}
CARRIER_TYPES = (JOINT_STATE, MULTI_ARRAY)
MESSAGE_DATA = 0x01


def _client() -> Any:
    try:
        from websockets.sync import client
    except ImportError:
        raise UsageError("following a live server needs the websockets package: "
                                "pip install 'mrrtool[live]'") from None
    return client


class LiveSource:
    """Channels and messages from the server at ``url`` (``ws://HOST:PORT``), reconnecting as needed.

    Parameters
    ----------
    url : str
        The server's address.
    topics : set of str
        Topics to subscribe to whatever their schema (the user's mapping).
    """

    closed = False  # a live stream has no end of its own (idle_timeout, a signal)

    def __init__(self, url: str, topics: set[str] = frozenset()):  # type: ignore[assignment]
        self.url = url
        self.topics = set(topics)
        self.client = _client()
        from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

        self._lost = (ConnectionClosed, OSError, TimeoutError, InvalidHandshake)
        self._bad_uri = InvalidURI
        self.ws: Any = None
        self.connections = 0
        self.backoff = BACKOFF_S[0]
        self.next_try = 0.0
        self.subs: dict[int, int] = {}  # subscription id -> channel id

    def poll(self, wait: float) -> list[Channel | Messages | Reopened | Status]:
        """What arrived within ``wait`` s (all that is there once something has)."""
        out: list[Channel | Messages | Reopened | Status] = []
        self.batches: dict[int, Messages] = {}
        if self.ws is None and not self._connect(out, wait):
            return out
        try:
            frame = self.ws.recv(timeout=wait)
            until = time.monotonic() + DRAIN_S
            while True:
                self._frame(frame, out)
                if time.monotonic() > until:  # frames keep coming: hand these over now
                    break
                frame = self.ws.recv(timeout=0)
        except TimeoutError:
            pass
        except self._lost as err:
            self.close()
            out.append(Status(f"{self.url}: connection lost ({err or type(err).__name__}); connecting again"))
        return out

    def _connect(self, out: list, wait: float) -> bool:
        now = time.monotonic()
        if now < self.next_try:
            time.sleep(min(wait, self.next_try - now))
            return False
        try:
            self.ws = self.client.connect(self.url, subprotocols=list(SUBPROTOCOLS), open_timeout=OPEN_TIMEOUT_S,
                                          max_size=None, compression=None)
        except self._bad_uri as err:
            raise BadInput(f"{self.url}: not a WebSocket address ({err}); expected ws://HOST:PORT") from None
        except self._lost as err:
            if self.next_try == 0.0:
                out.append(Status(f"{self.url}: cannot connect ({err}); trying again with a growing back-off"))
            self.next_try = time.monotonic() + self.backoff
            self.backoff = min(2 * self.backoff, BACKOFF_S[1])
            return False
        self.connections += 1
        self.backoff, self.next_try = BACKOFF_S[0], 0.0
        self.subs = {}
        if self.connections > 1:
            out.append(Reopened("reconnected", f"{self.url}: connected again; a fresh detector reads the stream"))
        return True

    def _frame(self, frame: str | bytes, out: list) -> None:
        if isinstance(frame, str):
            doc = json.loads(frame)
            if doc.get("op") == "advertise":
                self._advertised(doc.get("channels", []), out)
            elif doc.get("op") == "unadvertise":
                gone = set(doc.get("channelIds", []))
                self.subs = {s: c for s, c in self.subs.items() if c not in gone}
            return
        if len(frame) >= 13 and frame[0] == MESSAGE_DATA:
            sub, log_ns = struct.unpack_from("<IQ", frame, 1)
            key = self.subs.get(sub)
            if key is None:
                return
            add_message(out, self.batches, key, log_ns, frame[13:])

    def _advertised(self, channels: list[dict], out: list) -> None:
        subscribe = []
        for c in channels:
            msgtype = normalize_type(str(c.get("schemaName", "")))
            topic = str(c.get("topic", ""))
            if c.get("encoding") != "cdr" or not (msgtype in CARRIER_TYPES or topic in self.topics):
                continue
            schema = c.get("schema", "")
            fmt = SCHEMA_FORMATS.get(str(c.get("schemaEncoding", "")), "")
            if fmt and not _is_text(schema):
                schema = base64.b64decode(schema).decode("utf-8", errors="replace")
            decoder = ros2_decoder(msgtype, fmt, schema)
            if decoder.deserialize is None:
                out.append(Status(f"{self.url}: channel {topic} ({msgtype}) cannot be decoded: {decoder.reason}"))
                continue
            sub = max(self.subs, default=0) + 1
            self.subs[sub] = int(c["id"])
            subscribe.append({"id": sub, "channelId": int(c["id"])})
            out.append(Channel.of(int(c["id"]), topic, msgtype, "cdr", decoder.deserialize))
        if subscribe:
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscribe}))

    def close(self) -> None:
        """Close the connection (if any)."""
        if self.ws is not None:
            try:
                self.ws.close()
            except self._lost:
                pass
            self.ws = None


def _is_text(schema: str) -> bool:
    """Whether an advertised ros2msg schema is the definition's text (not base64 of it)."""
    return any(c in schema for c in " \n#")
