"""Transforms and poses read from an open container (``container.Container``: ROS1 bags,
rosbag2 folders, bare ``.db3`` / ``.mcap``); the maths on them is ``tf.py``.

``read_transforms`` collects every transform: ``tf2_msgs/TFMessage`` topics (``/tf``,
``/tf_static``, and the ROS1 ``tf/tfMessage``) and ``geometry_msgs/TransformStamped`` topics,
one edge per (parent, child) pair, into a ``TransformGraph``; ``pose_edge`` reads one pose topic
(``POSE_TYPES``: ``PoseStamped``, ``PoseWithCovarianceStamped``, ``TransformStamped``,
``nav_msgs/Odometry``) into an ``Edge`` and ``pose_stream`` as a ``PoseTrack``; ``base_track``
gives planar base samples (x, y, yaw) from a chain such as odom -> base_link, and
``base_from_tf`` the ``base`` signal of a log from it. Stamps are the header stamps (the log
time when a header has none).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import BadInput
from ..log import BASE_FIELDS
from .container import Container, find_topic
from .errors import one_line
from .signals import BASE_TYPES, FIELD_ERRORS, ODOMETRY, TF_TYPES, Samples, get_field, stamp_ns
from .tf import BASE_CHILDREN, BASE_PARENTS, Edge, PoseTrack, TransformGraph, base_frames, frame_name, planar, stream_track
from .topics import DEFAULT, Source

TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
#: pose topic types -> the path to their geometry_msgs/Pose (or Transform), as for the base signal
#: (Odometry and PoseWithCovarianceStamped hold a PoseWithCovariance, whose ``pose`` it is)
POSE_TYPES = {t: BASE_TYPES[t] for t in (POSE_STAMPED, "geometry_msgs/msg/PoseWithCovarianceStamped",
                                        TRANSFORM_STAMPED, ODOMETRY)}
#: the types whose ``child_frame_id`` names the posed frame (else the topic does)
CHILD_FRAME_TYPES = (TRANSFORM_STAMPED, ODOMETRY)


def read_transforms(cont: Container, source: str) -> TransformGraph:
    """Every transform in an open container: its TFMessage and TransformStamped topics.

    A (parent, child) pair seen on ``/tf_static`` (or with a single sample) is static. Samples are
    sorted by stamp; a repeated stamp keeps its last sample.
    """
    rows: dict[tuple[str, str], list] = {}
    statics: set[tuple[str, str]] = set()
    topics = [t for t in cont.topics.values() if t.msgtype in TF_TYPES or t.msgtype == TRANSFORM_STAMPED]
    for topic in topics:
        for msg, log_ns in _messages(cont, topic, source):
            items = get_field(msg, "transforms") if topic.msgtype in TF_TYPES else [msg]
            for tr in items:
                try:
                    key = (frame_name(get_field(tr, "header", "frame_id")), frame_name(get_field(tr, "child_frame_id")))
                    row = _transform_row(get_field(tr, "transform"), "translation", "rotation")
                except FIELD_ERRORS as err:
                    raise BadInput(f"{source}: {topic.name}: a transform lacks a field: {one_line(err)}") from None
                rows.setdefault(key, []).append((stamp_ns(tr, log_ns), topic.name, row))
                if "static" in topic.name:
                    statics.add(key)
    return TransformGraph((Edge.from_samples(key, samples, key in statics) for key, samples in rows.items()), source)


def pose_edge(cont: Container, source: str, topic_name: str) -> Edge:
    """A pose topic (``POSE_TYPES``) as an ``Edge``: parent the header's frame, child the
    ``child_frame_id`` (TransformStamped, Odometry) or the topic; nothing checked but the type and
    the fields (``tf.stream_track`` checks what a window uses)."""
    topic = find_topic(cont.topics, topic_name)
    poses = sorted(t.name for t in cont.topics.values() if t.msgtype in POSE_TYPES)
    if topic is None or topic.msgtype not in POSE_TYPES:
        found = "no such topic" if topic is None else f"it is {topic.msgtype}"
        raise BadInput(f"{source}: pose topic {topic_name!r}: expected geometry_msgs/PoseStamped, "
                       f"PoseWithCovarianceStamped, TransformStamped or nav_msgs/Odometry, {found}; "
                       f"pose topics present: {', '.join(poses) or 'none'}")
    path = POSE_TYPES[topic.msgtype]
    trans, rot = ("translation", "rotation") if path == ("transform",) else ("position", "orientation")
    stamped, frame, child = [], "", topic.name
    for msg, log_ns in _messages(cont, topic, source):
        try:
            row = _transform_row(get_field(msg, *path), trans, rot)
            if topic.msgtype in CHILD_FRAME_TYPES:
                child = frame_name(get_field(msg, "child_frame_id")) or child
            frame = frame or frame_name(get_field(msg, "header", "frame_id"))
        except FIELD_ERRORS as err:
            raise BadInput(f"{source}: {topic.name}: a message lacks a field: {one_line(err)}") from None
        stamped.append((stamp_ns(msg, log_ns), topic.name, row))
    if not stamped:
        raise BadInput(f"{source}: pose topic {topic.name} holds no message")
    return Edge.from_samples((frame, child), stamped, False, f"pose topic {topic.name}")


def pose_stream(cont: Container, source: str, topic_name: str, **over: Any) -> PoseTrack:
    """A pose topic (``POSE_TYPES``) as a ``PoseTrack`` (``pose_edge``), checked as a chain's
    moving edge; ``over``: ``window``, ``t0_ns``, ``max_gap`` of ``tf.stream_track``."""
    return stream_track(pose_edge(cont, source, topic_name), source, **over)


def base_track(cont: Container, source: str, parent: str | None = None, child: str | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Planar base samples from the chain ``parent`` -> ``child``: stamps (N,) ns and (N, 3)
    x, y, yaw (yaw in [-pi, pi], the ``base`` signal of a ``JointLog``).

    ``parent`` defaults to the first of ``BASE_PARENTS`` recorded, ``child`` to the first of
    ``BASE_CHILDREN``; absent frames raise ``BadInput`` as in ``chain``."""
    graph = read_transforms(cont, source)
    parent, child = base_frames(graph, parent, child)
    return planar(graph.chain(parent, child))


