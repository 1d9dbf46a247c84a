"""``mrrtool convert IN OUT``."""

import click

from ..errors import UsageError
from ..io import write_log
from ..output import refuse_overwrite_input
from ._base import Command
from ._common import info, log_options, optional_robot, robot_option
from ._types import InputFile, OutputFile

ROS_FORMATS = ("ros1", "ros2-mcap", "ros2-db3", "ros2-dir")
#: ``--compression auto``: the chunk compression each output format gets
AUTO_COMPRESSION = {"ros1": "lz4", "ros2-mcap": "zstd", "ros2-db3": "none"}


@click.command("convert", cls=Command)
@click.argument("src", type=InputFile(), metavar="IN")
@click.argument("dst", type=OutputFile(), metavar="OUT")
@robot_option()
@log_options
@click.option("--format", "fmt", default=None,
              help="Output format when OUT's extension does not tell (csv, ros1, ros2-mcap, ros2-db3, tum).")
@click.option("--only-signals", is_flag=True,
              help="Write only the signals mrrtool reads; by default a ROS-to-ROS conversion also copies "
                   "every other topic unchanged.")
@click.option("--compression", type=click.Choice(["auto", "none", "lz4", "bz2", "zstd"]), default="auto",
              show_default=True,
              help="Chunk compression of a ROS output: auto is zstd in .mcap, lz4 in .bag; "
                   "a .db3 is never compressed, a CSV by its .gz extension.")
def command(src, dst, robot_spec, fmt, only_signals, compression, log_reader):
    """Convert a log between formats (CSV, .csv.gz, ROS1 .bag, ROS2 .mcap / .db3, TUM .tum).

    The signals mrrtool reads go to its own topics (docs/cli.md, "Logs in brief") and survive
    any chain of conversions exactly; between ROS formats every other topic is copied unchanged
    (--only-signals: not). Renamed, resampled and dropped topics are listed on stderr. OUT may be
    '-' (CSV to stdout, without the metadata sidecar: start time, scalar truth and
    recorded metadata stay behind). A .tum OUT holds the base pose only
    (timestamp x y z qx qy qz qw, for evo).

    \b
    Example:
      mrrtool convert run.bag run.mcap
      mrrtool convert --topic base=/odometry/filtered run.bag base.tum && evo_traj tum base.tum --plot
      mrrtool convert --topic q=/arm/joint_states:position old.bag - > run.csv
    """
    from pathlib import Path

    from ..io.detect import detect_format, write_format

    tum = fmt == "tum" or (fmt is None and str(dst).lower().endswith(".tum"))
    kind = "tum" if tum else write_format(dst, fmt)
    if dst != "-":
        refuse_overwrite_input(Path(dst), (src,))
    chosen = _compression(compression, kind)
    log = log_reader(src, optional_robot(robot_spec))
    if tum:
        return _write_tum(log, src, dst)
    if dst == "-":
        import sys
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            path = write_log(log, Path(tmp) / "out.csv")
            sys.stdout.write(path.read_text())
        return 0
    src_fmt = "csv" if src == "-" else detect_format(src)
    passthrough, renamed = None, list[str]()
    if src_fmt in ROS_FORMATS and kind != "csv":
        from ..io.passthrough import plan_passthrough

        passthrough, renamed = plan_passthrough(log.meta, src, src_fmt)
        if only_signals or not passthrough.topics:
            passthrough = None
    write_log(log, dst, kind, inputs=(src,), compression=chosen, passthrough=passthrough)
    info(_summary(log, dst, chosen))
    _report(log, kind, renamed, passthrough, "--only-signals" if only_signals else
            "a log on stdin cannot be read again to copy them" if src == "-" else None)
    return 0


def _compression(choice: str, kind: str) -> str:
    """The chunk compression to write ``kind`` with; a choice the writer lacks is a usage error."""
    from ..io.writers import COMPRESSIONS

    if kind not in COMPRESSIONS:
        if choice not in ("auto", "none"):
            raise UsageError(f"--compression {choice}: a {kind} output has no chunk compression "
                             "(a CSV is gzipped by its .gz extension)")
        return "none"
    if choice == "auto":
        return AUTO_COMPRESSION[kind]
    if choice not in COMPRESSIONS[kind]:
        raise UsageError(f"--compression {choice} is not available for {kind}; choose one of "
                         f"auto, {', '.join(COMPRESSIONS[kind])}")
    return choice


def _summary(log, dst, compression: str) -> str:
    joints = f"joints {', '.join(log.joint_names)}" if log.joint_names else "no joints"
    signals = [*log.signals, *(s for s in ("base", "wrench") if getattr(log, s) is not None)]
    if log.truth_series:
        signals.append("truth")
    packed = "" if compression == "none" else f", {compression} chunks"
    return (f"wrote {dst}: {log.n_samples} samples, {log.duration:.3f} s, {joints}, "
            f"signals {', '.join(signals) or 'none'}{packed}")


def _report(log, kind: str, renamed: list[str], passthrough, reason: str | None) -> None:
    """What the output holds beyond (or instead of) the input's topics, on stderr."""
    for line in renamed:
        info(f"renamed {line}")
    read = {w.rsplit(':', 1)[0] for w in log.meta.get("topics_used", {}).values()}
    others = [t for t in log.meta.get("topics_present", []) if t not in read]
    if passthrough is not None:
        for topic, (count, size) in passthrough.copied.items():
            info(f"copied {topic}: {count} messages, {size} bytes")
        for reason in passthrough.dropped:
            info(f"dropped {reason}")
    elif others and log.meta.get("format") in ROS_FORMATS:
        why = reason or f"a {kind} output holds only the signals"
        info(f"dropped {len(others)} topic(s) ({why}): {', '.join(others)}")


def _write_tum(log, src: str, dst: str) -> int:
    """The base pose as a TUM trajectory (``io/tum.py``)."""
    import numpy as np

    from ..io.tum import tum_text
    from ..output import write_text

    log.require("base", what="a TUM trajectory (the base pose)")
    x, y, yaw = np.asarray(log.base).T
    text = tum_text(log.t0_ns, log.t, x, y, yaw)
    if dst == "-":
        click.echo(text, nl=False)
    else:
        write_text(dst, text, inputs=(src,))
        info(f"wrote {dst}: {log.n_samples} base poses, {log.duration:.3f} s (TUM: timestamp x y z qx qy qz qw)")
    return 0
