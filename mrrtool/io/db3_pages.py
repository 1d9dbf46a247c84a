"""The rows of a rosbag2 ``messages`` table straight from the sqlite3 file's pages.

Through sqlite3 every value of every row becomes a Python object, which is most of a ``.db3``
read. rosbag2's ``messages`` table is a plain rowid table (``id INTEGER PRIMARY KEY, topic_id,
timestamp, data``), so it is read the way sqlite stores it (the file format:
https://www.sqlite.org/fileformat2.html): the table b-tree's interior pages give its leaf pages
in key order; the cells of many leaf pages are parsed at once with numpy, each a payload size,
the rowid and a record (header size, serial types, then the values); a message's bytes are
handed over where they lie in the pages read, as ``RawBatch`` offsets. Most records of a
rosbag2 table are alike (one message size, one header): a batch's cells whose payload size and
header bytes are its middle cell's, their rowids one apart, are read from their values alone,
that shape checked once the exact way (``_alike``); every other cell is read the exact way,
each varint and serial type (``_exact``).

``scan`` parses every row once, for all topics (``Rows``: topic id, log time, where the data
lies), which gives an opened file its counts and time span (``db3_store.open_db3``);
``row_batches`` then reads only the leaf pages that hold a topic's rows. ``page_batches`` parses
the pages topic by topic, for files that ``scan`` does not read.

It reads only what it can read exactly as sqlite would: anything else (a page that is not a
table b-tree page, a payload spilled to overflow pages, a value that is neither an integer nor
a blob, rowids out of order, a short file) raises ``Unusual`` (from ``page_batches``, before
the batch holding it is yielded), and the caller reads the rest with sqlite
(``rosbags_container.db3_batches``).
"""

from __future__ import annotations

import functools
import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .codec import RawBatch

BATCH_BYTES = 1 << 20  # leaf pages parsed at once: 1 MB of them (256 of rosbag2's 4 kB pages)
LEAF, INTERIOR = 0x0D, 0x05  # table b-tree page types
_WIDTH = np.array([0, 1, 2, 3, 4, 6, 8, -1, 0, 0], dtype=np.int64)  # bytes of an integer's serial type 0..9


class Unusual(Exception):
    """The file holds something this reader does not read exactly; sqlite can."""


class Piece(NamedTuple):
    """The rows of one topic among the leaf pages ``scan`` parsed together (``BATCH_BYTES`` of
    them, from ``first``, the place of the first in ``Rows.leaves``), in rowid order: ``log_ns``
    (the timestamp), ``offset`` (where the data starts in its page) and ``length`` (bytes of
    data: within a page, so both fit 16 bits), the rows' leaves given as the places after
    ``first`` of the leaves holding them (``leaves``, ascending) and their rows in each (``rows``)."""

    first: int
    log_ns: np.ndarray  # int64
    offset: np.ndarray  # uint16
    length: np.ndarray  # uint16
    leaves: np.ndarray  # int32
    rows: np.ndarray  # int32

    @classmethod
    def of(cls, first: int, log_ns: np.ndarray, at: np.ndarray, length: np.ndarray, size: int) -> Piece:
        """The piece of rows whose data starts at ``at`` (a leaf's place after ``first`` times the
        page ``size``, plus the offset in it; ascending)."""
        place = at // size
        starts = np.flatnonzero(np.concatenate([[True], place[1:] != place[:-1]]))
        return cls(first, log_ns, (at % size).astype(np.uint16), length.astype(np.uint16),
                   place[starts].astype(np.int32), np.diff(np.append(starts, place.size)).astype(np.int32))


