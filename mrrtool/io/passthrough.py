"""The topics a conversion does not interpret, copied into the written ROS log unchanged.

``convert`` between ROS formats writes the log's signals on mrrtool's topics (``writers.py``)
and every other topic of the input through here: each message as it was, re-serialized only
where the wire format changes (ROS1 ⇄ CDR; a ROS1 header's ``seq`` has no place in ROS2 and is
dropped, and comes back as 0). Types come from the definitions embedded in the input (the stock
ROS2 Humble store for a ``.db3`` without them); a topic whose type does not resolve, or whose
name one of the written signals takes, is dropped with the reason. The per-connection
converters are rosbags' own (``rosbags.convert``, the code behind ``rosbags-convert``).
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import BadInput
from .errors import one_line

Converter = Callable[[bytes | memoryview], memoryview]


#: the topic ``writers.py`` writes each signal on
WRITTEN_TOPICS = {"q": "/joint_states", "dq": "/joint_states", "tau_s": "/joint_states",
                  "tau_cmd": "/joint_commands", "q_des": "/joint_references", "mode": "/joint_modes",
                  "base": "/odom", "wrench": "/wrist/wrench", "truth": "/truth", "meta": "/mrrtool/meta"}


def plan_passthrough(meta: dict, source: str | Path, fmt: str) -> tuple[PassThrough, list[str]]:
    """What a conversion of the ROS log ``source`` (read with ``meta``) copies and renames.

    Returns the ``PassThrough`` of every topic no signal was read from, and one line per read
    topic written under another name (``"/a -> /odom (base)"``)."""
    used: dict[str, list[str]] = {}
    for signal, where in meta.get("topics_used", {}).items():
        used.setdefault(where.rsplit(":", 1)[0], []).append(signal)
    renamed = []
    for topic, signals in used.items():
        targets = sorted({WRITTEN_TOPICS[s] for s in signals if s in WRITTEN_TOPICS})
        if targets != [topic]:
            renamed.append(f"{topic} -> {', '.join(targets)} ({', '.join(signals)})")
    others = [t for t in meta.get("topics_present", []) if t not in used]
    return PassThrough(Path(source), others, fmt != "ros1"), renamed


@dataclass
class PassThrough:
    """The topics of ``source`` to copy (``topics``), and after ``open``/``messages`` what was
    copied (``copied``: topic -> (messages, payload bytes)) and dropped (``dropped``: reasons)."""

    source: Path
    topics: list[str]
    ros2_input: bool
    copied: dict[str, list[int]] = field(default_factory=dict)
    dropped: list[str] = field(default_factory=list)

    def messages(self, writer: Any, taken: set[str]) -> Iterator[tuple[int, Any, bytes]]:
        """``(log time ns, writer connection, bytes)`` of every copied message, in time order.

        Adds the connections to the open rosbags ``writer``; ``taken`` are the topics the
        writer already holds (a copied topic of that name is dropped)."""
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        default = get_typestore(Stores.ROS2_HUMBLE) if self.ros2_input else None
        try:
            reader = AnyReader([self.source], default_typestore=default)
            reader.open()
        except Exception as err:  # rosbags raises many types for a file it cannot read
            raise BadInput(f"{self.source}: cannot read the other topics to copy them ({one_line(err)}); "
                           "convert only the signals instead") from None
        with contextlib.closing(reader):
            connmap, convmap = {}, {}
            for topic in self.topics:
                conns = [c for c in reader.connections if c.topic == topic]
                if topic in taken:
                    self.dropped.append(f"{topic}: its name is taken by a written signal topic")
                    continue
                try:
                    made = _converters(conns, reader, writer)
                except Exception as err:  # a type that does not resolve, in rosbags' own words
                    self.dropped.append(f"{topic} ({conns[0].msgtype}): type not convertible ({one_line(err)})")
                    continue
                connmap.update(made[0])
                convmap.update(made[1])
                self.copied[topic] = [0, 0]
            wanted = [c for c in reader.connections if (c.id, c.owner) in connmap]
            for conn, stamp, data in reader.messages(connections=wanted):
                out = bytes(convmap[conn.msgtype](data))
                counts = self.copied[conn.topic]
                counts[0] += 1
                counts[1] += len(out)
                yield stamp, connmap[(conn.id, conn.owner)], out


def _converters(conns: list[Any], reader: Any, writer: Any) -> tuple[dict, dict[str, Converter]]:
    """rosbags' writer connections and byte converters of ``conns`` (its progress text discarded)."""
    from rosbags.convert.converter import create_connections_converters

    with contextlib.redirect_stdout(io.StringIO()):
        return create_connections_converters(conns, None, reader, writer)
