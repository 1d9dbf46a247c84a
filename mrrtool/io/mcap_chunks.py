"""Message bytes straight from MCAP files, without one Python object per message.

``mcap_batches`` reads whole chunks and locates the messages of the wanted channels through the
chunk's message indexes (the fast path for JointState topics of ROS2 MCAP files);
``stream_batches`` walks the records in file order (``records``: the ``mcap`` stream reader with
chunks inflated within their declared size), for files whose chunks lack message indexes. Both
yield ``codec.RawBatch`` es, in file order.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import IO

import numpy as np
import zstandard
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, ChunkIndex, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary

from ..errors import BadInput
from .codec import RawBatch, u16_at, u64_at
from .container import inflate
from .errors import FormatError, one_line
from .thirdparty import BATCH, MCAP_ERRORS

_U32 = struct.Struct("<I")


def check_crc(records: bytes | memoryview, crc: int, where: str) -> None:
    """``BadInput`` if a chunk's stored CRC-32 of its uncompressed records (0: none stored, as the
    MCAP format allows) does not match ``records``: the file is damaged, its values are not read."""
    if crc and zlib.crc32(records) != crc:
        raise BadInput(f"{where}: CRC mismatch (stored {crc:#010x}, computed {zlib.crc32(records):#010x}): "
                       "the file is damaged")


def read_summary(fh: IO[bytes]) -> Summary:
    """The summary section of an MCAP file (``FormatError`` if it has none or it is unreadable)."""
    try:
        summary = make_reader(fh).get_summary()
    except MCAP_ERRORS as err:
        raise FormatError(f"no usable summary: {one_line(err)}") from None
    if summary is None:
        raise FormatError("no summary section")
    return summary


def chunk_compression(path: Path) -> set[str]:
    """The chunk compressions an MCAP file's summary lists (``"none"`` for uncompressed chunks;
    empty when it has no usable summary)."""
    try:
        with open(path, "rb") as fh:
            summary = read_summary(fh)
    except (FormatError, OSError):
        return set()
    return {ci.compression or "none" for ci in summary.chunk_indexes}


def topic_batches(path: Path, topic: str) -> Iterator[RawBatch]:
    """Raw messages of ``topic`` from the indexed MCAP at ``path``, one batch per chunk."""
    with open(path, "rb") as fh:
        summary = read_summary(fh)
        ids = {c.id for c in summary.channels.values() if c.topic == topic}
        if ids:
            yield from mcap_batches(fh, summary, ids)


def mcap_batches(fh: IO[bytes], summary: Summary, channel_ids: set[int]) -> Iterator[RawBatch]:
    """Raw messages of ``channel_ids`` from an indexed MCAP, one batch per chunk, in file order.

    ``summary`` is ``mcap``'s ``Summary`` (chunk indexes with message-index offsets). Raises
    ``FormatError`` if the indexes are missing or do not point at message records of those
    channels (the caller then falls back to a record-by-record reader).
    """
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    if not chunks:
        raise FormatError("no chunk index")
    wanted_ids = sorted(channel_ids)
    for ci in chunks:
        ids = sorted(channel_ids & set(ci.message_index_offsets))
        if not ids:
            continue
        buf = _chunk_records(fh, ci)
        log_ns, rec = _index_entries(fh, ci, ids)
        if rec.size and (rec.min() < 0 or rec.max() + 31 > buf.size or np.any(buf[rec] != 0x05)):
            raise FormatError("message index does not point at message records")
        rec_len = u64_at(buf, rec + 1)
        chan = u16_at(buf, rec + 9)
        wanted = chan == wanted_ids[0] if len(wanted_ids) == 1 else np.isin(chan, wanted_ids)
        if not wanted.all() or np.any(rec + 9 + rec_len > buf.size) or np.any(rec_len < 22):
            raise FormatError("message index entries inconsistent with the chunk's records")
        yield RawBatch(buf, rec + 31, rec_len - 22, log_ns)


def _chunk_records(fh: IO[bytes], ci: ChunkIndex) -> np.ndarray:
    """The decompressed records of one chunk, as uint8."""
    fh.seek(ci.chunk_start_offset)
    chunk = fh.read(ci.chunk_length)
    if len(chunk) != ci.chunk_length or len(chunk) < 49 or chunk[0] != 0x06:
        raise FormatError(f"no complete chunk record at byte {ci.chunk_start_offset}")
    crc, clen = struct.unpack_from("<II", chunk, 33)
    compression = chunk[41 : 41 + clen].decode("utf-8", errors="replace")
    records_len = struct.unpack_from("<Q", chunk, 41 + clen)[0]
    start = 49 + clen
    if start + records_len > len(chunk):
        raise FormatError(f"chunk at byte {ci.chunk_start_offset} is truncated")
    where = f"{getattr(fh, 'name', 'MCAP file')}: chunk at byte {ci.chunk_start_offset}"
    size = struct.unpack_from("<Q", chunk, 25)[0]  # the chunk's own uncompressed_size
    if size != ci.uncompressed_size:
        raise FormatError(f"chunk at byte {ci.chunk_start_offset}: its size ({size}) differs from its index's "
                          f"({ci.uncompressed_size})")
    data = memoryview(chunk)[start : start + records_len]
    if compression in ("", "none"):  # the records in place, not copied
        check_crc(data, crc, where)
        return np.frombuffer(chunk, dtype=np.uint8, count=records_len, offset=start)
    records = _one_frame(data, size) if compression == "zstd" else None
    if records is None:
        records = inflate(data, compression, size, where)
    check_crc(records, crc, where)
    return np.frombuffer(records, dtype=np.uint8)


ONE_SHOT = 1 << 26  # declared chunk sizes up to this are inflated in one call (``_one_frame``)


def _one_frame(data: memoryview, size: int) -> bytes | None:
    """``data`` inflated in one call when it is a single zstd frame whose header records exactly
    the chunk's declared ``size`` (at most ``ONE_SHOT``), the usual MCAP chunk: about twice as
    fast as ``container.inflate``'s pieces, and never past that size. None otherwise, and for
    data that does not inflate so: ``inflate`` then reads it or says what is wrong."""
    if not 0 < size <= ONE_SHOT:
        return None
    try:
        if zstandard.frame_content_size(data) != size:
            return None
        return zstandard.ZstdDecompressor().decompress(data, allow_extra_data=False)
    except zstandard.ZstdError:
        return None


def _index_entries(fh: IO[bytes], ci: ChunkIndex, ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(log times, record offsets) of channels ``ids`` in one chunk, in record order: the order the
    messages were written, which is what tells a clock that stepped back (never re-sorted by time)."""
    times, offs = [], []
    for cid in ids:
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
    log_ns, rec = np.concatenate(times), np.concatenate(offs)
    if rec.size > 1 and np.any(rec[1:] < rec[:-1]):  # in record order, as written (an index may list by time)
        order = np.argsort(rec, kind="stable")
        log_ns, rec = log_ns[order], rec[order]
    return log_ns, rec


