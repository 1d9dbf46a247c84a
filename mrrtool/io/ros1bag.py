"""ROS1 bags (v2.0): a lean index reader of our own, with rosbags' reader as the fallback.

``Ros1Bag`` reads connections, chunk infos and the per-chunk index data as numpy arrays instead
of one Python object per message (what makes rosbags' ROS1 reader slow to open on long bags),
and yields the raw messages of given connections chunk by chunk. ``open_ros1`` wraps it as a
``Container``; a bag it cannot index (unindexed, encrypted, odd records) is opened with rosbags
instead (``rosbags_container.py``), which ``meta["reader_notes"]`` says.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from rosbags.rosbag1 import Reader
from rosbags.typesys.msg import normalize_msgtype

from ..errors import BadInput
from .codec import RawBatch, u32_at
from .container import ContainerBase, TopicInfo, inflate
from .errors import FormatError, one_line
from .rosbags_container import ROSBAGS_ERRORS, RosbagsContainer
from .rosbags_internals import bound_ros1_chunks
from .thirdparty import DECOMPRESS_ERRORS
from .typestore import ros1_decoder

_U32 = struct.Struct("<I")
# what a damaged bag makes our index reader raise besides FormatError (a header field of the
# wrong size or missing, bytes that are not text, an index pointing outside its chunk, a corrupt length)
INDEX_ERRORS: tuple[type[BaseException], ...] = (struct.error, KeyError, ValueError, IndexError, OSError, OverflowError)
CHUNK_ERRORS: tuple[type[BaseException], ...] = (FormatError, *INDEX_ERRORS, *DECOMPRESS_ERRORS)  # reading a damaged chunk


@dataclass
class Ros1Connection:
    id: int
    topic: str
    msgtype: str  # as stored, e.g. "sensor_msgs/JointState"
    md5sum: str
    msgdef: str
    callerid: str | None = None  # the connection header's callerid and latching, when recorded
    latching: str | None = None


@dataclass
class Ros1Chunk:
    pos: int
    compression: str
    data_pos: int
    data_len: int
    index: dict[int, np.ndarray]  # conn id -> structured (sec, nsec, off)
    size: int | None = None  # the uncompressed size its header declares


def _parse_header(b: bytes) -> dict[str, bytes]:
    out, o = {}, 0
    while o < len(b):
        if o + 4 > len(b):
            raise FormatError("record header field truncated")
        n = _U32.unpack_from(b, o)[0]
        o += 4
        if o + n > len(b):
            raise FormatError("record header field runs past the header")
        name, sep, value = b[o : o + n].partition(b"=")
        if not sep:
            raise FormatError("record header field without '='")
        out[name.decode("latin-1")] = value
        o += n
    return out


_INDEX_DTYPE = np.dtype([("sec", "<u4"), ("nsec", "<u4"), ("off", "<u4")])


class Ros1Bag:
    """Reads the index of a ROS1 bag (v2.0) without one Python object per message."""

    def __init__(self, fh: IO[bytes], size: int) -> None:
        self.fh, self.size = fh, size
        magic = fh.read(13)
        if magic != b"#ROSBAG V2.0\n":
            raise FormatError("not a ROS1 bag v2.0 (bad magic)")
        hdr, _ = self._record(13)
        if hdr.get("op") != b"\x03":
            raise FormatError("first record is not a bag header")
        index_pos = struct.unpack("<Q", hdr["index_pos"])[0]
        conn_count = _U32.unpack(hdr["conn_count"])[0]
        chunk_count = _U32.unpack(hdr["chunk_count"])[0]
        if hdr.get("encryptor"):
            raise FormatError("encrypted bags are not supported")
        if index_pos == 0:
            raise FormatError("bag is not indexed (run `rosbag reindex`)")
        if index_pos >= size:
            raise FormatError(f"index position {index_pos} is beyond the end of the file ({size} bytes): truncated")
        self.connections: dict[int, Ros1Connection] = {}
        pos = index_pos
        for _ in range(conn_count):
            h, pos = self._record(pos)
            if h.get("op") != b"\x07":
                raise FormatError("expected a connection record in the index")
            data = self._last_data
            d = _parse_header(data)
            cid = _U32.unpack(h["conn"])[0]
            self.connections[cid] = Ros1Connection(
                cid, h["topic"].decode("utf-8"), d.get("type", b"").decode("utf-8"),
                d.get("md5sum", b"").decode("ascii", "replace"),
                d.get("message_definition", b"").decode("utf-8", "replace"),
                d["callerid"].decode("utf-8", "replace") if "callerid" in d else None,
                d["latching"].decode("ascii", "replace") if "latching" in d else None)
        infos = []
        for _ in range(chunk_count):
            h, pos = self._record(pos)
            if h.get("op") != b"\x06":
                raise FormatError("expected a chunk info record in the index")
            infos.append(struct.unpack("<Q", h["chunk_pos"])[0])
        self.chunks: list[Ros1Chunk] = [self._chunk(p) for p in sorted(infos)]  # file order

    _last_data = b""

    def _read(self, pos: int, n: int) -> bytes:
        self.fh.seek(pos)
        b = self.fh.read(n)
        if len(b) != n:
            raise FormatError(f"truncated at byte {pos + len(b)} (needed {n} bytes at {pos}, file has {self.size})")
        return b

    def _record(self, pos: int, want_data: bool = True) -> tuple[dict[str, bytes], int]:
        hl = _U32.unpack(self._read(pos, 4))[0]
        hdr = _parse_header(self._read(pos + 4, hl))
        dl = _U32.unpack(self._read(pos + 4 + hl, 4))[0]
        self._last_data_pos = pos + 8 + hl
        self._last_data_len = dl
        if want_data:
            self._last_data = self._read(pos + 8 + hl, dl) if dl else b""
        elif pos + 8 + hl + dl > self.size:
            raise FormatError(f"record at byte {pos} runs past the end of the file: truncated")
        return hdr, pos + 8 + hl + dl

    def _chunk(self, pos: int) -> Ros1Chunk:
        h, nxt = self._record(pos, want_data=False)
        if h.get("op") != b"\x05":
            raise FormatError(f"expected a chunk record at byte {pos}")
        size = _U32.unpack(h["size"])[0] if "size" in h else None
        chunk = Ros1Chunk(pos, h.get("compression", b"none").decode(), self._last_data_pos,
                          self._last_data_len, {}, size)
        # index data records follow the chunk, one per connection in it
        while nxt < self.size:
            hl = _U32.unpack(self._read(nxt, 4))[0]
            hdr = _parse_header(self._read(nxt + 4, hl))
            if hdr.get("op") != b"\x04":
                break
            dl = _U32.unpack(self._read(nxt + 4 + hl, 4))[0]
            if _U32.unpack(hdr["ver"])[0] != 1:
                raise FormatError("index data version is not 1")
            cid = _U32.unpack(hdr["conn"])[0]
            arr = np.frombuffer(self._read(nxt + 8 + hl, dl), dtype=_INDEX_DTYPE)
            chunk.index[cid] = arr
            nxt += 8 + hl + dl
        return chunk

    def times(self, cid: int) -> np.ndarray:
        """Log times (ns) of every message of a connection, from the index (no data read)."""
        parts = [c.index[cid] for c in self.chunks if cid in c.index]
        if not parts:
            return np.zeros(0, dtype=np.int64)
        arr = np.concatenate(parts)
        return arr["sec"].astype(np.int64) * 1_000_000_000 + arr["nsec"].astype(np.int64)

    def chunk_data(self, chunk: Ros1Chunk) -> np.ndarray:
        """The records of ``chunk``, inflated (``container.inflate``: never past its declared size)."""
        raw = self._read(chunk.data_pos, chunk.data_len)
        if chunk.compression == "none":
            return np.frombuffer(raw, dtype=np.uint8)
        where = f"{getattr(self.fh, 'name', 'bag')}: chunk at byte {chunk.pos}"
        return np.frombuffer(inflate(raw, chunk.compression, chunk.size, where), dtype=np.uint8)

    def batches(self, cids: set[int]) -> Iterator[RawBatch]:
        """Raw messages of connections ``cids``, one batch per chunk, in file order (chunks by
        position, messages by offset: the order they were recorded, never re-sorted by time)."""
        for chunk in self.chunks:
            present = [c for c in sorted(cids) if c in chunk.index]
            if not present:
                continue
            buf = self.chunk_data(chunk)
            idx = np.concatenate([chunk.index[c] for c in present]) if len(present) > 1 else chunk.index[present[0]]
            off = idx["off"].astype(np.int64)
            log_ns = idx["sec"].astype(np.int64) * 1_000_000_000 + idx["nsec"].astype(np.int64)
            if off.size > 1 and np.any(off[1:] < off[:-1]):  # record order, as written (rosbag's index is by time)
                order = np.argsort(off, kind="stable")
                off, log_ns = off[order], log_ns[order]
            data_off, data_len = self._locate(buf, off)
            yield RawBatch(buf, data_off, data_len, log_ns)

    @staticmethod
    def _locate(buf: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start and length of the message data of the records at ``off`` (vectorised, with a
        per-record walk past any connection record an index entry points at)."""
        if off.size == 0:
            return off, off
        if off.max() + 8 > buf.size:
            raise FormatError("index data points past the end of its chunk")
        hl = u32_at(buf, off)
        ok = (off + 8 + hl <= buf.size)
        data_len = np.zeros_like(off)
        data_off = off + 8 + hl
        data_len[ok] = u32_at(buf, off[ok] + 4 + hl[ok])
        # the op field: check vectorised that each header holds b"op=\x02"
        op_ok = _has_op(buf, off, hl, ok)
        bad = np.flatnonzero(~(ok & op_ok))
        for i in bad:  # walk records one by one (connection records before the data)
            data_off[i], data_len[i] = _walk_to_message(buf, int(off[i]))
        if np.any(data_off + data_len > buf.size):
            raise FormatError("message data runs past the end of its chunk")
        return data_off, data_len


