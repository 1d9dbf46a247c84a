"""Run one mrrtool subcommand with ``--json`` over many logs (``mrrtool batch``).

Each log is one *task*: the subcommand is run in-process (``cli.main(..., standalone_mode=False)``)
in a worker of a process pool, with its stdout and stderr captured. The JSON the command prints
becomes the task's ``result``; a non-zero exit other than 1 (a finding asked for) becomes an
``error`` carrying the command's one-line message. A failure in one log never stops the others.

Records come back in input order (a finished record waits for the ones before it), so two runs
over the same logs give the same output line for line.

The executor is a ``concurrent.futures`` process pool on this machine, or any other
``concurrent.futures`` executor — ``mrrtool batch --executor dask`` passes a Dask cluster's
``client.get_executor()``, so the same ``run_task`` runs on the cluster's workers (optional
dependency: ``pip install 'mrrtool[dask]'``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from .errors import UsageError
from .results import sha256_of

#: exit code of a task whose worker died or raised outside the command (an internal error)
EXIT_BUG = 70


@dataclass(frozen=True)
class BatchTask:
    """One command line to run: ``mrrtool COMMAND LOG *ARGS --json``."""

    index: int
    command: str
    log: str
    args: tuple[str, ...] = ()

    @property
    def argv(self) -> list[str]:
        extra = list(self.args)
        if "--json" not in extra:
            extra.append("--json")
        return [*self.command.split(), self.log, *extra]


@dataclass(frozen=True)
class BatchRecord:
    """The outcome of one log: ``{"log", "sha256", "exit_code", "result" | "error"}``.

    ``messages`` holds the command's other stderr lines (notes, warnings); ``seconds`` the
    wall time the task took in its worker.
    """

    index: int
    log: str
    sha256: str | None
    exit_code: int
    result: Any = None
    error: str | None = None
    messages: tuple[str, ...] = ()
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"log": self.log, "sha256": self.sha256, "exit_code": self.exit_code}
        if self.error is None:
            out["result"] = self.result
        else:
            out["error"] = self.error
        if self.messages:
            out["messages"] = list(self.messages)
        out["seconds"] = round(self.seconds, 3)
        return out


def worst_exit_code(codes) -> int:
    """The batch's exit code: the largest of the tasks' codes (0 when there are none).

    With mrrtool's codes (0 ok, 1 finding, 2 usage, 3 bad input, 4 not converged, 70 bug)
    the numeric order is also the order of seriousness we want: a bug outranks everything,
    a finding (1) only outranks a clean run.
    """
    return max(codes, default=0)


def run_task(task: BatchTask, group: str | None = None) -> BatchRecord:
    """Run one task in this process and capture what the command printed.

    ``group`` names the click group to run as ``"module:attribute"`` (a name, not the object,
    so it crosses process boundaries); default ``mrrtool.cli:cli``.
    """
    group = _resolve(group or "mrrtool.cli:cli")
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = group.main(args=task.argv, prog_name="mrrtool", standalone_mode=False)
        except SystemExit as exc:  # a command that exits by itself
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        except Exception as exc:
            code = EXIT_BUG
            print(f"mrrtool: internal error: {type(exc).__name__}: {exc}", file=err)
    seconds = time.perf_counter() - start
    code = int(code) if isinstance(code, int) else 0
    return _record(task, code, out.getvalue(), err.getvalue(), seconds)


def _resolve(spec: str):
    import importlib

    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr)


def _record(task: BatchTask, code: int, stdout: str, stderr: str, seconds: float) -> BatchRecord:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    result, error = None, None
    if code in (0, 1):
        try:
            result = json.loads(stdout) if stdout.strip() else None
        except json.JSONDecodeError:
            # commands that print several JSON documents (one per line) are kept as a list
            try:
                result = [json.loads(ln) for ln in stdout.splitlines() if ln.strip()]
            except json.JSONDecodeError:
                code, error = EXIT_BUG, f"{task.command} printed no valid JSON on stdout"
        if result is None and error is None:
            code, error = EXIT_BUG, f"{task.command} printed nothing on stdout with --json"
    else:
        errors = [ln for ln in lines if "error" in ln.lower()] or lines
        error = errors[-1] if errors else f"{task.command} exited with code {code}"
        error = error.removeprefix("mrrtool: error: ").removeprefix("Error: ")
    messages = tuple(ln for ln in lines if ln != error and not ln.endswith(error or "\0"))
    return BatchRecord(task.index, task.log, sha256_of(task.log), code, result, error, messages, seconds)


def make_tasks(command: str, logs: Sequence[str], args: Sequence[str] = ()) -> list[BatchTask]:
    if not command.strip():
        raise UsageError("batch: COMMAND is empty; give an mrrtool subcommand such as inspect")
    if not logs:
        raise UsageError("batch: no LOGS given (pass paths, or --from FILE with one path per line)")
    return [BatchTask(i, command, str(log), tuple(args)) for i, log in enumerate(logs)]


def run_batch(
    tasks: Sequence[BatchTask],
    jobs: int | None = None,
    on_done: Callable[[BatchRecord], None] | None = None,
    group: str | None = None,
    executor: Executor | None = None,
) -> Iterator[BatchRecord]:
    """Run ``tasks`` on a process pool of ``jobs`` workers; yield records in input order.

    ``on_done`` is called for each record as soon as it finishes (for a progress bar).
    ``jobs=1`` runs in this process, without a pool. ``executor``: any ``concurrent.futures``
    executor to use instead of the local pool (e.g. a Dask cluster's ``client.get_executor()``).
    """
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {jobs}")
    if executor is None and (jobs == 1 or len(tasks) == 1):
        for task in tasks:
            record = run_task(task, group)
            if on_done:
                on_done(record)
            yield record
        return
    pending: dict[int, BatchRecord] = {}
    next_index = 0
    order = [t.index for t in tasks]
    pool_context = (ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) if executor is None
                    else contextlib.nullcontext(executor))
    with pool_context as pool:
        futures = {pool.submit(run_task, task, group): task for task in tasks}
        for future in as_completed(futures):
            task = futures[future]
            try:
                record = future.result()
            except BrokenProcessPool as exc:
                record = _crashed(task, f"worker process died ({exc})")
            except Exception as exc:
                record = _crashed(task, f"{type(exc).__name__}: {exc}")
            if on_done:
                on_done(record)
            pending[record.index] = record
            while next_index < len(order) and order[next_index] in pending:
                yield pending.pop(order[next_index])
                next_index += 1


def _crashed(task: BatchTask, message: str) -> BatchRecord:
    return BatchRecord(task.index, task.log, sha256_of(task.log), EXIT_BUG, error=message)


def default_jobs() -> int:
    """CPU count available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
