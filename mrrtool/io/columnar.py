"""Columnar (vectorised) decoding and encoding of ``sensor_msgs/JointState``, and raw access to
the message bytes of MCAP chunks and ROS1 bag chunks.

Why: per-message deserialisation with rosbags manages ~40-75 k JointState messages/s, and its
readers alone iterate ~100-200 k raw messages/s; a 1 kHz, 1-hour recording (3.6 M messages)
would take about a minute. JointState messages of one recording almost always share one byte
layout (same joint names, same array lengths, same frame_id), so their values sit at the same
offsets. The decoder therefore

1. takes a batch of raw messages as one ``uint8`` buffer plus ``offsets``/``lengths`` (a whole
   decompressed MCAP or ROS1 chunk, located with the file's message index, never one Python
   ``bytes`` object per message);
2. groups messages by length, parses the first message of a group in Python to find its
   *layout* (where the stamp and the three float64 arrays are, which bytes are structure:
   encapsulation, frame_id, names, counts, padding), and keeps every message of the group whose
   structural bytes equal the template's (compared column-wise with numpy);
3. reads stamps and values of all matching messages at once through ``np.ndarray`` views at the
   computed offsets; messages that do not match become the next template (a name order change
   mid-stream is just another layout);
4. hands anything irregular (big-endian CDR, malformed arrays, more than ``MAX_LAYOUTS`` layouts
   in one length group) to a per-message deserialiser (rosbags) supplied by the caller.

``tests/io/test_rosbag.py`` checks it against rosbags' deserialiser on every field it fills, for
thousands of varied messages. The encoder is the inverse (same-layout messages only) and is used by
the bag writers.

Also here, because they serve the same speed goal: ``Ros1Bag`` (a ROS1 v2.0 index reader that keeps
the per-chunk index data as numpy arrays instead of one Python object per message, which is what
makes rosbags' ROS1 reader slow to open on long bags), ``mcap_batches`` (message bytes straight
from MCAP chunks through their message indexes) and ``parse_float_csv`` (the all-float canonical
CSV parsed in parallel byte ranges).
"""

from __future__ import annotations

import bz2
import io
import os
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

FIELDS = ("position", "velocity", "effort")
MAX_LAYOUTS = 64  # distinct layouts tried per length group before falling back per message
CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")


class FormatError(Exception):
    """A container (MCAP / ROS1 bag) could not be parsed by the fast path."""


# --------------------------------------------------------------------------------------------
# raw message batches
# --------------------------------------------------------------------------------------------
@dataclass
class RawBatch:
    """Serialized messages of one topic: ``buf[offsets[i]:offsets[i] + lengths[i]]``."""

    buf: np.ndarray  # (B,) uint8
    offsets: np.ndarray  # (n,) int64
    lengths: np.ndarray  # (n,) int64
    log_ns: np.ndarray  # (n,) int64, the container's receive/log time

    @property
    def size(self) -> int:
        return int(self.offsets.size)

    def message(self, i: int) -> bytes:
        a = int(self.offsets[i])
        return self.buf[a : a + int(self.lengths[i])].tobytes()

    @classmethod
    def from_messages(cls, datas: list[bytes], log_ns: list[int]) -> RawBatch:
        lengths = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
        offsets = np.zeros(len(datas), dtype=np.int64)
        if len(datas) > 1:
            np.cumsum(lengths[:-1], out=offsets[1:])
        buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
        return cls(buf, offsets, lengths, np.asarray(log_ns, dtype=np.int64))


