"""What every log container (ROS1 bag, rosbag2 folder, bare ``.db3`` / ``.mcap``) offers the
signal layer: the topics it holds and batches of raw messages per topic.

``ros1bag.open_ros1`` and ``rosbag2.open_ros2`` return a ``Container``; ``signals.read_container``
turns the mapped topics of one into streams. The JSON MCAP reader (``mcap_json.py``) scans its
file in one pass instead and feeds the same signal functions.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol, Self

from .codec import RawBatch

BATCH = 65536  # messages per batch where a library hands messages over one by one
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
    ``meta["reader_notes"]``; ``duration_ns``: the whole file's span if known. ``batches`` yields
    the raw messages of one topic in batches; it raises ``BadInput`` on damaged data and
    ``FastPathFailed`` when the caller must start the topic again (the container then reads it
    another way, noted in ``notes``).
    """

    topics: dict[str, TopicInfo]
    encoding: str
    notes: list[str]
    duration_ns: int | None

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
