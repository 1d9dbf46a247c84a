"""Every recorded topic of a ROS log, read to be copied into another ROS log (``convert``).

``open_copy`` opens a ROS1 bag, rosbag2 folder or bare ``.db3`` / ``.mcap`` (the containers of
``ros_read.open_container``) as a ``CopySource``: its connections as recorded (topic, type,
definition, md5 or type hash, caller id and latching, or serialization format and QoS) and its
messages as raw bytes with their log times, in file order, a chunk at a time (``batches``):
ROS1 bags through our index reader, MCAP storage files straight from their chunks (the mcap
stream reader when they have no indexes), anything else through rosbags' readers.

``output_connections`` says what each connection becomes in an output format: the same
connection (ROS1 → ROS1, CDR → CDR: the bytes are copied as they are), or the connection
re-serialized (ROS1 ⇄ CDR, ``transcode.py``), with the definition rosbags' converter would write
(ROS2 headers have no ``seq``; a latched ROS1 topic gets transient-local durability and back).
Types come from the definitions embedded in the input (the stock ROS1 Noetic store when the md5
matches it; the stock ROS2 Humble store for a ``.db3`` without them); a topic that has to be
re-serialized and whose type does not resolve is refused (``BadInput``), never dropped.

``added_signals`` decides which of mrrtool's own signal topics (``ADDED_FIELDS``;
``writers.signal_topics``) a ``--add-signals`` conversion adds beside the recorded ones. ``writers.write_copy`` writes.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput
from .codec import RawBatch
from .errors import FormatError, one_line
from .rosbags_container import ROSBAGS_ERRORS
from .thirdparty import BATCH, MCAP_ERRORS

BATCH_BYTES = 8 << 20  # a batch of messages handed over one by one ends at this many bytes (or BATCH messages)

#: what reading a damaged file's messages raises (the readers' own errors)
READ_ERRORS: tuple[type[BaseException], ...] = (*MCAP_ERRORS, *ROSBAGS_ERRORS, FormatError, OSError)


class FastPathFailed(Exception):
    """The MCAP chunk path did not locate every message: copy again through the stream reader."""


@dataclass
class SourceConnection:
    """One recorded connection. ``msgdef_format`` is ``MSG`` or ``IDL`` (``""``: none recorded);
    ``md5sum``, ``callerid``, ``latching`` are ROS1's, ``digest``, ``serialization_format``,
    ``qos`` (rosbags ``Qos`` objects) ROS2's."""

    key: int
    topic: str
    msgtype: str
    encoding: str  # "ros1" or "cdr"
    msgdef: str = ""
    msgdef_format: str = "MSG"
    md5sum: str = ""
    digest: str = ""
    callerid: str | None = None
    latching: int | None = None
    serialization_format: str = "cdr"
    qos: list = field(default_factory=list)
    count: int = 0


@dataclass
class MessageBatch:
    """Raw messages of several connections: ``buf[offsets[i]:offsets[i] + lengths[i]]`` on
    connection ``conn[i]`` (a ``SourceConnection.key``) at log time ``log_ns[i]``."""

    buf: np.ndarray
    offsets: np.ndarray
    lengths: np.ndarray
    log_ns: np.ndarray
    conn: np.ndarray
    publish_differs: int = 0  # MCAP messages whose publish time is not their log time

    @property
    def size(self) -> int:
        return int(self.offsets.size)

    @classmethod
    def from_messages(cls, datas: list, log_ns: list[int], conns: list[int]) -> MessageBatch:
        raw = RawBatch.from_messages(datas, log_ns)
        return cls(raw.buf, raw.offsets, raw.lengths, raw.log_ns, np.asarray(conns, dtype=np.int64))


