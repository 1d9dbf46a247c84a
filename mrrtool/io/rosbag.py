"""ROS logs through rosbags: ROS1 ``.bag``, ROS2 bag folders, bare ``.db3`` / ``.mcap``.

Reading (``read_ros``) returns the streams of the mapped topics (``topics.py``) as a ``RawLog``;
``align.build_log`` aligns them. Per signal:

- ``q``/``dq``/``tau_s``/``tau_cmd``/``q_des``/``mode``/``truth``: ``sensor_msgs/JointState``, the
  mapped field (position / velocity / effort), columns named by the message's joint names (matched
  by name, so topics may list joints in different orders and a message whose names change
  mid-stream still lands in the right columns). ``tau_cmd``, ``q_des`` and ``mode`` may also be
  ``std_msgs/Float64MultiArray`` in the robot's joint order (needs ``robot``).
- ``base``: ``nav_msgs/Odometry`` (also ``PoseStamped``, ``PoseWithCovarianceStamped``): x, y and
  the yaw of the orientation quaternion (``quat_to_yaw``), in [-π, π].
- ``wrench``: ``geometry_msgs/WrenchStamped`` (fx fy fz tx ty tz).
- ``meta``: ``std_msgs/String`` with JSON ``{"truth": {...}, "meta": {...}, "t0_ns": int}``.

Times are ``header.stamp`` when non-zero, else the container's log time. ``t0_ns`` is the
recorded ``t0_ns`` of the meta message when present (so a written log reads back on its own time
base), else the first time of the ``q`` stream, else the earliest stream's.

Robustness (issue #2 item 4): ROS1 bags are indexed by a lean reader of our own
(``columnar.Ros1Bag``; rosbags' reader as fallback) and types are resolved per connection — the
stock Noetic definition when its md5 matches, else the embedded definition — so an old bag whose
embedded definitions do not resolve (PR2: ``MSG: roslib/Header``) still reads. ROS2 types come
from the embedded definitions, else a default ROS2 store (Humble). A rosbag2 folder whose
metadata makes rosbags yield nothing (QoS mismatch in v4 metadata), that has no metadata.yaml
(split bag) or whose metadata cannot be used is read from its bare storage files. Channels whose
type cannot be resolved are listed in ``meta["skipped"]`` and left out; an MCAP whose chunks
lack message indexes (rosbags then yields nothing) is read with the mcap stream reader; a
truncated or corrupt file is refused with one ``BadInput`` line.

Speed: JointState topics are decoded column-wise (``columnar.py``), straight from MCAP chunks
(via the message indexes) and ROS1 chunks (via the bag's index data), without per-message Python
objects; other storages feed the same decoder in batches from rosbags' raw iterator.

Writing (``write_ros``): the default topics for whatever signals the log has, via rosbags'
writers; JointState payloads are serialized column-wise (Odometry and WrenchStamped through a
byte template located with sentinel values). Float64 values are stored bit-exact and stamps as
``t0_ns + round(t·1e9)`` ns (a time off the ns grid moves by at most 0.5 ns, once); the base yaw goes through a quaternion chosen (among the
nearest representable ones) so that the reader's formula gives back the same float64 (exact for
yaw in [-π, π]; other angles come back wrapped). Recorded metadata, ``t0_ns`` and scalar truth
go to ``/mrrtool/meta``.
"""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import BadInput
from ..log import BASE_FIELDS, JOINT_SIGNALS, WRENCH_FIELDS, JointLog
from ..output import json_default
from . import columnar as col
from .align import RawLog, Stream
from .topics import DEFAULT_TOPICS, Source

JOINT_STATE = "sensor_msgs/msg/JointState"
MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
ODOMETRY = "nav_msgs/msg/Odometry"
WRENCH = "geometry_msgs/msg/WrenchStamped"
BASE_TYPES = {  # type -> path to the geometry_msgs/Pose
    ODOMETRY: ("pose", "pose"),
    "geometry_msgs/msg/PoseStamped": ("pose",),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("pose", "pose"),
}
WRENCH_TYPES = {WRENCH: ("wrench",)}
JOINT_FIELDS = col.FIELDS
BATCH = 65536  # messages per batch on the generic (rosbags iterator) path
Progress = Callable[[int, int], None]


# --------------------------------------------------------------------------------------------
# type stores
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _stock(name: str):
    """A stock rosbags type store (cached; never mutated)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(getattr(Stores, name))


@functools.cache
def _stock_md5(msgtype: str) -> str:
    store = _stock("ROS1_NOETIC")
    return store.generate_msgdef(msgtype)[1] if msgtype in store.types else ""


def _embedded_store(msgdef: str, fmt: str, msgtype: str):
    """A fresh type store holding the types of one embedded definition (MSG or IDL text)."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    if fmt == "IDL":
        typs: dict = {}
        sep = "=" * 80 + "\n"
        if msgdef.startswith(f"{sep}IDL: "):
            for part in msgdef.split(sep)[1:]:
                typs.update(get_types_from_idl(part.split("\n", 1)[1]))
        else:
            typs.update(get_types_from_idl(msgdef))
    else:
        typs = get_types_from_msg(msgdef, msgtype)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    if msgtype not in store.types:
        raise ValueError(f"definition does not define {msgtype}")
    return store


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0][:160]}" if text else type(err).__name__


@dataclass
class _Topic:
    """One topic of the file, how to decode it, and what is known without reading it."""

    name: str
    msgtype: str
    count: int
    first_ns: int | None = None
    last_ns: int | None = None
    decode: Callable[[bytes], object] | None = None
    reason: str = ""  # why ``decode`` is None
    columnar: bool = False  # standard JointState layout: the fast decoder applies
    no_fast: bool = False  # the MCAP chunk reader failed: use rosbags' iterator
    conns: list = field(default_factory=list)


def _ros1_decoder(msgtype: str, md5: str, msgdef: str) -> tuple[Callable | None, str, bool]:
    """(deserialize, reason, standard_jointstate) for one ROS1 connection."""
    stock = _stock("ROS1_NOETIC")
    if msgtype in stock.types and md5 and _stock_md5(msgtype) == md5:
        store = stock
    else:
        try:
            store = _embedded_store(msgdef, "MSG", msgtype)
        except Exception as err:
            if msgtype in stock.types:
                return None, (f"embedded definition does not resolve ({_one_line(err)}) and md5 {md5} "
                              f"differs from the stock {msgtype}"), False
            return None, f"embedded definition does not resolve ({_one_line(err)})", False
    fn = functools.partial(store.deserialize_ros1, typename=msgtype)
    standard = msgtype == JOINT_STATE and md5 == _stock_md5(JOINT_STATE)
    return fn, "", standard


