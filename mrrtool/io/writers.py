"""Writing a JointLog as a ROS1 bag, a ROS2 MCAP or a ROS2 sqlite3 (``.db3``) file.

The default topics (``WRITE_TOPICS``, ``/odom``, ``/wrist/wrench``, ``/truth``, ``/mrrtool/derived``, ``/mrrtool/meta``)
for whatever signals the log has, through rosbags' writers. Payloads are serialized column-wise
(``codec.py``): JointState through ``encode_joint_states``, Odometry and WrenchStamped through a
byte template located with sentinel values; uncompressed bags and MCAP files are filled chunk by
chunk (``rosbags_internals.py``). Float64 values are stored bit-exact and stamps as
``t0_ns + round(t·1e9)`` ns (a time off the ns grid moves by at most 0.5 ns, once); the base yaw
goes through a quaternion chosen (among the nearest representable ones) so that the reader's
formula gives back the same float64 (exact for yaw in [-π, π]; other angles come back wrapped).
Recorded metadata, ``t0_ns`` and scalar truth go to ``/mrrtool/meta``.

Compression (``COMPRESSIONS``; ``DEFAULT_COMPRESSION`` when not told): ROS1 bags in lz4 or bz2
chunks, MCAP in zstd (the default) or lz4 chunks — rosbags' MCAP writer has zstd only, so for lz4
its chunk compressor is swapped for lz4 frames (``_chunk_codec``); a ``.db3`` is never compressed
(rosbag2's file/message compression would make a bare ``.db3`` unreadable without its metadata).
Every MCAP file has its CRC-32s: of each chunk and of the data section (``store_crcs``) and of the
summary section, written into the footer once the file is complete (``store_summary_crc``).

``write_copy`` writes a ROS log's recorded topics (``passthrough.CopySource``) into another ROS
format: every connection as it was recorded, every message with its log time, bytes unchanged
within ROS1 or within CDR and re-serialized between them (``transcode.py``), a chunk at a time;
optionally with a ``JointLog``'s signal topics beside them, merged in time order. Bags and MCAP
files are filled in bulk (``rosbags_internals.py``) with or without chunk compression; a
``.db3`` takes its messages one by one (rosbags' sqlite writer).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys.store import Typestore

from ..errors import BadInput, InvalidParameter
from ..log import JointLog
from ..output import json_default
from .codec import check_stamps, encode_joint_states, sentinel_layout
from .rosbags_internals import bulk_writer, store_crcs
from .signals import JOINT_STATE, ODOMETRY, STRING, WRENCH, quat_to_yaw
from .topics import DEFAULT_TOPICS
from .transcode import copy_runs
from .typestore import stock_store

if TYPE_CHECKING:
    from .passthrough import CopySource, MessageBatch, OutputPlan

WRITE_TOPICS = {  # topic -> {JointState field: signal}
    "/joint_states": {"position": "q", "velocity": "dq", "effort": "tau_s"},
    "/joint_commands": {"effort": "tau_cmd"},
    "/joint_references": {"position": "q_des"},
    "/joint_modes": {"position": "mode"},
}
#: chunk compressions each writer supports ("none" everywhere but in a .db3 only)
COMPRESSIONS = {"ros1": ("none", "lz4", "bz2"), "ros2-mcap": ("none", "lz4", "zstd"), "ros2-db3": ("none",)}
#: the compression of a writer not told one: MCAP chunked and zstd-compressed, bags as rosbag1 writes them
DEFAULT_COMPRESSION = {"ros1": "none", "ros2-mcap": "zstd", "ros2-db3": "none"}
BULK_WRITE = True  # tests switch it off to compare with rosbags' per-message writes
Payload = tuple[str, str, np.ndarray, np.ndarray]  # (topic, msgtype, stamps (n,), (n, L) uint8 messages)


def write_ros(log: JointLog, path: Path, kind: str, persisted_meta: dict, compression: str | None = None,
              passthrough: CopySource | None = None) -> None:
    """Write ``log`` as a ROS1 bag (``ros1``), ROS2 MCAP (``ros2-mcap``) or sqlite3 (``ros2-db3``).

    ``path`` must not exist; exactly one file is created there (rosbag2's folder is written next
    to it and its single storage file moved into place). ``compression`` is one of
    ``COMPRESSIONS[kind]`` (None: ``DEFAULT_COMPRESSION[kind]``); ``passthrough``: the recorded
    topics of a ROS input, written beside the signals (``write_copy``; the signals' topics must
    not be among them).
    """
    if passthrough is not None:
        write_copy(passthrough, path, kind, compression, log=log, persisted_meta=persisted_meta)
        return
    compression = check_compression(kind, compression)
    path = Path(path)
    stamps = _log_stamps(log, path, kind)
    if kind == "ros1":
        _write_ros1(log, path, stamps, persisted_meta, compression)
    elif kind in ("ros2-mcap", "ros2-db3"):
        _write_ros2(log, path, stamps, persisted_meta, kind, compression)
    else:
        raise BadInput(f"{path}: cannot write format {kind!r}; expected ros1, ros2-mcap or ros2-db3")


def check_compression(kind: str, compression: str | None) -> str:
    """The chunk compression to write format ``kind`` with (None: its default; a CSV has only
    ``none``, it is gzipped by its ``.gz`` extension); InvalidParameter if the writer lacks it."""
    if compression is None:
        return DEFAULT_COMPRESSION.get(kind, "none")
    if compression not in COMPRESSIONS.get(kind, ("none",)):
        raise InvalidParameter("compression", f"{compression!r} is not available for {kind}; "
                               f"choose one of {', '.join(COMPRESSIONS.get(kind, ('none',)))}")
    return compression


def _log_stamps(log: JointLog, path: Path, kind: str) -> np.ndarray:
    """The log's sample times as ROS stamps (ns); ``BadInput`` when a bag cannot hold them."""
    first, last = log.t0_ns + log.t[0] * 1e9, log.t0_ns + log.t[-1] * 1e9
    if first < 0 or last >= 2.0**63:
        raise BadInput(f"{path}: absolute times {first:.0f}..{last:.0f} ns are outside what a ROS bag "
                       "can store (0 to 2^63 ns since the epoch)")
    stamps = log.t0_ns + np.rint(log.t * 1e9).astype(np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise BadInput(f"{path}: time steps below 1 ns cannot be stored in a ROS bag")
    try:
        check_stamps(stamps, "ros1" if kind == "ros1" else "cdr")
    except ValueError as err:
        raise BadInput(f"{path}: the log's {err}") from None
    return stamps


def signal_topics(log: JointLog) -> dict[str, list[str]]:
    """The topics ``write_ros`` writes for ``log``, each with the signals it carries."""
    out: dict[str, list[str]] = {}
    if log.joint_names:
        for topic, fields in WRITE_TOPICS.items():
            carried = [s for s in fields.values() if getattr(log, s) is not None]
            if carried:
                out[topic] = carried
    for group, series in log.series_groups().items():
        if series:
            out[DEFAULT_TOPICS[group].topic] = [group]
    if log.base is not None:
        out["/odom"] = ["base"]
    if log.wrench is not None:
        out["/wrist/wrench"] = ["wrench"]
    out["/mrrtool/meta"] = ["meta"]
    return out


def yaw_to_quat(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) of a pure-yaw quaternion whose ``quat_to_yaw`` is exactly ``yaw``.

    ``z, w = sin(yaw/2), cos(yaw/2)``, nudged by a few ulps where needed so that
    ``2·atan2(z, w)`` reproduces the float64 ``yaw`` bit for bit. Angles outside [-π, π] are
    wrapped first (they come back wrapped).
    """
    yaw = np.asarray(yaw, dtype=np.float64)
    wrapped = np.where((yaw > np.pi) | (yaw < -np.pi), np.arctan2(np.sin(yaw), np.cos(yaw)), yaw)
    z, w = np.sin(wrapped / 2), np.cos(wrapped / 2)
    idx = np.flatnonzero(quat_to_yaw(0.0, 0.0, z, w) != wrapped)
    for dz in (0, 1, -1, 2, -2, 3, -3):
        for dw in (0, 1, -1, 2, -2, 3, -3):
            if not idx.size:
                break
            zc, wc = _ulps(z[idx], dz), _ulps(w[idx], dw)
            ok = quat_to_yaw(0.0, 0.0, zc, wc) == wrapped[idx]
            z[idx[ok]], w[idx[ok]] = zc[ok], wc[ok]
            idx = idx[~ok]
    return z, w


def _ulps(x: np.ndarray, k: int) -> np.ndarray:
    out = x.copy()
    for _ in range(abs(k)):
        out = np.nextafter(out, np.inf if k > 0 else -np.inf)
    return out


def _payloads(log: JointLog, stamps: np.ndarray, persisted_meta: dict, store: Typestore, encoding: str
              ) -> list[Payload]:
    """Every topic the log fills, its messages serialized."""
    out: list[Payload] = []
    names = tuple(log.joint_names)
    for topic, fields in WRITE_TOPICS.items():
        arrays = {f: getattr(log, s) for f, s in fields.items()}
        if all(a is None for a in arrays.values()) or not names:
            continue
        block, _ = encode_joint_states(stamps, names, arrays, encoding)
        out.append((topic, JOINT_STATE, stamps, block))
    for group, series in log.series_groups().items():
        if series:
            block, _ = encode_joint_states(stamps, tuple(series), {"position": np.column_stack(list(series.values()))},
                                           encoding)
            out.append((DEFAULT_TOPICS[group].topic, JOINT_STATE, stamps, block))
    if log.base is not None:
        z, w = yaw_to_quat(log.base[:, 2])
        layout = sentinel_layout(_serializer(store, ODOMETRY, encoding, _build_odometry), 4, encoding)
        out.append(("/odom", ODOMETRY, stamps, layout.fill(stamps, [log.base[:, 0], log.base[:, 1], z, w])))
    if log.wrench is not None:
        layout = sentinel_layout(_serializer(store, WRENCH, encoding, _build_wrench), 6, encoding)
        out.append(("/wrist/wrench", WRENCH, stamps, layout.fill(stamps, [log.wrench[:, k] for k in range(6)])))
    doc = {"format": "mrrtool-ros/1", "t0_ns": int(log.t0_ns), "truth": log.truth_values, "meta": persisted_meta}
    msg = store.types[STRING](data=json.dumps(doc, default=json_default))
    raw = bytes(_serialize(store, msg, STRING, encoding))
    out.append(("/mrrtool/meta", STRING, stamps[:1], np.frombuffer(raw, dtype=np.uint8)[None, :]))
    return out


def _serialize(store: Typestore, msg: object, msgtype: str, encoding: str) -> memoryview:
    return store.serialize_cdr(msg, msgtype) if encoding == "cdr" else store.serialize_ros1(msg, msgtype)


def _serializer(store: Typestore, msgtype: str, encoding: str, build: Callable[..., object]
                ) -> Callable[[int, int, list[float]], bytes]:
    """``serialize(sec, nsec, floats)`` for ``codec.sentinel_layout``."""
    return lambda sec, nsec, floats: bytes(_serialize(store, build(store, sec, nsec, floats), msgtype, encoding))


def _header(store: Typestore, sec: int, nsec: int, frame_id: str = "") -> Any:
    header: Any = store.types["std_msgs/msg/Header"]
    seq = {"seq": 0} if "seq" in header.__dataclass_fields__ else {}  # ROS1 headers carry seq
    return header(**seq, stamp=store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id)


def _build_odometry(store: Typestore, sec: int, nsec: int, v: list[float]) -> object:
    T = store.types
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=v[2], w=v[3]))
    twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                          angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
    return T[ODOMETRY](
        header=_header(store, sec, nsec, "odom"), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))


def _build_wrench(store: Typestore, sec: int, nsec: int, v: list[float]) -> object:
    T = store.types
    V = T["geometry_msgs/msg/Vector3"]
    return T[WRENCH](header=_header(store, sec, nsec, "wrist"), wrench=T["geometry_msgs/msg/Wrench"](
        force=V(x=v[0], y=v[1], z=v[2]), torque=V(x=v[3], y=v[4], z=v[5])))


def _interleaved(payloads: list[Payload]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, topic index, row) of all messages in time order (ties: topic order)."""
    if not payloads:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    ts = np.concatenate([p[2] for p in payloads])
    which = np.concatenate([np.full(p[2].size, k) for k, p in enumerate(payloads)])
    row = np.concatenate([np.arange(p[2].size) for p in payloads])
    order = np.lexsort((which, ts))
    return ts[order], which[order], row[order]


def _write_all(writer: Any, conns: list[Any], payloads: list[Payload]) -> None:
    """All messages in time order: in bulk (whole chunks at a time) where the writer's chunk
    bookkeeping is the one we know, else one ``writer.write`` call per message."""
    ts, which, row = _interleaved(payloads)
    blocks = [p[3] for p in payloads]
    bulk = bulk_writer(writer) if BULK_WRITE else None
    if bulk is not None:
        bulk.write(conns, ts, which, row, blocks)
        return
    write = writer.write
    for t, k, r in zip(ts.tolist(), which.tolist(), row.tolist()):
        write(conns[k], t, blocks[k][r].tobytes())


def _ros1_writer(path: Path, compression: str) -> Any:
    writer = Ros1Writer(path)
    if compression != "none":
        writer.set_compression(Ros1Writer.CompressionFormat[compression.upper()])
    return writer


def _write_ros1(log: JointLog, path: Path, stamps: np.ndarray, persisted_meta: dict, compression: str) -> None:
    store = stock_store("ROS1_NOETIC")
    payloads = _payloads(log, stamps, persisted_meta, store, "ros1")
    with _ros1_writer(path, compression) as writer:
        conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
        _write_all(writer, conns, payloads)


def _ros2_writer(bag: Path, kind: str, compression: str) -> Any:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode

    plugin = StoragePlugin.MCAP if kind == "ros2-mcap" else StoragePlugin.SQLITE3
    writer = Ros2Writer(bag, version=9, storage_plugin=plugin)
    if compression in ("zstd", "lz4"):  # chunk compression inside the MCAP file ("storage" mode)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    return writer


def _chunk_codec(writer: Any, compression: str) -> None:
    """Make the open MCAP ``writer`` compress its chunks with lz4 frames instead of zstd (rosbags
    has zstd only; its storage keeps the chunk compression's name and function in two fields)."""
    st = getattr(writer, "storage", None)
    if compression == "lz4" and st is not None:
        import lz4.frame

        st.compression, st.compressor = "lz4", lz4.frame.compress


#: offsets in the MCAP footer record (opcode, length, summary start, summary offset start, CRC)
#: and the sizes of the footer and the closing magic
_SUMMARY_START_AT, _SUMMARY_CRC_AT, _FOOTER_SIZE, _MAGIC_SIZE = 9, 25, 29, 8


def store_summary_crc(path: Path) -> int | None:
    """Write the CRC-32 of an MCAP file's summary section into its footer; return it.

    The CRC covers the summary from its start up to and including the footer's summary offset
    start field (the MCAP specification). None, file unchanged, when the file has no summary
    section or does not end in a footer.
    """
    with open(path, "r+b") as fh:
        size = fh.seek(0, os.SEEK_END)
        footer_at = size - _MAGIC_SIZE - _FOOTER_SIZE
        if footer_at < _MAGIC_SIZE:
            return None
        fh.seek(footer_at)
        footer = fh.read(_FOOTER_SIZE)
        start = int.from_bytes(footer[_SUMMARY_START_AT:_SUMMARY_START_AT + 8], "little")
        if footer[0] != 0x02 or not _MAGIC_SIZE <= start < footer_at:
            return None
        fh.seek(start)
        crc = zlib.crc32(fh.read(footer_at + _SUMMARY_CRC_AT - start))
        fh.seek(footer_at + _SUMMARY_CRC_AT)
        fh.write(crc.to_bytes(4, "little"))
    return crc


def _ros2_storage(path: Path, write: Callable[[Path], None]) -> None:
    """Run ``write(folder)`` (a rosbag2 writer into ``folder``), move its one storage file to
    ``path`` and, for an MCAP file, store its summary CRC."""
    # named before it is made, so a signal at any moment (even inside mkdir) finds it in the clean-up
    folder = path.parent / f".{path.name}.{secrets.token_hex(4)}"
    bag = folder / "bag"
    try:
        folder.mkdir()
        write(bag)
        files = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
        if len(files) != 1:
            raise RuntimeError(f"rosbag2 writer produced {len(files)} storage files, expected 1")
        os.replace(files[0], path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    if files[0].suffix == ".mcap":
        store_summary_crc(path)


def ros2_file(path: Path, kind: str, compression: str | None, fill: Callable[[Any], None]) -> None:
    """Write one ROS2 storage file at ``path`` (``kind`` ``ros2-mcap`` or ``ros2-db3``, must not
    exist): ``fill(writer)`` adds connections and messages to an open rosbags writer with the
    chunk ``compression`` (None: the default) and the CRCs stored (module docstring)."""
    compression = check_compression(kind, compression)

    def write(bag: Path) -> None:
        with _ros2_writer(bag, kind, compression) as writer:
            store_crcs(writer)
            _chunk_codec(writer, compression)
            fill(writer)

    _ros2_storage(Path(path), write)


def _write_ros2(log: JointLog, path: Path, stamps: np.ndarray, persisted_meta: dict, kind: str,
                compression: str) -> None:
    store = stock_store("ROS2_HUMBLE")
    payloads = _payloads(log, stamps, persisted_meta, store, "cdr")

    def fill(writer: Any) -> None:
        conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
        _write_all(writer, conns, payloads)

    ros2_file(path, kind, compression, fill)


# -- copying a ROS log's recorded topics --------------------------------------------------------


@dataclass
class CopyResult:
    """What ``write_copy`` wrote: per output topic (messages, bytes), the topics re-serialized,
    the added signal topics, and notes on what the output format does not hold."""

    topics: dict[str, list[int]] = field(default_factory=dict)
    converted: list[str] = field(default_factory=list)
    added: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    bulk: bool = False

    @property
    def messages(self) -> int:
        return sum(n for n, _ in self.topics.values())


def write_copy(source: CopySource, path: Path, kind: str, compression: str | None = None, *,
               log: JointLog | None = None, persisted_meta: dict | None = None,
               add: dict[str, list[str]] | None = None) -> CopyResult:
    """Write every recorded topic of ``source`` into a new ROS log at ``path`` (``kind``
    ``ros1``, ``ros2-mcap``, ``ros2-db3``), and with ``log`` its signal topics beside them
    (``add``: the topics of ``signal_topics(log)`` to write, default all; none may be a recorded
    topic's name).

    ``path`` must not exist; one file is created there. Raises ``BadInput`` for a message or
    topic that cannot be read or re-serialized, ``InvalidParameter`` for a signal topic whose
    name a recorded topic holds.
    """
    from .passthrough import FastPathFailed, output_connections

    compression = check_compression(kind, compression)
    path = Path(path)
    plan = output_connections(source, kind)
    payloads: list[Payload] = []
    encoding = "ros1" if kind == "ros1" else "cdr"
    store = stock_store("ROS1_NOETIC" if kind == "ros1" else "ROS2_HUMBLE")
    if log is not None:
        wanted = set(signal_topics(log) if add is None else add)
        recorded = {t.lstrip("/") for t in source.topics()}
        clash = sorted(t for t in wanted if t.lstrip("/") in recorded)
        if clash:
            raise InvalidParameter("add", f"{', '.join(clash)}: a recorded topic of {source.path} has that name")
        stamps = _log_stamps(log, path, kind)
        payloads = [p for p in _payloads(log, stamps, persisted_meta or {}, store, encoding) if p[0] in wanted]
    for fast in (True, False):
        result = CopyResult(converted=list(plan.converted), added=[p[0] for p in payloads], notes=list(plan.notes))
        try:
            if kind == "ros1":
                with _ros1_writer(path, compression) as writer:
                    _copy_into(writer, source, plan, payloads, store, fast, result)
            else:
                def fill(writer: Any, fast: bool = fast, result: CopyResult = result) -> None:
                    _copy_into(writer, source, plan, payloads, store, fast, result)

                ros2_file(path, kind, compression, fill)
            return result
        except FastPathFailed:
            if path.exists():
                path.unlink()
            if not fast:
                raise
    raise AssertionError("unreachable")  # pragma: no cover


def _copy_into(writer: Any, source: CopySource, plan: OutputPlan, payloads: list[Payload], store: Typestore,
               fast: bool, result: CopyResult) -> None:
    """The connections and messages of ``source`` (and the ``payloads``) into the open ``writer``."""
    is_ros1 = isinstance(writer, Ros1Writer)
    conns = [_add_connection(writer, oc, is_ros1) for oc in plan.connections]
    conns += [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
    names = [oc.topic for oc in plan.connections] + [p[0] for p in payloads]
    for name in names:
        result.topics.setdefault(name, [0, 0])
    out_of = np.array([plan.index[c.key] for c in source.connections], dtype=np.int64)
    bulk = bulk_writer(writer) if BULK_WRITE else None
    result.bulk = bulk is not None
    extra = _Added(payloads, len(plan.connections))
    counts = np.zeros(len(conns), dtype=np.int64)
    sizes = np.zeros(len(conns), dtype=np.int64)
    differs = 0
    for batch in source.batches(fast):
        differs += batch.publish_differs
        which = out_of[batch.conn]
        buf, off, length = _converted(batch, which, plan, source)
        ts = batch.log_ns
        if extra.pending:
            ts, which, buf, off, length = extra.merge(ts, which, buf, off, length, int(ts.max()) if ts.size else None)
        _write_messages(writer, bulk, conns, ts, which, buf, off, length, counts, sizes)
    if extra.pending:
        e = np.zeros(0, dtype=np.int64)
        ts, which, buf, off, length = extra.merge(e, e, np.zeros(0, dtype=np.uint8), e, e, None)
        _write_messages(writer, bulk, conns, ts, which, buf, off, length, counts, sizes)
    for k, name in enumerate(names):
        result.topics[name][0] += int(counts[k])
        result.topics[name][1] += int(sizes[k])
    if differs:
        result.notes.append(f"rosbag2 writers keep one time per message: {differs} MCAP message(s) whose publish "
                            "time differs from their log time keep the log time only")


def _add_connection(writer: Any, oc: Any, is_ros1: bool) -> Any:
    if is_ros1:
        return writer.add_connection(oc.topic, oc.msgtype, msgdef=oc.msgdef, md5sum=oc.md5sum, callerid=oc.callerid,
                                     latching=oc.latching)
    return writer.add_connection(oc.topic, oc.msgtype, msgdef=oc.msgdef, rihs01=oc.digest,
                                 serialization_format=oc.serialization_format, offered_qos_profiles=oc.qos)


def _converted(batch: MessageBatch, which: np.ndarray, plan: OutputPlan, source: CopySource
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The batch's messages in the output's serialization: (buffer, offsets, lengths)."""
    from .codec import UndecodableMessage

    targets = [int(w) for w in np.unique(which) if plan.connections[int(w)].transcoder is not None]
    if not targets:
        return batch.buf, batch.offsets, batch.lengths
    off, length = batch.offsets.copy(), batch.lengths.copy()
    parts, size = [], 0
    if len(targets) < np.unique(which).size:  # some messages stay as they are
        parts, size = [batch.buf], batch.buf.size
    for w in targets:
        m = which == w
        oc = plan.connections[w]
        try:
            out, o, n = oc.transcoder.convert(batch.buf, batch.offsets[m], batch.lengths[m])
        except UndecodableMessage as err:
            first = np.flatnonzero(m)[0]
            raise BadInput(f"{source.path}: {oc.topic} ({oc.msgtype}): a message (log time "
                           f"{int(batch.log_ns[first])} ns) cannot be re-serialized: {err}") from None
        off[m], length[m] = o + size, n
        parts.append(out)
        size += out.size
    return (np.concatenate(parts) if len(parts) > 1 else parts[0]), off, length


class _Added:
    """The signal payloads, handed out in time order beside the copied messages."""

    def __init__(self, payloads: list[Payload], first_conn: int) -> None:
        self.ts, which, row = _interleaved(payloads)
        self.which = which + first_conn
        blocks = [p[3] for p in payloads]
        self.lengths = np.array([b.shape[1] for b in blocks], dtype=np.int64)[which] if payloads else which
        starts = np.zeros(len(blocks), dtype=np.int64)
        if blocks:
            np.cumsum([b.size for b in blocks[:-1]], out=starts[1:])
            self.flat = np.concatenate([b.ravel() for b in blocks])
            widths = np.array([b.shape[1] for b in blocks], dtype=np.int64)
            self.offsets = starts[which] + row * widths[which]
        else:
            self.flat, self.offsets = np.zeros(0, dtype=np.uint8), which
        self.done = 0

    @property
    def pending(self) -> bool:
        return self.done < self.ts.size

    def merge(self, ts: np.ndarray, which: np.ndarray, buf: np.ndarray, off: np.ndarray, length: np.ndarray,
              until: int | None) -> tuple[np.ndarray, ...]:
        """The copied messages with the signal messages stamped up to ``until`` (None: all left)."""
        end = self.ts.size if until is None else int(np.searchsorted(self.ts, until, side="right"))
        if end <= self.done:
            return ts, which, buf, off, length
        sl = slice(self.done, end)
        self.done = end
        a_ts, a_which, a_len = self.ts[sl], self.which[sl], self.lengths[sl]
        a_off = np.zeros(a_len.size, dtype=np.int64)
        np.cumsum(a_len[:-1], out=a_off[1:])
        a_buf = np.empty(int(a_len.sum()), dtype=np.uint8)  # just these messages' bytes
        copy_runs(a_buf, self.flat, self.offsets[sl], a_off, a_len)
        all_ts = np.concatenate([ts, a_ts])
        order = np.argsort(all_ts, kind="stable")
        return (all_ts[order], np.concatenate([which, a_which])[order], np.concatenate([buf, a_buf]),
                np.concatenate([off, a_off + buf.size])[order], np.concatenate([length, a_len])[order])


def _write_messages(writer: Any, bulk: Any, conns: list[Any], ts: np.ndarray, which: np.ndarray, buf: np.ndarray,
                    off: np.ndarray, length: np.ndarray, counts: np.ndarray, sizes: np.ndarray) -> None:
    if ts.size == 0:
        return
    np.add.at(counts, which, 1)
    np.add.at(sizes, which, length)
    if bulk is not None:
        bulk.write_messages(conns, ts, which, buf, off, length)
        return
    write = writer.write
    for t, k, a, n in zip(ts.tolist(), which.tolist(), off.tolist(), length.tolist()):
        write(conns[k], t, buf[a:a + n].tobytes())
