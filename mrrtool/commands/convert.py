"""``mrrtool convert IN OUT``."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path

import click

from ..errors import BadInput, InvalidParameter, UsageError
from ._base import Command
from ._common import flag_hints, info, log_options, optional_robot, robot_option
from ._types import InputFile, OutputFile

ROS_FORMATS = ("ros1", "ros2-mcap", "ros2-db3", "ros2-dir")
ROS_OUTPUTS = ("ros1", "ros2-mcap", "ros2-db3")
#: ``--compression auto`` where it is not the writers' default: a converted bag is a recording kept
#: (lz4 chunks), where the bags mrrtool makes are written uncompressed (their fast path)
AUTO_COMPRESSION = {"ros1": "lz4"}
ENCODING = {"ros1": "ROS1", "ros2-mcap": "CDR", "ros2-db3": "CDR", "ros2-dir": "CDR"}


@click.command("convert", cls=Command)
@click.argument("src", type=InputFile(), metavar="IN")
@click.argument("dst", type=OutputFile(), metavar="OUT")
@robot_option()
@log_options
@click.option("--format", "fmt", default=None,
              help="Output format when OUT's extension does not tell (csv, ros1, ros2-mcap, ros2-db3, tum).")
@click.option("--add-signals", is_flag=True,
              help="ROS to ROS: also write the signals mrrtool reads, on its own topics (/joint_states, /odom, "
                   "/mrrtool/meta, ...) beside the recorded ones; refused when a recorded topic has such a name.")
@click.option("--only-signals", is_flag=True,
              help="ROS to ROS: write only the signals mrrtool reads, on its own topics, instead of the "
                   "recorded topics.")
@click.option("--compression", type=click.Choice(["auto", "none", "lz4", "bz2", "zstd"]), default="auto",
              show_default=True,
              help="Chunk compression of a ROS output: auto is zstd in .mcap, lz4 in .bag; "
                   "a .db3 is never compressed, a CSV by its .gz extension.")
def command(src, dst, robot_spec, fmt, add_signals, only_signals, compression, log_reader):
    """Convert a log between formats (CSV, .csv.gz, ROS1 .bag, ROS2 .mcap / .db3, TUM .tum).

    Between ROS formats (.bag, .mcap, .db3, a rosbag2 folder in) the conversion is lossless:
    every recorded topic keeps its name, type, message count, log times and message content
    (the bytes themselves within ROS1 or within ROS2, re-serialized field for field between
    them; ROS2 headers have no seq), whether or not mrrtool reads a signal from it. mrrtool's
    own signal topics are added only with --add-signals. To CSV the signals mrrtool reads are
    written; what a CSV cannot hold is named on stderr. OUT may be '-' (CSV to stdout, without
    the metadata sidecar). A .tum OUT holds the base's poses as recorded (timestamp x y z qx qy
    qz qw, for evo) from its pose topic or /tf chain.

    \b
    Example:
      mrrtool convert run.bag run.mcap
      mrrtool convert --add-signals --topic base=/husky_velocity_controller/odom run.bag run.mcap
      mrrtool convert --topic base=/odometry/filtered run.bag base.tum && evo_traj tum base.tum --plot
      mrrtool convert --topic q=/arm/joint_states:position old.bag - > run.csv
    """
    from ..io import write_log  # numpy: not at --help
    from ..io.detect import write_format
    from ..output import refuse_overwrite_input

    tum = fmt == "tum" or (fmt is None and str(dst).lower().endswith(".tum"))
    kind = "tum" if tum else write_format(dst, fmt)
    if dst != "-":
        refuse_overwrite_input(Path(dst), (src,))
    if add_signals and only_signals:
        raise UsageError("--add-signals and --only-signals exclude each other: add the signals beside the recorded "
                         "topics, or write the signals only")
    if add_signals and kind not in ROS_OUTPUTS:
        raise UsageError(f"--add-signals adds topics to a ROS output (.bag, .mcap, .db3); OUT is {kind}")
    chosen = _compression(compression, kind)
    with _input(src, need_file=tum or (kind in ROS_OUTPUTS and not only_signals)) as (path, name):
        src_fmt = _source_format(path)
        if tum:
            return _write_tum(path, name, src_fmt, dst, robot_spec, log_reader)
        if src_fmt in ROS_FORMATS and kind in ROS_OUTPUTS and not only_signals:
            return _copy(path, name, src_fmt, dst, kind, chosen, add_signals, robot_spec, log_reader)
        log = log_reader(path, optional_robot(robot_spec))
        if dst == "-":
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                out = write_log(log, Path(tmp) / "out.csv")
                sys.stdout.write(out.read_text())
        else:
            write_log(log, dst, kind, inputs=(src,), compression=chosen)
            info(_summary(log, dst, chosen))
        _not_written(log.meta, name, "the CSV" if kind == "csv" else "the output")
    return 0


@contextlib.contextmanager
def _input(src: str, need_file: bool) -> Iterator[tuple[str, str]]:
    """(path to read, name for messages) of IN. With ``need_file`` (a copy or a trajectory: the
    file is opened as a container) a ROS log on stdin is spooled to a temporary file; anything
    else on stdin stays ``-`` for the log reader."""
    if src != "-":
        yield src, src
        return
    import io
    import tempfile

    from ..io import STDIN_BINARY

    data = sys.stdin.buffer.read()
    suffix = next((sfx for magic, sfx in STDIN_BINARY.items() if data.startswith(magic)), None)
    if suffix is None or not need_file:
        saved = sys.stdin
        sys.stdin = io.TextIOWrapper(io.BytesIO(data))  # the log reader reads it from there
        try:
            yield "-", "-"
        finally:
            sys.stdin = saved
        return
    with tempfile.TemporaryDirectory() as folder:
        spooled = Path(folder) / f"stdin{suffix}"
        spooled.write_bytes(data)
        try:
            yield str(spooled), "stdin"
        except BadInput as err:
            raise type(err)(str(err).replace(str(spooled), "stdin")) from None


def _source_format(path: str) -> str:
    from ..io.detect import detect_format

    return "csv" if path == "-" else detect_format(path)


def _compression(choice: str, kind: str) -> str:
    """The chunk compression to write ``kind`` with; a choice the writer lacks is a usage error."""
    from ..io.writers import COMPRESSIONS, DEFAULT_COMPRESSION

    if kind not in COMPRESSIONS:
        if choice not in ("auto", "none"):
            raise UsageError(f"--compression {choice}: a {kind} output has no chunk compression "
                             "(a CSV is gzipped by its .gz extension)")
        return "none"
    if choice == "auto":
        return AUTO_COMPRESSION.get(kind, DEFAULT_COMPRESSION[kind])
    if choice not in COMPRESSIONS[kind]:
        raise UsageError(f"--compression {choice} is not available for {kind}; choose one of "
                         f"auto, {', '.join(COMPRESSIONS[kind])}")
    return choice


def _copy(path: str, name: str, src_fmt: str, dst: str, kind: str, compression: str, add_signals: bool,
          robot_spec, log_reader) -> int:
    """ROS to ROS: every recorded topic, and with ``add_signals`` mrrtool's signal topics beside them."""
    from ..io import persisted_meta
    from ..io.passthrough import added_signals, open_copy
    from ..io.writers import signal_topics, write_copy
    from ..output import atomic_path

    reading = _reading_options(robot_spec, log_reader)
    if reading and not add_signals:
        info(f"note: {', '.join(reading)} {'chooses' if len(reading) == 1 else 'choose'} how signals are read; "
             "a ROS-to-ROS convert copies the recorded topics as they are (--add-signals also writes the signals read)")
    with open_copy(path, src_fmt) as source:
        log, add, meta = None, None, None
        if add_signals:
            log = log_reader(path, optional_robot(robot_spec))
            plan = added_signals(signal_topics(log), log.meta.get("topics_used", {}), list(source.topics()))
            if plan.taken:
                raise UsageError(f"--add-signals: {', '.join(plan.taken)} is a recorded topic of {name}; mrrtool "
                                 "does not replace or rename recorded topics (without --add-signals they are copied "
                                 "as they are)")
            for topic, signals in plan.recorded.items():
                info(f"note: {name}: {topic} already holds {', '.join(signals)} as mrrtool reads them; not added again")
            add, meta = plan.topics, persisted_meta(log)
        with atomic_path(dst, (path,)) as tmp:
            try:
                result = write_copy(source, tmp, kind, compression, log=log, persisted_meta=meta, add=add)
            except BadInput as err:
                raise type(err)(str(err).replace(str(tmp), str(dst))) from None
            except InvalidParameter as err:  # a signal topic a recorded topic holds: checked above
                raise UsageError(f"--add-signals: {err.problem}") from None
    how = ("bytes as recorded" if not result.converted else
           f"{ENCODING[src_fmt]} re-serialized as {ENCODING[kind]}, field for field")
    added = f"; added {', '.join(result.added)}" if result.added else ""
    packed = "" if compression == "none" else f", {compression} chunks"
    recorded = len(result.topics) - len(result.added)
    info(f"wrote {dst}: {result.messages} messages, every recorded topic ({recorded}) with its "
         f"messages ({how}){added}{packed}")
    for note in result.notes:
        info(f"note: {name}: {note}")
    return 0


