"""Run one registry analysis over many logs (``mrrtool batch``).

Each log is one *task*: a worker of a process pool looks the analysis up in the registry
(:mod:`mrrtool.analyses`), reads the log and calls the analysis' library runner with the task's
options. The result's ``to_dict()`` — the document the analysis' command prints with ``--json`` —
becomes the task's ``result``; an error becomes an ``error`` carrying its one-line message and its
exit code (a finding, exit code 1, only when the task asks for it). A failure in one log never
stops the others.

Records come back in input order (a finished record waits for the ones before it), so two runs
over the same logs give the same output line for line.

The executor is a ``concurrent.futures`` process pool on this machine, or any other
``concurrent.futures`` executor — e.g. a Dask cluster's ``client.get_executor()``, so the same
``run_task`` runs on the cluster's workers (optional dependency: ``pip install '.[dask]'`` in the checkout).

Nothing waits forever: each log gets ``timeout`` seconds in its worker (the analysis runs in a
watchdog thread, abandoned when the time is up: its record says so), so while workers live a
record arrives at least every ``timeout`` seconds; a longer silence (``timeout + STALL_GRACE``)
means the workers are gone, and every log still outstanding ends with an error record. A stop
(SIGTERM, Ctrl-C) ends the local workers at once instead of waiting for their logs.

A log that is a named pipe is read once into a temporary file (``io.detect.read_once``) inside
its worker's time limit: a pipe nobody writes to ends as a timed-out record, not a hang.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from . import analyses
from .analyses import Analysis
from .errors import InvalidParameter, MrrError
from .results import sha256_of

#: exit code of a task whose analysis raised an unexpected error (a bug)
EXIT_BUG = 70
#: exit code of a log that ran out of time or whose worker was lost: a failure of where it ran,
#: not of the analysis (as for other environment errors, docs/cli.md)
EXIT_LOST = 74
#: seconds one log may take by default
DEFAULT_TIMEOUT = 3600.0
#: seconds beyond ``timeout`` without any record after which the workers are taken for lost
STALL_GRACE = 30.0
#: what the batch runs on one file: the analysis reads it as a log, or describes the file itself
SINGLE_FILE = ("log", "path", "source")


@dataclass(frozen=True)
class BatchTask:
    """One analysis on one log.

    ``options`` are the library runner's keyword options; ``robot`` a built-in name or robot
    file; ``topics``, ``profile`` and ``sort`` how the log is read; ``fail_on_finding`` makes a finding
    (e.g. a fault alarm) exit code 1.
    """

    index: int
    analysis: str
    log: str
    options: Mapping[str, Any] = field(default_factory=dict)
    robot: str | None = None
    topics: Mapping[str, str] = field(default_factory=dict)
    sort: bool = False
    fail_on_finding: bool = False
    profile: str | None = None


@dataclass(frozen=True)
class BatchRecord:
    """The outcome of one log: ``{"log", "sha256", "exit_code", "result" | "error"}``.

    ``messages`` holds the notes and warnings of reading and analysing the log; ``seconds`` the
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


def worst_exit_code(codes: Iterable[int]) -> int:
    """The batch's exit code: the largest of the tasks' codes (0 when there are none).

    With mrrtool's codes (0 ok, 1 finding, 2 usage, 3 bad input, 4 not converged, 70 bug)
    the numeric order is also the order of seriousness we want: a bug outranks everything,
    a finding (1) only outranks a clean run.
    """
    return max(codes, default=0)


def run_task(task: BatchTask, table: Mapping[str, Analysis] | None = None,
             timeout: float | None = None) -> BatchRecord:
    """Run one task in this process.

    ``table`` is the registry to look the analysis up in (default :data:`mrrtool.analyses.ANALYSES`);
    it is a plain mapping of picklable :class:`~mrrtool.analyses.Analysis` entries, so it crosses
    process boundaries. With ``timeout`` (s) the task runs in a daemon thread; past the time its
    record is an error (exit :data:`EXIT_LOST`) and the thread is left to finish on its own.
    """
    if timeout is None:
        return _run_task(task, table)
    done: list[BatchRecord] = []
    watched = threading.Thread(target=lambda: done.append(_run_task(task, table)), daemon=True,
                               name=f"mrrtool-batch-{task.index}")
    start = time.perf_counter()
    watched.start()
    watched.join(timeout)
    if done:
        return done[0]
    return BatchRecord(task.index, task.log, _digest(task.log), EXIT_LOST,
                       error=f"{task.log}: no result within the timeout of {timeout:g} s per log; abandoned",
                       seconds=time.perf_counter() - start)


