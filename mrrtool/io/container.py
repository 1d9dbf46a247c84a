"""Log containers (ROS1 bag, rosbag2 folder, bare ``.db3`` / ``.mcap``): the ``Container``
protocol, the topics a file holds and batches of raw messages per topic.

``ros1bag.open_ros1`` and ``rosbag2.open_ros2`` return a ``Container``; ``ros_read.read_container``
reads the mapped topics of one into a ``RawLog``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol, Self

from .codec import RawBatch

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