def _has_op(buf, off, hl, ok) -> np.ndarray:
    """Vectorised: does the record header at ``off`` contain the field ``op=\\x02``?"""
    res = np.zeros(off.size, dtype=bool)
    if not ok.any():
        return res
    first = int(np.flatnonzero(ok)[0])
    o0 = int(off[first])
    header = buf[o0 + 4 : o0 + 4 + int(hl[first])].tobytes()
    p, at = -1, 0
    while at + 4 <= len(header):
        n = _U32.unpack_from(header, at)[0]
        if header[at + 4 : at + 7] == b"op=" and n == 4:
            p = at
            break
        at += 4 + n
    if p < 0:
        return res
    same = ok & (hl == hl[first])
    idx = off[same] + 4 + p
    pattern = np.frombuffer(_U32.pack(4) + b"op=\x02", dtype=np.uint8)
    res[same] = (buf[idx[:, None] + np.arange(8)] == pattern).all(axis=1)
    return res


def _walk_to_message(buf: np.ndarray, pos: int) -> tuple[int, int]:
    raw = buf  # numpy array; slice to bytes as needed
    while True:
        if pos + 4 > raw.size:
            raise FormatError("record runs past the end of its chunk")
        hl = int(u32_at(raw, np.array([pos]))[0])
        hdr = _parse_header(raw[pos + 4 : pos + 4 + hl].tobytes())
        dl = int(u32_at(raw, np.array([pos + 4 + hl]))[0])
        if hdr.get("op") == b"\x02":
            return pos + 8 + hl, dl
        if hdr.get("op") != b"\x07":
            raise FormatError("index entry does not point at message data")
        pos += 8 + hl + dl


