"""A container opened with rosbags' readers: a rosbag2 folder, bare ``.db3`` / ``.mcap`` storage
files, or a ROS1 bag our own index reader refuses.

rosbags gives the topics, types and counts. The messages of rosbag2 storage files are read
straight from the files (of whole-file compressed ones, from rosbags' inflated copies; messages
rosbag2 compressed one by one are inflated by ``container.inflate``), in the order they were
written, never re-sorted by time: MCAP chunks through their message indexes (``mcap_chunks.py``;
without usable indexes with the mcap stream reader), sqlite3 rows in bulk per topic in row order
(from the file's pages, scanned once for all topics: ``plain_rows``, ``db3_pages.py``; else
``db3_batches``: page by page per topic, else in SQL queries). A ``.db3``, bare or in a folder,
is opened without rosbags' sqlite3 reader where it can be (``db3_store.py``: its scanned rows
come with it). Only a ROS1 bag
goes through rosbags' raw message iterator (in log-time order: a clock that stepped back cannot
be seen there, which ``notes`` says).
"""

from __future__ import annotations

import importlib
import sqlite3
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.exceptions import McapError
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import ReaderError as Ros2ReaderError

from ..errors import BadInput
from . import db3_pages, mcap_chunks
from .codec import RawBatch
from .container import ContainerBase, FastPathFailed, TopicInfo, inflate
from .errors import FormatError, one_line
from .thirdparty import BATCH, DECOMPRESS_ERRORS
from .typestore import Decoder, ros1_decoder, ros2_decoder


def _storage_errors() -> tuple[type[BaseException], ...]:
    """The error bases of the libraries under rosbags' storage plugins, whichever are installed:
    sqlite (apsw from rosbags 0.11, the stdlib ``sqlite3`` before) and zstd (the stdlib module from
    Python 3.14, ``backports.zstd`` before, ``zstandard`` before rosbags 0.11)."""
    found: list[type[BaseException]] = [sqlite3.Error, zstandard.ZstdError]
    for module, name in (("apsw", "Error"), ("compression.zstd", "ZstdError"), ("backports.zstd", "ZstdError")):
        try:
            found.append(getattr(importlib.import_module(module), name))
        except ImportError:
            continue
    return tuple(found)


# what rosbags' readers (and the storage libraries under them) raise on a damaged file; rosbags'
# ROS1 reader checks some record sizes with ``assert``; MemoryError: a corrupt length or zstd
# frame header that claims a huge size
ROSBAGS_ERRORS: tuple[type[BaseException], ...] = (
    Ros1ReaderError, Ros2ReaderError, McapError, struct.error, FormatError, *_storage_errors(),
    *DECOMPRESS_ERRORS, KeyError, IndexError, OverflowError, AssertionError, MemoryError)


DB3_ROWS = 16384  # row ids per query: each query's concatenated data is held twice while it is built


def read_only(path: Path) -> sqlite3.Connection:
    """A read-only connection to a rosbag2 sqlite3 file that leaves its folder as it was.

    rosbag2 writes in WAL mode, where even a read-only reader makes ``-wal``/``-shm`` files beside
    the database; ``immutable`` reads without them. A ``-wal`` file already there with pages in it
    (a recorder that did not close the bag) holds messages of its own, so then the WAL is read.
    """
    wal = path.with_name(path.name + "-wal")
    flags = "mode=ro" if wal.exists() and wal.stat().st_size else "mode=ro&immutable=1"
    return sqlite3.connect(f"{path.resolve().as_uri()}?{flags}", uri=True)


