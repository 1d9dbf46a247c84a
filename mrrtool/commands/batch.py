"""``mrrtool batch COMMAND LOGS... [--jobs N]``: one analysis over many logs, JSON lines out."""

from __future__ import annotations

import contextlib
import json
import shlex
import sys

import click

from ..batch import default_jobs, make_tasks, run_batch, worst_exit_code
from ..errors import UsageError
from ..output import to_jsonable
from ._common import info


@click.command("batch")
@click.argument("subcommand", metavar="COMMAND")
@click.argument("logs", nargs=-1, metavar="LOGS...")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: the CPU count].")
@click.option("--args", "extra", default="", metavar="'OPTIONS'",
              help="Options passed to every COMMAND run, as one quoted string (--json is added).")
@click.option("--from", "from_file", type=click.File("r"), default=None, metavar="FILE",
              help="Read more log paths from FILE, one per line ('-' for stdin; # comments).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="local: a process pool on this machine. dask: a dask.distributed cluster "
                   "(needs --scheduler; NOT available in this version, see below).")
@click.option("--scheduler", default=None, metavar="ADDR", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786.")
def command(subcommand, logs, jobs, extra, from_file, executor, scheduler):
    """Run COMMAND with --json on each of LOGS; one JSON line per log on stdout.

    Each line is {"log", "sha256", "exit_code", "result" | "error", "messages", "seconds"},
    in the order the logs were given. A failing log is reported and the rest still run.
    The exit code is the worst (largest) of the logs' exit codes. A progress bar is shown
    on stderr when it is a terminal.

    \b
    Examples:
      mrrtool batch inspect nightly/*.mcap --jobs 4 > inspect.jsonl
      mrrtool batch detect-faults runs/*.bag --args "--robot mrr-2link --threshold cusum"
      find /data -name '*.bag' | mrrtool batch detect-faults --from -

    \b
    On a Dask cluster (planned): `--executor dask --scheduler tcp://HOST:8786` would send the
    same per-log task (mrrtool.batch.run_task) to the cluster's workers instead of local
    processes; each worker needs mrrtool installed and the logs on a shared path. dask is not
    a dependency of this version, so --executor dask exits with code 2 and says so.
    """
    if executor == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError(
                "--executor dask needs dask.distributed, which is not installed "
                "(pip install 'dask[distributed]'); use the default --executor local"
            ) from None
        raise UsageError("--executor dask is documented but not implemented in this version; "
                         "use the default --executor local")
    if scheduler is not None:
        raise UsageError("--scheduler is only used with --executor dask")
    paths = list(logs)
    if from_file is not None:
        paths += [ln.strip() for ln in from_file if ln.strip() and not ln.lstrip().startswith("#")]
    try:
        args = shlex.split(extra)
    except ValueError as err:
        raise UsageError(f"--args {extra!r}: {err}") from None
    tasks = make_tasks(subcommand, paths, args)
    jobs = jobs or default_jobs()
    info(f"batch: {subcommand} over {len(tasks)} logs with {min(jobs, len(tasks))} workers")

    records = []
    with contextlib.ExitStack() as stack:
        on_done = None
        if sys.stderr.isatty():  # progress only on a terminal
            bar = stack.enter_context(click.progressbar(length=len(tasks), label="mrrtool batch", file=sys.stderr))
            on_done = lambda record: bar.update(1)  # noqa: E731
        for record in run_batch(tasks, jobs, on_done=on_done):
            records.append(record)
            click.echo(_line(record))
    failed = [r for r in records if not r.ok]
    for r in failed:
        info(f"batch: {r.log}: exit {r.exit_code}: {r.error}")
    worst = worst_exit_code(r.exit_code for r in records)
    info(f"batch: {len(records) - len(failed)} ok, {len(failed)} failed; exit code {worst}")
    return worst


def _line(record) -> str:
    return json.dumps(to_jsonable(record.to_dict()), separators=(",", ":"))