def _gather(buf: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """``(n, width)`` uint8 rows starting at ``offsets``: a zero-copy strided view when the
    offsets are evenly spaced (the usual case in a single-topic chunk), else a gathered copy."""
    n = offsets.size
    if n == 0:
        return np.empty((0, width), dtype=np.uint8)
    first = int(offsets[0])
    if n == 1:
        return buf[first : first + width][None, :]
    steps = np.diff(offsets)
    stride = int(steps[0])
    if stride >= width and np.all(steps == stride) and first + stride * (n - 1) + width <= buf.size:
        return np.lib.stride_tricks.as_strided(buf[first:], shape=(n, width), strides=(stride, 1),
                                               writeable=False)
    return buf[offsets[:, None] + np.arange(width)]


def _u32_at(buf: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Little-endian uint32 at each position (vectorised), as int64."""
    b = buf[positions[:, None] + np.arange(4)].astype(np.int64)
    return b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)


def _u64_at(buf: np.ndarray, positions: np.ndarray) -> np.ndarray:
    lo = _u32_at(buf, positions)
    hi = _u32_at(buf, positions + 4)
    return lo | (hi << 32)


# --------------------------------------------------------------------------------------------
# JointState layouts
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Layout:
    """Byte layout of one serialized JointState (see module docstring)."""

    length: int
    names: tuple[str, ...]
    stamp: int  # offset of header.stamp.sec (int32/uint32), nanosec follows
    arrays: tuple[tuple[int, int], ...]  # (offset, count) for position, velocity, effort
    variable: tuple[tuple[int, int], ...]  # byte spans that differ between same-layout messages

    def structural(self) -> list[tuple[int, int]]:
        """Byte spans that must equal the template's for a message to share this layout."""
        spans, at = [], 0
        for a, b in sorted(self.variable):
            if a > at:
                spans.append((at, a))
            at = max(at, b)
        if at < self.length:
            spans.append((at, self.length))
        return spans


def layout_cdr(msg: bytes) -> Layout | None:
    """Layout of a little-endian CDR (ROS2) JointState, or None if it is not one we decode.

    CDR aligns each primitive to its size, counted from the end of the 4-byte encapsulation
    header; strings are uint32 length (including the NUL) + bytes; sequences uint32 count + items.
    """
    if msg[:2] != CDR_LE[:2]:
        return None
    try:
        o = 12  # encapsulation (4) + stamp sec (4) + nanosec (4)
        o = _align(o, 4)
        n = _U32.unpack_from(msg, o)[0]
        if n < 1:
            return None
        o += 4 + n
        o = _align(o, 4)
        count = _U32.unpack_from(msg, o)[0]
        o += 4
        names = []
        for _ in range(count):
            o = _align(o, 4)
            n = _U32.unpack_from(msg, o)[0]
            if n < 1 or o + 4 + n > len(msg) or msg[o + 3 + n] != 0:
                return None
            names.append(msg[o + 4 : o + 3 + n].decode("utf-8"))
            o += 4 + n
        arrays, variable = [], [(4, 12)]
        for _ in FIELDS:
            o = _align(o, 4)
            k = _U32.unpack_from(msg, o)[0]
            o += 4
            if k:
                o = _align(o, 8)
                arrays.append((o, k))
                variable.append((o, o + 8 * k))
                o += 8 * k
            else:
                arrays.append((o, 0))
        if o > len(msg) or len(msg) - o > 8:  # at most alignment padding may follow
            return None
    except (struct.error, UnicodeDecodeError, IndexError):
        return None
    return Layout(len(msg), tuple(names), 4, tuple(arrays), tuple(variable))


def layout_ros1(msg: bytes) -> Layout | None:
    """Layout of a ROS1 JointState: no alignment, header = seq, stamp (sec, nsec), frame_id."""
    try:
        o = 12
        n = _U32.unpack_from(msg, o)[0]
        o += 4 + n
        count = _U32.unpack_from(msg, o)[0]
        o += 4
        names = []
        for _ in range(count):
            n = _U32.unpack_from(msg, o)[0]
            if o + 4 + n > len(msg):
                return None
            names.append(msg[o + 4 : o + 4 + n].decode("utf-8"))
            o += 4 + n
        arrays, variable = [], [(0, 12)]  # seq and stamp vary
        for _ in FIELDS:
            k = _U32.unpack_from(msg, o)[0]
            o += 4
            arrays.append((o, k))
            if k:
                variable.append((o, o + 8 * k))
            o += 8 * k
        if o != len(msg):
            return None
    except (struct.error, UnicodeDecodeError, IndexError):
        return None
    return Layout(len(msg), tuple(names), 4, tuple(arrays), tuple(variable))


def _align(o: int, size: int) -> int:
    """CDR alignment, relative to the end of the 4-byte encapsulation header."""
    r = (o - 4) % size
    return o + (size - r if r else 0)


# --------------------------------------------------------------------------------------------
# decoding
# --------------------------------------------------------------------------------------------
@dataclass
class Group:
    """Messages of one batch sharing a joint-name list: rows ``index`` of the batch."""

    index: np.ndarray  # (n,) int64 positions in the batch
    stamp_ns: np.ndarray  # (n,) int64 header stamps
    names: tuple[str, ...]
    values: dict[str, np.ndarray]  # field -> (n, len(names)) float64, only fields carried


@dataclass
class DecodeReport:
    """Counts of what the decoder did (for ``meta``)."""

    columnar: int = 0
    per_message: int = 0
    layouts: int = 0
    bad_arrays: dict[str, int] = field(default_factory=dict)
    undecodable: int = 0
    first_error: str = ""


Deserializer = Callable[[bytes], object]


def decode_joint_states(batch: RawBatch, encoding: str, deserialize: Deserializer | None,
                        report: DecodeReport | None = None) -> list[Group]:
    """Decode every JointState in ``batch`` (``encoding`` "cdr" or "ros1").

    Returns groups of messages (a group = one layout, or one per-message fallback). Messages the
    columnar path cannot take are passed to ``deserialize`` (rosbags); if that raises, the
    message is counted in ``report.undecodable`` and left out.
    """
    report = report if report is not None else DecodeReport()
    layout_of = layout_cdr if encoding == "cdr" else layout_ros1
    stamp_dtype = "<i4" if encoding == "cdr" else "<u4"
    groups: list[Group] = []
    leftovers: list[np.ndarray] = []
    lengths = batch.lengths
    uniq, inverse = np.unique(lengths, return_inverse=True)
    for g, length in enumerate(uniq):
        rows = np.flatnonzero(inverse == g) if uniq.size > 1 else np.arange(lengths.size)
        block = _gather(batch.buf, batch.offsets[rows], int(length))
        remaining = np.arange(rows.size)
        tried = 0
        while remaining.size and tried < MAX_LAYOUTS:
            tried += 1
            first = remaining[0]
            layout = layout_of(block[first].tobytes())
            if layout is None:
                leftovers.append(rows[first : first + 1])
                remaining = remaining[1:]
                continue
            sub = block[remaining] if remaining.size != rows.size else block
            match = np.ones(remaining.size, dtype=bool)
            template = block[first]
            for a, b in layout.structural():
                match &= (sub[:, a:b] == template[a:b]).all(axis=1)
            picked = remaining[match]
            report.layouts += 1
            report.columnar += int(picked.size)
            groups.append(_group_from_layout(block, picked, rows[picked], layout, stamp_dtype))
            remaining = remaining[~match]
        if remaining.size:
            leftovers.append(rows[remaining])
    if leftovers:
        groups.extend(_per_message(batch, np.sort(np.concatenate(leftovers)), deserialize, report))
    return groups


def _group_from_layout(block, picked, index, layout: Layout, stamp_dtype) -> Group:
    sub = block[picked] if picked.size != block.shape[0] else block
    st = layout.stamp
    sec = np.ascontiguousarray(sub[:, st : st + 4]).view(stamp_dtype)[:, 0].astype(np.int64)
    nsec = np.ascontiguousarray(sub[:, st + 4 : st + 8]).view("<u4")[:, 0].astype(np.int64)
    k = len(layout.names)
    values = {}
    for name, (off, count) in zip(FIELDS, layout.arrays):
        if count and count == k:
            values[name] = np.ascontiguousarray(sub[:, off : off + 8 * count]).view("<f8")
    return Group(np.asarray(index, dtype=np.int64), sec * 1_000_000_000 + nsec, layout.names, values)


def _per_message(batch: RawBatch, rows: np.ndarray, deserialize, report: DecodeReport) -> list[Group]:
    """rosbags per message, for whatever the columnar path left; grouped by names/fields."""
    by_key: dict[tuple, list] = {}
    for i in rows:
        raw = batch.message(int(i))
        try:
            if deserialize is None:
                raise ValueError("no per-message deserialiser")
            msg = deserialize(raw)
            names = tuple(str(n) for n in msg.name)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            vals = {}
            for f in FIELDS:
                arr = np.asarray(getattr(msg, f), dtype=np.float64)
                if arr.size == len(names) and arr.size:
                    vals[f] = arr
                elif arr.size:
                    report.bad_arrays[f] = report.bad_arrays.get(f, 0) + 1
        except Exception as err:  # malformed bytes: leave the message out, say so
            report.undecodable += 1
            if not report.first_error:
                report.first_error = f"{type(err).__name__}: {err}".splitlines()[0][:160]
            continue
        report.per_message += 1
        key = (names, tuple(sorted(vals)))
        by_key.setdefault(key, []).append((int(i), stamp, vals))
    groups = []
    for (names, fields), items in by_key.items():
        index = np.array([it[0] for it in items], dtype=np.int64)
        stamps = np.array([it[1] for it in items], dtype=np.int64)
        values = {f: np.vstack([it[2][f] for it in items]) for f in fields}
        groups.append(Group(index, stamps, names, values))
    return groups


# --------------------------------------------------------------------------------------------
# assembling groups into columns
# --------------------------------------------------------------------------------------------
@dataclass
class JointStateColumns:
    """All messages of one JointState topic, in log-time order.

    ``values[field]`` is ``(M, K)`` over the union of joint names (first-seen order); NaN where a
    message did not carry that joint; ``carried[field]`` says which messages carried the field.
    """

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    names: tuple[str, ...]
    values: dict[str, np.ndarray]
    carried: dict[str, np.ndarray]


class Assembler:
    """Collects decoded groups into preallocated (growable) columns, batch by batch, so that a
    long recording is held once (no per-message objects, no list of pieces)."""

    def __init__(self, capacity: int = 0) -> None:
        self.n = 0
        self.cap = max(int(capacity), 0)
        self.names: list[str] = []
        self.col: dict[str, int] = {}
        self.stamp = np.zeros(self.cap, dtype=np.int64)
        self.log = np.zeros(self.cap, dtype=np.int64)
        self.valid = np.zeros(self.cap, dtype=bool)
        self.values: dict[str, np.ndarray] = {}
        self.carried: dict[str, np.ndarray] = {}

    def _grow(self, need: int) -> None:
        if need <= self.cap:
            return
        cap = max(need, int(self.cap * 1.5) + 1024)
        self.stamp = _resize(self.stamp, cap, 0)
        self.log = _resize(self.log, cap, 0)
        self.valid = _resize(self.valid, cap, False)
        self.values = {f: _resize(v, cap, np.nan) for f, v in self.values.items()}
        self.carried = {f: _resize(v, cap, False) for f, v in self.carried.items()}
        self.cap = cap

    def _columns(self, names: tuple[str, ...]) -> np.ndarray:
        new = [n for n in names if n not in self.col]
        if new:
            for n in new:
                self.col[n] = len(self.names)
                self.names.append(n)
            k = len(self.names)
            for f, v in self.values.items():
                wider = np.full((self.cap, k), np.nan)
                wider[:, : v.shape[1]] = v
                self.values[f] = wider
        return np.array([self.col[n] for n in names], dtype=np.int64)

    def add(self, batch_log_ns: np.ndarray, groups: list[Group]) -> None:
        start, n = self.n, batch_log_ns.size
        self._grow(start + n)
        self.log[start : start + n] = batch_log_ns
        for g in groups:
            cols = self._columns(g.names)
            rows = g.index + start
            contiguous = g.index.size == n
            where = slice(start, start + n) if contiguous else rows
            self.stamp[where] = g.stamp_ns
            self.valid[where] = True
            for f, vals in g.values.items():
                if f not in self.values:
                    self.values[f] = np.full((self.cap, len(self.names)), np.nan)
                    self.carried[f] = np.zeros(self.cap, dtype=bool)
                target = self.values[f]
                if contiguous and cols.size == target.shape[1] and np.array_equal(cols, np.arange(cols.size)):
                    target[where] = vals
                elif contiguous:
                    target[where, cols] = vals
                else:
                    target[rows[:, None], cols[None, :]] = vals
                self.carried[f][where] = True
        self.n = start + n

    def finish(self) -> JointStateColumns:
        """The columns, ordered by log time (stable), undecodable messages removed."""
        n = self.n
        keep = self.valid[:n]
        log = self.log[:n]
        order = None
        if n > 1 and np.any(np.diff(log) < 0):
            order = np.argsort(log, kind="stable")
            order = order[keep[order]]
        elif not keep.all():
            order = np.flatnonzero(keep)

        def take(a):
            if order is not None:
                return a[order]
            a = a[:n]
            return a if a.base is None or self.cap == n else a.copy()

        return JointStateColumns(take(self.stamp), take(self.log), tuple(self.names),
                                 {f: take(v) for f, v in self.values.items()},
                                 {f: take(v) for f, v in self.carried.items()})


def _resize(a: np.ndarray, cap: int, fill) -> np.ndarray:
    out = np.full((cap,) + a.shape[1:], fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


# --------------------------------------------------------------------------------------------
# encoding (writers)
# --------------------------------------------------------------------------------------------
def encode_joint_states(stamp_ns: np.ndarray, names: tuple[str, ...], arrays: dict[str, np.ndarray | None],
                        encoding: str, frame_id: str = "") -> tuple[np.ndarray, int]:
    """Serialize N same-layout JointStates at once.

    ``arrays[field]`` is ``(N, K)`` float64 or None (an empty array in every message).
    Returns ``((N, L) uint8, L)``; row i is message i, byte-identical to rosbags' serializer.
    """
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    n = stamp_ns.size
    k = len(names)
    counts = [k if arrays.get(f) is not None else 0 for f in FIELDS]
    template, offsets = _template(names, counts, encoding, frame_id)
    length = len(template)
    out = np.empty((n, length), dtype=np.uint8)
    out[:] = np.frombuffer(template, dtype=np.uint8)
    sec, nsec = np.divmod(stamp_ns, 1_000_000_000)
    stamp_off = 4
    out[:, stamp_off : stamp_off + 4] = sec.astype("<i4" if encoding == "cdr" else "<u4").view(np.uint8).reshape(n, 4)
    out[:, stamp_off + 4 : stamp_off + 8] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    for f, off, cnt in zip(FIELDS, offsets, counts):
        if cnt:
            vals = np.ascontiguousarray(arrays[f], dtype="<f8")
            if vals.shape != (n, k):
                raise ValueError(f"JointState {f}: expected shape {(n, k)}, got {vals.shape}")
            out[:, off : off + 8 * cnt] = vals.view(np.uint8).reshape(n, 8 * cnt)
    return out, length


def _template(names, counts, encoding, frame_id) -> tuple[bytes, list[int]]:
    """One message with zero stamp and values, and the offsets of its three arrays."""
    buf = bytearray()
    if encoding == "cdr":
        buf += CDR_LE + bytes(8)

        def align(size):
            while (len(buf) - 4) % size:
                buf.append(0)

        def string(s):
            align(4)
            b = s.encode("utf-8") + b"\x00"
            buf.extend(_U32.pack(len(b)) + b)

        string(frame_id)
        align(4)
        buf += _U32.pack(len(names))
        for s in names:
            string(s)
        offsets = []
        for cnt in counts:
            align(4)
            buf += _U32.pack(cnt)
            if cnt:
                align(8)
            offsets.append(len(buf))
            buf += bytes(8 * cnt)
        return bytes(buf), offsets
    buf += bytes(12)
    fid = frame_id.encode("utf-8")
    buf += _U32.pack(len(fid)) + fid + _U32.pack(len(names))
    for s in names:
        b = s.encode("utf-8")
        buf += _U32.pack(len(b)) + b
    offsets = []
    for cnt in counts:
        buf += _U32.pack(cnt)
        offsets.append(len(buf))
        buf += bytes(8 * cnt)
    return bytes(buf), offsets


# --------------------------------------------------------------------------------------------
# MCAP: message bytes of given channels, chunk by chunk, located through the message indexes
# --------------------------------------------------------------------------------------------
def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression == "bz2":
        return bz2.decompress(data)
    raise FormatError(f"unsupported chunk compression {compression!r}")


def mcap_batches(fh, summary, channel_ids: set[int]) -> Iterator[RawBatch]:
    """Raw messages of ``channel_ids`` from an indexed MCAP, one batch per chunk.

    ``summary`` is ``mcap``'s ``Summary`` (chunk indexes with message-index offsets). Raises
    ``FormatError`` if the indexes are missing or do not point at message records of those
    channels (the caller then falls back to a record-by-record reader).
    """
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if not chunks:
        raise FormatError("no chunk index")
    wanted = [c for c in chunks if channel_ids & set(c.message_index_offsets)]
    for ci in wanted:
        fh.seek(ci.chunk_start_offset)
        rec = fh.read(ci.chunk_length)
        if len(rec) != ci.chunk_length or len(rec) < 49 or rec[0] != 0x06:
            raise FormatError(f"no complete chunk record at byte {ci.chunk_start_offset}")
        clen = _U32.unpack_from(rec, 37)[0]
        compression = rec[41 : 41 + clen].decode("utf-8", errors="replace")
        records_len = struct.unpack_from("<Q", rec, 41 + clen)[0]
        start = 49 + clen
        if start + records_len > len(rec):
            raise FormatError(f"chunk at byte {ci.chunk_start_offset} is truncated")
        records = _decompress(rec[start : start + records_len], compression, ci.uncompressed_size)
        del rec
        if len(records) != ci.uncompressed_size:
            raise FormatError(f"chunk at byte {ci.chunk_start_offset}: size mismatch after decompression")
        buf = np.frombuffer(records, dtype=np.uint8)
        times, offs = [], []
        for cid in sorted(channel_ids & set(ci.message_index_offsets)):
            fh.seek(ci.message_index_offsets[cid])
            mh = fh.read(15)
            if len(mh) < 15 or mh[0] != 0x07:
                raise FormatError(f"no message index at byte {ci.message_index_offsets[cid]}")
            n_bytes = _U32.unpack_from(mh, 11)[0]
            entries = np.frombuffer(fh.read(n_bytes), dtype=[("t", "<u8"), ("o", "<u8")])
            if entries.size * 16 != n_bytes:
                raise FormatError("truncated message index")
            times.append(entries["t"].astype(np.int64))
            offs.append(entries["o"].astype(np.int64))
        if not offs:
            continue
        log_ns, rec = np.concatenate(times), np.concatenate(offs)
        if len(offs) > 1:
            order = np.argsort(rec, kind="stable")
            log_ns, rec = log_ns[order], rec[order]
        if rec.size and (rec.max() + 31 > buf.size or np.any(buf[rec] != 0x05)):
            raise FormatError("message index does not point at message records")
        rec_len = _u64_at(buf, rec + 1)
        chan = buf[rec + 9].astype(np.int64) | (buf[rec + 10].astype(np.int64) << 8)
        if not np.isin(chan, list(channel_ids)).all() or np.any(rec + 9 + rec_len > buf.size) or np.any(rec_len < 22):
            raise FormatError("message index entries inconsistent with the chunk's records")
        yield RawBatch(buf, rec + 31, rec_len - 22, log_ns)


# --------------------------------------------------------------------------------------------
# ROS1 bag v2.0: a lean index reader (connections, chunk infos, per-chunk index data)
# --------------------------------------------------------------------------------------------
@dataclass
class Ros1Connection:
    id: int
    topic: str
    msgtype: str  # as stored, e.g. "sensor_msgs/JointState"
    md5sum: str
    msgdef: str


@dataclass
class Ros1Chunk:
    pos: int
    compression: str
    data_pos: int
    data_len: int
    index: dict[int, np.ndarray]  # conn id -> structured (sec, nsec, off)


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

    def __init__(self, fh, size: int) -> None:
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
                d.get("message_definition", b"").decode("utf-8", "replace"))
        infos = []
        for _ in range(chunk_count):
            h, pos = self._record(pos)
            if h.get("op") != b"\x06":
                raise FormatError("expected a chunk info record in the index")
            infos.append(struct.unpack("<Q", h["chunk_pos"])[0])
        self.chunks: list[Ros1Chunk] = [self._chunk(p) for p in infos]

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
        chunk = Ros1Chunk(pos, h.get("compression", b"none").decode(), self._last_data_pos,
                          self._last_data_len, {})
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
        raw = self._read(chunk.data_pos, chunk.data_len)
        comp = chunk.compression
        if comp == "none":
            data = raw
        elif comp == "bz2":
            data = bz2.decompress(raw)
        elif comp == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(raw)
        else:
            raise FormatError(f"unsupported chunk compression {comp!r}")
        return np.frombuffer(data, dtype=np.uint8)

    def batches(self, cids: set[int]) -> Iterator[RawBatch]:
        """Raw messages of connections ``cids``, one batch per chunk."""
        for chunk in self.chunks:
            present = [c for c in sorted(cids) if c in chunk.index]
            if not present:
                continue
            buf = self.chunk_data(chunk)
            idx = np.concatenate([chunk.index[c] for c in present]) if len(present) > 1 else chunk.index[present[0]]
            off = idx["off"].astype(np.int64)
            log_ns = idx["sec"].astype(np.int64) * 1_000_000_000 + idx["nsec"].astype(np.int64)
            if len(present) > 1:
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
        hl = _u32_at(buf, off)
        ok = (off + 8 + hl <= buf.size)
        data_len = np.zeros_like(off)
        data_off = off + 8 + hl
        data_len[ok] = _u32_at(buf, off[ok] + 4 + hl[ok])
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
        hl = int(_u32_at(raw, np.array([pos]))[0])
        hdr = _parse_header(raw[pos + 4 : pos + 4 + hl].tobytes())
        dl = int(_u32_at(raw, np.array([pos + 4 + hl]))[0])
        if hdr.get("op") == b"\x02":
            return pos + 8 + hl, dl
        if hdr.get("op") != b"\x07":
            raise FormatError("index entry does not point at message data")
        pos += 8 + hl + dl


# --------------------------------------------------------------------------------------------
# CSV: all-float files parsed in parallel byte ranges (speed of the canonical CSV reader)
# --------------------------------------------------------------------------------------------
class _ByteRange(io.RawIOBase):
    """A read-only view of bytes [start, end) of a file, for pandas' C parser."""

    def __init__(self, path: str, start: int, end: int) -> None:
        super().__init__()
        self._fh = open(path, "rb")
        self._fh.seek(start)
        self._left = end - start

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        n = min(len(b), self._left)
        if n <= 0:
            return 0
        got = self._fh.readinto(memoryview(b)[:n])
        self._left -= got
        return got

    def close(self) -> None:
        self._fh.close()
        super().close()


def _threads() -> int:
    """Parse threads: one per idle core (at most 4). On a busy machine extra threads only add
    contention (measured: 2 threads 25-30 % slower than 1 at load 7 on 2 cores), so 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        idle = cores - os.getloadavg()[0]
    except OSError:
        idle = 1.0
    return max(1, min(int(idle), cores, 4))


def _rows_guess(src, start: int, end: int) -> int:
    """Rows in bytes [start, end), estimated from the line length in its first MB (+2%)."""
    n = min(end - start, 1 << 20)
    if isinstance(src, bytes):
        head = src[start : start + n]
    else:
        with open(src, "rb") as fh:
            fh.seek(start)
            head = fh.read(n)
    lines = head.count(b"\n")
    return int((end - start) * lines / max(len(head), 1) * 1.02) + 1024


def parse_float_csv(src: str | bytes, body_start: int, columns: list[str],
                    threads: int | None = None, min_split: int = 8 << 20) -> dict[str, np.ndarray] | None:
    """Parse the rows of a CSV whose every cell is a finite float into ``{column: (N,) float64}``.

    ``src`` is a path (or the file's bytes), ``body_start`` the byte offset of the first data
    row. Files above ``min_split`` bytes are cut at line boundaries into one byte range per core
    (at most 4, or ``threads``) and the
    ranges parsed concurrently (pandas' C tokenizer and float converter release the GIL); each
    range fills preallocated per-column arrays chunk by chunk, so the peak is about one copy of
    the result. The float conversion is pandas' (the same as the general CSV path; "inf" reads as
    inf there too). Returns None if any cell is empty, text or nan, or a row has the wrong width.
    """
    import pandas as pd

    size = len(src) if isinstance(src, bytes) else os.path.getsize(src)
    if size <= body_start:
        return None
    k = threads or _threads()
    if isinstance(src, bytes) or size - body_start < min_split:
        k = 1
    bounds = [body_start]
    if k > 1:
        with open(src, "rb") as fh:
            for i in range(1, k):
                fh.seek(body_start + (size - body_start) * i // k)
                fh.readline()
                bounds.append(max(fh.tell(), bounds[-1]))
    bounds.append(size)
    ranges = list(zip(bounds[:-1], bounds[1:]))

    def one(rng):
        start, end = rng
        handle = io.BytesIO(src[start:end]) if isinstance(src, bytes) else io.BufferedReader(
            _ByteRange(src, start, end), 1 << 20)
        cols: list[np.ndarray] = []
        n = 0
        try:
            reader = pd.read_csv(handle, header=None, names=columns, engine="c", dtype=np.float64,
                                 na_filter=False, chunksize=1 << 17)
            for chunk in reader:
                arr = chunk.to_numpy(dtype=np.float64, copy=False)
                m = arr.shape[0]
                if not cols:
                    cols = [np.empty(max(_rows_guess(src, start, end), m)) for _ in columns]
                if n + m > cols[0].size:
                    cap = int((n + m) * 1.25) + 1024
                    cols = [np.concatenate([c[:n], np.empty(cap - n)]) for c in cols]
                for j, c in enumerate(cols):
                    c[n : n + m] = arr[:, j]
                n += m
        except pd.errors.EmptyDataError:
            return [np.empty(0) for _ in columns]
        finally:
            handle.close()
        return [c[:n] for c in cols] if cols else [np.empty(0) for _ in columns]

    try:
        if len(ranges) == 1:
            parts = [one(ranges[0])]
        else:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(len(ranges)) as pool:
                parts = list(pool.map(one, ranges))
    except (ValueError, pd.errors.ParserError):
        return None
    out = {}
    for j, name in enumerate(columns):
        pieces = [p[j] for p in parts if p[j].size]
        out[name] = pieces[0] if len(pieces) == 1 else np.concatenate(pieces) if pieces else np.empty(0)
    if out[columns[0]].size == 0:
        return None
    return out
