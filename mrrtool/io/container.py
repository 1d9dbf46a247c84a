"""Log containers (ROS1 bag, rosbag2 folder, bare ``.db3`` / ``.mcap``): the ``Container``
protocol, the topics a file holds and batches of raw messages per topic.

``ros1bag.open_ros1`` and ``rosbag2.open_ros2`` return a ``Container``; ``ros_read.read_container``
reads the mapped topics of one into a ``RawLog``. ``inflate`` is the one place chunks and
messages are decompressed: never past the size the container declares (or ``MAX_RATIO`` times
the compressed size where it declares none), so a small damaged or hostile file cannot take the
machine's memory.
"""

from __future__ import annotations

import bz2
import io
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol, Self

import lz4.frame
import zstandard

from ..errors import BadInput
from .codec import RawBatch
from .errors import FormatError

Progress = Callable[[int, int], None]  # callback(messages_done, messages_total)


@dataclass
class TopicInfo:
    """One topic of a container: type, message count, how to decode it, and its connections.

    ``decode`` is None when the type cannot be resolved (``reason`` says why);
    ``columnar``: the stock JointState layout, so the columnar decoder (``codec.py``) applies;
    ``no_fast``: a fast path failed for this topic, read it through the library instead.
    ``first_ns``/``last_ns`` are the log-time span, when known without reading.
    """

    name: str
    msgtype: str
    count: int
    first_ns: int | None = None
    last_ns: int | None = None
    decode: Callable[[bytes], object] | None = None
    reason: str = ""
    columnar: bool = False
    no_fast: bool = False
    conns: list[Any] = field(default_factory=list)  # the container's own connection handles


class FastPathFailed(Exception):
    """A fast path failed part-way through a topic: read the topic again from the start."""


class Container(Protocol):
    """An open log container (use as a context manager).

    ``topics``: name -> ``TopicInfo``; ``encoding``: ``"cdr"`` or ``"ros1"`` (the serialization of
    its messages); ``notes``: what the container did differently (fallbacks), for
    ``meta["reader_notes"]``; ``start_ns``, ``duration_ns``: the whole file's log-time span if
    known; ``compression``: how its messages are compressed, as one phrase. ``batches`` yields
    the raw messages of one topic in batches; it raises ``BadInput`` on damaged data and
    ``FastPathFailed`` when the caller must start the topic again (the container then reads it
    another way, noted in ``notes``).
    """

    topics: dict[str, TopicInfo]
    encoding: str
    notes: list[str]
    start_ns: int | None
    duration_ns: int | None
    compression: str

    def batches(self, topic: TopicInfo) -> Iterator[RawBatch]: ...

    def close(self) -> None: ...

    def __enter__(self) -> Container: ...

    def __exit__(self, *exc: object) -> None: ...


class ContainerBase:
    """Context-manager plumbing shared by the container implementations."""

    def close(self) -> None:
        """Release the container's files."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def container_info(start_ns: int | None, duration_ns: int | None, messages: int, compression: str) -> dict:
    """``meta["container"]``: the file's log-time span, message total and compression."""
    end = None if start_ns is None or duration_ns is None else start_ns + duration_ns
    return {"start_ns": start_ns, "end_ns": end, "messages": int(messages), "compression": compression}


def find_topic(topics: dict[str, TopicInfo], name: str) -> TopicInfo | None:
    """The topic ``name``, with or without its leading ``/``."""
    if name in topics:
        return topics[name]
    alt = name[1:] if name.startswith("/") else "/" + name
    return topics.get(alt)


#: the largest inflation accepted where the container declares no uncompressed size (a chunk of
#: identical JointStates compresses ~30-300x with lz4/zstd/bz2), and at least this many bytes
MAX_RATIO, MIN_LIMIT = 1024, 1 << 24


def inflate(data: bytes | memoryview, compression: str, size: int | None, where: str) -> bytes:
    """``data`` decompressed (``compression`` ``zstd``, ``lz4`` (frame), ``bz2``, ``""``/``none``).

    ``size`` is the uncompressed size the container declares (None: not declared, then at most
    ``max(MAX_RATIO * len(data), MIN_LIMIT)`` bytes). ``BadInput`` naming ``where`` (file and chunk)
    when the data inflates past it, or to less than the declared size; ``FormatError`` for an
    unknown compression. Output is produced ``PIECE`` bytes at a time and never past ``limit + 1``.
    """
    if compression in ("", "none"):
        return bytes(data)
    if compression not in ("zstd", "lz4", "bz2"):
        raise FormatError(f"unsupported compression {compression!r}")
    limit = size if size is not None else max(MAX_RATIO * len(data), MIN_LIMIT)
    parts, got = [], 0
    for part in _pieces(bytes(data), compression):
        parts.append(part)
        got += len(part)
        if got > limit:
            declared = f"its declared {size} bytes" if size is not None else f"{limit} bytes ({MAX_RATIO}x its {len(data)})"
            raise BadInput(f"{where}: {compression} data inflates past {declared}: damaged, or a decompression bomb")
    if size is not None and got != size:
        raise BadInput(f"{where}: {compression} data inflates to {got} bytes, not its declared {size}: damaged")
    return b"".join(parts)


PIECE = 1 << 24  # bytes of output per decompression step


def _pieces(data: bytes, compression: str) -> Iterator[bytes]:
    """The decompressed bytes of ``data`` (concatenated frames or streams), ``PIECE`` at a time."""
    if compression == "zstd":
        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data), read_across_frames=True) as reader:
            while part := reader.read(PIECE):
                yield part
        return
    while data:
        dec = lz4.frame.LZ4FrameDecompressor() if compression == "lz4" else bz2.BZ2Decompressor()
        part = dec.decompress(data, max_length=PIECE)
        while True:
            yield part
            if dec.eof or dec.needs_input:
                break
            part = dec.decompress(b"", max_length=PIECE)
        if not dec.eof:  # the input ends inside a frame
            raise EOFError(f"{compression} data ends inside a frame")
        data = dec.unused_data