@dataclass(frozen=True)
class Rows:
    """Every row of a ``messages`` table: ``pieces[topic id]``, the topic's rows ``Piece`` by
    ``Piece`` in rowid order (12 bytes a row, kept as scanned: never concatenated nor sorted)."""

    leaves: np.ndarray  # page numbers of the table's leaves, in key order
    size: int
    pieces: dict[int, list[Piece]]

    def counts(self) -> dict[int, int]:
        """``{topic id: rows}``, by topic id."""
        return {i: sum(p.log_ns.size for p in self.pieces[i]) for i in sorted(self.pieces)}

    @property
    def total(self) -> int:
        """The rows of the table."""
        return sum(self.counts().values())

    def span(self) -> tuple[int, int] | None:
        """(first, last) timestamp of the rows; None for an empty table."""
        stamps = [p.log_ns for ps in self.pieces.values() for p in ps if p.log_ns.size]
        if not stamps:
            return None
        return min(int(t.min()) for t in stamps), max(int(t.max()) for t in stamps)


def _open_tree(fh: io.BufferedReader, root: int) -> tuple[int, int, np.ndarray]:
    """(page size, usable bytes of a page, leaf pages in key order) of the table at ``root``."""
    head = fh.read(100)
    if len(head) < 100 or head[18] > 2 or head[19] > 2:
        raise Unusual("not a file format this reader knows")
    size = int.from_bytes(head[16:18], "big")
    size = 65536 if size == 1 else size
    usable = size - head[20]
    return size, usable, _leaves(fh, size, usable, root)