def _reading_options(robot_spec, log_reader) -> list[str]:
    """The reading options given (they matter only where signals are read)."""
    given = ["--robot"] if robot_spec else []
    keywords = getattr(log_reader, "keywords", {})
    given += ["--topic"] if keywords.get("topics") else []
    given += ["--columns"] if keywords.get("columns") else []
    given += ["--profile"] if keywords.get("profile") else []
    given += ["--sort"] if keywords.get("sort") else []
    return given


def _summary(log, dst, compression: str) -> str:
    joints = f"joints {', '.join(log.joint_names)}" if log.joint_names else "no joints"
    signals = [*log.signals, *(s for s in ("base", "wrench") if getattr(log, s) is not None)]
    if log.truth_series:
        signals.append("truth")
    packed = "" if compression == "none" else f", {compression} chunks"
    return (f"wrote {dst}: {log.n_samples} samples, {log.duration:.3f} s, {joints}, "
            f"signals {', '.join(signals) or 'none'}{packed}")


#: what the signals keep of a topic of each type they are read from (all of it when not listed)
PARTS = {"nav_msgs/msg/Odometry": "x, y and yaw of the pose only",
         "geometry_msgs/msg/PoseStamped": "x, y and yaw only",
         "geometry_msgs/msg/PoseWithCovarianceStamped": "x, y and yaw of the pose only",
         "geometry_msgs/msg/TransformStamped": "x, y and yaw only",
         "tf2_msgs/msg/TFMessage": "one chain's x, y and yaw only", "tf/msg/tfMessage": "one chain's x, y and yaw only",
         "trajectory_msgs/msg/JointTrajectory": "the first point's positions only",
         "control_msgs/msg/JointTrajectoryControllerState": "one point's positions only",
         "control_msgs/msg/DynamicJointState": "the interfaces read only"}


