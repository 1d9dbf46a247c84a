"""``batch`` never hangs: a Dask scheduler without workers is refused, a log past ``timeout`` ends
with its own error record, lost workers end the outstanding logs with error records."""

from __future__ import annotations

import time
from concurrent.futures import Executor, Future

import pytest
from click.testing import CliRunner

from mrrtool import batch
from mrrtool.analyses import Analysis
from mrrtool.batch import EXIT_LOST, make_tasks, run_batch, worst_exit_code
from mrrtool.cli import cli


@pytest.fixture(scope="module")
def distributed():
    return pytest.importorskip("dask.distributed", reason="optional extra: pip install '.[dask]'")


def nap(path, robot, **options):
    """An analysis that takes 3 s on a log named slow*, and no time on the others."""
    if "slow" in path:
        time.sleep(3)
    return {"log": path}


TABLE = {"nap": Analysis("nap", "Nap", f"{__name__}:nap", f"{__name__}:nap", reads="path")}


def _check_slow_one_timed_out(records, started):
    assert [r.log for r in records] == ["a", "slow", "b"]
    assert [r.exit_code for r in records] == [0, EXIT_LOST, 0]
    assert records[1].error == "slow: no result within the timeout of 0.5 s per log; abandoned"
    assert records[0].result == {"log": "a"} and records[2].result == {"log": "b"}
    assert time.perf_counter() - started < 2.5  # not the 3 s of the slow log
    assert worst_exit_code(r.exit_code for r in records) == EXIT_LOST


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.timeout(60)  # fails instead of hanging the suite
def test_a_log_past_the_timeout_gets_its_record_and_the_others_theirs(jobs):
    started = time.perf_counter()
    records = list(run_batch(make_tasks("nap", ["a", "slow", "b"]), jobs=jobs, table=TABLE, timeout=0.5))
    _check_slow_one_timed_out(records, started)


@pytest.mark.timeout(60)
def test_the_timeout_on_a_dask_cluster(distributed):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,  # in-process (inproc://)
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        started = time.perf_counter()
        records = list(run_batch(make_tasks("nap", ["a", "slow", "b"]), table=TABLE, timeout=0.5,
                                 executor=client.get_executor()))
    _check_slow_one_timed_out(records, started)


class _Stalled(Executor):
    """Workers that run the first task and then vanish without a word; or lose it (``fail``)."""

    def __init__(self, fail: BaseException | None = None):
        self.fail, self.submitted = fail, 0

    def submit(self, fn, /, *args, **kwargs):
        future: Future = Future()
        self.submitted += 1
        if self.submitted == 1:
            future.set_result(fn(*args, **kwargs))
        elif self.fail is not None:
            future.set_exception(self.fail)
        return future


@pytest.mark.timeout(60)
def test_vanished_workers_end_the_outstanding_logs_keeping_the_finished(monkeypatch):
    monkeypatch.setattr(batch, "STALL_GRACE", 0.3)
    seen = []
    started = time.perf_counter()
    records = list(run_batch(make_tasks("nap", ["a", "b", "c"]), table=TABLE, timeout=0.2,
                             executor=_Stalled(), on_done=seen.append))
    assert time.perf_counter() - started < 5
    assert [(r.log, r.exit_code) for r in records] == [("a", 0), ("b", EXIT_LOST), ("c", EXIT_LOST)]
    assert records[1].error == "no record from any worker for 0.5 s: the workers are lost; not analysed"
    assert len(seen) == 3


@pytest.mark.timeout(60)
def test_a_lost_worker_is_an_error_record_of_its_log():
    class CommError(OSError):  # what dask.distributed raises when a worker's connection drops
        pass

    records = list(run_batch(make_tasks("nap", ["a", "b"]), table=TABLE, timeout=5,
                             executor=_Stalled(fail=CommError("connection to tcp://10.0.0.7 closed"))))
    assert [r.exit_code for r in records] == [0, EXIT_LOST]
    assert records[1].error == "worker lost: CommError: connection to tcp://10.0.0.7 closed"


@pytest.mark.timeout(60)
def test_a_scheduler_without_workers_is_refused_within_the_wait(distributed, tmp_path):
    log = tmp_path / "a.csv"
    log.write_text("time,j1/q\n0,0\n0.001,0.1\n")
    with distributed.LocalCluster(n_workers=0, dashboard_address=None, host="127.0.0.1") as cluster:
        started = time.perf_counter()
        res = CliRunner().invoke(cli, ["batch", "inspect", str(log), "--executor", "dask", "--scheduler",
                                       cluster.scheduler_address, "--wait-workers", "1"])
        assert time.perf_counter() - started < 15
    assert res.exit_code == 2 and res.stdout == ""
    assert f"--scheduler {cluster.scheduler_address}: the Dask scheduler has no workers (waited 1 s" in res.stderr
    assert res.stderr.count("mrrtool: error") == 1 and "Traceback" not in res.stderr


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_timeout_and_wait_must_be_finite_and_positive(value, tmp_path):
    log = tmp_path / "a.csv"
    log.write_text("time,j1/q\n0,0\n0.001,0.1\n")
    res = CliRunner().invoke(cli, ["batch", "inspect", str(log), "-j", "1", "--timeout", value])
    assert res.exit_code == 2 and "--timeout" in res.stderr, res.output
    res = CliRunner().invoke(cli, ["batch", "inspect", str(log), "--executor", "dask", "--scheduler",
                                   "tcp://127.0.0.1:1", "--wait-workers", value])
    assert res.exit_code == 2 and "--wait-workers" in res.stderr, res.output


def test_the_cli_timeout_reaches_the_tasks(tmp_path, monkeypatch):
    """--timeout is what run_batch gets (a real timeout on a real log is timing-dependent: a tiny
    log can finish before the watchdog's join returns, so the record path is tested above)."""
    log = tmp_path / "a.csv"
    log.write_text("time,j1/q\n0,0\n0.001,0.1\n")
    seen = {}
    real = batch.run_batch

    def spy(tasks, **kwargs):
        seen.update(kwargs)
        return real(tasks, **kwargs)

    monkeypatch.setattr("mrrtool.commands.batch.run_batch", spy)
    res = CliRunner().invoke(cli, ["batch", "inspect", str(log), "-j", "1", "--timeout", "12.5"])
    assert res.exit_code == 0 and seen["timeout"] == 12.5
