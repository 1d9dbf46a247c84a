"""``mrrtool batch ANALYSIS LOGS... [--jobs N]``: one analysis over many logs, JSON lines out."""

from __future__ import annotations

import contextlib
import importlib
import json
import shlex
from typing import Any

import click

from .. import analyses
from ..batch import DEFAULT_TIMEOUT, SINGLE_FILE, default_jobs, make_tasks, run_batch, worst_exit_code
from ..ci import LogOutcome
from ..errors import UsageError
from ..progress import progress_bar
from ..validate import DAY_S
from ._base import Command
from ._ci import ci_options, ci_results
from ._common import info, parse_topic_options, profile_option, robot_option
from ._options import library_options, values_of
from ._quiet import quiet
from ._types import COUNT, Finite


@click.command("batch", cls=Command, flags={"analysis": "subcommand"})
@click.argument("subcommand", metavar="COMMAND")
@click.argument("logs", nargs=-1, metavar="LOGS...")
@click.option("-j", "--jobs", type=COUNT, default=None,
              help="Worker processes [default: the CPU count].")
@click.option("--args", "extra", default="", metavar="'OPTIONS'",
              help="Options for every run, as one quoted string: the options of `mrrtool COMMAND` itself "
                   "(e.g. --threshold cusum --cusum-h 30, --method lsq, --robot mrr-2link, --fail-on-fault); "
                   "per-run outputs (--plot, -o, ...) are refused.")
@click.option("--from", "from_file", type=click.File("r"), default=None, metavar="FILE",
              help="Read more log paths from FILE, one per line ('-' for stdin; # comments).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="local: a process pool on this machine. dask: the workers of a dask.distributed "
                   "cluster (needs --scheduler and, in the checkout, pip install '.[dask]').")
