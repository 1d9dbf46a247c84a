"""Options and presentation shared by the subcommands."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import click

from ..io import read_log
from ..io.topics import parse_topic_options
from ..log import JointLog
from ..output import dumps, write_text
from ..progress import progress_bar
from ..robot import RobotModel, load_robot


def robot_option(default: str | None = None):
    help_ = "Robot: a built-in name (mrrtool robot list) or a robot TOML file"
    help_ += f" [default: {default}]." if default else " (gives the joint order)."
    return click.option("--robot", "robot_spec", default=default, metavar="NAME|FILE", help=help_)


def log_options(func):
    """--topic SIGNAL=TOPIC[:FIELD] (repeatable) and --sort."""

    @click.option("--topic", "topic_specs", multiple=True, metavar="SIGNAL=TOPIC[:FIELD]",
                  help="Read SIGNAL (q, dq, tau_s, tau_cmd, q_des, mode, base, wrench) from another topic/field (repeatable).")
    @click.option("--sort", is_flag=True, help="Sort decreasing and drop duplicate timestamps instead of refusing the log.")
    @functools.wraps(func)
    def wrapper(*args, topic_specs=(), sort=False, **kwargs):
        kwargs["log_reader"] = functools.partial(_read, topics=parse_topic_options(topic_specs), sort=sort)
        return func(*args, **kwargs)

    return wrapper


def _read(path: str, robot: RobotModel | None, topics: dict, sort: bool) -> JointLog:
    bar = progress_bar(f"reading {path}")
    try:
        log = read_log(path, robot=robot, topics=topics, sort=sort, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    report_notes(log)
    return log


def report_notes(log: JointLog) -> None:
    """Alignment and repair notes of a freshly read log, to stderr."""
    for note in log.meta.get("alignment", []):
        click.echo(f"mrrtool: {log.meta.get('source', 'log')}: {note}", err=True)
    for note in log.meta.get("reader_notes", []):
        click.echo(f"mrrtool: {log.meta.get('source', 'log')}: {note}", err=True)
    for note in log.meta.get("skipped", []):
        click.echo(f"mrrtool: warning: {log.meta.get('source', 'log')}: {note}", err=True)


def get_robot(spec: str | None, default: str | None = None) -> RobotModel | None:
    if spec is None and default is None:
        return None
    return load_robot(spec, default=default or "mrr-2link")


def emit_json(data: dict) -> None:
    click.echo(dumps(data))


def warn(message: str) -> None:
    click.echo(f"mrrtool: warning: {message}", err=True)


def info(message: str) -> None:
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
    if path == "-":
        sys.stdout.write(text)
    else:
        write_text(Path(path), text, inputs)