def _not_written(meta: dict, name: str, where: str) -> None:
    """One note naming the topics of a ROS log (or JSON MCAP) the output does not hold."""
    if meta.get("format") not in (*ROS_FORMATS, "mcap"):
        return
    read = {w.rpartition(":")[0] for w in meta.get("topics_used", {}).values()}
    chains = {w.rpartition(":")[0]: w.rpartition(":")[2] for s, w in meta.get("topics_used", {}).items() if ">" in w}
    gone, part = [], []
    for t in meta.get("topics", []):
        topic, msgtype, count = t["topic"], t.get("type", "?"), t.get("count", 0)
        if topic not in read:
            gone.append(f"{topic} ({msgtype}, {count} messages)")
        elif msgtype in PARTS:
            what = PARTS[msgtype]
            if topic in chains:
                what = f"the chain {chains[topic].replace('>', ' -> ')}: x, y and yaw only"
            part.append(f"{topic} ({msgtype}: {what})")
    if not gone and not part:
        return
    line = f"note: {name}: not in {where}: {', '.join(gone)}" if gone else f"note: {name}:"
    if part:
        line += f"{';' if gone else ''} in part: {', '.join(part)}"
    info(line)


def _write_tum(path: str, name: str, src_fmt: str, dst: str, robot_spec, log_reader) -> int:
    """The base's poses as a TUM trajectory (``io/pose_source.py``, ``io/tum.py``): the recorded
    poses of a ROS log, the planar base (z = 0) of any other."""
    from ..output import write_text

    if src_fmt in ROS_FORMATS:
        text, count, span, lost = _tum_from_poses(path, name, src_fmt, robot_spec, log_reader)
    else:
        text, count, span, lost = _tum_from_log(path, name, robot_spec, log_reader)
    if dst == "-":
        click.echo(text, nl=False)
    else:
        write_text(dst, text, inputs=(path,))
        info(f"wrote {dst}: {count} poses, {span:.3f} s (TUM: timestamp x y z qx qy qz qw)")
    if lost:
        info(f"note: {name}: not in the TUM file: {lost}")
    return 0


def _tum_from_poses(path: str, name: str, src_fmt: str, robot_spec, log_reader):
    from ..io.pose_source import NOT_IN_POSE, read_pose_series
    from ..io.ros_read import open_container
    from ..io.tum import tum_pose_text

    keywords = getattr(log_reader, "keywords", {})
    with flag_hints(), open_container(Path(path), src_fmt) as cont:
        poses = read_pose_series(cont, name, keywords.get("topics"), optional_robot(robot_spec),
                                 keywords.get("profile"))
        others = [f"{t.name} ({t.msgtype}, {t.count} messages)" for t in sorted(cont.topics.values(), key=lambda t: t.name)
                  if t.name != poses.topic]
    for note in poses.notes:
        info(f"{name}: {note}")
    frames = f" ({poses.frames})" if poses.frames else ""
    info(f"{name}: base poses from {poses.topic}{frames}, {poses.msgtype}: x, y, z and orientation as recorded")
    part = NOT_IN_POSE.get(poses.msgtype)
    lost = ", ".join([*([f"the {part} of {poses.topic}"] if part else []), *others])
    span = (poses.t_ns[-1] - poses.t_ns[0]) / 1e9 if poses.t_ns.size else 0.0
    return tum_pose_text(poses.t_ns, poses.xyz, poses.quat), int(poses.t_ns.size), span, lost


def _tum_from_log(path: str, name: str, robot_spec, log_reader):
    import numpy as np

    from ..io.tum import tum_text

    log = log_reader(path, optional_robot(robot_spec))
    log.require("base", what="a TUM trajectory (the base pose)")
    x, y, yaw = np.asarray(log.base).T
    lost = "z, roll and pitch (the base of a CSV log is planar: x, y, yaw; written with z = 0)"
    return tum_text(log.t0_ns, log.t, x, y, yaw), log.n_samples, log.duration, lost
