"""MCAP logs that are not rosbag2 files (the ``mcap`` package): JSON messages, and ROS1 or CDR
messages whose ``ros1msg`` / ``ros2msg`` / ``ros2idl`` schema embeds their definition (an MCAP
converted from a ROS1 bag, say), decoded through ``typestore.py``.

Messages use the field names of the ROS types (``topics.py`` gives the default topic per signal):
JointState-like ``{"header": {"stamp": {"sec", "nanosec"}}, "name": [...], "position": [...],
"velocity": [...], "effort": [...]}``; ``{"data": [...]}`` (Float64MultiArray-like, in the
robot's joint order) for ``tau_cmd``/``q_des``/``mode``; Odometry/PoseStamped-like ``pose`` for
``base``; WrenchStamped-like ``wrench`` for ``wrench``; ``{"data": "<json>"}`` for ``meta``. Times
are ``header.stamp`` when present and non-zero, else the record's ``log_time``.

The file is read once in file order (``mcap_chunks.records``: CRCs checked, every chunk inflated
no further than its declared size), so each topic's messages keep the order they were recorded in
and time that goes backwards is refused later, not silently sorted. Channels whose messages cannot be decoded
are listed in ``meta["topics"]`` and noted in ``meta["skipped"]``. A truncated or corrupt file is
refused with one ``BadInput`` line.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput
from ..log import JOINT_SIGNALS, SERIES_GROUPS
from ..profiles import Profile
from ..robot import RobotModel
from .align import RawLog
from .codec import DecodeReport
from .container import Progress, container_info
from .discover import provenance, resolve
from .errors import TopicNotFound, one_line, present
from .mcap_chunks import chunk_compression
from .signals import (
    CARRIERS,
    JOINT_STATE,
    JointNaming,
    Recorded,
    Samples,
    choose_t0,
    joint_columns_from_messages,
    joint_state_signals,
    message_signal,
    meta_document,
    normalize_type,
    report_notes,
    streams_from_samples,
)
from .thirdparty import MCAP_ERRORS
from .topics import DEFAULT, Source


@dataclass
class _Channel:
    id: int
    topic: str
    encoding: str
    schema: str
    decode: Callable[[bytes], Any] | None = None  # None: not decodable (``why``)
    why: str = ""
    kind: str = "json"  # "json", or the ROS type its ros1msg / ros2msg schema defines
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    msgs: list = field(default_factory=list)
    logs: list = field(default_factory=list)
    places: list = field(default_factory=list)  # each kept message's place in the file (0, 1, ...)
    bad: int = 0
    error: str = ""


def read_mcap_json(path: Path, mapping: dict[str, Source], robot: RobotModel | None = None,
                   progress: Progress | None = None, profile: Profile | None = None,
                   describe: bool = False) -> RawLog:
    """Read the mapped topics of a JSON MCAP into streams (see the module docstring).

    Channels whose schema names a ROS type (``nav_msgs/Odometry``, ``pkg/msg/Name``) take part
    in the search by type (``discover.py``) for absent default topics; with a ``profile`` every
    JSON channel is kept until the profile's topics are chosen. ``describe``: as for
    ``ros_read.read_container``.
    """
    path = Path(path)
    topics = {src.topic for src in mapping.values()}

    def wanted(topic: str, schema: str) -> bool:
        return profile is not None or topic in topics or normalize_type(schema) in CARRIERS

    notes: list[str] = []
    try:
        channels = _scan(path, wanted, progress=progress)
    except MCAP_ERRORS as err:
        raise BadInput(f"{path}: cannot read MCAP (truncated or corrupt?): {one_line(err)}") from None
    return _streams(path, channels, mapping, robot, notes, profile, describe)


def _channel_decoder(encoding: str, schema: Any) -> tuple[Callable[[bytes], Any] | None, str, str]:
    """(decode, why not, kind) of a channel: JSON, or ROS1 / CDR messages through the message
    definition its schema embeds (``typestore.py``; types rosbags' stores lack, like
    franka_msgs/FrankaState, are registered from it)."""
    enc = encoding.lower()
    if enc == "json":
        return json.loads, "", "json"
    fmt = {("ros1", "ros1msg"): "ROS1", ("cdr", "ros2msg"): "MSG", ("cdr", "ros2idl"): "IDL"}.get(
        (enc, getattr(schema, "encoding", "")))
    if fmt is None:
        return None, f"message encoding {encoding!r} is not JSON", "json"
    from .typestore import DEFINITION_ERRORS, ros1_decoder, ros2_decoder

    msgtype = normalize_type(schema.name)
    text = bytes(schema.data).decode("utf-8", errors="replace")
    try:
        dec = ros1_decoder(msgtype, "", text) if fmt == "ROS1" else ros2_decoder(msgtype, fmt, text)
    except DEFINITION_ERRORS as err:
        return None, f"embedded definition does not parse ({one_line(err)})", msgtype
    return dec.deserialize, dec.reason, msgtype


def _scan(path: Path, wanted: Callable[[str, str], bool], progress: Progress | None = None) -> dict[int, _Channel]:
    channels: dict[int, _Channel] = {}
    schemas: dict[int, Any] = {}
    seen = [0]  # messages so far (the total is known only at the end of the file)

    def channel(ch: Any, schema: Any) -> _Channel:
        c = channels.get(ch.id)
        if c is None:
            decode, why, kind = _channel_decoder(ch.message_encoding, schema)
            c = channels[ch.id] = _Channel(ch.id, ch.topic, ch.message_encoding, getattr(schema, "name", ""),
                                           decode, why, kind)
        return c

    def message(c: _Channel, log_time: int, data: bytes) -> None:
        seen[0] += 1
        if progress is not None and seen[0] % 4096 == 0:
            progress(seen[0], seen[0])
        c.count += 1
        c.first_ns = log_time if c.first_ns is None else min(c.first_ns, log_time)
        c.last_ns = log_time if c.last_ns is None else max(c.last_ns, log_time)
        if c.decode is not None and wanted(c.topic, c.schema):
            try:
                c.msgs.append(c.decode(data))
                c.logs.append(log_time)
                c.places.append(seen[0])
            except (ValueError, UnicodeDecodeError) as err:  # incl. UndecodableMessage
                c.bad += 1
                c.error = c.error or one_line(err)

    from mcap.records import Channel, Message, Schema

    from .mcap_chunks import records

    with open(path, "rb") as fh:
        for rec in records(fh):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channel(rec, schemas.get(rec.schema_id))
            elif isinstance(rec, Message):
                found = channels.get(rec.channel_id)
                if found is not None:  # a message before its channel record: not valid MCAP
                    message(found, rec.log_time, rec.data)
    if progress is not None and seen[0]:
        progress(seen[0], seen[0])
    return channels


def _streams(path: Path, channels: dict[int, _Channel], mapping: dict[str, Source], robot: RobotModel | None,
             notes: list[str], profile: Profile | None, describe: bool = False) -> RawLog:
    source = str(path)
    by_topic: dict[str, list[_Channel]] = {}
    for c in channels.values():
        by_topic.setdefault(c.topic, []).append(c)
    types = {t: normalize_type(chans[0].schema) for t, chans in by_topic.items() if chans[0].decode is not None}

    def carried(topic: str) -> frozenset[str] | None:  # the JointState fields of a topic's first messages
        msgs = [m for c in by_topic.get(topic, []) for m in c.msgs[:16]]
        cols = joint_columns_from_messages(msgs, np.zeros(len(msgs), dtype=np.int64), DecodeReport())
        return frozenset(cols.values) if cols.stamp_ns.size else None

    resolution = resolve(mapping, types, source, profile, has_robot=robot is not None, describe=describe,
                         carried=carried)
    mapping = resolution.mapping
    naming = JointNaming(source, robot, profile, describe=describe)
    skipped = list(resolution.unusable)
    for topic, chans in by_topic.items():
        for c in chans:
            if c.decode is None:
                skipped.append(f"{topic} (schema {c.schema or '?'}): {c.why}; skipped")
            if c.bad:
                what = "valid JSON" if c.kind == "json" else f"decodable {c.kind}"
                skipped.append(f"{topic}: {c.bad} messages are not {what} ({c.error})")
    found: dict[str, Samples] = {}
    found_topic: dict[str, str] = {}
    used: dict[str, str] = {}
    recorded = Recorded({}, {}, None)
    # the recorded metadata first: the robot it names may name the joints of unnamed JointStates
    for signal, src in sorted(mapping.items(), key=lambda item: item[0] != "meta"):
        naming.recorded_robot = recorded.meta.get("robot") if isinstance(recorded.meta.get("robot"), str) else None
        chans = by_topic.get(src.topic, [])
        if not chans:
            if src.origin != DEFAULT:
                raise TopicNotFound(source, signal, src.topic, f"no such topic; topics present: {present(by_topic)}")
            continue
        # in file order, as recorded (channels of one topic merged by their place in the file)
        pairs = [(lt, m) for _, lt, m in sorted(((at, lt, m) for c in chans for at, lt, m in zip(c.places, c.logs, c.msgs)),
                                                 key=lambda p: p[0])]
        if not pairs:
            continue
        log_ns = np.array([p[0] for p in pairs], dtype=np.int64)
        msgs = [p[1] for p in pairs]
        kind = chans[0].kind
        if signal == "meta":
            doc = meta_document("json" if kind == "json" else kind, msgs, src.topic, skipped)
            if doc is not None:
                recorded = Recorded.from_doc(doc)
                used[signal] = f"{src.topic}:{src.field}"
            continue
        block = _signal(signal, src, kind, msgs, log_ns, robot, source, skipped, naming)
        if block is not None:
            found[signal], found_topic[signal] = block, src.topic
            used[signal] = f"{src.topic}:{src.field}"
    t0 = choose_t0(found, recorded.t0_ns)
    listing = _listing(by_topic)
    meta = {**recorded.meta, "source": source, "format": "mcap", "topics": listing,
            "topics_present": [t["topic"] for t in listing], "topics_used": used, "skipped": skipped,
            "message_counts": {t["topic"]: t["count"] for t in listing}, **provenance(mapping, used, resolution),
            "container": _container(path, channels)}
    if notes or naming.notes:
        meta["reader_notes"] = [*notes, *naming.notes]
    return RawLog(streams_from_samples(found, found_topic, t0), meta, t0_ns=t0, truth_values=recorded.truth)


def _signal(signal: str, src: Source, kind: str, msgs: list[Any], log_ns: np.ndarray, robot: RobotModel | None,
            source: str, skipped: list[str], naming: JointNaming | None = None) -> Samples | None:
    """One signal from the messages of its topic: ROS messages by their type (``kind``), JSON
    ones by what the first message looks like."""
    if kind != "json":
        if kind != JOINT_STATE:
            return message_signal(signal, kind, msgs, log_ns, robot, src.topic, source, skipped, src.field)
        report = DecodeReport()
        cols = joint_columns_from_messages(msgs, log_ns, report)
        report_notes(src.topic, report, skipped)
        return joint_state_signals(cols, [(signal, src)], src.topic, skipped, naming).get(signal)
    first = msgs[0] if isinstance(msgs[0], dict) else {}
    if signal not in JOINT_SIGNALS and signal not in SERIES_GROUPS:
        return message_signal(signal, "json", msgs, log_ns, robot, src.topic, source, skipped, src.field)
    if "name" in first:
        report = DecodeReport()
        cols = joint_columns_from_messages(msgs, log_ns, report)
        report_notes(src.topic, report, skipped)
        return joint_state_signals(cols, [(signal, src)], src.topic, skipped, naming).get(signal)
    if "data" in first and isinstance(first["data"], list) and signal not in SERIES_GROUPS:
        return message_signal(signal, "json-array", msgs, log_ns, robot, src.topic, source, skipped, src.field)
    skipped.append(f"{signal}: {src.topic} messages have neither 'name' (JointState-like) nor a 'data' array")
    return None


def _container(path: Path, channels: dict[int, _Channel]) -> dict:
    firsts = [c.first_ns for c in channels.values() if c.first_ns is not None]
    lasts = [c.last_ns for c in channels.values() if c.last_ns is not None]
    start = min(firsts) if firsts else None
    compression = ", ".join(sorted(chunk_compression(path))) or "none (no chunk index)"
    span = max(lasts) - start if start is not None else None
    return container_info(start, span, sum(c.count for c in channels.values()), compression)


def _listing(by_topic: dict[str, list[_Channel]]) -> list[dict]:
    listing = []
    for topic in sorted(by_topic):
        chans = by_topic[topic]
        count = sum(c.count for c in chans)
        firsts = [c.first_ns for c in chans if c.first_ns is not None]
        lasts = [c.last_ns for c in chans if c.last_ns is not None]
        rate = None
        if count > 1 and firsts and max(lasts) > min(firsts):
            rate = round((count - 1) / ((max(lasts) - min(firsts)) / 1e9), 3)
        kind = chans[0].schema or chans[0].encoding
        listing.append({"topic": topic, "type": kind, "count": count, "rate_hz": rate})
    return listing