class Ros1Container(ContainerBase):
    """A ROS1 bag read through ``Ros1Bag`` (``FormatError`` if it cannot index the bag)."""

    encoding = "ros1"

    def __init__(self, path: Path) -> None:
        self.source = path
        self.fh = open(path, "rb")
        try:
            self.bag = Ros1Bag(self.fh, os.path.getsize(path))
        except BaseException:
            self.fh.close()
            raise
        self.notes: list[str] = []
        self.topics: dict[str, TopicInfo] = {}
        self.duration_ns: int | None = None
        for cid, conn in sorted(self.bag.connections.items()):
            self._add(cid, conn)
        firsts = [t.first_ns for t in self.topics.values() if t.first_ns is not None]
        lasts = [t.last_ns for t in self.topics.values() if t.last_ns is not None]
        self.start_ns: int | None = min(firsts) if firsts else None
        self.duration_ns = max(lasts) - min(firsts) if firsts else None
        self.compression = ", ".join(sorted({c.compression for c in self.bag.chunks})) or "none"

    def _add(self, cid: int, conn: Ros1Connection) -> None:
        msgtype = normalize_msgtype(conn.msgtype)
        times = self.bag.times(cid)
        topic = self.topics.get(conn.topic)
        if topic is None:
            dec = ros1_decoder(msgtype, conn.md5sum, conn.msgdef)
            topic = self.topics[conn.topic] = TopicInfo(conn.topic, msgtype, 0, decode=dec.deserialize,
                                                        reason=dec.reason, columnar=dec.standard_joint_state)
        elif topic.msgtype != msgtype:
            self.notes.append(f"{conn.topic}: connection {cid} has type {msgtype}, not {topic.msgtype}; ignored")
            return
        topic.conns.append(cid)
        topic.count += int(times.size)
        if times.size:
            lo, hi = int(times.min()), int(times.max())
            topic.first_ns = lo if topic.first_ns is None else min(lo, topic.first_ns)
            topic.last_ns = hi if topic.last_ns is None else max(hi, topic.last_ns)

    def batches(self, topic: TopicInfo) -> Iterator[RawBatch]:
        try:
            yield from self.bag.batches(set(topic.conns))
        except CHUNK_ERRORS as err:
            raise BadInput(f"{self.source}: {topic.name}: cannot read messages: {one_line(err)}") from None

    def close(self) -> None:
        self.fh.close()


def open_ros1(path: Path) -> Ros1Container | RosbagsContainer:
    """An open ROS1 bag: our index reader, else rosbags' reader; ``BadInput`` if neither reads it."""
    try:
        return Ros1Container(path)
    except FormatError as err:
        ours = str(err)
    except INDEX_ERRORS as err:
        raise BadInput(f"{path}: cannot read ros1 log: {one_line(err)}") from None
    reader = Reader(path)
    try:
        reader.open()
    except ROSBAGS_ERRORS as err:
        raise BadInput(f"{path}: cannot read ROS1 bag: {ours} ({one_line(err)})") from None
    try:
        bound_ros1_chunks(reader, path)
    except ROSBAGS_ERRORS + (OSError,) as err:
        reader.close()
        raise BadInput(f"{path}: cannot read ROS1 bag: {ours} ({one_line(err)})") from None
    cont = RosbagsContainer(path, [reader], "ros1", [])
    cont.notes.append(f"index reader: {ours}; read with rosbags")
    return cont