def scan(path: Path, root: int) -> Rows:
    """Every row of the rosbag2 ``messages`` table whose b-tree starts at page ``root``, each
    record checked whole (``Unusual`` where one cannot be read exactly). What is kept of a row is
    written once, by the batch of pages that holds it, so the scan needs little more memory than
    its result."""
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        step = max(1, BATCH_BYTES // size)
        pieces: dict[int, list[Piece]] = {}
        last = 0
        buf = np.empty(step * size, dtype=np.uint8)  # the same pages' memory for every batch: only offsets are kept
        for a in range(0, leaves.size, step):
            rowids, topic, batch = _cells(_pages(fh, size, leaves[a : a + step], buf), size, usable, None)
            if rowids is None:
                continue
            if rowids[0] <= last:
                raise Unusual("rowids out of order")
            last = rowids[1]
            if topic.min() == topic.max():  # the usual batch: one topic
                piece = Piece.of(a, batch.log_ns, batch.offsets, batch.lengths, size)
                pieces.setdefault(int(topic[0]), []).append(piece)
                continue
            order = np.argsort(topic, kind="stable")
            ids, starts = np.unique(topic[order], return_index=True)
            for tid, rows in zip(ids.tolist(), np.split(order, starts[1:])):
                piece = Piece.of(a, batch.log_ns[rows], batch.offsets[rows], batch.lengths[rows], size)
                pieces.setdefault(tid, []).append(piece)
    return Rows(leaves, size, pieces)


def row_batches(path: Path, rows: Rows, topic_id: int) -> Iterator[RawBatch]:
    """The messages of ``topic_id`` among ``rows`` (``scan`` of the file at ``path``), in rowid
    order, one batch per ``Piece``: only the leaf pages holding them are read."""
    with open(path, "rb") as fh:
        for piece in rows.pieces.get(topic_id, []):
            buf = _pages(fh, rows.size, rows.leaves[piece.first + piece.leaves])
            place = np.repeat(np.arange(piece.leaves.size, dtype=np.int64) * rows.size, piece.rows)  # among those read
            yield RawBatch(buf, place + piece.offset, piece.length.astype(np.int64), piece.log_ns)


def page_batches(path: Path, root: int, topic_ids: list[int]) -> Iterator[tuple[int, RawBatch]]:
    """``(last rowid read, messages of topic_ids)`` of the rosbag2 ``messages`` table whose
    b-tree starts at page ``root``, ``BATCH_BYTES`` of leaf pages at a time, in rowid order."""
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        wanted = np.asarray(topic_ids, dtype=np.int64)
        last = 0
        step = max(1, BATCH_BYTES // size)
        for a in range(0, leaves.size, step):
            buf = _pages(fh, size, leaves[a : a + step])
            rowids, _, batch = _cells(buf, size, usable, wanted)
            if rowids is not None:
                if rowids[0] <= last:
                    raise Unusual("rowids out of order")
                last = rowids[1]
            yield last, batch


def _leaves(fh: io.BufferedReader, size: int, usable: int, root: int) -> np.ndarray:
    """Page numbers of the leaves of the table b-tree at ``root``, in key order (level by level:
    all leaves of a b-tree are at the same depth)."""
    level = np.array([root], dtype=np.int64)
    pages = fh.seek(0, 2) // size
    for _ in range(16):  # deeper than any file of 2^32 pages
        if level.size > pages or level.min() < 2 or level.max() > pages:
            raise Unusual("a b-tree pointer outside the file")
        kind = _pages(fh, size, level[:1])[0]
        if kind == LEAF:
            return level
        if kind != INTERIOR:
            raise Unusual(f"page {int(level[0])} is not a table b-tree page")
        children = []
        for page in level.tolist():
            p = _pages(fh, size, np.array([page]))
            if p[0] != INTERIOR:
                raise Unusual(f"page {page} is not an interior table page")
            n = int(p[3]) << 8 | int(p[4])
            if 12 + 2 * n > usable:
                raise Unusual(f"page {page}: more cells than the page holds")
            ptr = _u16(p, 12 + 2 * np.arange(n))
            if n and (ptr.min() < 12 + 2 * n or ptr.max() > usable - 4):
                raise Unusual(f"page {page}: a cell pointer outside the page")
            children += [_u32(p, ptr), np.array([_u32(p, np.array([8]))[0]])]
        level = np.concatenate(children)
    raise Unusual("b-tree deeper than any file")


def _pages(fh: io.BufferedReader, size: int, numbers: np.ndarray, into: np.ndarray | None = None) -> np.ndarray:
    """Pages ``numbers`` (1-based) as one uint8 array (the start of ``into``, when given: a buffer
    used again), read in runs of consecutive pages."""
    out = np.empty(numbers.size * size, dtype=np.uint8) if into is None else into[: numbers.size * size]
    breaks = np.flatnonzero(np.diff(numbers) != 1) + 1
    for a, b in zip([0, *breaks.tolist()], [*breaks.tolist(), numbers.size]):
        fh.seek((int(numbers[a]) - 1) * size)
        if fh.readinto(out[a * size : b * size].data) != (b - a) * size:
            raise Unusual(f"page {int(numbers[a])} lies past the end of the file")
    return out


def _cells(buf: np.ndarray, size: int, usable: int, wanted: np.ndarray | None
           ) -> tuple[tuple[int, int] | None, np.ndarray, RawBatch]:
    """``((first, last rowid) or None, their topic ids, messages of the topic ids wanted)`` of the
    cells of the leaf pages in ``buf``, in key order (``wanted`` None: of every topic); the records
    of other topics are checked only as far as their topic id."""
    cell, page = _cell_starts(buf, size, usable)
    rowid, topic, keep, at, length, log_ns = _records(buf, cell, page, usable, wanted)
    if rowid.size > 1 and (np.diff(rowid) <= 0).any():
        raise Unusual("rowids out of order")
    rowids = (int(rowid[0]), int(rowid[-1])) if rowid.size else None
    if keep is not None:
        topic = topic[keep]
    return rowids, topic, RawBatch(buf, at, length, log_ns)


def _cell_starts(buf: np.ndarray, size: int, usable: int) -> tuple[np.ndarray, np.ndarray]:
    """(where each cell starts, where its page starts) of the leaf pages in ``buf``, in key order."""
    base = np.arange(0, buf.size, size, dtype=np.int64)
    if (buf[base] != LEAF).any():
        raise Unusual("a leaf of the messages table is not a table leaf page")
    count = _u16(buf, base + 3)
    if (8 + 2 * count > usable).any():
        raise Unusual("a leaf page with more cells than it holds")
    page = np.repeat(base, count)
    slot = np.arange(page.size) - np.repeat(np.cumsum(count) - count, count)
    ptr = _u16(buf, page + 8 + 2 * slot)
    if ptr.size and ((ptr < 8 + 2 * np.repeat(count, count)).any() or (ptr >= usable).any()):
        raise Unusual("a cell pointer outside its page")
    return page + ptr, page


def _records(buf: np.ndarray, cell: np.ndarray, page: np.ndarray, usable: int, wanted: np.ndarray | None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """``(rowid, topic id, keep, data offset, data length, timestamp)`` of the cells at ``cell`` (in
    the leaf pages at ``page``): rowid and topic id of every cell, the rest of the cells ``keep``
    (indices; None: all) of the topics ``wanted``. The records of a rosbag2 table are mostly alike:
    the cells ``_alike`` finds are read from their values alone, the others by ``_exact``."""
    alike = _alike(buf, cell, page, usable)
    if alike is None:
        return _exact(buf, cell, page, usable, wanted)
    same, rowid_f, rec, (header, topic_w, topic_s, stamp_w, stamp_s, size) = alike
    values = rec + header
    topic_f = _ints_of(buf, values, topic_w, topic_s)
    stamp_f = _ints_of(buf, values + topic_w, stamp_w, stamp_s)
    at_f, length_f = values + topic_w + stamp_w, np.full(rec.size, size)
    if same is None:  # the usual batch: every record alike
        if wanted is None:
            return rowid_f, topic_f, None, at_f, length_f, stamp_f
        keep = np.flatnonzero(np.isin(topic_f, wanted))
        return rowid_f, topic_f, keep, at_f[keep], length_f[keep], stamp_f[keep]
    other = np.flatnonzero(~same)
    same = np.flatnonzero(same)
    rowid_o, topic_o, keep_o, at_o, length_o, stamp_o = _exact(buf, cell[other], page[other], usable, wanted)
    rowid, topic, at, length, stamp = (np.empty(cell.size, dtype=np.int64) for _ in range(5))
    have = other if keep_o is None else other[keep_o]
    for out, f, o in ((rowid, rowid_f, rowid_o), (topic, topic_f, topic_o)):
        out[same], out[other] = f[same], o
    for out, f, o in ((at, at_f, at_o), (length, length_f, length_o), (stamp, stamp_f, stamp_o)):
        out[same], out[have] = f[same], o
    if wanted is None:
        return rowid, topic, None, at, length, stamp
    keep = np.sort(np.concatenate([same[np.isin(topic_f[same], wanted)], have]))
    return rowid, topic, keep, at[keep], length[keep], stamp[keep]


def _alike(buf: np.ndarray, cell: np.ndarray, page: np.ndarray, usable: int
           ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, tuple[int, ...]] | None:
    """``(alike, rowids, record starts, shape)`` of the cells at ``cell`` where most are alike to
    the middle one: its payload size and record header (``shape``: header size, topic id width and
    serial type, timestamp width and serial type, data length), rowids one apart. ``alike`` is a
    mask of those cells (None: all), whose records are read exactly so, the shape being checked
    once by ``_exact`` (``_shape``). None where the middle cell or the batch is not so (the cells
    are then read by ``_exact``)."""
    if not cell.size or int(cell.max()) > buf.size - 32:
        return None
    j = cell.size // 2
    start = int(cell[j])
    payload, n1 = _varint(bytes(buf[start : start + 9]))
    mid, n2 = _varint(bytes(buf[start + n1 : start + n1 + 9]))
    rowid = np.arange(mid - j, mid - j + cell.size)
    if n2 > 4 or int(rowid[0]) < 1 or int(rowid[-1]) >= 1 << 28:
        return None  # (rowids of varints of 1 to 4 bytes)
    n = 1 + (rowid >= 1 << 7) + (rowid >= 1 << 14) + (rowid >= 1 << 21)  # bytes of each rowid's varint
    h = int(buf[start + n1 + n2])
    if not 5 <= h <= 7:  # (rowid, integer, integer, blob): 7 bytes for a blob within a 64 kB page
        return None
    shape = _shape(bytes(buf[start : start + n1]), bytes(buf[start + n1 + n2 : start + n1 + n2 + h]), usable)
    if shape is None:
        return None
    same = buf[cell] == buf[start]
    for k in range(1, n1):
        same &= buf[cell + k] == buf[start + k]
    longest = int(n[-1])
    for k in range(longest):  # the varint of each cell's rowid, byte by byte
        if int(n[0]) == longest:  # (the usual batch: all as long)
            same &= buf[cell + n1 + k] == rowid >> 7 * (longest - 1 - k) & 0x7F | (0x80 if k < longest - 1 else 0)
            continue
        digit = rowid >> 7 * np.maximum(n - 1 - k, 0) & 0x7F | np.where(k < n - 1, 0x80, 0)
        same &= (buf[cell + n1 + k] == digit) | (k >= n)
    rec = cell + n1 + n
    mask = (1 << 8 * h) - 1  # the header's bytes of the 8 read
    words = _unaligned(buf, "<i8")[rec]
    same &= (words & mask) == (int(words[j]) & mask)
    same &= rec + payload <= page + usable
    return None if same.all() else same, rowid, rec, shape


@functools.lru_cache(maxsize=64)
def _shape(payload: bytes, header: bytes, usable: int) -> tuple[int, ...] | None:
    """(header size, topic id width and serial type, timestamp width and serial type, data length)
    of a record of the payload size and header given (as they lie in a cell), None where
    ``_exact`` would not read such a record (it reads one so made up, with rowid 1)."""
    cell = np.zeros(usable, dtype=np.uint8)
    cell[: len(payload) + 1 + len(header)] = np.frombuffer(payload + b"\x01" + header, dtype=np.uint8)
    zero = np.zeros(1, dtype=np.int64)
    try:
        length = _exact(cell, zero, zero, usable, None)[4]
    except Unusual:
        return None
    topic_s, stamp_s = header[2], header[3]
    return len(header), int(_WIDTH[topic_s]), topic_s, int(_WIDTH[stamp_s]), stamp_s, int(length[0])


def _exact(buf: np.ndarray, cell: np.ndarray, page: np.ndarray, usable: int, wanted: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """``_records`` of the cells at ``cell``, each varint and serial type read and checked."""
    payload, n1 = _varints(buf, cell)
    rowid, n2 = _varints(buf, cell + n1)
    if rowid.size > 1 and np.any(np.diff(rowid) <= 0):
        raise Unusual("rowids out of order")
    rec = cell + n1 + n2
    if np.any(payload > usable - 35) or np.any(rec + payload > page + usable):
        raise Unusual("a payload that does not fit its page (overflow pages)")
    header, n3 = _varints(buf, rec)
    serial = buf[np.minimum(rec[:, None] + n3[:, None] + np.arange(2), buf.size - 1)].astype(np.int64)
    topic_w = _WIDTH[np.minimum(serial[:, 1], 9)]
    if np.any((serial[:, 0] != 0) | (serial[:, 1] > 9) | (topic_w < 0) | (header + topic_w > payload)):
        raise Unusual("a record that does not start (rowid, integer)")
    all_topics = topic = _ints(buf, rec + header, topic_w, serial[:, 1])
    keep = None
    if wanted is not None:
        keep = np.flatnonzero(np.isin(topic, wanted))
        rec, payload, header, n3, topic_w, topic = rec[keep], payload[keep], header[keep], n3[keep], topic_w[keep], topic[keep]
    serial = buf[rec + n3 + 2].astype(np.int64)
    blob, n4 = _varints(buf, rec + n3 + 3)
    stamp_w = _WIDTH[np.minimum(serial, 9)]
    length = (blob - 12) // 2
    if np.any((serial > 9) | (stamp_w < 0) | (blob < 12) | (blob % 2 == 1) | (header != n3 + 3 + n4)
              | (payload != header + topic_w + stamp_w + length)):
        raise Unusual("a record that is not (rowid, integer, integer, blob)")
    values = rec + header + topic_w
    return rowid, all_topics, keep, values + stamp_w, length, _ints(buf, values, stamp_w, serial)


def _unaligned(buf: np.ndarray, dtype: str) -> np.ndarray:
    """``buf`` seen as values of ``dtype`` starting at every byte (a gather reads them at once)."""
    kind = np.dtype(dtype)
    return np.ndarray((buf.size - kind.itemsize + 1,), kind, buffer=buf, strides=(1,))


def _u16(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    return buf[at].astype(np.int64) << 8 | buf[at + 1]


def _u32(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    return _u16(buf, at) << 16 | _u16(buf, at + 2)


def _varints(buf: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sqlite varints at ``at`` (big-endian, 7 bits a byte, the ninth byte all 8): (value, bytes).
    Each byte after the first is read only for the varints that go on to it."""
    first = buf[np.minimum(at, buf.size - 1)]
    value = (first & 0x7F).astype(np.uint64)
    used = np.ones(at.size, dtype=np.int64)
    going = np.flatnonzero(first >= 0x80)
    for k in range(1, 9):
        if not going.size:
            break
        byte = buf[np.minimum(at[going] + k, buf.size - 1)]
        last = k == 8  # the ninth byte gives all its 8 bits
        value[going] = (value[going] << np.uint64(8 if last else 7)) | (byte if last else byte & 0x7F).astype(np.uint64)
        used[going] += 1
        going = going[byte >= 0x80] if not last else going[:0]
    return value.view(np.int64), used


def _varint(data: bytes) -> tuple[int, int]:
    """The sqlite varint at the start of ``data``: (value, bytes), as ``_varints`` reads many."""
    value = 0
    for k, byte in enumerate(data[:8]):
        value = value << 7 | byte & 0x7F
        if byte < 0x80:
            return value, k + 1
    return value << 8 | data[8], 9


def _ints_of(buf: np.ndarray, at: np.ndarray, width: int, serial: int) -> np.ndarray:
    """``_ints`` of integers all of one ``width`` and ``serial`` type."""
    if width in (1, 2, 4, 8):
        return _unaligned(buf, f"<i{width}")[at].byteswap().astype(np.int64, copy=False)
    return _ints(buf, at, np.full(at.size, width), np.full(at.size, serial))


def _ints(buf: np.ndarray, at: np.ndarray, width: np.ndarray, serial: np.ndarray) -> np.ndarray:
    """The big-endian two's-complement integers of ``width`` bytes at ``at`` (serial types 8 and 9:
    the constants 0 and 1), read a width at a time."""
    windows = np.lib.stride_tricks.sliding_window_view
    widths = np.flatnonzero(np.bincount(width, minlength=9)[1:]) + 1
    if widths.size == 1 and int(widths[0]) in (1, 2, 4, 8) and np.all(width == widths[0]):  # the usual case
        return _ints_of(buf, at, int(widths[0]), 0)
    out = (serial == 9).astype(np.int64)
    for w in widths.tolist():
        take = np.flatnonzero(width == w)
        rows = windows(buf, w)[at[take]]
        if w in (1, 2, 4, 8):
            out[take] = rows.view(f">i{w}")[:, 0]
            continue
        value = np.zeros(take.size, dtype=np.int64)  # 3 and 6 bytes: assembled, then the sign
        for k in range(w):
            value = value << 8 | rows[:, k]
        out[take] = np.where(value >> (8 * w - 1) == 1, value - (1 << (8 * w)), value)
    return out
