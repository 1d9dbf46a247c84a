"""The one module that reaches into rosbags' private state (tested against rosbags 0.11; the
dependency is bounded ``rosbags>=0.10,<0.12`` in ``pyproject.toml``).

Bulk writing: rosbags' writers take one message per ``writer.write`` call, ~5 µs each; the bag
writers (``writers.py``) instead put the message records of whole chunks at once into the
writer's open chunk, keeping its bookkeeping (per-channel message indexes, counts, time spans,
chunk breaks) exactly as ``writer.write`` would: same bytes (``tests/io/test_rosbag.py``
compares the files byte for byte). ``bulk_writer`` returns None when the writer does not have
the internal layout this module knows (then every message goes through ``writer.write``);
``missing_state`` names what is missing, and a test fails on it, so a rosbags release that
changes the layout is noticed rather than silently slow.

CRCs: rosbags' MCAP writer stores 0 ("no CRC") in every chunk and in the Data End record;
``store_crcs`` makes it store the CRC-32 of each chunk's uncompressed records and of the data
section, as the MCAP format defines them, so readers detect a damaged file.

Reading: ``bound_ros1_chunks`` bounds the chunk decompression of rosbags' ROS1 reader;
``storages`` lists the storage files behind an opened rosbag2 reader (and their
readers), ``yields_nothing`` tells whether rosbags' message iterator would yield nothing through
a folder's metadata; ``open_db3_with`` makes a folder reader open its ``.db3`` files without
rosbags' counting join (``db3_store.open_db3``).
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1.writer import Header, RecordType

MCAP_STORAGE_STATE = ("path", "bio", "chunks", "close", "chunk", "close_chunk", "channel_stats",
                      "message_start_time", "message_end_time")
MCAP_CHUNK_STATE = ("bio", "msgs", "message_start_time", "message_end_time")
MCAP_WRITER_STATE = ("counts", "min_timestamp", "max_timestamp", "compression_mode")
ROS1_WRITER_STATE = ("chunk_threshold", "chunks", "write_chunk", "compression_format")
ROS1_CHUNK_STATE = ("data", "connections", "start", "end")


def mcap_storage_paths(reader: Any) -> list[Path]:
    """The ``.mcap`` storage files of an opened ``rosbags.rosbag2.Reader`` ([] if it has none or
    its storage does not expose them)."""
    return [path for path, _ in storages(reader) if path.suffix == ".mcap"]


def storages(reader: Any) -> list[tuple[Path, Any]]:
    """``[(path, storage reader)]`` of the ``.mcap`` / ``.db3`` files behind an opened
    ``rosbags.rosbag2.Reader`` (of a folder: in its metadata's order; of a bare file: that file),
    [] where the storage does not expose them. For a folder whose files rosbag2 compressed whole,
    the paths are rosbags' inflated temporary copies."""
    st = getattr(reader, "storage", None)
    inner = getattr(st, "storages", None)
    found = [(Path(getattr(s, "path", "")), s) for s in inner] if inner is not None else [(Path(reader.path), st)]
    return [(p, s) for p, s in found if p.suffix in (".mcap", ".db3")]


def yields_nothing(reader: Any) -> bool:
    """Whether ``reader.messages()`` of an opened rosbag2 folder reader would yield nothing: as it
    does, no storage connection matches a metadata connection by topic, type and ``ext`` (the
    serialization format and QoS profiles; a v4 metadata.yaml may list other QoS than its files)."""
    conns = reader.connections
    return not any(y.topic == x.topic and y.msgtype == x.msgtype and y.ext == x.ext
                   for _, st in storages(reader) for x in getattr(st, "connections", []) for y in conns)


def open_db3_with(reader: Any, opener: Callable[[Path], Any]) -> None:
    """Make an unopened ``rosbags.rosbag2.Reader`` of a folder open its sqlite3 storage files with
    ``opener(path)`` (a ``db3_store.Db3File``: connections with their counts, from one page scan),
    where it returns one; elsewhere, and for rosbags' message iterator (the copy of other topics,
    ``passthrough.py``), with rosbags' own sqlite3 reader. The folder's storage readers are
    ``reader.storage.storages``, made by the class in ``STORAGE_PLUGINS["sqlite3"]``; a reader
    without them (a bare file, another layout) is left as it is."""
    plugins = getattr(getattr(reader, "storage", None), "STORAGE_PLUGINS", None)
    if not isinstance(plugins, dict) or "sqlite3" not in plugins:
        return
    base = plugins["sqlite3"]

    class Db3Storage(base):  # type: ignore[misc, valid-type]
        opened: Any = None

        def open(self) -> None:
            self.opened = opener(Path(self.path))
            if self.opened is None:
                super().open()
            else:
                self.connections = [c._replace(owner=self) for c in self.opened.connections]

        def messages(self, connections: Any, start: int | None = None, stop: int | None = None) -> Any:
            if self.dbconn is None:  # opened from the pages: sqlite opened now, for rosbags' iterator
                connections = list(connections)
                mine = self.connections
                super().open()
                self.connections = mine
            return super().messages(connections, start, stop)

        def close(self) -> None:
            if self.dbconn is not None:
                super().close()
            if self.opened is not None:
                self.opened.close()
            self.connections, self.opened = [], None

    reader.storage.STORAGE_PLUGINS = {**plugins, "sqlite3": Db3Storage}


def bound_ros1_chunks(reader: Any, path: Path) -> None:
    """Make an opened ``rosbags.rosbag1.Reader`` inflate each chunk with ``container.inflate``,
    bounded by the uncompressed size the chunk's header declares (rosbags' own decompressors
    are unbounded: a small bag could claim all memory). Chunks are ``reader.chunks``: position ->
    ``Chunk(datasize, datapos, decompressor)``."""
    from rosbags.rosbag1.reader import Header as RecordHeader
    from rosbags.rosbag1.reader import RecordType as ReadRecordType

    from .container import inflate

    def bounded(compression: str, size: int, where: str):
        return lambda data: inflate(data, compression, size, where)

    with open(path, "rb") as fh:
        for pos, chunk in list(reader.chunks.items()):
            fh.seek(pos)
            header = RecordHeader.read(fh, ReadRecordType.CHUNK)
            compression = header.get_string("compression")
            if compression != "none":
                reader.chunks[pos] = chunk._replace(decompressor=bounded(
                    compression, header.get_uint32("size"), f"{path}: chunk at byte {pos}"))


def missing_state(writer: Any) -> list[str]:
    """The private attributes the bulk path needs that an open rosbags writer lacks ([] = usable)."""
    st = getattr(writer, "storage", None)
    if st is not None:  # rosbags.rosbag2.Writer
        if type(st).__name__ != "McapWriter":
            return [f"storage is {type(st).__name__}, not McapWriter"]
        missing = [f"writer.{x}" for x in MCAP_WRITER_STATE if not hasattr(writer, x)]
        missing += [f"writer.storage.{x}" for x in MCAP_STORAGE_STATE if not hasattr(st, x)]
        chunk = getattr(st, "chunk", None)
        return missing + [f"writer.storage.chunk.{x}" for x in MCAP_CHUNK_STATE if not hasattr(chunk, x)]
    missing = [f"writer.{x}" for x in ROS1_WRITER_STATE if not hasattr(writer, x)]
    chunks = getattr(writer, "chunks", None) or [None]
    return missing + [f"writer.chunks[-1].{x}" for x in ROS1_CHUNK_STATE if not hasattr(chunks[-1], x)]


#: offset of ``uncompressed_crc`` in an MCAP chunk record: opcode, length, start, end, size
CHUNK_CRC_AT = 1 + 8 + 8 + 8 + 8
#: sizes of the MCAP Footer record (opcode, length, summary start, summary offset start, CRC), the
#: Data End record (opcode, length, CRC) and the closing magic
FOOTER_SIZE, DATA_END_SIZE, MAGIC_SIZE = 29, 13, 8


def store_crcs(writer: Any) -> bool:
    """Make the open ``rosbags.rosbag2.Writer`` (MCAP storage) store chunk and data-section CRC-32s.

    Wraps the storage's ``close_chunk``: the CRC of the pending chunk's records is computed
    (``zlib.crc32``) before rosbags writes the chunk with CRC 0, then written into the chunk
    record's ``uncompressed_crc`` field; and its ``close``: the finished file's data section is
    read back once for the Data End record's CRC. False (nothing changed) for another storage
    or layout.
    """
    st = getattr(writer, "storage", None)
    if st is None or missing_state(writer):
        return False
    close_chunk, close = st.close_chunk, st.close

    def close_chunk_with_crc() -> None:
        crc = zlib.crc32(st.chunk.bio.getbuffer())
        close_chunk()
        start = struct.unpack_from("<Q", st.chunks[-1].getvalue(), 16)[0]  # chunk index: chunk_start_offset
        end = st.bio.tell()
        st.bio.seek(start + CHUNK_CRC_AT)
        st.bio.write(struct.pack("<I", crc))
        st.bio.seek(end)

    def close_with_crc(*args: Any, **kwargs: Any) -> None:
        close(*args, **kwargs)
        _store_data_section_crc(Path(st.path))

    st.close_chunk, st.close = close_chunk_with_crc, close_with_crc
    return True


def _store_data_section_crc(path: Path) -> None:
    """Write the CRC-32 of everything before the Data End record (magic included) into it."""
    with open(path, "r+b") as fh:
        fh.seek(-(FOOTER_SIZE + MAGIC_SIZE), io.SEEK_END)
        footer = fh.read(FOOTER_SIZE)
        data_end = struct.unpack_from("<Q", footer, 9)[0] - DATA_END_SIZE  # summary start - Data End
        fh.seek(max(data_end, 0))
        if footer[0] != 0x02 or data_end < MAGIC_SIZE or fh.read(1) != b"\x0f":
            return  # not the layout rosbags writes: the CRC stays 0 ("not available")
        fh.seek(0)
        crc = 0
        while fh.tell() < data_end:
            crc = zlib.crc32(fh.read(min(data_end - fh.tell(), 1 << 22)), crc)
        fh.seek(data_end + 9)
        fh.write(struct.pack("<I", crc))


def bulk_writer(writer: Any) -> BulkWriter | None:
    """A bulk writer into the open rosbags ``writer`` (MCAP storage, uncompressed or with chunk
    compression; ROS1 bag, any chunk compression), or None where the per-message ``writer.write``
    must be used (MCAP per-message compression). Chunks are compressed where rosbags compresses
    them, when it closes one, so the bytes are the same either way."""
    if missing_state(writer):
        return None
    if getattr(writer, "storage", None) is not None:
        mode = writer.compression_mode
        return McapBulkWriter(writer) if mode is not None and mode.name in ("NONE", "STORAGE") else None
    return Ros1BulkWriter(writer)


class BulkWriter:
    """Writes message records chunk by chunk; subclasses know one writer's record format."""

    overhead = 0  # record bytes besides the message data
    threshold = 0  # chunk size at which the writer closes a chunk

    def chunk_size(self) -> int:
        raise NotImplementedError

    def header(self, conn: Any, ts: np.ndarray, length: int) -> np.ndarray:
        """``(n, overhead)`` uint8 record headers of n messages of ``length`` bytes on ``conn``."""
        n = ts.size
        return self.headers(np.full(n, conn.id, dtype=np.int64), ts, np.full(n, length, dtype=np.int64))

    def headers(self, cids: np.ndarray, ts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """``(n, overhead)`` uint8 record headers: message i on connection id ``cids[i]``, ``lengths[i]`` bytes."""
        raise NotImplementedError

    def put(self, conns: list[Any], ts: np.ndarray, which: np.ndarray, data: bytes, offs: np.ndarray) -> None:
        """Append one chunk's worth of records (``data``; record i at ``offs[i]`` in the chunk)
        and update the bookkeeping."""
        raise NotImplementedError

    def write(self, conns: list[Any], ts: np.ndarray, which: np.ndarray, row: np.ndarray,
              blocks: list[np.ndarray]) -> None:
        """Message i is row ``row[i]`` of ``blocks[which[i]]`` on ``conns[which[i]]`` at ``ts[i]``."""
        lengths = np.array([b.shape[1] for b in blocks], dtype=np.int64)
        self._chunked(conns, ts, which, lengths[which], lambda a, b, sizes, start: self.records(
            conns, ts[a:b], which[a:b], row[a:b], blocks, sizes, start))

    def write_messages(self, conns: list[Any], ts: np.ndarray, which: np.ndarray, buf: np.ndarray,
                       offsets: np.ndarray, lengths: np.ndarray) -> None:
        """Message i is ``buf[offsets[i]:offsets[i] + lengths[i]]`` on ``conns[which[i]]`` at ``ts[i]``."""
        cids = np.array([c.id for c in conns], dtype=np.int64)
        self._chunked(conns, ts, which, lengths, lambda a, b, sizes, start: self.message_records(
            cids[which[a:b]], ts[a:b], buf, offsets[a:b], lengths[a:b], sizes, start))

    def _chunked(self, conns: list[Any], ts: np.ndarray, which: np.ndarray, lengths: np.ndarray,
                 build: Any) -> None:
        """Cut the messages where rosbags would close a chunk and ``put`` each part's records."""
        sizes = lengths + self.overhead
        cum = np.cumsum(sizes)
        a, n = 0, ts.size
        while a < n:
            start = self.chunk_size()
            base = cum[a - 1] if a else 0
            # rosbags closes a chunk right after the message that takes it past the threshold
            e = int(np.searchsorted(cum, base + (self.threshold - start), side="right"))
            b = min(n, e + 1)
            data, offs = build(a, b, sizes[a:b], start)
            self.put(conns, ts[a:b], which[a:b], data, offs)
            a = b

    def message_records(self, cids: np.ndarray, ts: np.ndarray, buf: np.ndarray, offsets: np.ndarray,
                        lengths: np.ndarray, sizes: np.ndarray, start: int) -> tuple[bytes, np.ndarray]:
        """(record bytes, offset of each record in the chunk) of variable-length messages."""
        from .transcode import copy_runs, place_rows

        offs = np.zeros(sizes.size, dtype=np.int64)
        np.cumsum(sizes[:-1], out=offs[1:])
        out = np.empty(int(sizes.sum()), dtype=np.uint8)
        place_rows(out, self.headers(cids, ts, lengths), offs)
        copy_runs(out, buf, np.asarray(offsets, dtype=np.int64), offs + self.overhead, lengths)
        return out.tobytes(), offs + start

    def records(self, conns: list[Any], ts: np.ndarray, which: np.ndarray, row: np.ndarray,
                blocks: list[np.ndarray], sizes: np.ndarray, start: int) -> tuple[bytes, np.ndarray]:
        """(record bytes, offset of each record in the chunk)."""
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


class McapBulkWriter(BulkWriter):
    """Into ``rosbags.rosbag2.Writer`` with MCAP storage (``writer.storage.chunk``)."""

    overhead = 31
    threshold = 2**20

    def __init__(self, writer: Any) -> None:
        self.writer, self.st = writer, writer.storage

    def chunk_size(self) -> int:
        return self.st.chunk.bio.tell()

    def headers(self, cids: np.ndarray, ts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        n = ts.size
        rec = np.zeros((n, 31), dtype=np.uint8)
        rec[:, 0] = 0x05
        rec[:, 1:9] = (np.asarray(lengths) + 22).astype("<u8").view(np.uint8).reshape(n, 8)
        rec[:, 9:11] = np.asarray(cids).astype("<u2").view(np.uint8).reshape(n, 2)
        t = np.ascontiguousarray(ts).astype("<u8").view(np.uint8).reshape(n, 8)
        rec[:, 15:23] = t
        rec[:, 23:31] = t
        return rec

    def put(self, conns, ts, which, data, offs) -> None:
        st, w = self.st, self.writer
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


class Ros1BulkWriter(BulkWriter):
    """Into ``rosbags.rosbag1.Writer`` (``writer.chunks[-1]``)."""

    def __init__(self, writer: Any) -> None:
        probe = io.BytesIO()
        h = Header()
        h.set_uint32("conn", 0x5A5A5A5A)
        h.set_time("time", 0x3C3C3C3C * 10**9 + 0x1E1E1E1E)
        h.write(probe, RecordType.MSGDATA)
        tmpl = probe.getvalue()
        self.writer = writer
        self.template = np.frombuffer(tmpl + bytes(4), dtype=np.uint8)
        self.conn_at = tmpl.find(np.uint32(0x5A5A5A5A).tobytes())
        self.time_at = tmpl.find(np.uint32(0x3C3C3C3C).tobytes())
        if self.conn_at < 0 or self.time_at < 0:
            raise RuntimeError("rosbags' ROS1 record header layout changed: conn/time fields not found")
        self.overhead = len(tmpl) + 4
        self.threshold = writer.chunk_threshold

    def chunk_size(self) -> int:
        return self.writer.chunks[-1].data.tell()

    def headers(self, cids: np.ndarray, ts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        n = ts.size
        rec = np.empty((n, self.overhead), dtype=np.uint8)
        rec[:] = self.template
        rec[:, self.conn_at : self.conn_at + 4] = np.asarray(cids).astype("<u4").view(np.uint8).reshape(n, 4)
        sec, nsec = np.divmod(ts, 10**9)
        rec[:, self.time_at : self.time_at + 4] = sec.astype("<u4").view(np.uint8).reshape(n, 4)
        rec[:, self.time_at + 4 : self.time_at + 8] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
        rec[:, self.overhead - 4 :] = np.asarray(lengths).astype("<u4").view(np.uint8).reshape(n, 4)
        return rec

    def put(self, conns, ts, which, data, offs) -> None:
        w = self.writer
        chunk = w.chunks[-1]
        for k in _first_seen(which):
            m = which == k
            chunk.connections[conns[k].id].extend(zip(ts[m].tolist(), offs[m].tolist()))
        chunk.start = min(int(ts.min()), chunk.start)
        chunk.end = max(int(ts.max()), chunk.end)
        chunk.data.write(data)
        if chunk.data.tell() > self.threshold:
            w.write_chunk(chunk)
