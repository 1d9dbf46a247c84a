"""A tool's pose track from a ROS log file: the ``/tf`` chain to a frame, or a pose topic.

``read_grasp_track`` opens the log (``open_log_container``), takes ``read_log``'s time origin
from the joint states and recorded metadata alone (``time_origin``: no other signal, so a
broken base chain or an odometry topic elsewhere in the file does not matter), refuses a track
that cannot move (``StaticTrack``), and reads the track through ``tf_read.py`` over the
estimation window only.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..errors import BadInput, InvalidParameter
from .container import Container
from .detect import detect_format
from .ros_read import open_container, read_container
from .tf import PoseTrack, Window, compose, frame_name, gap_notes, stream_track
from .tf_read import pose_edge, read_transforms
from .topics import topic_map

#: the signals the time origin and metadata come from (``read_log``'s: recorded t0, else the first q)
ORIGIN_SIGNALS = ("q", "meta")


class StaticTrack(BadInput):
    """The tool cannot move in the base frame over the whole recording (exit 3): the same frame,
    only static transforms, transforms or poses that never change."""


def read_grasp_track(path: str | Path, *, frame: str | None = None, base_frame: str | None = None,
                     topic: str | None = None, robot=None, topics: dict | None = None,
                     window: Window | None = None, max_gap: float | None = None
                     ) -> tuple[PoseTrack, int, dict, tuple[str, ...]]:
    """The pose of a tool in a base frame from a ROS log, over the estimation window.

    Either ``frame`` (the /tf chain ``base_frame`` -> ``frame``; ``base_frame`` defaults to
    ``TransformGraph.default_base``) or ``topic`` (a pose topic, ``tf_read.POSE_TYPES``, in
    ``base_frame`` through /tf when given and different from its header frame). The time origin
    is ``read_log``'s (``robot`` and ``topics`` as there; ``time_origin``), or the track's first
    stamp when the log has neither a recorded origin nor joint states. ``window`` (s on that
    time base; None: the log's ``phases["estimation"]``, else the whole track) is the only part
    read: a gap in it is refused unless ``max_gap`` (s) accepts it, what lies outside does not
    matter.

    Returns (track, t0_ns, meta, notes): ``notes`` name the gaps ``max_gap`` accepted.

    Raises
    ------
    StaticTrack
        The tool cannot move in the base frame over the recording (one line saying why).
    BadInput
        As ``TransformGraph.chain`` and ``tf.stream_track``: frames, chains, a window without a
        pose, gaps and bad samples in the window.
    """
    if (frame is None) == (topic is None):
        raise InvalidParameter("frame", "give either frame (a /tf frame) or topic (a pose topic), not both or neither")
    if max_gap is not None and not max_gap > 0:
        raise InvalidParameter("max_gap", f"must be > 0 s, got {max_gap}")
    source = str(path)
    with open_log_container(path) as cont:
        t0, meta = time_origin(cont, source, detect_format(path), robot, topics)
        win = window if window is not None else phase_window(meta)
        if topic is not None:
            track, t0 = _topic_track(cont, source, topic, base_frame, t0, win, max_gap)
        else:
            graph = read_transforms(cont, source)
            base = base_frame or graph.default_base(str(frame))
            reason = graph.static_reason(base, str(frame))
            if reason is not None:
                raise StaticTrack(f"{source}: the /tf chain {frame_name(base)} -> {frame_name(frame)} is static: "
                                  f"{reason}; a grasp track needs the tool moving in the base frame "
                                  "(check the tool and base frames)")
            t0 = int(graph.timeline(base, str(frame))[0]) if t0 is None else t0
            track = graph.chain(base, str(frame), window=win, t0_ns=t0, max_gap=max_gap)
    return track, t0, meta, gap_notes(track.gaps, max_gap, t0)


def _topic_track(cont: Container, source: str, topic: str, base_frame: str | None, t0: int | None,
                 window: Window | None, max_gap: float | None) -> tuple[PoseTrack, int]:
    """The pose topic's track over the window (in ``base_frame`` through /tf when given), and the
    time origin (``t0``, else the topic's first stamp)."""
    edge = pose_edge(cont, source, topic)
    graph = None
    if base_frame is not None and frame_name(base_frame) != edge.parent:
        graph = read_transforms(cont, source)
    base_moves = graph is not None and graph.static_reason(str(base_frame), edge.parent) is None
    if len(edge.t_ns) == 1 or (edge.still and not base_moves):
        what = "holds one pose" if len(edge.t_ns) == 1 else f"never changes ({len(edge.t_ns)} equal poses)"
        raise StaticTrack(f"{source}: pose topic {edge.topic} is static: it {what}; a grasp track needs the "
                          "tool moving in the base frame (check the topic)")
    t0 = int(edge.t_ns[0]) if t0 is None else t0
    track = stream_track(edge, source, window=window, t0_ns=t0, max_gap=max_gap)
    if graph is not None:
        assert base_frame is not None
        track = compose(graph.chain(base_frame, track.parent, at_ns=track.t_ns, t0_ns=t0, max_gap=max_gap), track)
    return dataclasses.replace(track, source=source), t0


def time_origin(cont: Container, source: str, fmt: str, robot=None, topics: dict | None = None
                ) -> tuple[int | None, dict]:
    """``read_log``'s time origin (ns) and the log's metadata, read from the joint states and the
    recorded metadata only (``ORIGIN_SIGNALS``); None when the log has neither a recorded origin
    nor joint states."""
    from . import _profile
    from .columns import split_topics

    signal_topics, _ = split_topics(topics or {})
    mapping = {k: v for k, v in topic_map(signal_topics, robot.topics if robot else None).items()
               if k in ORIGIN_SIGNALS}
    raw = read_container(cont, source, fmt, mapping, robot=robot, profile=_profile(None, robot))
    return (raw.t0_ns if (raw.streams or raw.t0_ns) else None), raw.meta


def phase_window(meta: dict) -> Window | None:
    """The log's ``phases["estimation"]`` as a window, or None (absent or malformed: the door
    estimate reports a malformed one)."""
    phases = meta.get("phases")
    est = phases.get("estimation") if isinstance(phases, dict) else None
    try:
        return (float(est[0]), float(est[1])) if est is not None else None
    except (TypeError, ValueError, IndexError):
        return None


def open_log_container(path: str | Path) -> Container:
    """The open ``Container`` of a ROS log (a ``BadInput`` for CSV and JSON MCAP, which hold no
    transforms)."""
    fmt = detect_format(path)
    if fmt in ("csv", "mcap"):
        kind = "a CSV file" if fmt == "csv" else "a JSON MCAP file"
        raise BadInput(f"{path}: transforms are read from ROS logs (.bag, rosbag2, .db3, .mcap); this is {kind}")
    return open_container(Path(path), fmt)