def _ros2_decoder(msgtype: str, msgdef_fmt: str, msgdef: str, default_store: str) -> tuple[Callable | None, str, bool]:
    """(deserialize, reason, standard_jointstate) for one ROS2 connection."""
    stock = _stock(default_store)
    store, why = None, ""
    if msgdef_fmt in ("MSG", "IDL") and msgdef:
        try:
            store = _embedded_store(msgdef, msgdef_fmt, msgtype)
        except Exception as err:
            why = f"embedded definition does not parse ({_one_line(err)})"
    if store is None:
        if msgtype not in stock.types:
            return None, why or "no type definition in the file and not a standard ROS2 type", False
        store = stock
    fn = functools.partial(store.deserialize_cdr, typename=msgtype)
    standard = msgtype == JOINT_STATE and (
        store is stock or store.generate_msgdef(msgtype)[0] == stock.generate_msgdef(msgtype)[0])
    return fn, "", standard


# --------------------------------------------------------------------------------------------
# containers: what is in the file, and raw message batches per topic
# --------------------------------------------------------------------------------------------
class _Ros1Container:
    """A ROS1 bag read through our lean index reader."""

    encoding = "ros1"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.fh = open(path, "rb")
        try:
            self.bag = col.Ros1Bag(self.fh, os.path.getsize(path))
        except BaseException:
            self.fh.close()
            raise
        from rosbags.typesys.msg import normalize_msgtype

        self.notes: list[str] = []
        self.topics: dict[str, _Topic] = {}
        for cid, conn in sorted(self.bag.connections.items()):
            msgtype = normalize_msgtype(conn.msgtype)
            times = self.bag.times(cid)
            topic = self.topics.get(conn.topic)
            if topic is None:
                fn, reason, standard = _ros1_decoder(msgtype, conn.md5sum, conn.msgdef)
                topic = self.topics[conn.topic] = _Topic(conn.topic, msgtype, 0, decode=fn, reason=reason,
                                                         columnar=standard)
            elif topic.msgtype != msgtype:
                self.notes.append(f"{conn.topic}: connection {cid} has type {msgtype}, not {topic.msgtype}; ignored")
                continue
            topic.conns.append(cid)
            topic.count += int(times.size)
            if times.size:
                lo, hi = int(times.min()), int(times.max())
                topic.first_ns = lo if topic.first_ns is None else min(lo, topic.first_ns)
                topic.last_ns = hi if topic.last_ns is None else max(hi, topic.last_ns)
        self.duration_ns = None

    def batches(self, topic: _Topic) -> Iterator[col.RawBatch]:
        return self.bag.batches(set(topic.conns))

    def close(self) -> None:
        self.fh.close()


class _RosbagsContainer:
    """One or more rosbags readers (a ROS2 folder, bare storage files, or a ROS1 bag)."""

    def __init__(self, readers: list, encoding: str, mcap_files: list[Path], default_store: str = "ROS2_HUMBLE") -> None:
        self.readers, self.encoding, self.mcap_files = readers, encoding, mcap_files
        self.notes: list[str] = []
        self.topics: dict[str, _Topic] = {}
        starts, ends = [], []
        for reader in readers:
            if reader.message_count:
                starts.append(reader.start_time)
                ends.append(reader.end_time)
            for conn in reader.connections:
                topic = self.topics.get(conn.topic)
                if topic is None:
                    if encoding == "ros1":
                        fn, reason, standard = _ros1_decoder(conn.msgtype, conn.digest, conn.msgdef.data)
                    else:
                        fn, reason, standard = _ros2_decoder(conn.msgtype, conn.msgdef.format.name,
                                                             conn.msgdef.data, default_store)
                    topic = self.topics[conn.topic] = _Topic(conn.topic, conn.msgtype, 0, decode=fn,
                                                             reason=reason, columnar=standard)
                elif topic.msgtype != conn.msgtype:
                    self.notes.append(f"{conn.topic}: a connection has type {conn.msgtype}, not {topic.msgtype}; ignored")
                    continue
                topic.conns.append(conn)
                topic.count += int(conn.msgcount)
        self.duration_ns = (max(ends) - min(starts)) if starts else None

    def batches(self, topic: _Topic) -> Iterator[col.RawBatch]:
        if topic.columnar and self.mcap_files and not topic.no_fast:
            got = 0
            try:
                for batch in self._mcap_fast(topic):
                    got += batch.size
                    yield batch
                if got < topic.count:  # e.g. chunks without message indexes for this channel
                    raise col.FormatError(f"the message indexes locate {got} of {topic.count} messages")
                return
            except col.FormatError as err:
                self.notes.append(f"{topic.name}: fast MCAP decode not possible ({err}); read message by message")
                raise _Restart from None
        got = 0
        for batch in self._generic(topic):
            got += batch.size
            yield batch
        if got == 0 and topic.count and self.mcap_files:
            # rosbags locates MCAP messages through the message indexes; without them it yields none
            self.notes.append(f"{topic.name}: rosbags yields none of the {topic.count} messages; "
                              "read with the mcap stream reader")
            yield from self._mcap_stream(topic)

    def _mcap_stream(self, topic: _Topic) -> Iterator[col.RawBatch]:
        from mcap.records import Channel, Message
        from mcap.stream_reader import StreamReader

        for path in self.mcap_files:
            ids: set[int] = set()
            datas, times = [], []
            with open(path, "rb") as fh:
                for rec in StreamReader(fh).records:
                    if isinstance(rec, Channel) and rec.topic == topic.name:
                        ids.add(rec.id)
                    elif isinstance(rec, Message) and rec.channel_id in ids:
                        datas.append(rec.data)
                        times.append(rec.log_time)
                        if len(datas) >= BATCH:
                            yield col.RawBatch.from_messages(datas, times)
                            datas, times = [], []
            if datas:
                yield col.RawBatch.from_messages(datas, times)

    def _mcap_fast(self, topic: _Topic) -> Iterator[col.RawBatch]:
        from mcap.reader import make_reader

        for path in self.mcap_files:
            with open(path, "rb") as fh:
                try:
                    summary = make_reader(fh).get_summary()
                except Exception as err:
                    raise col.FormatError(f"no usable summary: {_one_line(err)}") from None
                if summary is None:
                    raise col.FormatError("no summary section")
                ids = {c.id for c in summary.channels.values() if c.topic == topic.name}
                if ids:
                    yield from col.mcap_batches(fh, summary, ids)

    def _generic(self, topic: _Topic) -> Iterator[col.RawBatch]:
        for reader in self.readers:
            conns = [c for c in reader.connections if c.topic == topic.name and c.msgtype == topic.msgtype]
            if not conns:
                continue
            datas, times = [], []
            for _, ts, data in reader.messages(connections=conns):
                datas.append(data)
                times.append(ts)
                if len(datas) >= BATCH:
                    yield col.RawBatch.from_messages(datas, times)
                    datas, times = [], []
            if datas:
                yield col.RawBatch.from_messages(datas, times)

    def close(self) -> None:
        for reader in self.readers:
            try:
                reader.close()
            except Exception:
                pass