class CopySource(contextlib.AbstractContextManager):
    """The recorded connections and messages of an open ROS log (see the module docstring).

    ``connections[k].key == k``; ``MessageBatch.conn`` holds these keys."""

    def __init__(self, path: Path, fmt: str, container: Any) -> None:
        self.path, self.fmt, self.container = path, fmt, container
        self.encoding = container.encoding
        self.connections: list[SourceConnection] = []
        self._ros1_keys: dict[int, int] = {}  # ROS1 connection id -> key
        self._reader_keys: list[dict[int, int]] = []  # per rosbags reader: its connection id -> key
        bag = getattr(container, "bag", None)
        if bag is not None:  # our ROS1 index reader
            from rosbags.typesys.msg import normalize_msgtype

            for cid, c in sorted(bag.connections.items()):
                latching = int(c.latching) if c.latching and c.latching.isdigit() else None
                self._ros1_keys[cid] = len(self.connections)
                self.connections.append(SourceConnection(
                    len(self.connections), c.topic, normalize_msgtype(c.msgtype), "ros1", c.msgdef, "MSG", c.md5sum,
                    callerid=c.callerid, latching=latching, count=int(bag.times(cid).size)))
        else:
            for reader in container.readers:
                keys = {}
                for c in reader.connections:
                    keys[c.id] = len(self.connections)
                    self.connections.append(_from_rosbags(len(self.connections), c, self.encoding))
                self._reader_keys.append(keys)

    def topics(self) -> dict[str, tuple[str, int]]:
        """{topic: (message type, messages)} of every recorded topic."""
        out: dict[str, tuple[str, int]] = {}
        for c in self.connections:
            mt, n = out.get(c.topic, (c.msgtype, 0))
            out[c.topic] = (mt, n + c.count)
        return out

    def batches(self, fast: bool = True) -> Iterator[MessageBatch]:
        """Every message, in file order, a chunk (or ``BATCH`` messages) at a time. ``fast``:
        MCAP files from their chunk indexes (``FastPathFailed`` when those do not locate every
        message); else through the stream reader."""
        bag = getattr(self.container, "bag", None)
        try:
            if bag is not None:
                yield from self._ros1_batches(bag)
                return
            for r, reader in enumerate(self.container.readers):
                mcap = _mcap_file(reader, self.container.mcap_files)
                if mcap is not None:
                    yield from self._mcap_batches(r, mcap, fast)
                else:
                    yield from self._rosbags_batches(r, reader)
        except (FastPathFailed, BadInput):
            raise
        except READ_ERRORS as err:
            raise BadInput(f"{self.path}: cannot read its messages: {one_line(err)}") from None

    def _ros1_batches(self, bag: Any) -> Iterator[MessageBatch]:
        from .ros1bag import CHUNK_ERRORS, Ros1Bag

        lut = np.full(max(self._ros1_keys, default=0) + 1, -1, dtype=np.int64)
        for cid, key in self._ros1_keys.items():
            lut[cid] = key
        for chunk in bag.chunks:
            cids = sorted(c for c in chunk.index if c in self._ros1_keys)
            if not cids:
                continue
            try:
                buf = bag.chunk_data(chunk)
                idx = np.concatenate([chunk.index[c] for c in cids])
                conn = np.concatenate([np.full(chunk.index[c].size, lut[c], dtype=np.int64) for c in cids])
                off = idx["off"].astype(np.int64)
                order = np.argsort(off, kind="stable")
                log_ns = idx["sec"].astype(np.int64) * 1_000_000_000 + idx["nsec"].astype(np.int64)
                off, conn, log_ns = off[order], conn[order], log_ns[order]
                data_off, data_len = Ros1Bag._locate(buf, off)
            except CHUNK_ERRORS as err:
                raise BadInput(f"{self.path}: chunk at byte {chunk.pos}: cannot read its messages: "
                               f"{one_line(err)}") from None
            yield MessageBatch(buf, data_off, data_len, log_ns, conn)

    def _rosbags_batches(self, r: int, reader: Any) -> Iterator[MessageBatch]:
        datas: list = []
        times: list[int] = []
        keys: list[int] = []
        key = self._reader_keys[r]
        got = dict.fromkeys(key.values(), 0)
        size = 0
        for conn, ts, data in reader.messages(connections=reader.connections):
            if not isinstance(data, (bytes, memoryview)):  # a row of a damaged sqlite3 file
                raise FormatError(f"a message holds {type(data).__name__}, not bytes (corrupt storage)")
            datas.append(data)
            times.append(ts)
            keys.append(key[conn.id])
            got[key[conn.id]] += 1
            size += len(data)
            if len(datas) >= BATCH or size >= BATCH_BYTES:
                yield MessageBatch.from_messages(datas, times, keys)
                datas, times, keys, size = [], [], [], 0
        if datas:
            yield MessageBatch.from_messages(datas, times, keys)
        short = [self.connections[k] for k, n in got.items() if n < self.connections[k].count]
        if short:
            c = short[0]
            raise BadInput(f"{self.path}: {c.topic}: rosbags yields {got[c.key]} of the {c.count} messages the file "
                           "lists; it cannot be copied whole")

    def _mcap_batches(self, r: int, path: Path, fast: bool) -> Iterator[MessageBatch]:
        """The messages of one MCAP storage file: from its chunks (message indexes), else record by record."""
        from . import mcap_chunks

        mine = [self.connections[k] for k in self._reader_keys[r].values()]
        by_name: dict[tuple[str, str], list[int]] = {}
        for c in mine:
            by_name.setdefault((c.topic, c.msgtype), []).append(c.key)
        with open(path, "rb") as fh:
            try:
                summary = mcap_chunks.read_summary(fh) if fast and mine else None
            except FormatError:
                summary = None
            if summary is None or not summary.chunk_indexes:
                yield from self._mcap_stream(fh, by_name)
                return
            lut = _channel_lut(summary.channels.values(), summary.schemas, by_name)
            if lut is None:
                raise FastPathFailed("channels do not match the recorded connections one to one")
            ids = {int(i) for i in np.flatnonzero(lut >= 0)}
            counts = np.zeros(len(self.connections), dtype=np.int64)
            try:
                for raw in (mcap_chunks.mcap_batches(fh, summary, ids) if ids else ()):
                    rec = raw.offsets - 31
                    chan = raw.buf[rec + 9].astype(np.int64) | (raw.buf[rec + 10].astype(np.int64) << 8)
                    conn = lut[chan]
                    np.add.at(counts, conn, 1)
                    pub = _u64(raw.buf, rec + 23)
                    yield MessageBatch(raw.buf, raw.offsets, raw.lengths, raw.log_ns, conn,
                                       int(np.count_nonzero(pub != raw.log_ns)))
            except FormatError as err:
                raise FastPathFailed(str(err)) from None
            if any(counts[c.key] < c.count for c in mine):
                raise FastPathFailed("the chunk indexes locate fewer messages than the file lists")

    def _mcap_stream(self, fh: Any, by_name: dict[tuple[str, str], list[int]]) -> Iterator[MessageBatch]:
        from mcap.records import Channel, Message, Schema

        from . import mcap_chunks

        fh.seek(0)
        schemas: dict[int, str] = {}
        keys: dict[int, int] = {}
        datas: list = []
        times: list[int] = []
        conns: list[int] = []
        differs = size = 0
        for rec in mcap_chunks.records(fh):  # chunks inflated no further than their declared size
            if isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                found = by_name.get((rec.topic, schemas.get(rec.schema_id, "")), [])
                if found:
                    keys[rec.id] = found[0]
            elif isinstance(rec, Message) and rec.channel_id in keys:
                datas.append(rec.data)
                times.append(rec.log_time)
                conns.append(keys[rec.channel_id])
                differs += rec.publish_time != rec.log_time
                size += len(rec.data)
                if len(datas) >= BATCH or size >= BATCH_BYTES:
                    batch = MessageBatch.from_messages(datas, times, conns)
                    batch.publish_differs, differs, size = differs, 0, 0
                    yield batch
                    datas, times, conns = [], [], []
        if datas:
            batch = MessageBatch.from_messages(datas, times, conns)
            batch.publish_differs = differs
            yield batch

    def __exit__(self, *exc: object) -> None:
        self.container.close()


