"""``mrrtool convert IN OUT``."""

import click

from ..io import write_log
from ..output import refuse_overwrite_input
from ._base import Command
from ._common import info, log_options, optional_robot, robot_option
from ._types import InputFile, OutputFile


@click.command("convert", cls=Command)
@click.argument("src", type=InputFile(), metavar="IN")
@click.argument("dst", type=OutputFile(), metavar="OUT")
@robot_option()
@log_options
@click.option("--format", "fmt", default=None,
              help="Output format when OUT's extension does not tell (csv, ros1, ros2-mcap, ros2-db3).")
def command(src, dst, robot_spec, fmt, log_reader):
    """Convert a log between formats (CSV, .csv.gz, ROS1 .bag, ROS2 .mcap / .db3).

    Canonical signals, ground truth and recorded metadata survive any chain of conversions
    exactly. OUT may be '-' (CSV to stdout).

    \b
    Example:
      mrrtool convert run.bag run.mcap
      mrrtool convert --topic q=/arm/joint_states:position old.bag - > run.csv
    """
    from pathlib import Path

    if dst != "-":
        refuse_overwrite_input(Path(dst), (src,))
    log = log_reader(src, optional_robot(robot_spec))
    if dst == "-":
        import sys
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            path = write_log(log, Path(tmp) / "out.csv")
            sys.stdout.write(path.read_text())
        return 0
    write_log(log, dst, fmt, inputs=(src,))
    info(f"wrote {dst}: {log.n_samples} samples, {log.duration:.3f} s, joints {', '.join(log.joint_names)}, "
         f"signals {', '.join(log.signals)}")
    return 0