def stream_batches(path: Path, topic: str) -> Iterator[RawBatch]:
    """Raw messages of ``topic`` in file order, record by record (needs no index)."""
    ids: set[int] = set()
    datas: list[bytes] = []
    times: list[int] = []
    with open(path, "rb") as fh:
        for r in records(fh):
            if isinstance(r, Channel) and r.topic == topic:
                ids.add(r.id)
            elif isinstance(r, Message) and r.channel_id in ids:
                datas.append(r.data)
                times.append(r.log_time)
                if len(datas) >= BATCH:
                    yield RawBatch.from_messages(datas, times)
                    datas, times = [], []
    if datas:
        yield RawBatch.from_messages(datas, times)


def records(fh: IO[bytes]) -> Iterator[object]:
    """Every record of an MCAP file in file order, with the records of each chunk in its place:
    the ``mcap`` stream reader (CRCs validated), but each chunk inflated by ``container.inflate``
    (never past its declared size; the stream reader's own decompression is unbounded)."""
    for rec in StreamReader(fh, validate_crcs=True, emit_chunks=True).records:
        if isinstance(rec, Chunk):
            yield from _chunk_contents(rec, fh)
        else:
            yield rec


def _chunk_contents(chunk: Chunk, fh: IO[bytes]) -> list:
    """The records of a chunk the stream reader has just read (``fh`` is at its end)."""
    start = fh.tell() - (9 + 40 + len(chunk.compression.encode()) + len(chunk.data))
    where = f"{getattr(fh, 'name', 'MCAP file')}: chunk at byte {start}"
    data = inflate(chunk.data, chunk.compression, chunk.uncompressed_size, where)
    check_crc(data, chunk.uncompressed_crc, where)
    return breakup_chunk(replace(chunk, compression="", data=data, uncompressed_crc=0))
