"""The full pose a trajectory file (TUM, ``convert OUT.tum``) is written from.

The base signal of a ``JointLog`` is planar (x, y, yaw). A trajectory keeps what the log
recorded instead: ``read_pose_series`` finds the base's source the way the reader does (``--topic
base=...``, the robot file's ``[topics]``, a profile, ``/odom``, else a topic found by type, else
the ``/tf`` chain odom -> base_link; ``discover.resolve``) and reads its poses whole: x, y, z and
the orientation quaternion of a ``nav_msgs/Odometry``, ``geometry_msgs/PoseStamped``,
``PoseWithCovarianceStamped`` or ``TransformStamped`` topic, or of a ``/tf`` chain
(``base=/tf:PARENT>CHILD``; ``tf_read.read_transforms``, ``tf.TransformGraph.chain``), each pose
at its own stamp (the header stamp, else the log time), not resampled.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput, MissingSignal
from ..profiles import Profile, load_profile
from ..robot import RobotModel
from .container import Container, find_topic
from .errors import TopicNotFound, one_line, present
from .signals import BASE_TYPES, FIELD_ERRORS, TF_TYPES, get_field, stamp_ns
from .topics import DEFAULT, topic_map

#: what a trajectory leaves out of each pose type (the frames aside)
NOT_IN_POSE = {"nav_msgs/msg/Odometry": "twist and covariances",
               "geometry_msgs/msg/PoseWithCovarianceStamped": "covariance"}
UNIT_TOLERANCE = 1e-3  # |quaternion| - 1 a trajectory accepts (read_tum's)


@dataclass(frozen=True)
class PoseSeries:
    """Poses at stamps ``t_ns`` (N,) ns: ``xyz`` (N, 3) m and ``quat`` (N, 4) ``qx qy qz qw``, read
    from ``topic`` (``msgtype``); ``frames`` is "PARENT -> CHILD" when known; ``notes`` say what
    was repaired (sorted stamps, repeated stamps)."""

    t_ns: np.ndarray
    xyz: np.ndarray
    quat: np.ndarray
    topic: str
    msgtype: str
    frames: str = ""
    notes: tuple[str, ...] = ()


def read_pose_series(cont: Container, source: str, topics: dict[str, str] | None = None,
                     robot: RobotModel | None = None, profile: str | Profile | None = None) -> PoseSeries:
    """The base's full poses from an open ROS container (see the module docstring).

    Raises ``TopicNotFound`` for a mapped topic the file lacks, ``AmbiguousTopic`` for several
    topics that could carry the base, ``MissingSignal`` when nothing gives a base pose, and
    ``BadInput`` for a topic of another type, a message lacking a field or a pose whose
    orientation is not a unit quaternion.
    """
    from .discover import resolve

    signal_topics = {k: v for k, v in (topics or {}).items() if ":" not in k}  # JOINT:SIGNAL maps CSV columns
    mapping = topic_map(signal_topics, robot.topics if robot else None)
    chosen = load_profile(profile) if isinstance(profile, (str, Path)) else profile
    if chosen is None and robot is not None and robot.profile:
        chosen = load_profile(robot.profile)
    types = {t.name: t.msgtype for t in cont.topics.values() if t.decode is not None}
    src = resolve({"base": mapping["base"]}, types, source, chosen, has_robot=robot is not None).mapping["base"]
    topic = find_topic(cont.topics, src.topic)
    if topic is not None and topic.msgtype in TF_TYPES:
        return _chain(cont, source, topic.name, src.field, given=True)
    if topic is not None and topic.msgtype in BASE_TYPES:
        return _topic_poses(cont, source, topic)
    if topic is not None:
        raise BadInput(f"{source}: base: {topic.name} is {topic.msgtype}; a trajectory needs nav_msgs/Odometry, "
                       "geometry_msgs/PoseStamped, PoseWithCovarianceStamped, TransformStamped or a /tf chain")
    if src.origin != DEFAULT:
        raise TopicNotFound(source, "base", src.topic, f"no such topic; topics present: {present(cont.topics)}")
    tf = sorted(t.name for t in cont.topics.values() if t.msgtype in TF_TYPES and t.decode is not None)
    if tf:
        from .tf import BASE_CHILDREN, BASE_PARENTS
        from .tf_read import read_transforms

        frames = set(read_transforms(cont, source).frames)
        if frames & set(BASE_PARENTS) and frames & set(BASE_CHILDREN):
            return _chain(cont, source, "/tf" if "/tf" in tf else tf[0], "", given=False)
    raise MissingSignal(f"{source}: no base pose: no {mapping['base'].topic}, no topic of a pose type "
                        "(nav_msgs/Odometry, geometry_msgs/PoseStamped, PoseWithCovarianceStamped, TransformStamped) "
                        "and no /tf chain odom -> base_link", signals=("base",))


def _chain(cont: Container, source: str, topic: str, spec: str, given: bool) -> PoseSeries:
    """The poses of a ``/tf`` chain (``spec`` "PARENT>CHILD", frames defaulting as for the base)."""
    from .tf import base_frames
    from .tf_read import read_transforms

    graph = read_transforms(cont, source)
    parent, sep, child = spec.partition(">")
    parent, child = base_frames(graph, parent if given and sep else None, child if given and sep else None)
    track = graph.chain(parent, child)
    quat = np.asarray(track.rotation.as_quat(), dtype=np.float64).reshape(-1, 4)
    return PoseSeries(np.asarray(track.t_ns, dtype=np.int64), np.asarray(track.position, dtype=np.float64), quat,
                      topic, cont.topics[topic].msgtype, f"{parent} -> {child}")


def _topic_poses(cont: Container, source: str, topic: Any) -> PoseSeries:
    """Every message of a pose topic: position and orientation at its stamp."""
    path = BASE_TYPES[topic.msgtype]
    trans, rot = ("translation", "rotation") if path == ("transform",) else ("position", "orientation")
    if topic.decode is None:
        raise BadInput(f"{source}: base: {topic.name} ({topic.msgtype}) cannot be decoded: {topic.reason}")
    stamps: list[int] = []
    rows: list[list[float]] = []
    frame = child = ""
    for batch in cont.batches(topic):
        for i in range(batch.size):
            log_ns = int(batch.log_ns[i])
            try:
                msg = topic.decode(batch.message(i))
                pose = get_field(msg, *path)
                p, q = get_field(pose, trans), get_field(pose, rot)
                rows.append([float(get_field(p, k)) for k in "xyz"] + [float(get_field(q, k)) for k in "xyzw"])
                frame = frame or str(get_field(msg, "header", "frame_id"))
                if topic.msgtype in ("nav_msgs/msg/Odometry", "geometry_msgs/msg/TransformStamped"):
                    child = child or str(get_field(msg, "child_frame_id"))
            except ValueError as err:  # UndecodableMessage
                raise BadInput(f"{source}: {topic.name}: message {len(rows)} cannot be decoded: {one_line(err)}") from None
            except FIELD_ERRORS as err:
                raise BadInput(f"{source}: {topic.name}: a message lacks a field: {one_line(err)}") from None
            stamps.append(stamp_ns(msg, log_ns))
    if not rows:
        raise BadInput(f"{source}: base: {topic.name} holds no message")
    t_ns = np.asarray(stamps, dtype=np.int64)
    vals = np.asarray(rows, dtype=np.float64)
    notes = []
    if np.any(np.diff(t_ns) < 0):
        order = np.argsort(t_ns, kind="stable")
        t_ns, vals = t_ns[order], vals[order]
        notes.append(f"{topic.name}: stamps do not increase; poses sorted by stamp")
    last = np.append(t_ns[1:] != t_ns[:-1], True)
    if not last.all():
        notes.append(f"{topic.name}: {int((~last).sum())} pose(s) share a stamp with the next; the last of each "
                     "stamp kept (a trajectory's stamps increase)")
        t_ns, vals = t_ns[last], vals[last]
    norm = np.linalg.norm(vals[:, 3:], axis=1)
    bad = ~np.isfinite(vals).all(axis=1) | ~(np.abs(norm - 1) <= UNIT_TOLERANCE)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise BadInput(f"{source}: {topic.name}: {int(bad.sum())} of {len(vals)} poses have a non-finite value or an "
                       f"orientation that is not a unit quaternion (first at stamp {int(t_ns[k])} ns: "
                       f"{vals[k].tolist()}); a trajectory needs unit quaternions")
    frames = f"{frame.lstrip('/')} -> {(child or topic.name).lstrip('/')}" if frame else ""
    return PoseSeries(t_ns, vals[:, :3], vals[:, 3:], topic.name, topic.msgtype, frames, tuple(notes))
