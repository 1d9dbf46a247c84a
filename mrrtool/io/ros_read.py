"""A ROS log (ROS1 bag, rosbag2 folder, bare ``.db3`` / ``.mcap``) into a ``RawLog``.

``open_container`` opens the file's ``Container`` by its format (``ros1bag.open_ros1``,
``rosbag2.open_ros2``); ``read_container`` reads the mapped topics of an open container. It
decodes JointState topics column-wise (``codec.py``) and other topics message by message, turns
the messages into signals with ``signals.py``, and takes a base from a ``/tf`` chain
(``tf_read.base_from_tf``) when no topic gives one. The JSON MCAP reader (``mcap_json.py``) scans
its file in one pass instead and feeds the same signal functions.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..digests import hash_beside
from ..errors import BadInput
from ..profiles import Profile
from ..robot import RobotModel
from .align import RawLog
from .codec import Assembler, DecodeReport, JointStateColumns, decode_joint_states, decode_per_message
from .container import Container, FastPathFailed, Progress, TopicInfo, container_info, find_topic
from .discover import Resolution, provenance, resolve
from .errors import TopicNotFound, one_line, present
from .signals import (
    JOINT_STATE,
    TF_TYPES,
    JointNaming,
    Recorded,
    Samples,
    SignalRequest,
    choose_t0,
    joint_state_signals,
    message_signals,
    report_notes,
    streams_from_samples,
)
from .tf_read import base_from_tf
from .topics import DEFAULT, DEFAULT_TOPICS, FOUND, Source


def open_container(path: Path, fmt: str, digest: bool = False) -> Container:
    """The open container of a ROS1 or ROS2 log (``BadInput`` if it cannot be opened); with
    ``digest`` its sha256 is taken beside the read (``digests.hash_beside``: these readers seek)."""
    if digest:
        hash_beside(path)
    if fmt == "ros1":
        from .ros1bag import open_ros1

        return open_ros1(path)
    from .rosbag2 import open_ros2

    return open_ros2(path, fmt)


def read_container(cont: Container, source: str, fmt: str, mapping: dict[str, Source],
                   robot: RobotModel | None = None, progress: Progress | None = None,
                   profile: Profile | None = None, describe: bool = False) -> RawLog:
    """The streams of the topics ``mapping`` names, read from an open container.

    ``source`` names the file in messages and ``meta``; ``fmt`` is the detected format. Absent
    default topics are looked for by type, ``profile`` places signals first (``discover.resolve``).
    A user's or robot file's mapping to a topic the container does not hold raises ``TopicNotFound``.
    ``describe`` (``inspect``): ambiguous topics and a profile's missing topics are listed in
    ``meta`` instead of raised, and so is a joint-count mismatch (``signals.JointNaming``).
    """
    skipped = [f"{t.name} ({t.msgtype}): {t.reason}" for t in cont.topics.values() if t.decode is None]
    types = {t.name: t.msgtype for t in cont.topics.values() if t.decode is not None}
    resolution = resolve(mapping, types, source, profile, has_robot=robot is not None, describe=describe,
                         carried=_carried_fields(cont))
    mapping = resolution.mapping
    naming = JointNaming(source, robot, profile, describe=describe)
    skipped += resolution.unusable
    wanted: dict[str, list[SignalRequest]] = {}
    for signal, src in mapping.items():
        topic = find_topic(cont.topics, src.topic)
        if signal == "base" and topic is not None and topic.msgtype in TF_TYPES:
            continue  # a /tf chain, read after the topics
        if topic is None:
            if src.origin != DEFAULT:
                raise TopicNotFound(source, signal, src.topic, f"no such topic; topics present: {present(cont.topics)}")
            continue
        wanted.setdefault(topic.name, []).append((signal, src))
    tick = _ticker(sum(cont.topics[t].count for t in wanted), progress)
    found: dict[str, Samples] = {}
    found_topic: dict[str, str] = {}
    used: dict[str, str] = {}
    read_counts: dict[str, int] = {}
    recorded = Recorded({}, {}, None)
    # the recorded metadata first: the robot it names may name the joints of unnamed JointStates
    for name, signals in sorted(wanted.items(), key=lambda item: all(s != "meta" for s, _ in item[1])):
        topic = cont.topics[name]
        if topic.decode is None:
            continue  # already in skipped
        naming.recorded_robot = recorded.meta.get("robot") if isinstance(recorded.meta.get("robot"), str) else None
        out, meta_doc, count = _decode_topic(cont, topic, signals, robot, source, skipped, tick, naming)
        read_counts[name] = count
        if topic.count and count < topic.count:
            skipped.append(f"{name}: read {count} of the {topic.count} messages the file lists")
        topic.count = max(count, topic.count) if count else topic.count
        for signal, src in signals:
            if signal == "meta":
                if meta_doc is not None:
                    recorded = Recorded.from_doc(meta_doc)
                    used["meta"] = f"{name}:{src.field}"
            elif signal in out:
                found[signal], found_topic[signal] = out[signal], name
                used[signal] = f"{name}:{src.field}"
    if "base" in mapping and "base" not in found:
        _base_from_tf(cont, source, mapping, resolution, found, found_topic, used)
    t0 = choose_t0(found, recorded.t0_ns)
    listing = [_listing(t, cont.duration_ns) for t in sorted(cont.topics.values(), key=lambda t: t.name)]
    meta = {**recorded.meta, "source": source, "format": fmt, "topics": listing,
            "topics_present": [t["topic"] for t in listing], "topics_used": used, "skipped": skipped,
            "message_counts": read_counts, **provenance(mapping, used, resolution),
            "container": container_info(cont.start_ns, cont.duration_ns, sum(t.count for t in cont.topics.values()),
                                        cont.compression)}
    if cont.notes or naming.notes:
        meta["reader_notes"] = list(dict.fromkeys([*cont.notes, *naming.notes]))
    return RawLog(streams_from_samples(found, found_topic, t0), meta, t0_ns=t0, truth_values=recorded.truth)


def _base_from_tf(cont: Container, source: str, mapping: dict[str, Source], resolution: Resolution,
                  found: dict[str, Samples], found_topic: dict[str, str], used: dict[str, str]) -> None:
    """The base from a ``/tf`` chain (``tf_read.base_from_tf``) when no topic gave it; noted as
    found by type when the mapping was the default."""
    chained = base_from_tf(cont, source, mapping["base"])
    if chained is None:
        return
    found["base"], found_topic["base"], frames = chained
    if mapping["base"].origin == DEFAULT:
        mapping["base"] = Source(found_topic["base"], frames, FOUND)
        resolution.notes.append(f"base: read from the {found_topic['base']} chain {frames.replace('>', ' -> ')}, "
                                f"found by type; {DEFAULT_TOPICS['base'].topic} is not in the file")
    used["base"] = f"{found_topic['base']}:{frames}"


def _ticker(total: int, progress: Progress | None) -> Callable[[int], None]:
    done = [0]

    def tick(n: int) -> None:
        done[0] += n
        if progress is not None:
            progress(done[0], total)

    return tick


def _listing(t: TopicInfo, duration_ns: int | None) -> dict:
    rate = None
    if t.count > 1 and t.first_ns is not None and t.last_ns is not None and t.last_ns > t.first_ns:
        rate = (t.count - 1) / ((t.last_ns - t.first_ns) / 1e9)
    elif t.count > 1 and duration_ns:
        rate = t.count / (duration_ns / 1e9)  # whole-file span: an estimate for unread topics
    return {"topic": t.name, "type": t.msgtype, "count": int(t.count),
            "rate_hz": None if rate is None else round(rate, 3)}


def _decode_topic(cont: Container, topic: TopicInfo, signals: list[SignalRequest], robot: RobotModel | None,
                  source: str, skipped: list[str], tick: Callable[[int], None], naming: JointNaming | None = None
                  ) -> tuple[dict[str, Samples], dict | None, int]:
    """Decode one topic for the signals mapped to it: ({signal: Samples}, meta document, count).

    Sets the topic's log-time span from what was read.
    """
    if topic.msgtype == JOINT_STATE:
        try:
            cols, report = _joint_state_columns(cont, topic, tick)
        except FastPathFailed:
            topic.no_fast = True
            cols, report = _joint_state_columns(cont, topic, tick)
        report_notes(topic.name, report, skipped)
        if cols.log_ns.size:
            topic.first_ns, topic.last_ns = int(cols.log_ns.min()), int(cols.log_ns.max())
        return joint_state_signals(cols, signals, topic.name, skipped, naming), None, int(cols.stamp_ns.size)
    decode = topic.decode
    assert decode is not None
    msgs, logs = [], []
    bad, first_error = 0, ""
    for batch in cont.batches(topic):
        for i in range(batch.size):
            try:
                msgs.append(decode(batch.message(i)))
                logs.append(int(batch.log_ns[i]))
            except ValueError as err:  # UndecodableMessage
                bad += 1
                first_error = first_error or one_line(err)
        tick(batch.size)
    if bad:
        skipped.append(f"{topic.name}: {bad} messages could not be decoded ({first_error})")
    log_ns = np.asarray(logs, dtype=np.int64)
    if log_ns.size:
        topic.first_ns, topic.last_ns = int(log_ns.min()), int(log_ns.max())
    out, meta_doc = message_signals(signals, topic.msgtype, msgs, log_ns, robot, topic.name, source, skipped)
    return out, meta_doc, len(msgs)


PEEK = 16  # messages of a JointState topic's first batch that tell which fields it carries


def _carried_fields(cont: Container) -> Callable[[str], frozenset[str] | None]:
    """``carried(topic)``: the JointState fields (position, velocity, effort) the first messages of
    ``topic`` hold, read once and kept; None when the topic cannot be peeked (the full read then
    reports what is wrong)."""
    seen: dict[str, frozenset[str] | None] = {}

    def carried(name: str) -> frozenset[str] | None:
        if name not in seen:
            seen[name] = _peek(cont, cont.topics[name]) if name in cont.topics else None
        return seen[name]

    return carried


def _peek(cont: Container, topic: TopicInfo) -> frozenset[str] | None:
    if topic.msgtype != JOINT_STATE or topic.decode is None:
        return None
    batches = cont.batches(topic)
    try:
        batch = next(iter(batches), None)
        if batch is None:
            return None
        rows = np.arange(min(batch.size, PEEK))
        groups = decode_per_message(batch, rows, topic.decode, DecodeReport())
    except (BadInput, FastPathFailed):
        return None
    finally:
        close = getattr(batches, "close", None)
        if close is not None:
            close()
    return frozenset(f for g in groups for f in g.values) if groups else None


def _joint_state_columns(cont: Container, topic: TopicInfo, tick: Callable[[int], None]
                         ) -> tuple[JointStateColumns, DecodeReport]:
    report = DecodeReport()
    asm = Assembler(topic.count)
    decode = topic.decode if topic.columnar else None
    for batch in cont.batches(topic):
        if topic.columnar:
            groups = decode_joint_states(batch, cont.encoding, decode, report, views=True)
        else:
            groups = decode_per_message(batch, np.arange(batch.size), topic.decode, report)
        asm.add(batch.log_ns, groups)
        tick(batch.size)
    return asm.finish(), report
