"""The rows of a rosbag2 ``messages`` table straight from the sqlite3 file's pages.

Through sqlite3 every value of every row becomes a Python object, which is most of a ``.db3``
read. rosbag2's ``messages`` table is a plain rowid table (``id INTEGER PRIMARY KEY, topic_id,
timestamp, data``), so it is read the way sqlite stores it (the file format:
https://www.sqlite.org/fileformat2.html): the table b-tree's interior pages give its leaf pages
in key order, a level at a time; the cells of ``BATCH_BYTES`` of leaf pages are parsed at once
with numpy, each a payload size, the rowid and a record (header size, serial types, then the
values). A table written in order has its leaves in file order with a few pages of its timestamp
index between: a batch's pages are then read in one read, those between too (``_read``). Most
records of a rosbag2 table are alike (one message size, one header): a batch's cells whose
payload size and header bytes are its middle cell's, their rowids one apart, are read from their
values alone, that shape checked once the exact way (``_alike``); every other cell is read the
exact way, each varint and serial type (``_exact``).

``scan`` parses every row once, for all topics (``Rows``: topic id, log time, where the data
lies), which gives an opened file its counts and time span (``db3_store.open_db3``);
``row_batches`` then reads only the leaf pages that hold a topic's rows, ``PART_BYTES`` of them
a batch, its messages packed end to end when they are of one length. ``page_batches`` parses
the pages topic by topic, for files that ``scan`` does not read (a message's bytes handed over
where they lie in the pages read, as ``RawBatch`` offsets).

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

BATCH_BYTES = 4 << 20  # leaf pages parsed at once: 4 MB of them (1024 of rosbag2's 4 kB pages)
PART_BYTES = 1 << 20  # leaf pages of a batch handed to the decoder (one within a core's cache)
SPAN = 4  # the pages from a batch's lowest leaf to its highest are read at once if at most 1/SPAN more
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
    def of(cls, first: int, log_ns: np.ndarray, offset: np.ndarray, length: np.ndarray, leaf: np.ndarray) -> Piece:
        """The piece of rows whose data starts at ``offset`` in the leaf at place ``leaf`` after
        ``first`` (ascending)."""
        starts = np.flatnonzero(np.concatenate([[True], leaf[1:] != leaf[:-1]]))
        return cls(first, log_ns, offset.astype(np.uint16), length.astype(np.uint16),
                   leaf[starts].astype(np.int32), np.diff(np.append(starts, leaf.size)).astype(np.int32))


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
        into = np.empty((step + step // SPAN) * size, dtype=np.uint8)  # every batch's pages: only offsets are kept
        for a in range(0, leaves.size, step):
            buf, bases = _read(fh, size, leaves[a : a + step], into)
            cell, page, count = _cell_starts(buf, bases, usable)
            rowid, topic, _, at, length, log_ns = _records(buf, cell, page, usable, None)
            if not rowid.size:
                continue
            last = _in_order(rowid, last)
            offset = at - page
            if topic[0] == topic[-1] and topic.min() == topic.max():  # the usual batch: one topic
                held = np.flatnonzero(count)
                piece = Piece(a, log_ns, offset.astype(np.uint16), length.astype(np.uint16), held.astype(np.int32),
                              count[held].astype(np.int32))
                pieces.setdefault(int(topic[0]), []).append(piece)
                continue
            leaf = np.repeat(np.arange(count.size), count)
            order = np.argsort(topic, kind="stable")
            ids, starts = np.unique(topic[order], return_index=True)
            for tid, rows in zip(ids.tolist(), np.split(order, starts[1:])):
                pieces.setdefault(tid, []).append(Piece.of(a, log_ns[rows], offset[rows], length[rows], leaf[rows]))
    return Rows(leaves, size, pieces)


def row_batches(path: Path, rows: Rows, topic_id: int) -> Iterator[RawBatch]:
    """The messages of ``topic_id`` among ``rows`` (``scan`` of the file at ``path``), in rowid
    order, a batch per ``PART_BYTES`` of a ``Piece``'s leaves: only the leaf pages holding them are
    read. Messages all of one length are handed over packed end to end, as an MCAP chunk holds
    them (the decoder then takes them as one block, without copying them out one by one)."""
    step = max(1, PART_BYTES // rows.size)
    with open(path, "rb") as fh:
        for piece in rows.pieces.get(topic_id, []):
            ends = [0, *np.cumsum(piece.rows).tolist()]  # its rows before each of its leaves
            for a in range(0, piece.leaves.size, step):
                b = min(a + step, piece.leaves.size)
                yield _part(fh, rows, piece, a, b, ends[a], ends[b])


def _part(fh: io.BufferedReader, rows: Rows, piece: Piece, a: int, b: int, lo: int, hi: int) -> RawBatch:
    """The messages in the leaves ``a:b`` of ``piece`` (its rows ``lo:hi``), packed end to end when
    all of one length (the pages read then let go before the batch is decoded)."""
    buf, bases = _read(fh, rows.size, rows.leaves[piece.first + piece.leaves[a:b]])
    at = np.repeat(bases, piece.rows[a:b]) + piece.offset[lo:hi]
    length, log_ns = piece.length[lo:hi], piece.log_ns[lo:hi]
    if length.size and length.min() == length.max() and length[0]:
        n = int(length[0])
        return RawBatch(_unaligned(buf, f"V{n}")[at].view(np.uint8), np.arange(0, at.size * n, n), np.full(at.size, n), log_ns)
    return RawBatch(buf, at, length.astype(np.int64), log_ns)


def page_batches(path: Path, root: int, topic_ids: list[int]) -> Iterator[tuple[int, RawBatch]]:
    """``(last rowid read, messages of topic_ids)`` of the rosbag2 ``messages`` table whose
    b-tree starts at page ``root``, ``BATCH_BYTES`` of leaf pages at a time, in rowid order."""
    with open(path, "rb") as fh:
        size, usable, leaves = _open_tree(fh, root)
        wanted = np.asarray(topic_ids, dtype=np.int64)
        last = 0
        step = max(1, BATCH_BYTES // size)
        for a in range(0, leaves.size, step):
            buf, bases = _read(fh, size, leaves[a : a + step])
            cell, page, _ = _cell_starts(buf, bases, usable)
            rowid, _, _, at, length, log_ns = _records(buf, cell, page, usable, wanted)
            last = _in_order(rowid, last)
            yield last, RawBatch(buf, at, length, log_ns)


def _leaves(fh: io.BufferedReader, size: int, usable: int, root: int) -> np.ndarray:
    """Page numbers of the leaves of the table b-tree at ``root``, in key order (level by level:
    all leaves of a b-tree are at the same depth; each interior page gives its cells' children,
    then its right-most child)."""
    level = np.array([root], dtype=np.int64)
    pages = fh.seek(0, 2) // size
    for _ in range(16):  # deeper than any file of 2^32 pages
        if level.size > pages or level.min() < 2 or level.max() > pages:
            raise Unusual("a b-tree pointer outside the file")
        if _pages(fh, size, level[:1])[0] == LEAF:
            return level
        buf, bases = _read(fh, size, level)
        cell, _, count = _cell_starts(buf, bases, usable, INTERIOR)
        right = np.cumsum(count) + np.arange(count.size)  # where each page's right-most child goes
        level = np.empty(cell.size + count.size, dtype=np.int64)
        child = np.ones(level.size, dtype=bool)
        child[right] = False
        level[right], level[child] = _u32(buf, bases + 8), _u32(buf, cell)
    raise Unusual("b-tree deeper than any file")


def _read(fh: io.BufferedReader, size: int, numbers: np.ndarray, into: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """``(buf, where each page starts in it)`` of the pages ``numbers`` (1-based; the start of
    ``into``, when given: a buffer used again). Where they make most of the pages from the lowest
    to the highest (a table written in order: its leaves, some pages of the timestamp index
    between), all those are read at once; else only the pages, in runs of consecutive ones."""
    lo, hi = int(numbers.min()), int(numbers.max())
    span = hi - lo + 1
    if span > numbers.size + numbers.size // SPAN:
        return _pages(fh, size, numbers, into), np.arange(numbers.size, dtype=np.int64) * size
    out = np.empty(span * size, dtype=np.uint8) if into is None else into[: span * size]
    fh.seek((lo - 1) * size)
    if fh.readinto(out.data) != span * size:
        raise Unusual(f"page {hi} lies past the end of the file")
    return out, (numbers - lo) * size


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


def _in_order(rowid: np.ndarray, last: int) -> int:
    """The last rowid read, after ``rowid`` (a batch's, in key order), which must come after ``last``
    and each after the one before (``Unusual`` else)."""
    if not rowid.size:
        return last
    if int(rowid[0]) <= last or (rowid.size > 1 and (np.diff(rowid) <= 0).any()):
        raise Unusual("rowids out of order")
    return int(rowid[-1])


def _cell_starts(buf: np.ndarray, bases: np.ndarray, usable: int, kind: int = LEAF
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(where each cell starts, where its page starts, the cells of each page) of the table b-tree
    pages of ``kind`` (leaves, or interior pages) starting at ``bases`` in ``buf``, in key order."""
    head, smallest = (8, 1) if kind == LEAF else (12, 4)  # page header, cell bytes
    if (buf[bases] != kind).any():
        raise Unusual(f"a page of the messages table is not a table {'leaf' if kind == LEAF else 'interior'} page")
    count = _u16(buf, bases + 3)
    if (head + 2 * count > usable).any():
        raise Unusual("a b-tree page with more cells than it holds")
    page = np.repeat(bases, count)
    first = np.cumsum(count) - count  # each page's first cell
    ptr = buf[np.repeat(bases + head - 2 * first, 2 * count) + np.arange(2 * page.size)].view(">u2")  # (their bytes)
    held = np.flatnonzero(count)
    if ptr.size and ((np.minimum.reduceat(ptr, first[held]) < head + 2 * count[held]).any()
                     or ptr.max() > usable - smallest):
        raise Unusual("a cell pointer outside its page")
    return page + ptr, page, count


def _records(buf: np.ndarray, cell: np.ndarray, page: np.ndarray, usable: int, wanted: np.ndarray | None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """``(rowid, topic id, keep, data offset, data length, timestamp)`` of the cells at ``cell`` (in
    the leaf pages at ``page``): rowid and topic id of every cell, the rest of the cells ``keep``
    (indices; None: all) of the topics ``wanted``. The records of a rosbag2 table are mostly alike:
    the cells ``_alike`` finds are read from their values alone, the others by ``_exact``."""
    alike = _alike(buf, cell, page, usable)
    if alike is None:
        return _exact(buf, cell, page, usable, wanted)
    same, rowid_f, topic_f, stamp_f, at_f, shape = alike
    length_f = np.full(cell.size, shape[5])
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
           ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]] | None:
    """``(alike, rowids, topic ids, timestamps, data offsets, shape)`` of the cells at ``cell``
    where most are alike to the middle one: its payload size and record header (``shape``: header
    size, topic id width and serial type, timestamp width and serial type, data length), rowids
    one apart. ``alike`` is a mask of those cells (None: all), whose records are read exactly so,
    the shape being checked once by ``_exact`` (``_shape``). Each cell's first 32 bytes are taken
    at once: its payload size and rowid (as varints of the middle one's and the rowid's lengths)
    are compared as one word, its header as another, and its values read from them. None where
    the middle cell or the batch is not so (the cells are then read by ``_exact``)."""
    if not cell.size or int(cell.max()) > buf.size - 32:
        return None
    j = cell.size // 2
    start = int(cell[j])
    payload, n1 = _varint(bytes(buf[start : start + 9]))
    mid, n2 = _varint(bytes(buf[start + n1 : start + n1 + 9]))
    first = mid - j
    if n2 > 4 or first < 1 or first + cell.size > 1 << 28:
        return None  # (rowids of varints of 1 to 4 bytes)
    h = int(buf[start + n1 + n2])
    if not 5 <= h <= 7:  # (rowid, integer, integer, blob): 7 bytes for a blob within a 64 kB page
        return None
    header = bytes(buf[start + n1 + n2 : start + n1 + n2 + h])
    shape = _shape(bytes(buf[start : start + n1]), header, usable)
    if shape is None:
        return None
    _, topic_w, topic_s, stamp_w, stamp_s, _ = shape
    heads = _unaligned(buf, "V32")[cell].view(np.uint8).reshape(cell.size, 32)  # (a gather of bytes by 32: fast)
    same = np.zeros(cell.size, dtype=bool)
    topic, stamp, at = (np.empty(cell.size, dtype=np.int64) for _ in range(3))
    lo = 0
    for n in range(1, 5):  # the cells whose rowids are varints of n bytes: a run, the rowids ascending
        hi = min(max((1 << 7 * n) - first, 0), cell.size)
        if hi <= lo:
            continue
        rows, rowid = heads[lo:hi], np.arange(first + lo, first + hi, dtype=np.uint64)
        shifts = [(8 * (n1 + k), 7 * (n - 1 - k)) for k in range(n)]  # (bit in the word, of the rowid)
        word = int.from_bytes(buf[start : start + n1].tobytes(), "little") + sum(0x80 << t for t, _ in shifts[:-1])
        expected = np.full(hi - lo, word, dtype=np.uint64)
        for t, r in shifts:  # each 7 bits of the rowid moved to its byte at once
            expected += (rowid << t - r if t >= r else rowid >> r - t) & 0x7F << t
        rec = n1 + n  # where the record starts in the cell
        ok = (rows[:, :8].view("<u8")[:, 0] & (1 << 8 * rec) - 1) == expected
        ok &= (rows[:, rec : rec + 8].view("<u8")[:, 0] & (1 << 8 * h) - 1) == int.from_bytes(header, "little")
        same[lo:hi] = ok & (cell[lo:hi] + (rec + payload) <= page[lo:hi] + usable)
        topic[lo:hi] = _column(buf, rows, cell[lo:hi], rec + h, topic_w, topic_s)
        stamp[lo:hi] = _column(buf, rows, cell[lo:hi], rec + h + topic_w, stamp_w, stamp_s)
        at[lo:hi] = cell[lo:hi] + (rec + h + topic_w + stamp_w)
        lo = hi
    return None if same.all() else same, np.arange(first, first + cell.size), topic, stamp, at, shape


def _column(buf: np.ndarray, rows: np.ndarray, cell: np.ndarray, at: int, width: int, serial: int) -> np.ndarray:
    """The integers of ``width`` bytes and ``serial`` type at ``at`` in the cells at ``cell``, whose
    first bytes are ``rows`` (a row a cell): a view of those of 1, 2, 4 or 8 bytes, the constant
    of serial types 8 and 9 (0, 1: rosbag2's first topic id), else ``_ints``."""
    if width in (1, 2, 4, 8):
        return rows[:, at : at + width].view(f">i{width}")[:, 0]
    if not width:
        return np.full(cell.size, serial - 8)
    return _ints(buf, cell + at, np.full(cell.size, width), np.full(cell.size, serial))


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
