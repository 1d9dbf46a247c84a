"""The byte codec of the messages we decode and write column-wise: ``sensor_msgs/JointState`` in
little-endian CDR (ROS2) and ROS1 serialization, and fixed-size messages (Odometry, WrenchStamped)
through a sentinel template.

Why: per-message deserialisation with rosbags manages ~40-75 k JointState messages/s, and its
readers alone iterate ~100-200 k raw messages/s; a 1 kHz, 1-hour recording (3.6 M messages)
would take about a minute. JointState messages of one recording almost always share one byte
layout (same joint names, same array lengths, same frame_id), so their values sit at the same
offsets. The decoder therefore

1. takes a batch of raw messages as one ``uint8`` buffer plus ``offsets``/``lengths``
   (``RawBatch``: a whole decompressed MCAP or ROS1 chunk, never one Python ``bytes`` object per
   message);
2. groups messages by length, parses the first message of a group in Python to find its
   *layout* (where the stamp and the three float64 arrays are, which bytes are structure:
   encapsulation, frame_id, names, counts, padding), and keeps every message of the group whose
   structural bytes equal the template's (compared 8 bytes at a time, through unaligned integer
   views of the messages: ``_matching``);
3. reads stamps and values of all matching messages at once through ``np.ndarray`` views at the
   computed offsets; messages that do not match become the next template (a name order change
   mid-stream is just another layout);
4. hands anything irregular (big-endian CDR, malformed arrays, more than ``MAX_LAYOUTS`` layouts
   in one length group) to a per-message deserialiser (rosbags) supplied by the caller.

A message with an empty ``name`` array (franka_ros, many drivers) carries its values by position:
its group is named with ``slot_names(width)`` — placeholders no real joint name equals (``Slot``) —
and ``signals.py`` later gives the slots the joint names of the robot, the profile, ... . The width
is the length of its position array (else velocity, else effort); an array of another length is
counted in ``DecodeReport.bad_arrays`` and left out, as it is for a named message.

``tests/io/test_rosbag.py`` checks it against rosbags' deserialiser on every field it fills, for
thousands of varied messages. The encoders are the inverse (same-layout messages only) and are
used by the bag writers (``writers.py``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FIELDS = ("position", "velocity", "effort")
MAX_LAYOUTS = 64  # distinct layouts tried per length group before falling back per message
CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")


class Slot(str):
    """The joint at 1-based ``position`` of a message that names no joints.

    A ``str`` (so it fits where joint names go) that equals only another ``Slot`` of the same
    position: no joint name read from a file can take its place in a dict or a comparison.
    """

    __slots__ = ()

    @property
    def position(self) -> int:
        """The 1-based position of the value in its message."""
        return int(self[1:])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Slot) and str.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def __hash__(self) -> int:
        return hash((Slot, str(self)))


_SLOTS: dict[int, tuple[Slot, ...]] = {}


def slot_names(width: int) -> tuple[Slot, ...]:
    """``(Slot("#1"), ..., Slot("#width"))``: the column names of ``width`` unnamed joint values."""
    names = _SLOTS.get(width)
    if names is None:
        names = _SLOTS[width] = tuple(Slot(f"#{i}") for i in range(1, width + 1))
    return names


def is_slot(name: str) -> bool:
    return isinstance(name, Slot)


def slot_position(name: str) -> int:
    """The 1-based position of a ``Slot`` name (``ValueError`` for a joint name)."""
    if not isinstance(name, Slot):
        raise ValueError(f"{name!r} is a joint name, not a position")
    return name.position


def positional_width(counts: Sequence[int]) -> int:
    """How many joints a message without names carries: its position array's length, else its
    velocity's, else its effort's (``counts`` in ``FIELDS`` order)."""
    return next((int(c) for c in counts if c), 0)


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
    def from_messages(cls, datas: Sequence[bytes | memoryview], log_ns: Sequence[int] | np.ndarray) -> RawBatch:
        lengths = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
        offsets = np.zeros(len(datas), dtype=np.int64)
        if len(datas) > 1:
            np.cumsum(lengths[:-1], out=offsets[1:])
        buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
        return cls(buf, offsets, lengths, np.asarray(log_ns, dtype=np.int64))


def _gather(buf: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """``(n, width)`` uint8 rows starting at ``offsets``: a zero-copy strided view when the
    offsets are evenly spaced (the usual case in a single-topic chunk), else a copy of the rows
    (gathered as ``width``-byte items of a view holding one at every byte: a row copied whole, not
    byte by byte through an index)."""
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
    rows = np.ndarray((buf.size - width + 1,), f"V{width}", buffer=np.ascontiguousarray(buf), strides=(1,))
    return rows[offsets].view(np.uint8).reshape(n, width)


def _int_at(buf: np.ndarray, positions: np.ndarray, dtype: str) -> np.ndarray:
    """The little-endian integers of ``dtype`` that start at each byte position of ``buf`` (1-D
    uint8), as int64: gathered from a view of ``buf`` holding one integer at every byte (unaligned,
    nothing copied but the result). ``IndexError`` for a position whose integer passes the end."""
    size = np.dtype(dtype).itemsize
    buf = np.ascontiguousarray(buf)
    every = np.ndarray((max(buf.size - size + 1, 0),), dtype, buffer=buf, strides=(1,))
    return every[positions].astype(np.int64)


def u16_at(buf: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Little-endian uint16 at each position (vectorised), as int64."""
    return _int_at(buf, positions, "<u2")


