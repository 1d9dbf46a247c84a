"""Log input/output: every supported format into and out of a JointLog.

``read_log`` sniffs the format (``detect.py``), maps topics to signals (``topics.py``), reads
the streams (``csvlog.py``, ``rosbag.py``, ``mcap_json.py``) and aligns them (``align.py``).
``write_log`` picks the writer from the extension (``.csv``, ``.bag``, ``.mcap``, ``.db3``) and
writes atomically. Recorded metadata (scenario, phases, scalar truth) survives every format.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import BadInput
from ..log import JointLog
from ..output import atomic_path
from ..robot import RobotModel
from .align import RawLog, Stream, build_log
from .detect import detect_format, write_format
from .topics import topic_map

# meta keys a reader fills in; everything else in meta was recorded and is written back
READER_KEYS = ("source", "format", "topics", "topics_present", "alignment", "time_base",
               "topics_used", "skipped", "message_counts", "reader_notes")


def read_raw(
    path: str | Path, robot: RobotModel | None = None, topics: dict[str, str] | None = None,
    progress=None,
) -> RawLog:
    """The streams of a log as found in the file, before alignment (see ``read_log``).

    ``progress``: optional ``callback(messages_done, messages_total)`` for bag/MCAP reads
    (``mrrtool.progress.progress_bar`` draws one on a terminal).
    """
    fmt = detect_format(path)
    mapping = topic_map({**(robot.topics if robot else {}), **(topics or {})})
    if fmt == "csv":
        from .csvlog import read_csv

        return read_csv(path, mapping)
    if fmt == "mcap":
        from .mcap_json import read_mcap_json

        return read_mcap_json(Path(path), mapping, robot, progress=progress)
    from .rosbag import read_ros

    return read_ros(Path(path), fmt, mapping, robot, progress=progress)


def read_log(
    path: str | Path,
    robot: RobotModel | None = None,
    topics: dict[str, str] | None = None,
    sort: bool = False,
    progress=None,
) -> JointLog:
    """Read any supported log into a JointLog.

    Parameters
    ----------
    path : CSV file (or ``-`` for stdin), ROS1 ``.bag``, ROS2 bag folder, bare ``.db3`` or
        ``.mcap`` (ROS2), or a non-ROS MCAP with JSON messages.
    robot : optional robot model; gives the joint order (and the order of Float64MultiArray
        commands) and its ``[topics]`` table.
    topics : ``{signal: "TOPIC[:FIELD]"}`` overrides (win over the robot's table).
    sort : repair decreasing or duplicate timestamps instead of refusing them.
    progress : optional ``callback(done, total)`` called while a bag/MCAP is read.
    """
    raw = read_raw(path, robot, topics, progress=progress)
    return build_log(raw, joint_order=robot.joint_names if robot else None, sort=sort)


def write_log(log: JointLog, path: str | Path, fmt: str | None = None, inputs: tuple = ()) -> Path:
    """Write ``log`` to ``path`` (format from the extension or ``fmt``), atomically.

    ``inputs`` are paths the output must not overwrite.
    """
    kind = write_format(path, fmt)
    meta = persisted_meta(log)
    with atomic_path(path, inputs) as tmp:
        try:
            if kind == "csv":
                from .csvlog import write_csv

                write_csv(log, tmp, meta, compress=str(path).lower().endswith(".gz"))
            else:
                from .rosbag import write_ros

                write_ros(log, tmp, kind, meta)
        except BadInput as err:  # name the output, not its temporary file
            raise type(err)(str(err).replace(str(tmp), str(path))) from None
    return Path(path)


def persisted_meta(log: JointLog) -> dict:
    """The part of ``log.meta`` that was recorded (not filled in by a reader)."""
    return {k: v for k, v in log.meta.items() if k not in READER_KEYS}


__all__ = ["READER_KEYS", "read_log", "read_raw", "write_log", "detect_format", "RawLog", "Stream", "build_log"]