def db3_batches(path: Path, topic: str, msgtype: str) -> Iterator[RawBatch]:
    """Raw messages of ``topic`` (of type ``msgtype``) from a rosbag2 sqlite3 file, in row order
    (the order they were written).

    Read from the file's pages (``db3_pages``) where they hold the plain rosbag2 table, else, and
    from the first row they do not, with sqlite (``sql_batches``).
    """
    con = read_only(path)
    try:
        ids = topic_ids(con, topic, msgtype)
        # two queries: one min() or max() is a b-tree lookup, both in one query a scan
        lo, hi = (con.execute(f"SELECT {f}(id) FROM messages").fetchone()[0] for f in ("min", "max"))
        if not ids or lo is None:
            return
        if con.execute("PRAGMA encoding").fetchone()[0] != "UTF-8":
            raise BadInput(f"{path}: text encoding {con.execute('PRAGMA encoding').fetchone()[0]}, not rosbag2's UTF-8")
        start, root = int(lo), _plain_table(con, path)
        if root is not None:
            try:
                for last, batch in db3_pages.page_batches(path, root, ids):
                    start = last + 1
                    if batch.size:
                        yield batch
                return
            except db3_pages.Unusual:
                pass  # the rest through sqlite, which reads it or says what is wrong
        yield from sql_batches(con, path, topic, ids, start, int(hi))
    finally:
        con.close()


def topic_ids(con: sqlite3.Connection, topic: str, msgtype: str) -> list[int]:
    """The ``topics`` ids of ``topic`` with type ``msgtype``."""
    return [int(i) for (i,) in con.execute("SELECT id FROM topics WHERE name = ? AND type = ?", (topic, msgtype))]


def plain_rows(path: Path) -> db3_pages.Rows | None:
    """Every row of a rosbag2 sqlite3 file's ``messages`` table, from its pages
    (``db3_pages.scan``); None where they cannot be read so exactly (then ``db3_batches``)."""
    try:
        con = read_only(path)
        try:
            utf8 = con.execute("PRAGMA encoding").fetchone()[0] == "UTF-8"
            root = _plain_table(con, path) if utf8 else None
        finally:
            con.close()
        return None if root is None else db3_pages.scan(path, root)
    except (sqlite3.Error, db3_pages.Unusual):
        return None


def _plain_table(con: sqlite3.Connection, path: Path) -> int | None:
    """The root page of the ``messages`` table when it is rosbag2's plain rowid table and the file
    alone holds it (no WAL with pages in it), else None."""
    wal = path.with_name(path.name + "-wal")
    if wal.exists() and wal.stat().st_size:
        return None
    columns = [(name, kind.upper(), pk) for _, name, kind, _, _, pk in con.execute("PRAGMA table_info(messages)")]
    if columns != [("id", "INTEGER", 1), ("topic_id", "INTEGER", 0), ("timestamp", "INTEGER", 0), ("data", "BLOB", 0)]:
        return None
    row = con.execute("SELECT rootpage, sql FROM sqlite_master WHERE type = 'table' AND name = 'messages'").fetchone()
    return None if row is None or "WITHOUT ROWID" in str(row[1]).upper() else int(row[0])


def sql_batches(con: sqlite3.Connection, path: Path, topic: str, ids: list[int], start: int, end: int
                ) -> Iterator[RawBatch]:
    """Raw messages of the topic ``ids`` in rows ``start..end``, one batch per ``DB3_ROWS`` row ids.

    Each batch is one query over a range of row ids (scanned in id order) whose aggregate
    concatenates the rows' data, stamps and lengths in SQLite itself (``group_concat``: bytes as
    they are in a UTF-8 database, rosbag2's), so no Python object is made per message; a row
    whose data is not a blob, or whose timestamp is not an integer, is ``BadInput``.
    """
    query = ("SELECT CAST(group_concat(data, x'') AS BLOB), group_concat(timestamp), group_concat(length(data)), "
             "count(*), sum(typeof(data) != 'blob' OR typeof(timestamp) != 'integer') FROM (SELECT timestamp, data FROM messages "
             f"WHERE id BETWEEN ? AND ? AND topic_id IN ({','.join('?' * len(ids))}) ORDER BY id)")
    for first in range(start, end + 1, DB3_ROWS):
        data, stamps, sizes, count, odd = con.execute(query, (first, first + DB3_ROWS - 1, *ids)).fetchone()
        if not count:
            continue
        lengths = log_ns = np.zeros(0, dtype=np.int64)
        if not odd:  # np.fromstring reads the lists only when every value is an integer
            lengths = np.fromstring(sizes or "", dtype=np.int64, sep=",")
            log_ns = np.fromstring(stamps or "", dtype=np.int64, sep=",")
        if odd or lengths.size != count or log_ns.size != count or int(lengths.sum()) != len(data or b""):
            raise BadInput(f"{path}: {topic}: rows {first}..{first + DB3_ROWS - 1} hold messages that are not blobs "
                           "or timestamps that are not integers (corrupt storage)")
        offsets = np.zeros(count, dtype=np.int64)
        np.cumsum(lengths[:-1], out=offsets[1:])
        yield RawBatch(np.frombuffer(data, dtype=np.uint8), offsets, lengths, log_ns)