class _Restart(Exception):
    """The fast path failed part-way: read this topic again on the generic path."""


def _open_ros1(path: Path) -> _Ros1Container | _RosbagsContainer:
    try:
        return _Ros1Container(path)
    except col.FormatError as err:
        ours = str(err)
    from rosbags.rosbag1 import Reader

    reader = Reader(path)
    try:
        reader.open()
    except Exception as err:
        raise BadInput(f"{path}: cannot read ROS1 bag: {ours} ({_one_line(err)})") from None
    cont = _RosbagsContainer([reader], "ros1", [])
    cont.notes.append(f"index reader: {ours}; read with rosbags")
    return cont


def _storage_files(folder: Path) -> list[Path]:
    return sorted([*folder.glob("*.mcap"), *folder.glob("*.db3")])


def _open_bare(files: list[Path], source: Path) -> _RosbagsContainer:
    from rosbags.rosbag2 import Reader

    readers = []
    try:
        for f in files:
            if f.suffix == ".db3":
                _check_sqlite_size(f, source)
            reader = Reader(f)
            try:
                reader.open()
            except Exception as err:
                raise BadInput(f"{source}: cannot read {f.name} (truncated or corrupt?): {_one_line(err)}") from None
            readers.append(reader)
    except BaseException:
        for r in readers:
            r.close()
        raise
    return _RosbagsContainer(readers, "cdr", [f for f in files if f.suffix == ".mcap"])


def _check_sqlite_size(f: Path, source: Path) -> None:
    """Refuse a truncated sqlite3 file: its header records the page size and page count."""
    try:
        with open(f, "rb") as fh:
            head = fh.read(100)
        size = f.stat().st_size
    except OSError as err:
        raise BadInput(f"{source}: cannot read {f.name}: {err.strerror}") from None
    if len(head) < 100 or not head.startswith(b"SQLite format 3\x00"):
        raise BadInput(f"{source}: {f.name} is not an sqlite3 database (truncated or corrupt?)")
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    valid = head[24:28] == head[92:96]  # "in-header database size" is valid
    wal = f.with_name(f.name + "-wal").exists()
    if valid and not wal and pages and size < page * pages:
        raise BadInput(f"{source}: {f.name} is truncated: its header records {pages} pages of {page} bytes "
                       f"({page * pages} bytes) but the file has {size}")


def _open_ros2(path: Path, fmt: str) -> _RosbagsContainer:
    from rosbags.rosbag2 import Reader

    if fmt != "ros2-dir":
        return _open_bare([path], path)
    files = _storage_files(path)
    if not (path / "metadata.yaml").exists():
        cont = _open_bare(files, path)
        cont.notes.append(f"no metadata.yaml: read {len(files)} storage file(s) directly")
        return cont
    reader = Reader(path)
    try:
        reader.open()
    except Exception as err:
        if not files:
            raise BadInput(f"{path}: cannot read rosbag2 folder: {_one_line(err)}") from None
        cont = _open_bare(files, path)
        cont.notes.append(f"metadata.yaml unusable ({_one_line(err)}): read {len(files)} storage file(s) directly")
        return cont
    expected = reader.message_count
    if expected:
        gen = reader.messages()
        try:
            got = next(gen, None)
        except Exception as err:
            reader.close()
            raise BadInput(f"{path}: cannot read rosbag2 folder: {_one_line(err)}") from None
        finally:
            gen.close()
        if got is None and files:
            reader.close()
            cont = _open_bare(files, path)
            cont.notes.append(
                f"metadata.yaml lists {expected} messages but rosbags yields none through it (its "
                f"connections/QoS do not match the storage file): read {len(files)} storage file(s) directly")
            return cont
    store = "ROS2_HUMBLE"
    compressed = reader.compression_mode is not None
    mcap = [] if compressed else [Path(s.path) for s in getattr(reader.storage, "storages", [])
                                  if str(getattr(s, "path", "")).endswith(".mcap")]
    return _RosbagsContainer([reader], "cdr", mcap, store)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def read_ros(path: Path, fmt: str, mapping: dict[str, Source], robot=None,
             progress: Progress | None = None) -> RawLog:
    """Read the mapped topics of a ROS1/ROS2 log into streams (see the module docstring).

    Parameters
    ----------
    path : the ``.bag``, bag folder, ``.db3`` or ``.mcap``.
    fmt : ``ros1``, ``ros2-dir``, ``ros2-db3`` or ``ros2-mcap`` (from ``detect_format``).
    mapping : signal -> Source(topic, field).
    robot : gives the joint order of ``Float64MultiArray`` topics (needed only for those).
    progress : optional ``callback(messages_done, messages_total)`` (the CLI draws a bar).
    """
    path = Path(path)
    try:
        cont = _open_ros1(path) if fmt == "ros1" else _open_ros2(path, fmt)
    except BadInput:
        raise
    except Exception as err:  # rosbags/mcap errors on a damaged file
        raise BadInput(f"{path}: cannot read {fmt} log: {_one_line(err)}") from None
    try:
        return _read(cont, path, fmt, mapping, robot, progress)
    finally:
        cont.close()


def _find_topic(cont, name: str) -> _Topic | None:
    if name in cont.topics:
        return cont.topics[name]
    alt = name[1:] if name.startswith("/") else "/" + name
    return cont.topics.get(alt)


@dataclass
class _Found:
    """A decoded topic: absolute times (ns) and per-signal value blocks."""

    t_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray


def _read(cont, path: Path, fmt: str, mapping: dict[str, Source], robot, progress) -> RawLog:
    source = str(path)
    skipped = [f"{t.name} ({t.msgtype}): {t.reason}" for t in cont.topics.values() if t.decode is None]
    wanted: dict[str, list[tuple[str, Source]]] = {}
    for signal, src in mapping.items():
        topic = _find_topic(cont, src.topic)
        if topic is None:
            if src != DEFAULT_TOPICS.get(signal):
                present = ", ".join(sorted(cont.topics)) or "none"
                raise BadInput(f"{source}: --topic {signal}={src.topic}: no such topic; topics present: {present}")
            continue
        wanted.setdefault(topic.name, []).append((signal, src))
    total = sum(cont.topics[t].count for t in wanted)
    done = [0]

    def tick(n: int) -> None:
        done[0] += n
        if progress is not None:
            progress(done[0], total)

    found: dict[str, _Found] = {}
    found_topic: dict[str, str] = {}
    used: dict[str, str] = {}
    read_counts: dict[str, int] = {}
    recorded: dict = {}
    truth_values: dict = {}
    t0_recorded = None
    for name, signals in wanted.items():
        topic = cont.topics[name]
        if topic.decode is None:
            continue  # already in skipped
        try:
            out, count = _decode_topic(cont, topic, signals, robot, source, skipped, tick)
        except BadInput:
            raise
        except Exception as err:  # damaged data inside an otherwise readable file
            raise BadInput(f"{source}: {name}: cannot read messages: {_one_line(err)}") from None
        read_counts[name] = count
        if topic.count and count < topic.count:
            skipped.append(f"{name}: read {count} of the {topic.count} messages the file lists")
        if count:
            topic.first_ns, topic.last_ns = out.pop("__span__")
        topic.count = max(count, topic.count) if count else topic.count
        for signal, src in signals:
            if signal == "meta":
                meta_doc = out.get("meta")
                if meta_doc is not None:
                    recorded, truth_values, t0_recorded = _meta_parts(meta_doc)
                    used["meta"] = f"{name}:{src.field}"
                continue
            if signal in out:
                found[signal] = out[signal]
                found_topic[signal] = name
                used[signal] = f"{name}:{src.field}"
    t0 = _t0(found, t0_recorded)
    streams, times = {}, {}
    for signal, f in found.items():
        if id(f.t_ns) not in times:  # signals of one topic share one time array
            times[id(f.t_ns)] = (f.t_ns - t0) / 1e9
        streams[signal] = Stream(times[id(f.t_ns)], f.values, f.names, found_topic[signal])
    listing = [_listing(t, cont.duration_ns) for t in sorted(cont.topics.values(), key=lambda t: t.name)]
    meta = {
        **recorded,
        "source": source,
        "format": fmt,
        "topics": listing,
        "topics_present": [t["topic"] for t in listing],
        "topics_used": used,
        "skipped": skipped,
        "message_counts": read_counts,
    }
    if cont.notes:
        meta["reader_notes"] = list(cont.notes)
    return RawLog(streams, meta, t0_ns=t0, truth_values=truth_values)


def _meta_parts(doc: dict) -> tuple[dict, dict, int | None]:
    """(recorded meta, scalar truth, t0_ns) from a ``/mrrtool/meta`` JSON document."""
    meta = doc.get("meta")
    truth = doc.get("truth")
    t0 = doc.get("t0_ns")
    return (dict(meta) if isinstance(meta, dict) else {}, dict(truth) if isinstance(truth, dict) else {},
            t0 if isinstance(t0, int) and not isinstance(t0, bool) else None)


def _t0(found: dict[str, _Found], recorded) -> int:
    if recorded is not None:
        try:
            return int(recorded)
        except (TypeError, ValueError):
            pass
    if "q" in found and found["q"].t_ns.size:
        return int(found["q"].t_ns[0])
    firsts = [int(f.t_ns.min()) for f in found.values() if f.t_ns.size]
    return min(firsts) if firsts else 0


def _listing(t: _Topic, duration_ns) -> dict:
    rate = None
    if t.count > 1 and t.first_ns is not None and t.last_ns is not None and t.last_ns > t.first_ns:
        rate = (t.count - 1) / ((t.last_ns - t.first_ns) / 1e9)
    elif t.count > 1 and duration_ns:
        rate = t.count / (duration_ns / 1e9)  # whole-file span: an estimate for unread topics
    return {"topic": t.name, "type": t.msgtype, "count": int(t.count),
            "rate_hz": None if rate is None else round(rate, 3)}


def _decode_topic(cont, topic: _Topic, signals, robot, source, skipped, tick) -> tuple[dict, int]:
    """Decode one topic for the signals mapped to it; returns ({signal: _Found}, count)."""
    mt = topic.msgtype
    if mt == JOINT_STATE:
        try:
            cols, report = _joint_state_columns(cont, topic, tick)
        except _Restart:
            topic.no_fast = True
            cols, report = _joint_state_columns(cont, topic, tick)
        _report_notes(topic, report, skipped)
        out = _joint_state_signals(cols, signals, topic, skipped)
        n = int(cols.stamp_ns.size)
        if n:
            out["__span__"] = (int(cols.log_ns.min()), int(cols.log_ns.max()))
        return out, n
    msgs, logs = [], []
    bad = [0, ""]
    for batch in cont.batches(topic):
        for i in range(batch.size):
            try:
                msgs.append(topic.decode(batch.message(i)))
                logs.append(int(batch.log_ns[i]))
            except Exception as err:
                bad[0] += 1
                bad[1] = bad[1] or _one_line(err)
        tick(batch.size)
    if bad[0]:
        skipped.append(f"{topic.name}: {bad[0]} messages could not be decoded ({bad[1]})")
    log_ns = np.asarray(logs, dtype=np.int64)
    out: dict = {}
    if log_ns.size:
        out["__span__"] = (int(log_ns.min()), int(log_ns.max()))
    for signal, src in signals:
        block = _message_signal(signal, src, mt, msgs, log_ns, robot, topic, source, skipped)
        if isinstance(block, dict):
            out["meta"] = block
        elif block is not None:
            out[signal] = block
    return out, len(msgs)


def _joint_state_columns(cont, topic: _Topic, tick) -> tuple[col.JointStateColumns, col.DecodeReport]:
    report = col.DecodeReport()
    asm = col.Assembler(topic.count)
    decode = topic.decode if topic.columnar else None
    for batch in cont.batches(topic):
        if topic.columnar:
            groups = col.decode_joint_states(batch, cont.encoding, decode, report)
        else:
            groups = col._per_message(batch, np.arange(batch.size), topic.decode, report)
        asm.add(batch.log_ns, groups)
        tick(batch.size)
    return asm.finish(), report


