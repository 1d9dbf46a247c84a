"""A container read through rosbags' readers: a rosbag2 folder, bare ``.db3`` / ``.mcap`` storage
files, or a ROS1 bag our own index reader refuses.

JointState topics of MCAP storage files are read straight from the chunks (``mcap_chunks.py``)
when the message indexes allow it; everything else goes through rosbags' raw message iterator in
batches. An MCAP whose chunks lack message indexes (rosbags then yields nothing) is read with the
mcap stream reader.
"""

from __future__ import annotations

import importlib
import sqlite3
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import zstandard
from mcap.exceptions import McapError
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import ReaderError as Ros2ReaderError

from ..errors import BadInput
from . import mcap_chunks
from .codec import RawBatch
from .container import ContainerBase, FastPathFailed, TopicInfo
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

    ``encoding`` is ``"ros1"`` or ``"cdr"``; ``mcap_files`` the uncompressed MCAP storage files
    behind the readers (for the chunk fast path).
    """

    def __init__(self, source: Path, readers: list[Any], encoding: str, mcap_files: list[Path],
                 default_store: str = "ROS2_HUMBLE") -> None:
        self.source = source
        self.readers, self.encoding, self.mcap_files = readers, encoding, mcap_files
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
        self.compression = _compression(readers, mcap_files, encoding)

    def _decoder(self, conn: Any, default_store: str) -> Decoder:
        if self.encoding == "ros1":
            return ros1_decoder(conn.msgtype, conn.digest, conn.msgdef.data)
        return ros2_decoder(conn.msgtype, conn.msgdef.format.name, conn.msgdef.data, default_store)

    def batches(self, topic: TopicInfo) -> Iterator[RawBatch]:
        try:
            yield from self._batches(topic)
        except ROSBAGS_ERRORS as err:  # damaged data inside an otherwise readable file
            raise BadInput(f"{self.source}: {topic.name}: cannot read messages: {one_line(err)}") from None

    def _batches(self, topic: TopicInfo) -> Iterator[RawBatch]:
        if topic.columnar and self.mcap_files and not topic.no_fast:
            got = 0
            try:
                for batch in self._mcap_fast(topic):
                    got += batch.size
                    yield batch
                if got < topic.count:  # e.g. chunks without message indexes for this channel
                    raise FormatError(f"the message indexes locate {got} of {topic.count} messages")
                return
            except FormatError as err:
                self.notes.append(f"{topic.name}: fast MCAP decode not possible ({err}); read message by message")
                raise FastPathFailed from None
        got = 0
        for batch in self._generic(topic):
            got += batch.size
            yield batch
        if got == 0 and topic.count and self.mcap_files:
            # rosbags locates MCAP messages through the message indexes; without them it yields none
            self.notes.append(f"{topic.name}: rosbags yields none of the {topic.count} messages; "
                              "read with the mcap stream reader")
            for path in self.mcap_files:
                yield from mcap_chunks.stream_batches(path, topic.name)

    def _mcap_fast(self, topic: TopicInfo) -> Iterator[RawBatch]:
        for path in self.mcap_files:
            yield from mcap_chunks.topic_batches(path, topic.name)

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
        for reader in self.readers:
            try:
                reader.close()
            except ROSBAGS_ERRORS + (OSError,):
                pass