def _channel_lut(channels: Any, schemas: dict, by_name: dict[tuple[str, str], list[int]]) -> np.ndarray | None:
    """MCAP channel id -> connection key (-1: none), or None when a (topic, type) pair is not one
    connection (several QoS profiles on one topic: told apart by rosbags only)."""
    lut = np.full(65536, -1, dtype=np.int64)  # channel ids are uint16
    for c in channels:
        schema = schemas.get(c.schema_id)
        keys = by_name.get((c.topic, schema.name if schema is not None else ""), [])
        if len(keys) > 1:
            return None
        if keys:
            lut[c.id] = keys[0]
    return lut


def _u64(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    out = np.zeros(at.size, dtype=np.uint64)
    for k in range(8):
        out |= buf[at + k].astype(np.uint64) << np.uint64(8 * k)
    return out.astype(np.int64)


def _mcap_file(reader: Any, mcap_files: list[Path]) -> Path | None:
    """The one MCAP storage file behind ``reader`` when rosbag2 compresses neither files nor
    messages (None: read it through rosbags). ``mcap_files``: the container's bare MCAP files."""
    from .rosbags_internals import mcap_storage_paths

    if getattr(reader, "compression_mode", None):  # "" or None: no rosbag2 compression
        return None
    paths = mcap_storage_paths(reader) if hasattr(reader, "storage") else []
    path = Path(getattr(reader, "path", ""))
    if not paths and any(path.resolve() == m.resolve() for m in mcap_files):
        paths = [path]
    return paths[0] if len(paths) == 1 and paths[0].suffix == ".mcap" else None


def _from_rosbags(key: int, c: Any, encoding: str) -> SourceConnection:
    fmt = getattr(c.msgdef.format, "name", "NONE")
    out = SourceConnection(key, c.topic, c.msgtype, encoding, c.msgdef.data or "", fmt if fmt in ("MSG", "IDL") else "",
                           count=int(c.msgcount))
    if encoding == "ros1":
        out.md5sum, out.callerid, out.latching = c.digest, c.ext.callerid, c.ext.latching
    else:
        out.digest, out.serialization_format = c.digest, c.ext.serialization_format
        out.qos = list(c.ext.offered_qos_profiles)
    return out




def open_copy(path: str | Path, fmt: str) -> CopySource:
    """The ``CopySource`` of a ROS log (``fmt``: ``detect_format``'s ros1, ros2-mcap, ros2-db3,
    ros2-dir); ``BadInput`` if it cannot be opened."""
    from .ros_read import open_container

    path = Path(path)
    cont = open_container(path, fmt)
    try:
        return CopySource(path, fmt, cont)
    except BaseException:
        cont.close()
        raise


# -- what each connection becomes in the output ----------------------------------------------


@dataclass
class OutputConnection:
    """A connection of the output: ROS1 (``msgdef``, ``md5sum``, ``callerid``, ``latching``) or ROS2
    (``msgdef``, ``digest``, ``serialization_format``, ``qos``); ``transcoder`` re-serializes
    the messages of the source connections mapped to it (None: copied as they are)."""

    topic: str
    msgtype: str
    msgdef: str
    md5sum: str = ""
    digest: str = ""
    callerid: str | None = None
    latching: int | None = None
    serialization_format: str = "cdr"
    qos: list = field(default_factory=list)
    transcoder: Any = None

    def identity(self, ros1: bool) -> tuple:
        """What makes two output connections one: rosbags' writers refuse a second connection
        equal in all of it (ROS1: every field; ROS2: topic, type, serialization format, QoS)."""
        if ros1:
            return (self.topic, self.msgtype, self.msgdef, self.md5sum, self.callerid, self.latching)
        return (self.topic, self.msgtype, self.serialization_format, tuple(repr(q) for q in self.qos))


@dataclass
class OutputPlan:
    """The output's connections, the output index of each source connection key, and notes on
    what the output format cannot hold (one line each)."""

    connections: list[OutputConnection]
    index: dict[int, int]
    converted: list[str] = field(default_factory=list)  # topics re-serialized
    notes: list[str] = field(default_factory=list)


def output_connections(source: CopySource, kind: str) -> OutputPlan:
    """The output connections for writing ``source`` as ``kind`` (``ros1``, ``ros2-mcap``, ``ros2-db3``).

    Raises ``BadInput`` naming the topic when a connection has to be re-serialized and its type
    does not resolve (or has no counterpart in the output format)."""
    out_enc = "ros1" if kind == "ros1" else "cdr"
    plan = OutputPlan([], {})
    seen: dict[tuple, int] = {}
    seq_topics: list[str] = []
    callerids = qos_dropped = 0
    for c in source.connections:
        if c.encoding == out_enc:
            oc = _same(c, out_enc)
        else:
            oc = _converted(c, out_enc, source.path)
            if c.topic not in plan.converted:
                plan.converted.append(c.topic)
            if out_enc == "cdr" and _has_header(oc.transcoder.store, c.msgtype) and c.topic not in seq_topics:
                seq_topics.append(c.topic)
            callerids += out_enc == "cdr" and bool(c.callerid)
            qos_dropped += out_enc == "ros1" and bool(c.qos)
        ident = oc.identity(out_enc == "ros1")
        if ident not in seen:
            seen[ident] = len(plan.connections)
            plan.connections.append(oc)
        plan.index[c.key] = seen[ident]
    if seq_topics:
        plan.notes.append(f"ROS2 headers have no seq field: the header seq of {_listed(seq_topics)} is not kept "
                          "(a ROS1 bag made from the output has seq 0)")
    if callerids:
        plan.notes.append(f"ROS2 connections have no caller id: the caller ids of {callerids} ROS1 connection(s) are not kept")
    if qos_dropped:
        plan.notes.append(f"ROS1 bags hold no QoS profiles: those of {qos_dropped} connection(s) are not kept "
                          "(transient-local durability becomes latching)")
    return plan


def _listed(topics: list[str], most: int = 6) -> str:
    more = f" and {len(topics) - most} more" if len(topics) > most else ""
    return ", ".join(topics[:most]) + more


def _same(c: SourceConnection, out_enc: str) -> OutputConnection:
    if out_enc == "ros1":
        return OutputConnection(c.topic, c.msgtype, c.msgdef, md5sum=c.md5sum or "*", callerid=c.callerid,
                                latching=c.latching)
    msgdef = c.msgdef
    digest = c.digest
    if not msgdef or not digest:
        store = _cdr_store(c)
        if isinstance(store, str):
            digest = digest or NO_DIGEST
        else:
            msgdef = msgdef or store.generate_msgdef(c.msgtype, ros_version=2)[0]
            digest = digest or _rihs01(store, c.msgtype)
    return OutputConnection(c.topic, c.msgtype, msgdef, digest=digest, serialization_format=c.serialization_format,
                            qos=list(c.qos))


NO_DIGEST = "RIHS01_" + "0" * 64  # rosbags' writer needs a type hash; one that resolves nothing


def _rihs01(store: Any, msgtype: str) -> str:
    try:
        return str(store.hash_rihs01(msgtype))
    except Exception:  # rosbags cannot hash some definitions (e.g. bounded types it does not model)
        return NO_DIGEST


def _converted(c: SourceConnection, out_enc: str, path: Path) -> OutputConnection:
    from rosbags.convert.converter import LATCH

    from .transcode import CDR_TO_ROS1, ROS1_TO_CDR, Transcoder, ros1_header_store, ros2_header_store

    store = _ros1_store(c) if c.encoding == "ros1" else _cdr_store(c)
    what = "a ROS2 file" if out_enc == "cdr" else "a ROS1 bag"
    if isinstance(store, str):
        raise BadInput(f"{path}: topic {c.topic} ({c.msgtype}) cannot be re-serialized for {what}: {store}; "
                       f"an output in its own format ({'.bag' if c.encoding == 'ros1' else '.mcap or .db3'}) "
                       "copies it byte for byte")
    try:
        if out_enc == "cdr":
            ros2 = _cached(ros2_header_store, store, c.msgtype)
            tc = Transcoder(ros2, c.msgtype, ROS1_TO_CDR)
            return OutputConnection(c.topic, c.msgtype, ros2.generate_msgdef(c.msgtype, ros_version=2)[0],
                                    digest=_rihs01(ros2, c.msgtype), qos=list(LATCH) if c.latching else [],
                                    transcoder=tc)
        ros1 = _cached(ros1_header_store, store, c.msgtype)
        msgdef, md5 = ros1.generate_msgdef(c.msgtype)
        tc = Transcoder(store, c.msgtype, CDR_TO_ROS1)
        latched = int(any(getattr(q.durability, "value", 0) == 1 for q in c.qos))
        return OutputConnection(c.topic, c.msgtype, msgdef, md5sum=md5, latching=latched, transcoder=tc)
    except Exception as err:  # rosbags refuses a definition it cannot express in the other version
        raise BadInput(f"{path}: topic {c.topic} ({c.msgtype}) cannot be re-serialized for {what}: "
                       f"{one_line(err)}") from None


_STORES: dict[tuple[int, str, str], Any] = {}


def _cached(make: Any, store: Any, msgtype: str) -> Any:
    """``make(store, msgtype)``, once per store and type (a stock store is registered anew otherwise)."""
    key = (id(store), make.__name__, msgtype)
    hit = _STORES.get(key)
    if hit is None or hit[0] is not store:
        hit = _STORES[key] = (store, make(store, msgtype))
    return hit[1]


def _ros1_store(c: SourceConnection) -> Any:
    """The type store of a ROS1 connection: stock Noetic when the md5 matches, else its embedded
    definition; a reason (str) when neither resolves."""
    from .typestore import DEFINITION_ERRORS, embedded_store, stock_md5, stock_store

    stock = stock_store("ROS1_NOETIC")
    if c.msgtype in stock.types and c.md5sum and stock_md5(c.msgtype) == c.md5sum:
        return stock
    try:
        return _resolved(_fresh(embedded_store(c.msgdef, "MSG", c.msgtype)), c.msgtype, 1)
    except DEFINITION_ERRORS as err:
        return f"its embedded definition does not resolve ({one_line(err)})"


def _cdr_store(c: SourceConnection) -> Any:
    """The type store of a CDR connection: its embedded definition when it resolves, else stock
    Humble; a reason (str) when neither has the type."""
    from .typestore import DEFINITION_ERRORS, embedded_store, stock_store

    why = "no type definition in the file and not a standard ROS2 type"
    if c.msgdef_format in ("MSG", "IDL") and c.msgdef:
        try:
            return _resolved(_fresh(embedded_store(c.msgdef, c.msgdef_format, c.msgtype)), c.msgtype, 2)
        except DEFINITION_ERRORS as err:
            why = f"its embedded definition does not resolve ({one_line(err)})"
    stock = stock_store("ROS2_HUMBLE")
    return stock if c.msgtype in stock.types else why


def _resolved(store: Any, msgtype: str, version: int) -> Any:
    """``store`` once every type ``msgtype`` uses is known to it (``KeyError`` naming one that is not)."""
    from rosbags.typesys.base import TypesysError

    try:
        store.generate_msgdef(msgtype, ros_version=version)
    except TypesysError as err:
        raise KeyError(str(err)) from None
    return store


_EMBEDDED: dict[tuple, Any] = {}


def _fresh(store: Any) -> Any:
    """One store per distinct set of embedded definitions (connections repeat them)."""
    key = tuple(sorted((k, repr(v)) for k, v in store.fielddefs.items()))
    return _EMBEDDED.setdefault(key, store)


def _has_header(store: Any, msgtype: str, seen: set[str] | None = None) -> bool:
    """Whether ``msgtype`` holds a ``std_msgs/Header`` anywhere."""
    from rosbags.interfaces import Nodetype

    seen = set() if seen is None else seen
    if msgtype == "std_msgs/msg/Header":
        return True
    if msgtype in seen or msgtype not in store.fielddefs:
        return False
    seen.add(msgtype)
    for _, desc in store.fielddefs[msgtype][1]:
        sub = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
        if sub[0] == Nodetype.NAME and _has_header(store, sub[1], seen):
            return True
    return False


# -- mrrtool's own signal topics beside the recorded ones ------------------------------------


#: each written topic, the signals it carries and the field each is read back from
ADDED_FIELDS = {"/joint_states": {"q": "position", "dq": "velocity", "tau_s": "effort"},
                "/joint_commands": {"tau_cmd": "effort"}, "/joint_references": {"q_des": "position"},
                "/joint_modes": {"mode": "position"}, "/odom": {"base": "pose"}, "/wrist/wrench": {"wrench": "wrench"},
                "/truth": {"truth": "position"}, "/mrrtool/derived": {"derived": "position"},
                "/mrrtool/meta": {"meta": "data"}}


@dataclass
class Added:
    """What ``--add-signals`` writes: ``topics`` (mrrtool's topics to add, each with its
    signals), ``recorded`` (topics whose signals were read from that very topic and field, so
    they are there already) and ``taken`` (an added topic's name held by a recorded topic)."""

    topics: dict[str, list[str]]
    recorded: dict[str, list[str]]
    taken: list[str]


def added_signals(written: dict[str, list[str]], topics_used: dict[str, str], recorded: list[str]) -> Added:
    """Which of the topics mrrtool would write (``written``: topic -> signals) to add beside the
    ``recorded`` topics, given where the log read each signal (``topics_used``: signal ->
    ``"TOPIC:FIELD"``). A topic name with or without its leading ``/`` is the same topic."""
    names = {t.lstrip("/"): t for t in recorded}
    out = Added({}, {}, [])
    for topic, signals in written.items():
        held = names.get(topic.lstrip("/"))
        if held is None:
            out.topics[topic] = signals
            continue
        fields = ADDED_FIELDS.get(topic, {})
        same = all(topics_used.get(s, "").rpartition(":")[0].lstrip("/") == topic.lstrip("/")
                   and topics_used.get(s, "").rpartition(":")[2] == fields.get(s) for s in signals)
        if same:
            out.recorded[held] = signals
        else:
            out.taken.append(held)
    return out