def joint_columns_from_messages(msgs: list, log_ns: np.ndarray, report: col.DecodeReport) -> col.JointStateColumns:
    """JointState-like messages (ROS objects or JSON dicts with ``name``, ``position``, ...,
    ``header.stamp``) into columns, matched by joint name (used by the JSON MCAP reader)."""
    by_key: dict[tuple, list] = {}
    for i, m in enumerate(msgs):
        try:
            names = tuple(str(n) for n in _get(m, "name"))
            vals = {}
            for f in JOINT_FIELDS:
                arr = np.asarray(m.get(f, []) if isinstance(m, dict) else getattr(m, f), dtype=np.float64)
                if arr.size and arr.size == len(names):
                    vals[f] = arr
                elif arr.size:
                    report.bad_arrays[f] = report.bad_arrays.get(f, 0) + 1
        except (KeyError, AttributeError, TypeError, ValueError) as err:
            report.undecodable += 1
            report.first_error = report.first_error or _one_line(err)
            continue
        by_key.setdefault((names, tuple(sorted(vals))), []).append((i, _stamp_ns(m, 0), vals))
        report.per_message += 1
    groups = [col.Group(np.array([it[0] for it in items], dtype=np.int64),
                        np.array([it[1] for it in items], dtype=np.int64), names,
                        {f: np.vstack([it[2][f] for it in items]) for f in fields})
              for (names, fields), items in by_key.items()]
    asm = col.Assembler(len(msgs))
    asm.add(np.asarray(log_ns, dtype=np.int64), groups)
    return asm.finish()


def _report_notes(topic: _Topic, report: col.DecodeReport, skipped: list[str]) -> None:
    if report.undecodable:
        skipped.append(f"{topic.name}: {report.undecodable} messages could not be decoded ({report.first_error})")
    for f, n in report.bad_arrays.items():
        skipped.append(f"{topic.name}: {n} messages have a {f} array whose length differs from their name list; ignored")


def _joint_state_signals(cols: col.JointStateColumns, signals, topic: _Topic, skipped) -> dict:
    out = {}
    if cols.stamp_ns.size == 0:
        return out
    t_ns = np.where(cols.stamp_ns != 0, cols.stamp_ns, cols.log_ns)
    for signal, src in signals:
        if signal == "meta":
            skipped.append(f"meta: {topic.name} is a JointState, expected std_msgs/String JSON")
            continue
        fld = src.field
        if fld not in JOINT_FIELDS:
            raise BadInput(f"--topic {signal}={topic.name}:{fld}: JointState has no field {fld!r}; "
                           f"use one of {', '.join(JOINT_FIELDS)}")
        if fld not in cols.values:
            skipped.append(f"{signal}: {topic.name} carries no {fld} values")
            continue
        carried = cols.carried[fld]
        values = cols.values[fld]
        if carried.all():
            out[signal] = _Found(t_ns, cols.names, values)
        else:
            skipped.append(f"{signal}: {topic.name}: {int((~carried).sum())} of {carried.size} messages carry no {fld}; left out")
            out[signal] = _Found(t_ns[carried], cols.names, values[carried])
    return out


def _get(obj, *path):
    for p in path:
        obj = obj[p] if isinstance(obj, dict) else getattr(obj, p)
    return obj


def _stamp_ns(msg, log_ns: int) -> int:
    try:
        st = _get(msg, "header", "stamp")
        sec = _get(st, "sec")
        nsec = _get(st, "nanosec") if not isinstance(st, dict) or "nanosec" in st else st.get("nsec", 0)
        ns = int(sec) * 1_000_000_000 + int(nsec)
    except (AttributeError, KeyError, TypeError, ValueError, OverflowError):  # e.g. JSON "sec": "x"
        return log_ns
    return ns if 0 < ns < 2**63 else log_ns


def quat_to_yaw(x, y, z, w):
    """Yaw (rad, in [-π, π]) of a quaternion, vectorised.

    The Z-Y-X yaw ``atan2(2(wz + xy), 1 - 2(y² + z²))`` in general; for a pure-yaw quaternion
    (x = y = 0, what planar odometry publishes) the equivalent, better-conditioned and
    scale-invariant ``2·atan2(z, w)``, wrapped into [-π, π].
    """
    x, y, z, w = (np.asarray(v, dtype=np.float64) for v in (x, y, z, w))
    general = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    pure = 2.0 * np.arctan2(z, w)
    pure = np.where(pure > np.pi, pure - 2 * np.pi, np.where(pure < -np.pi, pure + 2 * np.pi, pure))
    return np.where((x == 0) & (y == 0), pure, general)