def total_rows(path: Path) -> int:
    """The rows of a rosbag2 sqlite3 file's ``messages`` table."""
    con = read_only(path)
    try:
        return int(con.execute("SELECT COUNT(*) FROM messages").fetchone()[0])
    finally:
        con.close()


def orphan_rows(path: Path) -> list[tuple[int, int]]:
    """``[(topic_id, rows)]`` of the rows of a rosbag2 sqlite3 file's ``messages`` table whose
    ``topic_id`` names no row of its ``topics`` table (rosbag2 writes a topic before its messages)."""
    con = read_only(path)
    try:
        return [(int(i), int(n)) for i, n in con.execute(
            "SELECT topic_id, COUNT(*) FROM messages WHERE topic_id NOT IN (SELECT id FROM topics) "
            "GROUP BY topic_id ORDER BY topic_id")]
    finally:
        con.close()


def _compression(readers: list[Any], mcap_files: list[Path], encoding: str) -> str:
    """rosbag2's file/message compression and the MCAP chunk compressions, as one phrase."""
    kinds = {f"{r.compression_format} per {r.compression_mode}" for r in readers
             if getattr(r, "compression_mode", None)}
    for f in mcap_files:
        kinds |= mcap_chunks.chunk_compression(f)
    if kinds:
        return ", ".join(sorted(kinds))
    return "unknown (read with rosbags)" if encoding == "ros1" else "none"


