"""A tool's pose track from a ROS log file: the ``/tf`` chain to a frame, or a pose topic.

``read_grasp_track`` opens the log (``open_log_container``), reads the track through
``tf_read.py`` and puts it on ``read_log``'s time origin.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import BadInput, InvalidParameter
from . import read_raw
from .container import Container
from .detect import detect_format
from .ros_read import open_container
from .tf import PoseTrack, compose, frame_name
from .tf_read import pose_stream, read_transforms


def read_grasp_track(path: str | Path, *, frame: str | None = None, base_frame: str | None = None,
                     topic: str | None = None, robot=None, topics: dict | None = None
                     ) -> tuple[PoseTrack, int, dict]:
    """The pose of a tool in a base frame from a ROS log, with the log's time origin and meta.

    Either ``frame`` (the /tf chain ``base_frame`` -> ``frame``; ``base_frame`` defaults to
    ``TransformGraph.default_base``) or ``topic`` (a PoseStamped / TransformStamped stream, in
    ``base_frame`` through /tf when given and different from its header frame). The time origin
    is ``read_log``'s (``robot`` and ``topics`` as there), or the track's first stamp when the
    log has no signal ``read_log`` reads. Returns (track, t0_ns, meta).
    """
    if (frame is None) == (topic is None):
        raise InvalidParameter("frame", "give either frame (a /tf frame) or topic (a pose topic), not both or neither")
    source = str(path)
    with open_log_container(path) as cont:
        if topic is not None:
            track = pose_stream(cont, source, topic)
            if base_frame is not None and frame_name(base_frame) != track.parent:
                track = compose(read_transforms(cont, source).chain(base_frame, track.parent), track)
        else:
            graph = read_transforms(cont, source)
            track = graph.chain(base_frame or graph.default_base(str(frame)), str(frame))
    raw = read_raw(path, robot, topics)
    t0 = raw.t0_ns if (raw.streams or raw.t0_ns) else int(track.t_ns[0])
    return track, int(t0), raw.meta


def open_log_container(path: str | Path) -> Container:
    """The open ``Container`` of a ROS log (a ``BadInput`` for CSV and JSON MCAP, which hold no
    transforms)."""
    fmt = detect_format(path)
    if fmt in ("csv", "mcap"):
        kind = "a CSV file" if fmt == "csv" else "a JSON MCAP file"
        raise BadInput(f"{path}: transforms are read from ROS logs (.bag, rosbag2, .db3, .mcap); this is {kind}")
    return open_container(Path(path), fmt)
