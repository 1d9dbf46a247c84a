"""Options and presentation shared by the subcommands.

The readers, the robot model and the JSON writer are imported inside the functions that use
them, so that building a command's options (its ``--help``) loads no numpy.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import click

from ..errors import BadInput, InvalidParameter, MissingSignal, UsageError
from ..progress import progress_bar
from ._quiet import quiet
from ._types import RobotSpec

if TYPE_CHECKING:
    from ..log import JointLog
    from ..robot import RobotModel


def robot_option(default: str | None = None):
    help_ = "Robot: a built-in name (mrrtool robot list) or a robot TOML file"
    help_ += f" [default: {default}]." if default else " (gives the joint order)."
    return click.option("--robot", "robot_spec", type=RobotSpec(), default=default, metavar="NAME|FILE", help=help_)


def profile_option():
    return click.option("--profile", "profile", default=None, metavar="NAME|FILE",
                        help="Robot-stack profile placing the signals (mrrtool profile list) [default: the robot "
                             "file's profile].")


def log_options(func):
    """--topic [JOINT:]SIGNAL=TOPIC[:FIELD] (repeatable), --columns PATTERN:SIGNAL (repeatable),
    --profile and --sort."""

    @click.option("--topic", "topic_specs", multiple=True, metavar="[JOINT:]SIGNAL=TOPIC[:FIELD]",
                  help="Read SIGNAL (q, dq, tau_s, tau_cmd, q_des, mode, base, wrench) from another topic/field; "
                       "for a plain CSV, JOINT:SIGNAL=COLUMN reads joint JOINT's SIGNAL from a column (repeatable).")
    @click.option("--columns", "column_specs", multiple=True, metavar="PATTERN:SIGNAL",
                  help="For a plain CSV, read SIGNAL of every joint from the columns PATTERN matches: {i} the "
                       "joint's index (0- or 1-based), {joint} its name, e.g. 'actual_q_{i}:q' (repeatable).")
    @profile_option()
    @click.option("--sort", is_flag=True, help="Sort decreasing and drop duplicate timestamps instead of refusing the log.")
    @functools.wraps(func)
    def wrapper(*args, topic_specs=(), column_specs=(), profile=None, sort=False, **kwargs):
        kwargs["log_reader"] = functools.partial(_read, topics=parse_topic_options(topic_specs), sort=sort,
                                                 profile=profile, columns=tuple(column_specs))
        return func(*args, **kwargs)

    return wrapper


def parse_topic_options(values: tuple[str, ...] | list[str]) -> dict[str, str]:
    """``--topic`` values ``["q=/arm/js:position", "joint2:dq=vel2"]`` → ``{"q": "/arm/js:position",
    "joint2:dq": "vel2"}``; a signal (of a joint) given twice is a usage error."""
    out: dict[str, str] = {}
    for item in values:
        signal, sep, spec = item.partition("=")
        key, spec = signal.strip(), spec.strip()
        if not sep or not spec or not key:
            raise UsageError(f"--topic {item}: expected SIGNAL=TOPIC[:FIELD] (e.g. q=/joint_states:position) "
                             "or, for a plain CSV, JOINT:SIGNAL=COLUMN (e.g. joint2:dq=vel2)")
        if key in out:
            raise UsageError(f"--topic {item}: {key} is already mapped (--topic {key}={out[key]}); give it once")
        out[key] = spec
    return out


def _read(path: str, robot: RobotModel | None, topics: dict, sort: bool, profile: str | None = None,
          drop_incomplete_joints: bool = False, columns: tuple[str, ...] = (), digest: bool = False) -> JointLog:
    """The log at ``path``; ``digest``: the command will name it by its sha256 (``read_log``)."""
    from ..io import read_log

    bar = progress_bar(f"reading {path}", quiet=quiet())
    try:
        with flag_hints():
            log = read_log(path, robot=robot, topics=topics, profile=profile, sort=sort, progress=bar,
                           drop_incomplete_joints=drop_incomplete_joints, columns=columns, digest=digest)
    finally:
        if bar is not None:
            bar.close()
    report_notes(log)
    return log


@contextlib.contextmanager
def flag_hints() -> Iterator[None]:
    """Around a log read: the readers' parameter-naming errors reworded with the flag that fixes
    them (``topics`` → ``--topic``, ``columns`` → ``--columns``, ``robot`` → ``--robot``, ``sort`` → ``--sort``)."""
    from ..io.errors import AmbiguousTopic, JointOrderUnknown, TopicNotFound, UnsortedTimestamps

    try:
        yield
    except (InvalidParameter, TopicNotFound, JointOrderUnknown, UnsortedTimestamps, AmbiguousTopic) as err:
        raise _with_flag_hint(err) from None


def _with_flag_hint(err: InvalidParameter | BadInput) -> Exception:
    from ..io.errors import AmbiguousTopic, JointOrderUnknown, TopicNotFound, UnsortedTimestamps

    if isinstance(err, InvalidParameter) and err.parameter == "topics":
        return UsageError(f"--topic {err.problem}")
    if isinstance(err, InvalidParameter) and err.parameter == "columns":
        return UsageError(f"--columns {err.problem}")
    if isinstance(err, InvalidParameter) and err.parameter == "profile":
        return UsageError(f"--profile {err.problem}")
    if isinstance(err, AmbiguousTopic):
        flags = err.remedy(lambda m: " ".join(f"--topic {s}={t}" for s, t in m.items()))
        return MissingSignal(f"{err.detail}; {flags}", signals=err.signals)
    if isinstance(err, TopicNotFound):
        prefix = f"{err.where}: " if err.where else ""
        return MissingSignal(f"{prefix}--topic {err.signal}={err.spec}: {err.problem}", signals=err.signals)
    if isinstance(err, JointOrderUnknown):
        return BadInput(f"{err.detail}; pass --robot NAME|FILE to give the joint order")
    if isinstance(err, UnsortedTimestamps):
        return BadInput(f"{err.detail}; use --sort to sort and drop duplicates")
    return err


def report_notes(log: JointLog) -> None:
    """Alignment and repair notes of a freshly read log, to stderr."""
    for note in log.meta.get("alignment", []):
        click.echo(f"mrrtool: {log.meta.get('source', 'log')}: {note}", err=True)
    for note in log.meta.get("discovery", []):
        click.echo(f"mrrtool: {log.meta.get('source', 'log')}: {note}", err=True)
    for note in log.meta.get("reader_notes", []):
        click.echo(f"mrrtool: {log.meta.get('source', 'log')}: {note}", err=True)
    for note in log.meta.get("skipped", []):
        click.echo(f"mrrtool: warning: {log.meta.get('source', 'log')}: {note}", err=True)


def optional_robot(spec: str | None) -> RobotModel | None:
    """The robot of ``--robot`` when it was given, else None (the log or the analysis picks one)."""
    from ..robot import load_robot

    return load_robot(spec) if spec else None


def emit_json(data: dict) -> None:
    from ..output import dumps

    click.echo(dumps(data))


def warn(message: str) -> None:
    click.echo(f"mrrtool: warning: {message}", err=True)


def info(message: str) -> None:
    if not quiet():  # --quiet: no informational lines
        click.echo(f"mrrtool: {message}", err=True)


PLOT_FORMATS = (".png", ".svg", ".pdf")


def check_plot_path(ctx, param, value: str | None) -> str | None:
    """Click callback for ``--plot FILE``: refuse an unknown figure format before any work."""
    if value is not None and not value.lower().endswith(PLOT_FORMATS):
        raise click.BadParameter(f"{value!r}: the figure format comes from the extension; use one of "
                                 f"{', '.join(PLOT_FORMATS)}")
    return value


def write_plot(path: str | None, analysis: str, result, inputs: tuple = ()) -> None:
    """With ``--plot PATH``: draw ``result`` with the figure of the registry's ``analysis``
    (:mod:`mrrtool.analyses`) and save it atomically. matplotlib is imported only when a plot
    is asked for."""
    if not path:
        return
    from .. import analyses
    from ..plots import save_figure

    save_figure(analyses.get(analysis).draw(result), path, inputs=inputs)
    info(f"wrote {path}")


def write_output(path: str, text: str, inputs: tuple = ()) -> None:
    """Text to a file (atomically) or to stdout for ``-``."""
    from ..output import write_text

    if path == "-":
        sys.stdout.write(text)
    else:
        write_text(Path(path), text, inputs)