class RosbagsContainer(ContainerBase):
    """One or more opened rosbags readers (``rosbags.rosbag1.Reader`` or ``rosbags.rosbag2.Reader``).

    ``encoding`` is ``"ros1"`` or ``"cdr"``; ``storage`` the storage files behind the readers, in
    recording order, that are read directly (``.mcap`` and ``.db3``; [] to read everything
    through rosbags); ``zstd_messages``: rosbag2 compressed each message of them with zstd.
    ``mcap_files`` are the ``.mcap`` ones; ``rows``: the ``.db3`` ones already scanned
    (``plain_rows``; the others are scanned when first read).
    """

    def __init__(self, source: Path, readers: list[Any], encoding: str, storage: list[Path],
                 default_store: str = "ROS2_HUMBLE", zstd_messages: bool = False,
                 rows: dict[Path, db3_pages.Rows] | None = None) -> None:
        self.source = source
        self.readers, self.encoding, self.storage = readers, encoding, storage
        self._rows: dict[Path, db3_pages.Rows | None] = dict(rows or {})
        self.mcap_files = [f for f in storage if f.suffix == ".mcap"]
        self.zstd_messages = zstd_messages
        self.notes: list[str] = []
        self.topics: dict[str, TopicInfo] = {}
        starts, ends = [], []
        for reader in readers:
            if reader.message_count:
                starts.append(reader.start_time)
                ends.append(reader.end_time)
            for conn in reader.connections:
                topic = self.topics.get(conn.topic)
                if topic is None:
                    dec = self._decoder(conn, default_store)
                    topic = self.topics[conn.topic] = TopicInfo(conn.topic, conn.msgtype, 0, decode=dec.deserialize,
                                                                reason=dec.reason, columnar=dec.standard_joint_state)
                elif topic.msgtype != conn.msgtype:
                    self.notes.append(f"{conn.topic}: a connection has type {conn.msgtype}, not {topic.msgtype}; ignored")
                    continue
                topic.conns.append(conn)
                topic.count += int(conn.msgcount)
        self.duration_ns = (max(ends) - min(starts)) if starts else None
        self.start_ns: int | None = min(starts) if starts else None
        self.compression = _compression(readers, self.mcap_files, encoding)
        if not storage:
            self.notes.append("read through rosbags, in log-time order: stamps that step back in the order "
                              "the messages were recorded cannot be seen")

    def _decoder(self, conn: Any, default_store: str) -> Decoder:
        if self.encoding == "ros1":
            return ros1_decoder(conn.msgtype, conn.digest, conn.msgdef.data)
        return ros2_decoder(conn.msgtype, conn.msgdef.format.name, conn.msgdef.data, default_store)

    def batches(self, topic: TopicInfo) -> Iterator[RawBatch]:
        try:
            for batch in self._batches(topic):
                yield self._inflated(batch, topic) if self.zstd_messages else batch
        except ROSBAGS_ERRORS as err:  # damaged data inside an otherwise readable file
            raise BadInput(f"{self.source}: {topic.name}: cannot read messages: {one_line(err)}") from None

    def _batches(self, topic: TopicInfo) -> Iterator[RawBatch]:
        if not self.storage:
            yield from self._generic(topic)
            return
        if topic.no_fast or not self.mcap_files:
            yield from self._direct(topic, indexed=False)
            return
        got, held = 0, []
        try:
            for batch in self._direct(topic, indexed=True):
                got += batch.size
                if topic.columnar:
                    yield batch
                else:  # decoded one by one anyway: hold the bytes, so a failure needs no restart
                    held.append(batch)
            if got < topic.count:  # e.g. chunks without message indexes for this channel
                raise FormatError(f"the message indexes locate {got} of {topic.count} messages")
        except FormatError as err:
            self.notes.append(f"{topic.name}: fast MCAP decode not possible ({err}); read with the mcap stream reader")
            if topic.columnar and got:
                raise FastPathFailed from None
            yield from self._direct(topic, indexed=False)
            return
        yield from held

    def _direct(self, topic: TopicInfo, indexed: bool) -> Iterator[RawBatch]:
        """The topic's messages from the storage files themselves, file by file; MCAP through its
        message indexes (``indexed``) or with the stream reader."""
        for path in self.storage:
            if path.suffix == ".db3":
                yield from self._db3(path, topic)
            elif indexed:
                yield from mcap_chunks.topic_batches(path, topic.name)
            else:
                yield from mcap_chunks.stream_batches(path, topic.name)

    def _db3(self, path: Path, topic: TopicInfo) -> Iterator[RawBatch]:
        """The topic's rows of one ``.db3``: from its rows scanned once (``plain_rows``), else
        (and for a topic under several ids) ``db3_batches``."""
        if path not in self._rows:
            self._rows[path] = plain_rows(path)
        rows = self._rows[path]
        if rows is not None:
            con = read_only(path)
            try:
                ids = topic_ids(con, topic.name, topic.msgtype)
            finally:
                con.close()
            if len(ids) < 2:  # a topic under several ids (not rosbag2's way): their rows merged by sqlite
                yield from db3_pages.row_batches(path, rows, ids[0]) if ids else ()
                return
        yield from db3_batches(path, topic.name, topic.msgtype)

    def _inflated(self, batch: RawBatch, topic: TopicInfo) -> RawBatch:
        """The batch with each message's zstd frame (rosbag2 per-message compression) inflated."""
        where = f"{self.source}: {topic.name}"
        datas = [inflate(batch.message(i), "zstd", None, f"{where}: a message logged at {int(batch.log_ns[i])} ns")
                 for i in range(batch.size)]
        return RawBatch.from_messages(datas, batch.log_ns)

    def _generic(self, topic: TopicInfo) -> Iterator[RawBatch]:
        for reader in self.readers:
            conns = [c for c in reader.connections if c.topic == topic.name and c.msgtype == topic.msgtype]
            if not conns:
                continue
            datas, times = [], []
            for _, ts, data in reader.messages(connections=conns):
                if not isinstance(data, (bytes, memoryview)):  # a row of a damaged sqlite3 file
                    raise FormatError(f"a message holds {type(data).__name__}, not bytes (corrupt storage)")
                datas.append(data)
                times.append(ts)
                if len(datas) >= BATCH:
                    yield RawBatch.from_messages(datas, times)
                    datas, times = [], []
            if datas:
                yield RawBatch.from_messages(datas, times)

    def close(self) -> None:
        self._rows.clear()
        for reader in self.readers:
            try:
                reader.close()
            except ROSBAGS_ERRORS + (OSError,):
                pass