@click.option("--scheduler", default=None, metavar="ADDR", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786.")
@click.option("--timeout", type=Finite(0, DAY_S, min_open=True), default=DEFAULT_TIMEOUT, show_default=True, metavar="S",
              help="Seconds one log may take; past it the log gets an error record (exit 74) and the rest go on.")
@click.option("--wait-workers", type=Finite(0, DAY_S, min_open=True), default=10.0, show_default=True, metavar="S",
              help="With --executor dask: seconds to wait for the scheduler to have a worker; none by then is exit 2.")
@click.option("--fail-on-fault", is_flag=True,
              help="A log with a finding (detect-faults: an alarm) has exit code 1, and so has the batch.")
@ci_options
def command(subcommand, logs, jobs, extra, from_file, executor, scheduler, timeout, wait_workers, fail_on_fault,
            junit_out, annotate):
    """Run the analysis COMMAND on each of LOGS; one JSON line per log on stdout.

    COMMAND is one of: {analyses}. Each log runs the analysis' library function in a worker
    process; each line is {{"log", "sha256", "exit_code", "result" | "error", "messages", "seconds"}},
    with "result" the document `mrrtool COMMAND LOG --json` prints, in the order the logs were
    given. A failing log is reported and the rest still run. The exit code is the worst (largest)
    of the logs' exit codes. Progress on stderr: a bar on a terminal, else a line every 30 s.

    \b
    Examples:
      mrrtool batch inspect nightly/*.mcap --jobs 4 > inspect.jsonl
      mrrtool batch detect-faults runs/*.bag --args "--robot mrr-2link --threshold cusum"
      find /data -name '*.bag' | mrrtool batch detect-faults --from -

    \b
    On a Dask cluster: in the mrrtool checkout, `.venv/bin/pip install '.[dask]'` here and on
    every worker (mrrtool is installed from its source, not an index), put the logs on
    a path all workers see, start `dask scheduler` and `dask worker tcp://HOST:8786` on the
    machines, then `mrrtool batch detect-faults /shared/*.mcap --executor dask --scheduler
    tcp://HOST:8786`. Each log is the same task (mrrtool.batch.run_task) as with the local pool;
    the output and exit code are the same. A scheduler without workers is refused before any
    log is sent (exit 2); lost workers, and logs past --timeout, end with an error record
    (exit 74) while the records already printed stay.
    """
    from ..report import plain  # numpy: not at --help

    if (executor == "dask") != (scheduler is not None):
        raise UsageError("--executor dask and --scheduler ADDR go together")
    paths = list(logs)
    if from_file is not None:
        paths += [ln.strip() for ln in from_file if ln.strip() and not ln.lstrip().startswith("#")]
    if not paths:
        raise UsageError("batch: no LOGS given (pass paths, or --from FILE with one path per line)")
    try:
        args = shlex.split(extra)
    except ValueError as err:
        raise UsageError(f"--args {extra!r}: {err}") from None
    options = batch_options(subcommand, args)
    options["fail_on_finding"] = options["fail_on_finding"] or fail_on_fault
    tasks = make_tasks(subcommand, paths, **options)
    jobs = jobs or default_jobs()
    where = f"the Dask cluster at {scheduler}" if executor == "dask" else f"{min(jobs, len(tasks))} workers"
    info(f"batch: {subcommand} over {len(tasks)} logs with {where}")

    records = []
    with contextlib.ExitStack() as stack:
        on_done = None
        bar = progress_bar("batch", quiet=quiet())
        if bar is not None:
            stack.enter_context(bar)
            finished = [0]

            def on_done(record):
                finished[0] += 1
                bar(finished[0], len(tasks))
        pool = stack.enter_context(_dask_client(scheduler, wait_workers)).get_executor() if executor == "dask" else None
        for record in run_batch(tasks, jobs=jobs, on_done=on_done, executor=pool, timeout=timeout):
            records.append(record)
            click.echo(_line(record))  # flushed: the records printed stay if the batch is then killed
    failed = [r for r in records if not r.ok]
    for r in failed:
        info(f"batch: {plain(r.log)}: exit {r.exit_code}: {plain(r.error)}")
    finding = analyses.get(subcommand).finding
    found = [r for r in records if r.ok and finding and isinstance(r.result, dict) and r.result.get(finding)]
    worst = worst_exit_code(r.exit_code for r in records)
    if junit_out or annotate:
        outcomes = [LogOutcome(r.log, r.exit_code, r.result if r.ok else None, r.error, r.seconds) for r in records]
        ci_results(outcomes, subcommand, junit_out, annotate, tuple(paths))
    info(f"batch: {len(records) - len(failed) - len(found)} ok, {len(found)} with findings, {len(failed)} failed; "
         f"exit code {worst}")
    return worst


command.help = (command.help or "").format(
    analyses=", ".join(a.name for a in analyses.ANALYSES.values() if a.reads in SINGLE_FILE))


def batch_options(name: str, args: list[str]) -> dict[str, Any]:
    """``make_tasks`` keywords from ``--args``: the analysis' options (its library table, spelled
    as on ``mrrtool NAME LOG``) and how each log is read (``--robot``, ``--topic``, ``--profile``,
    ``--sort``), plus ``--fail-on-fault``. Any other option of the command shapes one run's output
    (``--plot``, ``-o``, ``--strict``...) and is refused: in a batch, each log's result is its JSON line.
    """
    if name not in analyses.ANALYSES or analyses.get(name).reads not in SINGLE_FILE:
        known = ", ".join(a.name for a in analyses.ANALYSES.values() if a.reads in SINGLE_FILE)
        raise UsageError(f"batch: {name!r} is not an analysis batch runs; use one of: {known}")
    table = analyses.get(name).option_table()

    @click.command(name, cls=Command, add_help_option=False)
    @robot_option()
    @click.option("--topic", "topic_specs", multiple=True)
    @profile_option()
    @click.option("--sort", is_flag=True)
    @click.option("--fail-on-fault", is_flag=True)
    @click.option("--json", "as_json", is_flag=True)  # batch output is JSON anyway
    @library_options(table)
    def parser(**params):
        return params

    try:
        params = parser.main(args, prog_name=f"mrrtool batch {name} --args", standalone_mode=False)
    except click.NoSuchOption as err:
        if err.option_name not in _command_options(name):
            raise
        raise UsageError(f"--args: {err.option_name} is not available in batch (each log's result is its JSON line; "
                         f"the options of {name} in batch: {_spelled(table)})") from None
    return {"options": values_of(table, params), "robot": params["robot_spec"],
            "topics": parse_topic_options(params["topic_specs"]), "profile": params["profile"],
            "sort": params["sort"], "fail_on_finding": params["fail_on_fault"]}


def _command_options(name: str) -> set[str]:
    """Every option spelling of the command of analysis ``name`` (``"replay-controller passive"``:
    the sub-verb's; a group's default sub-verb for ``"detect-faults"``)."""
    words = name.split()
    found: click.Command | None = importlib.import_module(f"{__package__}.{words[0].replace('-', '_')}").command
    for word in [*words[1:], None]:
        if isinstance(found, click.Group):
            found = found.get_command(click.Context(found), word or getattr(found, "default", ""))
    return {o for p in (found.params if found else ()) for o in p.opts}


def _spelled(table) -> str:
    return ", ".join(["--robot", "--topic", "--profile", "--sort", "--fail-on-fault", "--json", *(o.cli_flag for o in table)])


def _line(record) -> str:
    from ..output import to_jsonable

    return json.dumps(to_jsonable(record.to_dict()), separators=(",", ":"))


def _dask_client(scheduler: str, wait_workers: float):
    """A dask.distributed Client for ``scheduler`` (a context manager) that has at least one
    worker within ``wait_workers`` seconds, with one-line errors."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise UsageError("--executor dask needs dask.distributed, which is not installed (in the mrrtool "
                         "checkout: .venv/bin/pip install '.[dask]'); or use the default --executor local") from None
    try:
        client = Client(scheduler, timeout="5s")
    except (OSError, TimeoutError) as err:
        raise UsageError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err})") from None
    try:
        client.wait_for_workers(1, timeout=wait_workers)
    except (OSError, TimeoutError):
        client.close()
        raise UsageError(f"--scheduler {scheduler}: the Dask scheduler has no workers (waited "
                         f"{wait_workers:g} s, --wait-workers); start some with `dask worker {scheduler}`") from None
    return client