def base_from_tf(cont: Container, source: str, src: Source) -> tuple[Samples, str, str] | None:
    """The ``base`` signal from a ``/tf`` chain: (samples, tf topic, ``"PARENT>CHILD"``), or None.

    A mapping to a tf topic (``base=/tf`` or ``base=/tf:PARENT>CHILD``) reads that chain, frames
    defaulting as in ``base_track``, and raises ``BadInput`` when it cannot. For the default
    mapping (no base topic in the file) the chain is read only when the file records a frame of
    ``BASE_PARENTS`` and one of ``BASE_CHILDREN``; otherwise None.
    """
    tf_topics = sorted(t.name for t in cont.topics.values() if t.msgtype in TF_TYPES and t.decode is not None)
    if src.origin == DEFAULT:
        if not tf_topics:
            return None
        graph = read_transforms(cont, source)
        frames = set(graph.frames)
        if not (frames & set(BASE_PARENTS) and frames & set(BASE_CHILDREN)):
            return None
        topic, (parent, child) = ("/tf" if "/tf" in tf_topics else tf_topics[0]), base_frames(graph)
    else:
        topic = src.topic
        given, sep, child = src.field.partition(">")
        graph = read_transforms(cont, source)
        parent, child = base_frames(graph, given if sep else None, child if sep else None)
    t_ns, values = planar(graph.chain(parent, child))
    return Samples(t_ns, BASE_FIELDS, values), topic, f"{parent}>{child}"


def _messages(cont: Container, topic, source: str):
    """(decoded message, log time ns) of one topic; undecodable topics and messages are bad input."""
    if topic.decode is None:
        raise BadInput(f"{source}: topic {topic.name} ({topic.msgtype}) cannot be decoded: {topic.reason}")
    for batch in cont.batches(topic):
        for i in range(batch.size):
            try:
                yield topic.decode(batch.message(i)), int(batch.log_ns[i])
            except ValueError as err:
                raise BadInput(f"{source}: {topic.name}: message {i} cannot be decoded: {one_line(err)}") from None


def _transform_row(obj: Any, trans: str, rot: str) -> list[float]:
    p, q = get_field(obj, trans), get_field(obj, rot)
    return [float(get_field(p, k)) for k in "xyz"] + [float(get_field(q, k)) for k in "xyzw"]