def _message_signal(signal, src, mt, msgs, log_ns, robot, topic, source, skipped):
    """Values of one non-JointState signal from deserialized messages (ROS objects or dicts)."""
    n = len(msgs)
    if signal == "meta":
        if mt != STRING and mt != "json":
            skipped.append(f"meta: {topic.name} is {mt}, expected std_msgs/String")
            return None
        for msg in reversed(msgs):
            try:
                doc = json.loads(_get(msg, "data"))
            except (ValueError, TypeError, KeyError, AttributeError) as err:
                skipped.append(f"meta: {topic.name}: not JSON ({_one_line(err)})")
                return None
            if isinstance(doc, dict):
                return doc
        return None
    if n == 0:
        return None
    t_ns = np.array([_stamp_ns(m, int(lt)) for m, lt in zip(msgs, log_ns)], dtype=np.int64)
    if signal == "base":
        pose_path = BASE_TYPES.get(mt)
        if pose_path is None and mt == "json":
            pose_path = ("pose", "pose") if _has(msgs[0], "pose", "pose") else ("pose",)
        if pose_path is None:
            skipped.append(f"base: {topic.name} is {mt}, expected nav_msgs/Odometry or a Pose(Stamped) type")
            return None
        def pose_row(m):
            p = _get(m, *pose_path)
            pos, ori = _get(p, "position"), _get(p, "orientation")
            return [_get(pos, "x"), _get(pos, "y"), _get(ori, "x"), _get(ori, "y"), _get(ori, "z"), _get(ori, "w")]

        keep, vals = _rows(msgs, pose_row, 6, signal, topic, skipped)
        if vals is None:
            return None
        yaw = quat_to_yaw(vals[:, 2], vals[:, 3], vals[:, 4], vals[:, 5])
        return _Found(t_ns[keep], BASE_FIELDS, np.column_stack([vals[:, 0], vals[:, 1], yaw]))
    if signal == "wrench":
        wpath = WRENCH_TYPES.get(mt) or (("wrench",) if mt == "json" else None)
        if wpath is None:
            skipped.append(f"wrench: {topic.name} is {mt}, expected geometry_msgs/WrenchStamped")
            return None
        def wrench_row(m):
            w = _get(m, *wpath)
            f, tq = _get(w, "force"), _get(w, "torque")
            return [_get(f, "x"), _get(f, "y"), _get(f, "z"), _get(tq, "x"), _get(tq, "y"), _get(tq, "z")]

        keep, vals = _rows(msgs, wrench_row, 6, signal, topic, skipped)
        return None if vals is None else _Found(t_ns[keep], WRENCH_FIELDS, vals)
    if signal in JOINT_SIGNALS and mt in (MULTI_ARRAY, "json-array"):
        if signal in ("q", "dq", "tau_s"):
            skipped.append(f"{signal}: {topic.name} is {mt}; joint states need sensor_msgs/JointState")
            return None
        if robot is None:
            raise BadInput(f"{source}: {signal}: {topic.name} is std_msgs/Float64MultiArray, which carries no "
                           "joint names; pass --robot NAME|FILE to give the joint order")
        names = tuple(robot.joint_names)
        keep, _ = _rows(msgs, lambda m: [float(len(_get(m, "data")))], 1, signal, topic, skipped)
        if not keep.any():
            return None
        rows = [np.asarray(_get(m, "data"), dtype=np.float64) for m, k in zip(msgs, keep) if k]
        log_ns = log_ns[keep]
        lengths = {r.size for r in rows}
        if lengths != {len(names)}:
            raise BadInput(f"{source}: {signal}: {topic.name} has arrays of length {sorted(lengths)}, "
                           f"expected {len(names)} (robot joints {list(names)})")
        # no header: the log time is the only time
        return _Found(log_ns.copy(), names, np.vstack(rows))
    skipped.append(f"{signal}: {topic.name} is {mt}, which does not carry {signal}")
    return None


def _rows(msgs, row, width, signal, topic, skipped):
    """Apply ``row`` to every message; messages lacking a field are left out (and noted)."""
    keep = np.ones(len(msgs), dtype=bool)
    out = np.empty((len(msgs), width))
    first = ""
    for i, m in enumerate(msgs):
        try:
            out[i] = row(m)
        except (KeyError, AttributeError, TypeError, ValueError, IndexError) as err:
            keep[i] = False
            first = first or _one_line(err)
    if not keep.all():
        skipped.append(f"{signal}: {topic.name}: {int((~keep).sum())} of {keep.size} messages lack the "
                       f"expected fields ({first}); left out")
    if not keep.any():
        return keep, None
    return keep, out[keep]


def _has(obj, *path) -> bool:
    try:
        _get(obj, *path)
    except (KeyError, AttributeError, TypeError):
        return False
    return True


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------
WRITE_TOPICS = {  # topic -> (message type, {JointState field: signal})
    "/joint_states": {"position": "q", "velocity": "dq", "effort": "tau_s"},
    "/joint_commands": {"effort": "tau_cmd"},
    "/joint_references": {"position": "q_des"},
    "/joint_modes": {"position": "mode"},
}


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