def _run_task(task: BatchTask, table: Mapping[str, Analysis] | None) -> BatchRecord:
    """The task's record; a named pipe is read once (``read_once``) and the record names the pipe."""
    from .io.detect import is_pipe, read_once  # the readers (numpy): in the worker, not at --help

    start = time.perf_counter()
    messages: list[str] = []
    digest = None
    try:
        with read_once(task.log) as path:
            try:
                analysis = _lookup(task.analysis, table)
                result = _analyse(analysis, dataclasses.replace(task, log=path), messages)
            finally:  # taken beside the read (``digest=True``), else here
                digest = sha256_of(path)
            text = _dumps(result.to_dict() if hasattr(result, "to_dict") else result)
            if path != task.log:
                text = text.replace(json.dumps(path)[1:-1], json.dumps(task.log)[1:-1])
                messages = [m.replace(path, task.log) for m in messages]
        data = json.loads(text)
        found = analysis.finding is not None and bool(getattr(result, analysis.finding))
        code, error = (1 if task.fail_on_finding and found else 0), None
    except MrrError as exc:
        data, code, error = None, exc.exit_code, str(exc)
    except MemoryError:
        data, code, error = None, EXIT_LOST, f"{task.log}: out of memory; not analysed"
    except Exception as exc:  # a bug in an analysis: reported in its record, the others still run
        data, code, error = None, EXIT_BUG, f"internal error: {type(exc).__name__}: {exc}"
    return BatchRecord(task.index, task.log, digest if is_pipe(task.log) else _digest(task.log), code, data, error,
                       tuple(messages), time.perf_counter() - start)


def _digest(path: str) -> str | None:
    """sha256 of the log; None for a named pipe (reading it again would wait for a new writer)."""
    from .io.detect import is_pipe

    return None if is_pipe(path) else sha256_of(path)


def _lookup(name: str, table: Mapping[str, Analysis] | None) -> Analysis:
    if table is None:
        analysis = analyses.get(name)
    elif name in table:
        analysis = table[name]
    else:
        raise InvalidParameter("analysis", f"unknown analysis {name!r}; known: {', '.join(sorted(table))}")
    if analysis.reads not in SINGLE_FILE:
        raise InvalidParameter("analysis", f"{name} does not analyse one log at a time")
    return analysis


def _analyse(analysis: Analysis, task: BatchTask, messages: list[str]) -> Any:
    """Read the task's log as the analysis needs it and run it (``Analysis.run_on``); the notes
    of reading and analysing go to ``messages``."""
    base = analysis.reader(topics=task.topics, sort=task.sort, profile=task.profile, digest=True)

    def read(path: str, robot: Any) -> Any:
        log = base(path, robot)
        source = log.meta.get("source", "log")
        messages.extend(f"mrrtool: {source}: {note}" for key in ("discovery", "alignment", "reader_notes")
                        for note in log.meta.get(key, []))
        messages.extend(f"mrrtool: warning: {source}: {note}" for note in log.meta.get("skipped", []))
        return log

    result = analysis.run_on(task.log, task.robot, read=read, topics=task.topics, sort=task.sort,
                             profile=task.profile, **task.options)
    messages += [f"mrrtool: warning: {w}" for w in getattr(result, "warnings", ())]
    return result


def _dumps(value: Any) -> str:
    from .output import dumps

    return dumps(value)


def make_tasks(analysis: str, logs: Sequence[str], *, options: Mapping[str, Any] | None = None,
               robot: str | None = None, topics: Mapping[str, str] | None = None, sort: bool = False,
               fail_on_finding: bool = False, profile: str | None = None) -> list[BatchTask]:
    """One task per log, all running ``analysis`` with the same options (see :class:`BatchTask`).

    The analysis is looked up when each task runs, so an unknown name is reported per log.
    """
    if not analysis.strip():
        raise InvalidParameter("analysis", "is empty; give an analysis such as inspect")
    if not logs:
        raise InvalidParameter("logs", "no log given")
    return [BatchTask(i, analysis, str(log), dict(options or {}), robot, dict(topics or {}), sort, fail_on_finding,
                      profile) for i, log in enumerate(logs)]