def u32_at(buf: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Little-endian uint32 at each position (vectorised), as int64."""
    return _int_at(buf, positions, "<u4")


def u64_at(buf: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Little-endian uint64 at each position (vectorised), as int64 (wrapping past 2**63 - 1)."""
    return _int_at(buf, positions, "<u8")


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
    positional: bool = False  # the messages name no joints: ``names`` are ``slot_names``


@dataclass
class DecodeReport:
    """Counts of what the decoder did (for ``meta``)."""

    columnar: int = 0
    per_message: int = 0
    layouts: int = 0
    bad_arrays: dict[str, int] = field(default_factory=dict)
    undecodable: int = 0
    first_error: str = ""


Deserializer = Callable[[bytes], Any]  # raises ValueError (e.g. UndecodableMessage) on bad bytes


class UndecodableMessage(ValueError):
    """The bytes of one message do not deserialize (raised by a ``Deserializer``)."""


def decode_joint_states(batch: RawBatch, encoding: str, deserialize: Deserializer | None,
                        report: DecodeReport | None = None, views: bool = False) -> list[Group]:
    """Decode every JointState in ``batch`` (``encoding`` "cdr" or "ros1").

    Returns groups of messages (a group = one layout, or one per-message fallback). Messages the
    columnar path cannot take are passed to ``deserialize`` (rosbags); if that raises, the
    message is counted in ``report.undecodable`` and left out. ``views``: a group's values may
    be read-only views of the batch's buffer (for a caller that copies them before the next
    batch), else they are arrays of their own.
    """
    report = report if report is not None else DecodeReport()
    layout_of = layout_cdr if encoding == "cdr" else layout_ros1
    stamp_dtype = "<i4" if encoding == "cdr" else "<u4"
    groups: list[Group] = []
    leftovers: list[np.ndarray] = []
    lengths = batch.lengths
    if lengths.size and lengths.min() == lengths.max():  # the usual batch: one length
        uniq, inverse = lengths[:1], None
    else:
        uniq, inverse = np.unique(lengths, return_inverse=True)
    for g, length in enumerate(uniq):
        rows = np.flatnonzero(inverse == g) if inverse is not None else np.arange(lengths.size)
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
            match = _matching(sub, block[first], layout.structural())
            picked = remaining[match]
            report.layouts += 1
            report.columnar += int(picked.size)
            groups.append(_group_from_layout(block, picked, rows[picked], layout, stamp_dtype, report, views))
            remaining = remaining[~match]
        if remaining.size:
            leftovers.append(rows[remaining])
    if leftovers:
        groups.extend(decode_per_message(batch, np.sort(np.concatenate(leftovers)), deserialize, report))
    return groups


def _matching(block: np.ndarray, template: np.ndarray, spans: list[tuple[int, int]]) -> np.ndarray:
    """Which rows of ``block`` (``(n, L)`` uint8, each row contiguous) equal ``template`` in every
    byte of ``spans``: compared 8 bytes at a time (unaligned integer views of the rows, XORed
    with the template's and ORed together; a span's last word may overlap the one before)."""
    differ = np.zeros(block.shape[0], dtype=np.uint64)
    for at, dtype in _words(spans):
        size = np.dtype(dtype).itemsize
        differ |= block[:, at : at + size].view(dtype)[:, 0] ^ template[at : at + size].view(dtype)[0]
    return differ == 0


def _words(spans: list[tuple[int, int]]) -> list[tuple[int, str]]:
    """(offset, little-endian unsigned dtype) pieces covering every byte of ``spans``."""
    words = []
    for a, b in spans:
        at = a
        while b - at >= 8:
            words.append((at, "<u8"))
            at += 8
        if at < b and b - a >= 8:
            words.append((b - 8, "<u8"))
            continue
        for size in (4, 2, 1):
            if b - at >= size:
                words.append((at, f"<u{size}"))
                at += size
    return words


def _group_from_layout(block, picked, index, layout: Layout, stamp_dtype, report: DecodeReport,
                       views: bool = False) -> Group:
    sub = block[picked] if picked.size != block.shape[0] else block
    st = layout.stamp
    sec = sub[:, st : st + 4].view(stamp_dtype)[:, 0].astype(np.int64)
    nsec = sub[:, st + 4 : st + 8].view("<u4")[:, 0].astype(np.int64)
    names: tuple[str, ...] = layout.names
    k = len(names)
    positional = not k
    if positional:  # no joint names: the values by position
        k = positional_width([count for _, count in layout.arrays])
        names = slot_names(k)
    values = {}
    for name, (off, count) in zip(FIELDS, layout.arrays):
        if count and count == k:
            column = sub[:, off : off + 8 * count].view("<f8")  # unaligned, strided: a view of the bytes
            values[name] = column if views else np.ascontiguousarray(column)
        elif count:
            report.bad_arrays[name] = report.bad_arrays.get(name, 0) + int(sub.shape[0])
    return Group(np.asarray(index, dtype=np.int64), sec * 1_000_000_000 + nsec, names, values,
                 positional and bool(values))


def decode_per_message(batch: RawBatch, rows: np.ndarray, deserialize: Deserializer | None,
                       report: DecodeReport) -> list[Group]:
    """Messages ``rows`` of ``batch`` one by one through ``deserialize`` (rosbags), for whatever the
    columnar path cannot take; grouped by names/fields."""
    by_key: dict[tuple, list] = {}
    for i in rows:
        raw = batch.message(int(i))
        try:
            if deserialize is None:
                raise ValueError("no per-message deserialiser")
            msg = deserialize(raw)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            names, vals = message_row(tuple(str(n) for n in msg.name),
                                      [np.asarray(getattr(msg, f), dtype=np.float64) for f in FIELDS], report)
        except (ValueError, AttributeError, TypeError) as err:  # malformed bytes: leave the message out, say so
            report.undecodable += 1
            if not report.first_error:
                report.first_error = f"{type(err).__name__}: {err}".splitlines()[0][:160]
            continue
        report.per_message += 1
        key = (names, tuple(sorted(vals)))
        by_key.setdefault(key, []).append((int(i), stamp, vals))
    return groups_from_rows(by_key)


def message_row(names: tuple[str, ...], arrays: Sequence[np.ndarray], report: DecodeReport
                ) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """The joint names and carried fields of one decoded message (``arrays`` in ``FIELDS``
    order): a field whose length differs from the names (without names: from the width,
    ``positional_width``) is counted in ``report.bad_arrays`` and left out."""
    if not names:
        names = slot_names(positional_width([a.size for a in arrays]))
    vals = {}
    for f, arr in zip(FIELDS, arrays):
        if arr.size == len(names) and arr.size:
            vals[f] = arr
        elif arr.size:
            report.bad_arrays[f] = report.bad_arrays.get(f, 0) + 1
    return names, vals


def groups_from_rows(by_key: dict[tuple, list]) -> list[Group]:
    """Groups from messages decoded one by one: ``{(names, fields): [(index, stamp, {field: (K,)})]}``."""
    groups = []
    for (names, fields), items in by_key.items():
        index = np.array([it[0] for it in items], dtype=np.int64)
        stamps = np.array([it[1] for it in items], dtype=np.int64)
        values = {f: np.vstack([it[2][f] for it in items]) for f in fields}
        groups.append(Group(index, stamps, names, values, bool(fields) and bool(names) and is_slot(names[0])))
    return groups


# --------------------------------------------------------------------------------------------
# assembling groups into columns
# --------------------------------------------------------------------------------------------
@dataclass
class JointStateColumns:
    """All messages of one JointState topic, in the order the file records them.

    ``values[field]`` is ``(M, K)`` over the union of joint names (first-seen order); NaN where a
    message did not carry that joint; ``carried[field]`` says which messages carried the field.
    Messages that name no joints fill the ``Slot`` columns (``slot_names``): ``unnamed`` marks
    them (None when there are none) and ``widths`` lists how many values they carry.
    """

    stamp_ns: np.ndarray
    log_ns: np.ndarray
    names: tuple[str, ...]
    values: dict[str, np.ndarray]
    carried: dict[str, np.ndarray]
    unnamed: np.ndarray | None = None
    widths: tuple[int, ...] = ()


class Assembler:
    """Collects decoded groups into preallocated (growable) columns, batch by batch, so that a
    long recording is held once (no per-message objects, no list of pieces).

    The columns are allocated unwritten (no NaN prefill of memory the values overwrite anyway):
    every message of a batch belongs to one group, and each group writes every field's row, with
    NaN for the joints and fields its messages do not carry. Rows of undecodable messages stay
    unwritten and are dropped by ``finish`` (``valid``)."""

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
        self.unnamed: np.ndarray | None = None  # allocated with the first message that names no joints
        self.widths: set[int] = set()

    def _grow(self, need: int) -> None:
        if need <= self.cap:
            return
        cap = max(need, int(self.cap * 1.5) + 1024)
        self.stamp = _resize(self.stamp, cap, self.n)
        self.log = _resize(self.log, cap, self.n)
        self.valid = _resize(self.valid, cap, self.n)
        self.values = {f: _resize(v, cap, self.n) for f, v in self.values.items()}
        self.carried = {f: _resize(v, cap, self.n) for f, v in self.carried.items()}
        if self.unnamed is not None:
            self.unnamed = _resize(self.unnamed, cap, self.n)
        self.cap = cap

    def _columns(self, names: tuple[str, ...], upto: int) -> np.ndarray:
        """The column of each name, new names appended; ``upto``: the rows written so far (the
        current batch's included: its earlier groups may have written some)."""
        new = [n for n in names if n not in self.col]
        if new:
            for n in new:
                self.col[n] = len(self.names)
                self.names.append(n)
            k = len(self.names)
            for f, v in self.values.items():
                wider = np.empty((self.cap, k))
                wider[:upto, : v.shape[1]] = v[:upto]
                wider[:upto, v.shape[1] :] = np.nan  # the earlier messages did not carry the new joints
                self.values[f] = wider
        return np.array([self.col[n] for n in names], dtype=np.int64)

    def add(self, batch_log_ns: np.ndarray, groups: list[Group]) -> None:
        start, n = self.n, batch_log_ns.size
        self._grow(start + n)
        self.log[start : start + n] = batch_log_ns
        self.valid[start : start + n] = False
        for carried in self.carried.values():
            carried[start : start + n] = False
        if self.unnamed is not None:
            self.unnamed[start : start + n] = False
        for g in groups:
            cols = self._columns(g.names, start + n)
            rows = g.index + start
            contiguous = g.index.size == n
            where = slice(start, start + n) if contiguous else rows
            self.stamp[where] = g.stamp_ns
            self.valid[where] = True
            if g.positional:
                if self.unnamed is None:
                    self.unnamed = np.zeros(self.cap, dtype=bool)
                self.unnamed[where] = True
                self.widths.add(len(g.names))
            for f in g.values:
                if f not in self.values:  # rows up to this batch's end are NaN until written
                    self.values[f] = np.empty((self.cap, len(self.names)))
                    self.values[f][: start + n] = np.nan
                    self.carried[f] = np.zeros(self.cap, dtype=bool)
            every_joint = cols.size == len(self.names) and np.array_equal(cols, np.arange(cols.size))
            for f, target in self.values.items():
                vals = g.values.get(f)
                if vals is None:  # this group's messages do not carry f
                    target[where] = np.nan
                    continue
                if every_joint:
                    target[where] = vals
                else:
                    target[where] = np.nan
                    if contiguous:
                        target[where, cols] = vals
                    else:
                        target[rows[:, None], cols[None, :]] = vals
                self.carried[f][where] = True
        self.n = start + n

    def finish(self) -> JointStateColumns:
        """The columns in the order the messages were added (the file's: never re-sorted, so a
        clock that stepped back stays visible to the time checks), undecodable messages removed."""
        n = self.n
        keep = self.valid[:n]
        order = None if keep.all() else np.flatnonzero(keep)

        def take(a):
            if order is not None:
                return a[order]
            a = a[:n]
            return a if a.base is None or self.cap == n else a.copy()

        return JointStateColumns(take(self.stamp), take(self.log), tuple(self.names),
                                 {f: take(v) for f, v in self.values.items()},
                                 {f: take(v) for f, v in self.carried.items()},
                                 None if self.unnamed is None else take(self.unnamed), tuple(sorted(self.widths)))


def _resize(a: np.ndarray, cap: int, n: int) -> np.ndarray:
    """``a`` with room for ``cap`` rows; its first ``n`` rows kept, the others not yet written."""
    out = np.empty((cap,) + a.shape[1:], dtype=a.dtype)
    out[:n] = a[:n]
    return out


# --------------------------------------------------------------------------------------------
# encoding (writers)
# --------------------------------------------------------------------------------------------
#: the seconds a message header can hold: builtin_interfaces/Time.sec is int32 (CDR, ROS2),
#: ROS1's time.sec is uint32
HEADER_SECONDS = {"cdr": (-(2**31), 2**31 - 1), "ros1": (0, 2**32 - 1)}


def check_stamps(stamp_ns: np.ndarray, encoding: str) -> None:
    """ValueError unless every stamp's seconds fit the message header of ``encoding`` (no wrapping)."""
    lo, hi = HEADER_SECONDS[encoding]
    sec = np.asarray(stamp_ns, dtype=np.int64) // 1_000_000_000
    if sec.size and (sec.min() < lo or sec.max() > hi):
        raise ValueError(f"stamps {int(sec.min())}..{int(sec.max())} s are outside what a "
                         f"{'ROS 2' if encoding == 'cdr' else 'ROS1'} header holds ({lo}..{hi} s since the epoch)")


def encode_joint_states(stamp_ns: np.ndarray, names: tuple[str, ...], arrays: dict[str, np.ndarray | None],
                        encoding: str, frame_id: str = "") -> tuple[np.ndarray, int]:
    """Serialize N same-layout JointStates at once.

    ``arrays[field]`` is ``(N, K)`` float64 or None (an empty array in every message).
    Returns ``((N, L) uint8, L)``; row i is message i, byte-identical to rosbags' serializer.
    """
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    check_stamps(stamp_ns, encoding)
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
# fixed-size messages (Odometry, WrenchStamped): a template located with sentinel values
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FixedLayout:
    """One serialized message of a fixed-size type, with the offsets of its stamp and floats."""

    template: bytes
    stamp: int  # offset of header.stamp.sec; nanosec follows
    floats: tuple[int, ...]  # offsets of the float64 fields, in the order they were built
    encoding: str  # "cdr" or "ros1"

    def fill(self, stamp_ns: np.ndarray, columns: Sequence[np.ndarray]) -> np.ndarray:
        """``(N, L)`` uint8: the template with each row's stamp and float values written in."""
        n = stamp_ns.size
        out = np.empty((n, len(self.template)), dtype=np.uint8)
        out[:] = np.frombuffer(self.template, dtype=np.uint8)
        sec, nsec = np.divmod(stamp_ns, 1_000_000_000)
        st = self.stamp
        out[:, st : st + 4] = sec.astype("<i4" if self.encoding == "cdr" else "<u4").view(np.uint8).reshape(n, 4)
        out[:, st + 4 : st + 8] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
        for off, c in zip(self.floats, columns):
            out[:, off : off + 8] = np.ascontiguousarray(c, dtype="<f8").view(np.uint8).reshape(n, 8)
        return out


def sentinel_layout(serialize: Callable[[int, int, list[float]], bytes], nfloat: int, encoding: str) -> FixedLayout:
    """Serialize one message with distinctive sentinel values and locate them.

    ``serialize(sec, nsec, floats)`` builds and serializes one message; the returned layout
    writes N messages of that fixed-size type column-wise (``FixedLayout.fill``). ValueError if
    a sentinel is not found exactly once (the type is not fixed-size).
    """
    sent = [math.ldexp(1.0 + (k + 1) / 1024.0, -1000 + 7 * k) for k in range(nfloat)]
    sec, nsec = 0x5A5A5A5A, 0x3C3C3C3C
    raw = bytes(serialize(sec, nsec, sent))
    offs = []
    for v in sent:
        b = np.float64(v).tobytes()
        at = raw.find(b)
        if at < 0 or raw.find(b, at + 1) >= 0:
            raise ValueError("cannot lay out the message column-wise")
        offs.append(at)
    st = raw.find(np.uint32(sec).tobytes())
    if st < 0 or raw[st + 4 : st + 8] != np.uint32(nsec).tobytes():
        raise ValueError("cannot find the stamp of the message")
    return FixedLayout(raw, st, tuple(offs), encoding)