def write_ros(log: JointLog, path: Path, kind: str, persisted_meta: dict) -> None:
    """Write ``log`` as a ROS1 bag (``ros1``), ROS2 MCAP (``ros2-mcap``) or sqlite3 (``ros2-db3``).

    ``path`` must not exist; exactly one file is created there (rosbag2's folder is written next
    to it and its single storage file moved into place).
    """
    path = Path(path)
    first, last = log.t0_ns + log.t[0] * 1e9, log.t0_ns + log.t[-1] * 1e9
    if first < 0 or last >= 2.0**63:
        raise BadInput(f"{path}: absolute times {first:.0f}..{last:.0f} ns are outside what a ROS bag "
                       "can store (0 to 2^63 ns since the epoch)")
    stamps = log.t0_ns + np.rint(log.t * 1e9).astype(np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise BadInput(f"{path}: time steps below 1 ns cannot be stored in a ROS bag")
    if kind == "ros1":
        _write_ros1(log, path, stamps, persisted_meta)
    elif kind in ("ros2-mcap", "ros2-db3"):
        _write_ros2(log, path, stamps, persisted_meta, kind)
    else:
        raise BadInput(f"{path}: cannot write format {kind!r}; expected ros1, ros2-mcap or ros2-db3")


def _payloads(log: JointLog, stamps: np.ndarray, persisted_meta: dict, store, encoding: str):
    """[(topic, msgtype, stamps (n,), payload(i) -> bytes)] for everything the log holds."""
    out = []
    names = tuple(log.joint_names)
    for topic, fields in WRITE_TOPICS.items():
        arrays = {f: getattr(log, s) for f, s in fields.items()}
        if all(a is None for a in arrays.values()) or not names:
            continue
        block, _ = col.encode_joint_states(stamps, names, arrays, encoding)
        out.append((topic, JOINT_STATE, stamps, block))
    if log.truth_series:
        tnames = tuple(log.truth_series)
        tvals = np.column_stack([log.truth_series[k] for k in tnames])
        block, _ = col.encode_joint_states(stamps, tnames, {"position": tvals}, encoding)
        out.append(("/truth", JOINT_STATE, stamps, block))
    if log.base is not None:
        out.append(("/odom", ODOMETRY, stamps, _encode_odometry(log.base, stamps, store, encoding)))
    if log.wrench is not None:
        out.append(("/wrist/wrench", WRENCH, stamps, _encode_wrench(log.wrench, stamps, store, encoding)))
    doc = {"format": "mrrtool-ros/1", "t0_ns": int(log.t0_ns), "truth": log.truth_values, "meta": persisted_meta}
    text = json.dumps(doc, default=json_default)
    msg = store.types[STRING](data=text)
    raw = store.serialize_cdr(msg, STRING) if encoding == "cdr" else store.serialize_ros1(msg, STRING)
    out.append(("/mrrtool/meta", STRING, stamps[:1], [bytes(raw)]))
    return out


def _sentinel_encoder(store, msgtype: str, encoding: str, build: Callable, nfloat: int):
    """Serialize one message with distinctive sentinel values, locate them, and return
    ``(template bytes, stamp offset, [float offsets])`` so that N messages of this fixed-size
    type can be written column-wise."""
    sent = [math.ldexp(1.0 + (k + 1) / 1024.0, -1000 + 7 * k) for k in range(nfloat)]
    sec, nsec = 0x5A5A5A5A, 0x3C3C3C3C
    msg = build(store, sec, nsec, sent)
    raw = bytes(store.serialize_cdr(msg, msgtype) if encoding == "cdr" else store.serialize_ros1(msg, msgtype))
    offs = []
    for v in sent:
        b = np.float64(v).tobytes()
        at = raw.find(b)
        if at < 0 or raw.find(b, at + 1) >= 0:
            raise RuntimeError(f"cannot lay out {msgtype} column-wise")
        offs.append(at)
    st = raw.find(np.uint32(sec).tobytes())
    if st < 0 or raw[st + 4 : st + 8] != np.uint32(nsec).tobytes():
        raise RuntimeError(f"cannot find the stamp of {msgtype}")
    return raw, st, offs


def _fill(template: bytes, st: int, offs: list[int], stamps: np.ndarray, cols: list[np.ndarray], encoding: str):
    n = stamps.size
    out = np.empty((n, len(template)), dtype=np.uint8)
    out[:] = np.frombuffer(template, dtype=np.uint8)
    sec, nsec = np.divmod(stamps, 1_000_000_000)
    out[:, st : st + 4] = sec.astype("<i4" if encoding == "cdr" else "<u4").view(np.uint8).reshape(n, 4)
    out[:, st + 4 : st + 8] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    for off, c in zip(offs, cols):
        out[:, off : off + 8] = np.ascontiguousarray(c, dtype="<f8").view(np.uint8).reshape(n, 8)
    return out


def _header(store, sec, nsec, frame_id=""):
    return store.types["std_msgs/msg/Header"](
        **({"seq": 0} if "seq" in store.types["std_msgs/msg/Header"].__dataclass_fields__ else {}),
        stamp=store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id)


def _build_odometry(store, sec, nsec, v):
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


def _build_wrench(store, sec, nsec, v):
    T = store.types
    V = T["geometry_msgs/msg/Vector3"]
    return T[WRENCH](header=_header(store, sec, nsec, "wrist"), wrench=T["geometry_msgs/msg/Wrench"](
        force=V(x=v[0], y=v[1], z=v[2]), torque=V(x=v[3], y=v[4], z=v[5])))


def _encode_odometry(base: np.ndarray, stamps, store, encoding):
    template, st, offs = _sentinel_encoder(store, ODOMETRY, encoding, _build_odometry, 4)
    z, w = yaw_to_quat(base[:, 2])
    return _fill(template, st, offs, stamps, [base[:, 0], base[:, 1], z, w], encoding)


def _encode_wrench(wrench: np.ndarray, stamps, store, encoding):
    template, st, offs = _sentinel_encoder(store, WRENCH, encoding, _build_wrench, 6)
    return _fill(template, st, offs, stamps, [wrench[:, k] for k in range(6)], encoding)


def _interleaved(payloads):
    """(topic index, row) pairs of all messages in time order (ties: topic order)."""
    ts = np.concatenate([p[2] for p in payloads])
    which = np.concatenate([np.full(p[2].size, k) for k, p in enumerate(payloads)])
    row = np.concatenate([np.arange(p[2].size) for p in payloads])
    order = np.lexsort((which, ts))
    return ts[order], which[order], row[order]


def _write_ros1(log, path: Path, stamps, persisted_meta) -> None:
    from rosbags.rosbag1 import Writer

    store = _stock("ROS1_NOETIC")
    payloads = _payloads(log, stamps, persisted_meta, store, "ros1")
    with Writer(path) as writer:
        conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
        _write_all(writer, conns, payloads)


BULK_WRITE = True  # tests switch it off to compare with rosbags' per-message writes


def _write_all(writer, conns, payloads) -> None:
    """All messages in time order: in bulk (whole chunks at a time) where the writer's chunk
    bookkeeping is the one we know, else one ``writer.write`` call per message."""
    ts, which, row = _interleaved(payloads)
    blocks = [np.frombuffer(p[3][0], dtype=np.uint8)[None, :] if isinstance(p[3], list) else p[3]
              for p in payloads]
    bulk = None
    if BULK_WRITE:
        bulk = _Ros1Bulk.make(writer) or _McapBulk.make(writer)
    if bulk is not None:
        bulk.write(conns, ts, which, row, blocks)
        return
    write = writer.write
    for t, k, r in zip(ts.tolist(), which.tolist(), row.tolist()):
        write(conns[k], t, blocks[k][r].tobytes())


class _Bulk:
    """Writes the message records of whole chunks at once into a rosbags writer's open chunk,
    keeping its bookkeeping exactly as ``writer.write`` would (same bytes, same chunk breaks:
    ``tests/io/test_rosbag.py`` compares the files byte for byte). Used only when the writer
    has the internal layout of rosbags 0.11; otherwise messages go through ``writer.write``."""

    overhead = 0
    threshold = 0

    def write(self, conns, ts, which, row, blocks) -> None:
        lengths = np.array([b.shape[1] for b in blocks], dtype=np.int64)
        sizes = lengths[which] + self.overhead
        cum = np.cumsum(sizes)
        a, n = 0, ts.size
        while a < n:
            start = self.chunk_size()
            base = cum[a - 1] if a else 0
            # rosbags closes a chunk right after the message that takes it past the threshold
            e = int(np.searchsorted(cum, base + (self.threshold - start), side="right"))
            b = min(n, e + 1)
            self.put(conns, ts[a:b], which[a:b], row[a:b], blocks, sizes[a:b], start)
            a = b

    def records(self, conns, ts, which, row, blocks, sizes, start) -> tuple[bytes, np.ndarray]:
        offs = np.zeros(sizes.size, dtype=np.int64)
        np.cumsum(sizes[:-1], out=offs[1:])
        kinds = np.unique(which)
        if kinds.size == 1:  # one topic: the records are simply consecutive rows
            k = int(kinds[0])
            body = np.concatenate([self.header(conns[k], ts, blocks[k].shape[1]), blocks[k][row]], axis=1)
            return body.tobytes(), offs + start
        buf = np.empty(int(sizes.sum()), dtype=np.uint8)
        for k in kinds:
            m = which == k
            rec = self.header(conns[k], ts[m], blocks[k].shape[1])
            body = np.concatenate([rec, blocks[k][row[m]]], axis=1)
            buf[offs[m][:, None] + np.arange(body.shape[1])] = body
        return buf.tobytes(), offs + start


def _first_seen(which: np.ndarray) -> np.ndarray:
    """Distinct values in order of first appearance (the order rosbags' dicts see them in)."""
    _, first = np.unique(which, return_index=True)
    return which[np.sort(first)]


class _McapBulk(_Bulk):
    overhead = 31
    threshold = 2**20

    @classmethod
    def make(cls, writer):
        st = getattr(writer, "storage", None)
        needed = ("chunk", "close_chunk", "channel_stats", "message_start_time", "message_end_time")
        if type(st).__name__ != "McapWriter" or not all(hasattr(st, x) for x in needed):
            return None
        if not all(hasattr(st.chunk, x) for x in ("bio", "msgs", "message_start_time", "message_end_time")):
            return None
        if getattr(writer, "compression_mode", None) is None or writer.compression_mode.name != "NONE":
            return None
        bulk = cls()
        bulk.writer, bulk.st = writer, st
        return bulk

    def chunk_size(self) -> int:
        return self.st.chunk.bio.tell()

    def header(self, conn, ts, length) -> np.ndarray:
        n = ts.size
        rec = np.zeros((n, 31), dtype=np.uint8)
        rec[:, 0] = 0x05
        rec[:, 1:9] = np.frombuffer(np.uint64(22 + length).tobytes(), dtype=np.uint8)
        rec[:, 9:11] = np.frombuffer(np.uint16(conn.id).tobytes(), dtype=np.uint8)
        t = ts.astype("<u8").view(np.uint8).reshape(n, 8)
        rec[:, 15:23] = t
        rec[:, 23:31] = t
        return rec

    def put(self, conns, ts, which, row, blocks, sizes, start) -> None:
        st, w = self.st, self.writer
        data, offs = self.records(conns, ts, which, row, blocks, sizes, start)
        ch = st.chunk
        for k in _first_seen(which):
            m = which == k
            cid = conns[k].id
            ch.msgs[cid].extend(zip(ts[m].tolist(), offs[m].tolist()))
            st.channel_stats[cid] += int(m.sum())
            w.counts[cid] += int(m.sum())
        lo, hi = int(ts.min()), int(ts.max())
        st.message_start_time = min(lo, st.message_start_time)
        st.message_end_time = max(hi, st.message_end_time)
        ch.message_start_time = min(lo, ch.message_start_time)
        ch.message_end_time = max(hi, ch.message_end_time)
        w.min_timestamp = min(lo, w.min_timestamp)
        w.max_timestamp = max(hi, w.max_timestamp)
        ch.bio.write(data)
        if ch.bio.tell() > self.threshold:
            st.close_chunk()


class _Ros1Bulk(_Bulk):
    @classmethod
    def make(cls, writer):
        if type(writer).__name__ != "Writer" or not hasattr(writer, "chunk_threshold") or not hasattr(writer, "chunks"):
            return None
        chunk = writer.chunks[-1] if writer.chunks else None
        if chunk is None or not all(hasattr(chunk, x) for x in ("data", "connections", "start", "end")):
            return None
        if getattr(writer, "compression_format", "none") != "none":
            return None
        import io as _io

        from rosbags.rosbag1.writer import Header, RecordType

        probe = _io.BytesIO()
        h = Header()
        h.set_uint32("conn", 0x5A5A5A5A)
        h.set_time("time", 0x3C3C3C3C * 10**9 + 0x1E1E1E1E)
        h.write(probe, RecordType.MSGDATA)
        tmpl = probe.getvalue()
        bulk = cls()
        bulk.writer = writer
        bulk.template = np.frombuffer(tmpl + bytes(4), dtype=np.uint8)
        bulk.conn_at = tmpl.find(np.uint32(0x5A5A5A5A).tobytes())
        bulk.time_at = tmpl.find(np.uint32(0x3C3C3C3C).tobytes())
        if bulk.conn_at < 0 or bulk.time_at < 0:
            return None
        bulk.overhead = len(tmpl) + 4
        bulk.threshold = writer.chunk_threshold
        return bulk

    def chunk_size(self) -> int:
        return self.writer.chunks[-1].data.tell()

    def header(self, conn, ts, length) -> np.ndarray:
        n = ts.size
        rec = np.empty((n, self.overhead), dtype=np.uint8)
        rec[:] = self.template
        rec[:, self.conn_at : self.conn_at + 4] = np.frombuffer(np.uint32(conn.id).tobytes(), dtype=np.uint8)
        sec, nsec = np.divmod(ts, 10**9)
        rec[:, self.time_at : self.time_at + 4] = sec.astype("<u4").view(np.uint8).reshape(n, 4)
        rec[:, self.time_at + 4 : self.time_at + 8] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
        rec[:, self.overhead - 4 :] = np.frombuffer(np.uint32(length).tobytes(), dtype=np.uint8)
        return rec

    def put(self, conns, ts, which, row, blocks, sizes, start) -> None:
        w = self.writer
        chunk = w.chunks[-1]
        data, offs = self.records(conns, ts, which, row, blocks, sizes, start)
        for k in _first_seen(which):
            m = which == k
            chunk.connections[conns[k].id].extend(zip(ts[m].tolist(), offs[m].tolist()))
        chunk.start = min(int(ts.min()), chunk.start)
        chunk.end = max(int(ts.max()), chunk.end)
        chunk.data.write(data)
        if chunk.data.tell() > self.threshold:
            w.write_chunk(chunk)


def _write_ros2(log, path: Path, stamps, persisted_meta, kind) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _stock("ROS2_HUMBLE")
    payloads = _payloads(log, stamps, persisted_meta, store, "cdr")
    folder = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    bag = folder / "bag"
    try:
        plugin = StoragePlugin.MCAP if kind == "ros2-mcap" else StoragePlugin.SQLITE3
        with Writer(bag, version=9, storage_plugin=plugin) as writer:
            conns = [writer.add_connection(topic, mt, typestore=store) for topic, mt, _, _ in payloads]
            _write_all(writer, conns, payloads)
        files = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
        if len(files) != 1:
            raise RuntimeError(f"rosbag2 writer produced {len(files)} storage files, expected 1")
        os.replace(files[0], path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