def run_batch(
    tasks: Sequence[BatchTask],
    *,
    jobs: int | None = None,
    on_done: Callable[[BatchRecord], None] | None = None,
    table: Mapping[str, Analysis] | None = None,
    executor: Executor | None = None,
    timeout: float = DEFAULT_TIMEOUT,
) -> Iterator[BatchRecord]:
    """Run ``tasks`` on a process pool of ``jobs`` workers; yield the records in input order.

    Parameters
    ----------
    tasks : from :func:`make_tasks`.
    jobs : worker processes (default: the CPU count); ``1`` runs in this process, without a pool.
    on_done : called with each record as soon as it finishes (for a progress bar).
    table : the registry to run from (default :data:`mrrtool.analyses.ANALYSES`).
    executor : any ``concurrent.futures`` executor to use instead of the local pool (e.g. a Dask
        cluster's ``client.get_executor()``).
    timeout : seconds each log may take (finite, > 0); a log past it, or every log outstanding
        when no record came for ``timeout + STALL_GRACE`` s (the workers are lost), gets an
        error record with exit code :data:`EXIT_LOST`.

    Returns
    -------
    Iterator[BatchRecord]
        One record per task, in the order of ``tasks``.

    Raises
    ------
    InvalidParameter
        For ``jobs`` < 1 or a ``timeout`` that is not a finite number > 0. Errors of the analyses
        themselves end up in their records.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from mrrtool import JointLog, write_log
    >>> tmp = tempfile.TemporaryDirectory()
    >>> folder = Path(tmp.name)
    >>> t = np.arange(200) / 1000.0
    >>> _ = write_log(JointLog(t=t, joint_names=("j1",), q=np.sin(t)[:, None]), folder / "run.csv")
    >>> tasks = make_tasks("inspect", [str(folder / "run.csv"), str(folder / "missing.csv")])
    >>> [(r.exit_code, r.result and r.result["samples"]) for r in run_batch(tasks, jobs=1)]
    [(0, 200), (3, None)]
    >>> tmp.cleanup()
    """
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise InvalidParameter("jobs", f"must be >= 1, got {jobs}")
    if not (math.isfinite(timeout) and timeout > 0):
        raise InvalidParameter("timeout", f"must be a finite number of seconds > 0, got {timeout}")
    if executor is None and (jobs == 1 or len(tasks) == 1):
        for task in tasks:
            record = run_task(task, table, timeout)
            if on_done:
                on_done(record)
            yield record
        return
    pending: dict[int, BatchRecord] = {}
    next_index = 0
    order = [t.index for t in tasks]
    pool_context: contextlib.AbstractContextManager[Executor] = (
        ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) if executor is None
        else contextlib.nullcontext(executor))
    with pool_context as pool:
        futures: dict[Future[BatchRecord], BatchTask] = {
            pool.submit(run_task, task, table, timeout): task for task in tasks}
        remaining = set(futures)
        try:
            while remaining:
                done, remaining = wait(remaining, timeout=timeout + STALL_GRACE, return_when=FIRST_COMPLETED)
                records = [_outcome(future, futures[future]) for future in done]
                if not done:  # every running log ends within timeout: the workers are gone
                    records = [_lost(futures[future], timeout + STALL_GRACE) for future in remaining]
                    for future in remaining:
                        future.cancel()
                    remaining = set()
                for record in records:
                    if on_done:
                        on_done(record)
                    pending[record.index] = record
                while next_index < len(order) and order[next_index] in pending:
                    yield pending.pop(order[next_index])
                    next_index += 1
        except BaseException:  # a signal, Ctrl-C, the caller stopped reading: stop now, not after the running logs
            for future in remaining:
                future.cancel()
            if executor is None:
                _stop_workers(pool)
            raise


def _stop_workers(pool: Executor) -> None:
    """End the worker processes of our own pool at once (SIGTERM, then SIGKILL after 1 s)."""
    workers = list((getattr(pool, "_processes", None) or {}).values())  # ProcessPoolExecutor's, by pid
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        worker.terminate()
    for worker in workers:
        worker.join(1.0)
        if worker.is_alive():
            worker.kill()


def _outcome(future: Future[BatchRecord], task: BatchTask) -> BatchRecord:
    """The future's record, or an error record when its worker died or could not run it."""
    try:
        return future.result()
    except BrokenProcessPool as exc:
        message = f"worker process died ({exc})"
    except Exception as exc:  # the executor's own failure (a Dask KilledWorker, CommError...): that task only
        message = f"worker lost: {type(exc).__name__}: {exc}"
    return BatchRecord(task.index, task.log, sha256_of(task.log), EXIT_LOST, error=message)


def _lost(task: BatchTask, silence: float) -> BatchRecord:
    return BatchRecord(task.index, task.log, sha256_of(task.log), EXIT_LOST,
                       error=f"no record from any worker for {silence:g} s: the workers are lost; not analysed")


def default_jobs() -> int:
    """CPU count available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
