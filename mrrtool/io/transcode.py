"""ROS1 ⇄ CDR re-serialization of whole batches of messages at once, field for field.

A ROS1 message and its CDR (ROS2) counterpart hold the same fields in the same order; they
differ in the layout only: CDR starts with a 4-byte encapsulation header, aligns every
primitive to its size (counted from the end of that header), ends a string with a NUL
(counted in its length), and a ``std_msgs/Header`` has no ``seq`` (ROS1 has it first; it is
dropped going to CDR and written as 0 coming back). ``Transcoder`` walks a message type's fields
for all messages of a batch together, with one position vector per side, and collects byte copies
(fixed or per-message sizes) and length fields; the copies are then done with numpy gathers, a
few per field rather than one Python call per message. Messages sharing a sequence length walk
together; messages with different counts of a nested-message sequence are walked per count.

The result is byte-identical to rosbags' own converters (``Typestore.ros1_to_cdr`` /
``cdr_to_ros1``, the code behind ``rosbags-convert``; ``tests/io/test_convert_transcode.py``
checks it on generated types and messages). A batch whose messages do not walk cleanly (a length
that runs past its message, a ROS1 message with bytes left over, big-endian CDR) or whose
nesting would take too many steps is converted message by message with rosbags' converters,
which raise ``UndecodableMessage`` for a message that does not fit its type.

Types come from a rosbags ``Typestore`` with ROS2 headers (``ros2_header_store`` makes one from
a ROS1 store, as rosbags' converter does).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from .codec import UndecodableMessage

ROS1_TO_CDR, CDR_TO_ROS1 = "ros1->cdr", "cdr->ros1"
HEADER = "std_msgs/msg/Header"
CDR_LE = b"\x00\x01\x00\x00"  # encapsulation: CDR, little endian, no options
#: bytes per primitive (rosbags' SIZEMAP); also its CDR alignment
SIZES = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4,
         "uint32": 4, "float32": 4, "int64": 8, "uint64": 8, "float64": 8, "float128": 16}
STEP_BUDGET = 4096  # walk steps per batch before falling back to rosbags' per-message converters
EMPTY_STRUCT = "structure_needs_at_least_one_member"  # the one byte of an empty ROS2 message


class Irregular(Exception):
    """The batch does not walk cleanly (or too slowly): convert it message by message."""


def ros2_header_store(store: Typestore, msgtype: str | None = None) -> Typestore:
    """A type store with ``store``'s types (``msgtype`` and the types it uses, when given) and the
    ROS2 ``std_msgs/Header`` (no ``seq``): what rosbags' converter builds for a ROS1 source, and
    what ``Transcoder`` walks."""
    header = store.fielddefs.get(HEADER)
    if header is None or not any(name == "seq" for name, _ in header[1]):
        return store
    return _with_header(store, msgtype, get_typestore(Stores.ROS2_HUMBLE).fielddefs[HEADER])


def ros1_header_store(store: Typestore, msgtype: str | None = None) -> Typestore:
    """``store``'s types (``msgtype`` and the types it uses, when given) with the ROS1
    ``std_msgs/Header`` (``seq`` first): to generate ROS1 definitions and md5 sums of CDR types."""
    return _with_header(store, msgtype, get_typestore(Stores.ROS1_NOETIC).fielddefs[HEADER])


def _with_header(store: Typestore, msgtype: str | None, header: Any) -> Typestore:
    out = get_typestore(Stores.EMPTY)
    types = store.fielddefs if msgtype is None else {t: store.fielddefs[t] for t in uses(store, msgtype)}
    out.register({**types, HEADER: header})
    return out


def uses(store: Typestore, msgtype: str) -> list[str]:
    """``msgtype`` and every type its fields name, nested (``KeyError`` for one ``store`` lacks)."""
    seen: list[str] = []
    todo = [msgtype]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.append(name)
        for _, desc in store.fielddefs[name][1]:
            sub = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
            if sub[0] == Nodetype.NAME:
                todo.append(sub[1])
    return seen


class _Pos:
    """Per-message byte positions ``vec + const``; ``vec`` values are multiples of ``align``."""

    __slots__ = ("align", "const", "vec")

    def __init__(self, vec: np.ndarray, const: int = 0, align: int = 16) -> None:
        self.vec, self.const, self.align = vec, const, align

    def at(self) -> np.ndarray:
        return self.vec + self.const if self.const else self.vec

    def known_align(self) -> int:
        low = self.const & -self.const if self.const else 16
        return min(self.align, low)

    def align_to(self, a: int) -> None:
        if a <= 1:
            return
        if self.align >= a:
            self.const = (self.const + a - 1) & -a
        else:
            self.vec = (self.at() + a - 1) & -a
            self.const, self.align = 0, a

    def align_where(self, a: int, mask: np.ndarray) -> None:
        """Align to ``a`` the positions where ``mask`` holds (a sequence with elements)."""
        if a <= 1 or self.known_align() >= a or not mask.any():
            return
        if mask.all():
            self.align_to(a)
            return
        old, here = self.known_align(), self.at()
        self.vec = np.where(mask, (here + a - 1) & -a, here)
        self.const, self.align = 0, old

    def add(self, sizes: np.ndarray, sizes_align: int) -> None:
        self.vec = self.at() + sizes
        self.align = min(self.known_align(), sizes_align)
        self.const = 0

    def subset(self, mask: np.ndarray) -> _Pos:
        return _Pos(self.at()[mask], 0, self.known_align())

    def merge(self, mask: np.ndarray, sub: _Pos) -> None:
        full = self.at().copy()
        full[mask] = sub.at()
        self.vec, self.const, self.align = full, 0, min(self.known_align(), sub.known_align())


@dataclass
class _Copy:
    sel: np.ndarray  # message indices (into the batch)
    src: np.ndarray  # source positions, relative to each message's data
    dst: np.ndarray
    size: int | np.ndarray


@dataclass
class _Walk:
    """The state of one batch's walk: its messages' bytes and the copies and length fields found."""

    buf: np.ndarray
    base: np.ndarray  # start of each message's data (after the CDR header on a CDR source)
    length: np.ndarray  # bytes of each message's data
    cdr_src: bool
    steps: int = 0
    bad: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    copies: list[_Copy] = field(default_factory=list)
    u32: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)  # (sel, dst, value)
    pending: tuple | None = None  # the last fixed copy, extended while the next one is adjacent
    uniform: bool = True  # every length and count read was the same in every message (one layout)

    def step(self) -> None:
        self.steps += 1
        if self.steps > STEP_BUDGET:
            raise Irregular("too many steps")

    def read_u32(self, sel: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """The uint32 at ``pos`` of each message ``sel`` (0, and the message marked bad, past its end)."""
        ok = (pos + 4 <= self.length[sel]) & (self.buf.size >= 4)
        if not ok.all():
            self.bad[sel[~ok]] = True
            pos = np.where(ok, pos, 0)
        b = self.buf
        if b.size < 4:
            return np.zeros(sel.size, dtype=np.int64)
        at = np.clip(self.base[sel] + pos, 0, b.size - 4)
        out = _rows(b, 4)[at].view("<u4").reshape(-1).astype(np.int64)
        if self.uniform and out.size > 1 and out.min() != out.max():
            self.uniform = False
        return np.where(ok, out, 0)

    def copy(self, sel: np.ndarray, src: _Pos, dst: _Pos, size: int) -> None:
        """Copy ``size`` bytes from ``src`` to ``dst`` (both advance)."""
        if size <= 0:
            return
        p = self.pending
        if p is not None and p[0] is sel and p[1] is src.vec and p[3] is dst.vec and \
                p[2] + p[5] == src.const and p[4] + p[5] == dst.const:
            self.pending = (*p[:5], p[5] + size)
        else:
            self.flush()
            self.pending = (sel, src.vec, src.const, dst.vec, dst.const, size)
        src.const += size
        dst.const += size

    def copy_var(self, sel: np.ndarray, src: _Pos, dst: _Pos, sizes: np.ndarray, align: int) -> None:
        self.flush()
        self.copies.append(_Copy(sel, src.at(), dst.at(), sizes))
        src.add(sizes, align)
        dst.add(sizes, align)

    def put_u32(self, sel: np.ndarray, dst: _Pos, values: np.ndarray) -> None:
        self.u32.append((sel, dst.at(), values))
        dst.const += 4

    def flush(self) -> None:
        if self.pending is not None:
            sel, sv, sc, dv, dc, size = self.pending
            self.copies.append(_Copy(sel, sv + sc, dv + dc, size))
            self.pending = None


class Transcoder:
    """Converts batches of one message type between ROS1 and CDR (``direction``).

    ``store`` holds the type with ROS2 headers (``ros2_header_store``).
    """

    def __init__(self, store: Typestore, msgtype: str, direction: str) -> None:
        if direction not in (ROS1_TO_CDR, CDR_TO_ROS1):
            raise ValueError(f"direction must be {ROS1_TO_CDR!r} or {CDR_TO_ROS1!r}")
        store = ros2_header_store(store, msgtype)
        self.store, self.msgtype, self.direction = store, msgtype, direction
        self.to_cdr = direction == ROS1_TO_CDR
        self._fields: dict[str, list[tuple[str, Any]]] = {}
        self.fallbacks = 0  # batches converted message by message
        self._least_of: dict[Any, int] = {}
        self.fields(msgtype)  # KeyError now for an unknown type
        self.per_message: Callable[[bytes], memoryview] = (
            (lambda raw: store.ros1_to_cdr(raw, msgtype)) if self.to_cdr else (lambda raw: store.cdr_to_ros1(raw, msgtype)))

    def fields(self, msgtype: str) -> list[tuple[str, Any]]:
        got = self._fields.get(msgtype)
        if got is None:
            got = self._fields[msgtype] = list(self.store.fielddefs[msgtype][1])
        return got

    def convert(self, buf: np.ndarray, offsets: np.ndarray, lengths: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The messages ``buf[offsets[i]:offsets[i] + lengths[i]]`` converted: (buffer, offsets, lengths).

        Raises ``UndecodableMessage`` naming the first message that does not fit the type."""
        offsets = np.asarray(offsets, dtype=np.int64)
        lengths = np.asarray(lengths, dtype=np.int64)
        if offsets.size == 0:
            return np.zeros(0, dtype=np.uint8), offsets, lengths
        try:
            return self._vectorized(buf, offsets, lengths)
        except Irregular:
            self.fallbacks += 1
            return self._one_by_one(buf, offsets, lengths)

    def _one_by_one(self, buf: np.ndarray, offsets: np.ndarray, lengths: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        outs = []
        for i, (a, n) in enumerate(zip(offsets.tolist(), lengths.tolist())):
            try:
                outs.append(bytes(self.per_message(buf[a:a + n].tobytes())))
            except (SerdeError, ValueError, IndexError, KeyError, AssertionError, OverflowError) as err:
                raise UndecodableMessage(f"message {i} of the batch is not a {self.msgtype}: {err}") from None
        out_len = np.fromiter((len(o) for o in outs), dtype=np.int64, count=len(outs))
        out_off = np.zeros_like(out_len)
        np.cumsum(out_len[:-1], out=out_off[1:])
        return np.frombuffer(b"".join(outs), dtype=np.uint8), out_off, out_len

    def _vectorized(self, buf: np.ndarray, offsets: np.ndarray, lengths: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = offsets.size
        head = 0 if self.to_cdr else 4
        if not self.to_cdr:
            if np.any(lengths < 4):
                raise Irregular("shorter than the CDR header")
            hdr = buf[offsets[:, None] + np.arange(4)]
            if not (hdr == np.frombuffer(CDR_LE, dtype=np.uint8)).all():
                raise Irregular("not little-endian CDR")
        walk = _Walk(buf, offsets + head, lengths - head, not self.to_cdr, bad=np.zeros(n, dtype=bool))
        sel = np.arange(n)
        zero = np.zeros(n, dtype=np.int64)
        src, dst = _Pos(zero), _Pos(zero.copy())
        self._message(walk, self.msgtype, sel, src, dst)
        walk.flush()
        end_src, end_dst = src.at(), dst.at()
        if walk.bad.any() or np.any(end_src > walk.length) or (self.to_cdr and np.any(end_src != walk.length)):
            raise Irregular("does not walk cleanly")
        out_head = 4 if self.to_cdr else 0
        if walk.uniform and n > 1:
            return self._one_layout(walk, buf, offsets, head, int(end_src[0]), int(end_dst[0]) + out_head, out_head)
        out_len = end_dst + out_head
        out_off = np.zeros(n, dtype=np.int64)
        np.cumsum(out_len[:-1], out=out_off[1:])
        out = np.zeros(int(out_len.sum()), dtype=np.uint8)
        if self.to_cdr:
            out[out_off[:, None] + np.arange(4)] = np.frombuffer(CDR_LE, dtype=np.uint8)
        out_base = out_off + out_head
        for c in walk.copies:
            s = walk.base[c.sel] + c.src
            d = out_base[c.sel] + c.dst
            if isinstance(c.size, int):
                copy_rows(out, buf, s, d, c.size)
            else:
                copy_runs(out, buf, s, d, c.size)
        for sel_, at, values in walk.u32:
            d = out_base[sel_] + at
            le = values.astype("<u4").view(np.uint8).reshape(-1, 4)
            out[d[:, None] + np.arange(4)] = le
        return out, out_off, out_len

    def _one_layout(self, walk: _Walk, buf: np.ndarray, offsets: np.ndarray, head: int, src_len: int,
                    out_len: int, out_head: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every message of the batch has one layout: the conversion is one byte map, applied to
        all messages in two gathers (their rows, then the mapped columns)."""
        n = offsets.size
        src_of = np.full(out_len, -1, dtype=np.int64)  # output byte -> source byte (-1: constant)
        template = np.zeros(out_len, dtype=np.uint8)
        if self.to_cdr:
            template[:4] = np.frombuffer(CDR_LE, dtype=np.uint8)
        for c in walk.copies:
            size = c.size if isinstance(c.size, int) else int(c.size[0])
            d0 = int(c.dst[0]) + out_head
            src_of[d0:d0 + size] = head + int(c.src[0]) + np.arange(size)
        for _, at, values in walk.u32:
            d0 = int(at[0]) + out_head
            template[d0:d0 + 4] = np.frombuffer(np.uint32(values[0]).tobytes(), dtype=np.uint8)
        cols = np.flatnonzero(src_of >= 0)
        out = np.empty((n, out_len), dtype=np.uint8)
        out[:] = template
        if cols.size:
            rows = _rows(buf, head + src_len)[offsets] if head + src_len else np.zeros((n, 0), dtype=np.uint8)
            out[:, cols] = rows[:, src_of[cols]]
        out_off = np.arange(n, dtype=np.int64) * out_len
        return out.reshape(-1), out_off, np.full(n, out_len, dtype=np.int64)

    # -- the walk --------------------------------------------------------------------------------

    def _message(self, w: _Walk, msgtype: str, sel: np.ndarray, src: _Pos, dst: _Pos) -> None:
        if msgtype == HEADER:  # ROS1's seq, first
            (src if self.to_cdr else dst).const += 4
        for name, desc in self.fields(msgtype):
            w.step()
            if name == EMPTY_STRUCT:  # a zero byte in CDR, nothing in ROS1
                self._cdr(src, dst).const += 1
                continue
            self._field(w, desc, sel, src, dst)

    def _least(self, desc: Any, depth: int = 0) -> int:
        """The fewest bytes a field of ``desc`` takes in the source serialization."""
        known = self._least_of.get(desc)
        if known is None:
            known = self._least_of[desc] = self._least_uncached(desc, depth)
        return known

    def _least_uncached(self, desc: Any, depth: int) -> int:
        kind = desc[0]
        if kind == Nodetype.BASE:
            return 4 if desc[1][0] == "string" else SIZES.get(desc[1][0], 1)
        if kind == Nodetype.SEQUENCE:
            return 4
        if kind == Nodetype.ARRAY:
            return desc[1][1] * self._least(desc[1][0], depth)
        if depth > 32:  # pragma: no cover - types do not nest this deep
            return 0
        total = 4 if desc[1] == HEADER and self.to_cdr else 0
        for name, sub in self.fields(desc[1]):
            total += (0 if self.to_cdr else 1) if name == EMPTY_STRUCT else self._least(sub, depth + 1)
        return total

    def _cdr(self, src: _Pos, dst: _Pos) -> _Pos:
        return dst if self.to_cdr else src

    def _field(self, w: _Walk, desc: Any, sel: np.ndarray, src: _Pos, dst: _Pos) -> None:
        kind = desc[0]
        if kind == Nodetype.NAME:
            self._message(w, desc[1], sel, src, dst)
        elif kind == Nodetype.BASE:
            self._base(w, desc[1][0], sel, src, dst)
        elif kind == Nodetype.ARRAY:
            sub, count = desc[1]
            if sub[0] == Nodetype.BASE and sub[1][0] != "string":
                size = SIZES[sub[1][0]]
                self._cdr(src, dst).align_to(size)
                w.copy(sel, src, dst, size * count)
            else:
                for _ in range(count):
                    w.step()
                    self._field(w, sub, sel, src, dst)
        elif kind == Nodetype.SEQUENCE:
            self._sequence(w, desc[1][0], sel, src, dst)
        else:  # pragma: no cover - rosbags has no other node types
            raise Irregular(f"unknown field kind {kind}")

    def _base(self, w: _Walk, typ: str, sel: np.ndarray, src: _Pos, dst: _Pos) -> None:
        if typ == "string":
            self._string(w, sel, src, dst)
            return
        size = SIZES.get(typ)
        if size is None:
            raise Irregular(f"primitive {typ!r}")
        self._cdr(src, dst).align_to(size)
        w.copy(sel, src, dst, size)

    def _string(self, w: _Walk, sel: np.ndarray, src: _Pos, dst: _Pos) -> None:
        cdr = self._cdr(src, dst)
        cdr.align_to(4)
        w.flush()
        n = w.read_u32(sel, src.at())
        chars = n if self.to_cdr else n - 1
        if not self.to_cdr and np.any(n < 1):
            w.bad[sel[n < 1]] = True
            chars = np.maximum(chars, 0)
        room = w.length[sel] - src.at() - 4
        if np.any(n > room):
            w.bad[sel[n > room]] = True
            chars = np.minimum(chars, np.maximum(room, 0))
        w.put_u32(sel, dst, chars + 1 if self.to_cdr else chars)
        src.const += 4
        w.copy_var(sel, src, dst, chars, 1)
        (dst if self.to_cdr else src).const += 1  # the NUL

    def _sequence(self, w: _Walk, sub: Any, sel: np.ndarray, src: _Pos, dst: _Pos) -> None:
        cdr = self._cdr(src, dst)
        cdr.align_to(4)
        count = w.read_u32(sel, src.at())
        least = self._least(sub)
        if least:  # a count whose elements cannot fit in what is left of the message
            room = np.maximum(w.length[sel] - src.at() - 4, 0)
            over = count * least > room
            if np.any(over):
                w.bad[sel[over]] = True
                count = np.where(over, room // least, count)
        w.copy(sel, src, dst, 4)
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            size = SIZES.get(sub[1][0])
            if size is None:
                raise Irregular(f"primitive {sub[1][0]!r}")
            cdr.align_where(size, count > 0)
            w.flush()
            w.copy_var(sel, src, dst, count * size, size)
            return
        if count.size == 0:
            return
        for k in range(int(count.max())):
            w.step()
            mask = count > k
            if mask.all():
                self._field(w, sub, sel, src, dst)
                continue
            w.flush()
            w.uniform = False
            s_src, s_dst = src.subset(mask), dst.subset(mask)
            self._field(w, sub, sel[mask], s_src, s_dst)
            w.flush()
            src.merge(mask, s_src)
            dst.merge(mask, s_dst)


def copy_rows(out: np.ndarray, buf: np.ndarray, src: np.ndarray, dst: np.ndarray, size: int) -> None:
    """``out[dst[i]:dst[i] + size] = buf[src[i]:src[i] + size]`` for every i: rows of sliding-window
    views, so numpy copies each run whole (no per-byte index arrays)."""
    if size <= 0 or src.size == 0:
        return
    if src.size == 1:
        a, b = int(src[0]), int(dst[0])
        out[b:b + size] = buf[a:a + size]
        return
    _rows(out, size)[dst] = _rows(buf, size)[src]


def place_rows(out: np.ndarray, rows: np.ndarray, dst: np.ndarray) -> None:
    """``out[dst[i]:dst[i] + w] = rows[i]`` for the ``(n, w)`` uint8 ``rows``."""
    if rows.size == 0:
        return
    _rows(out, rows.shape[1])[dst] = rows


def _rows(a: np.ndarray, size: int) -> np.ndarray:
    """Every ``size``-byte window of the 1-D uint8 ``a`` as a row (a view, writeable if ``a`` is)."""
    return np.lib.stride_tricks.as_strided(a, shape=(a.size - size + 1, size), strides=(1, 1))


def copy_runs(out: np.ndarray, buf: np.ndarray, src: np.ndarray, dst: np.ndarray, sizes: np.ndarray) -> None:
    """``out[dst[i]:dst[i] + sizes[i]] = buf[src[i]:src[i] + sizes[i]]`` for every i: per distinct
    size when there are few, one gather of every byte when runs are short, else run by run."""
    sizes = np.asarray(sizes, dtype=np.int64)
    if sizes.size == 0:
        return
    lo, hi = int(sizes.min()), int(sizes.max())
    if lo == hi:  # the usual case: one size (joint names of one length, arrays of one count)
        copy_rows(out, buf, src, dst, lo)
        return
    keep = sizes > 0
    if not keep.all():
        src, dst, sizes = src[keep], dst[keep], sizes[keep]
    distinct = np.unique(sizes)
    if distinct.size <= 8:
        for size in distinct.tolist():
            m = sizes == size
            copy_rows(out, buf, src[m], dst[m], size)
        return
    total = int(sizes.sum())
    if total > 256 * sizes.size:  # long runs: numpy per run beats an index per byte
        for a, b, n in zip(src.tolist(), dst.tolist(), sizes.tolist()):
            out[b:b + n] = buf[a:a + n]
        return
    starts = np.zeros(sizes.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    within = np.arange(total, dtype=np.int64) - np.repeat(starts, sizes)
    out[np.repeat(dst, sizes) + within] = buf[np.repeat(src, sizes) + within]
