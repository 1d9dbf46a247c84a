"""``mrrtool batch``: process pool over logs, JSON lines in input order, worst exit code."""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog, write_log
from mrrtool.analyses import Analysis
from mrrtool.batch import BatchTask, make_tasks, run_batch, run_task, worst_exit_code
from mrrtool.cli import cli
from mrrtool.errors import NotConverged
from mrrtool.results import sha256_of


@pytest.fixture
def logs(tmp_path):
    """Three good CSV logs of different lengths, one malformed, one missing."""
    paths = []
    for k, n in enumerate((200, 300, 400)):
        t = np.arange(n) / 1000.0
        log = JointLog(t=t, joint_names=("j1", "j2"), q=np.c_[np.sin(t * (k + 1)), np.cos(t)],
                       tau_s=np.zeros((n, 2)))
        p = tmp_path / f"run{k}.csv"
        write_log(log, p)
        paths.append(str(p))
    bad = tmp_path / "bad.csv"
    bad.write_text("stamp,j1/q\n0.0,1.0\n")  # no time column: refused (exit 3)
    return {"good": paths, "bad": str(bad), "missing": str(tmp_path / "nope.csv")}


def _records(output: str) -> list[dict]:
    return [json.loads(line) for line in output.splitlines() if line.strip()]


def test_batch_inspect_pool_reports_each_log_in_order(logs):
    paths = [logs["good"][0], logs["bad"], logs["good"][1], logs["missing"], logs["good"][2]]
    result = CliRunner().invoke(cli, ["batch", "inspect", *paths, "--jobs", "2"])
    recs = _records(result.stdout)
    assert [r["log"] for r in recs] == paths
    assert [r["exit_code"] for r in recs] == [0, 3, 0, 3, 0]
    assert result.exit_code == 3
    for path, rec in zip(paths, recs):
        assert rec["sha256"] == sha256_of(path)
        if rec["exit_code"] == 0:
            assert "error" not in rec
            assert rec["result"]["schema"] == "mrrtool.inspect/2"
            assert rec["result"]["samples"] == {p: n for p, n in zip(logs["good"], (200, 300, 400))}[path]
        else:
            assert "result" not in rec
            assert path.split("/")[-1] in rec["error"]
    assert "no time column" in recs[1]["error"]
    assert recs[3]["sha256"] is None
    assert "2 failed" in result.stderr


def test_batch_all_good_exits_zero_and_passes_args(logs):
    result = CliRunner().invoke(cli, ["batch", "inspect", *logs["good"], "-j", "3", "--args", "--robot mrr-2link"])
    assert result.exit_code == 0, result.output
    recs = _records(result.stdout)
    assert len(recs) == 3 and all(r["exit_code"] == 0 for r in recs)


def test_batch_reads_paths_from_stdin(logs):
    text = "# nightly\n" + "\n".join(logs["good"][:2]) + "\n\n"
    result = CliRunner().invoke(cli, ["batch", "inspect", "--from", "-", "-j", "1"], input=text)
    assert result.exit_code == 0, result.output
    assert [r["log"] for r in _records(result.stdout)] == logs["good"][:2]


def test_batch_usage_errors():
    runner = CliRunner()
    assert runner.invoke(cli, ["batch", "inspect"]).exit_code == 2  # no logs
    res = runner.invoke(cli, ["batch", "inspect", "x.csv", "--executor", "dask"])
    assert res.exit_code == 2 and "--executor dask and --scheduler ADDR go together" in res.stderr
    assert runner.invoke(cli, ["batch", "inspect", "x.csv", "--scheduler", "tcp://h:1"]).exit_code == 2
    assert runner.invoke(cli, ["batch", "inspect", "x.csv", "--args", "'unclosed"]).exit_code == 2


def test_batch_refuses_what_is_not_an_analysis_before_running(logs):
    for name in ("no-such-command", "convert", "simulate"):
        result = CliRunner().invoke(cli, ["batch", name, logs["good"][0], "-j", "1"])
        assert result.exit_code == 2 and not result.stdout
        assert f"batch: {name!r} is not an analysis batch runs; use one of: inspect," in result.stderr


# an analysis of our own for outcomes the real analyses cannot be made to give on demand
@dataclass(frozen=True)
class Judgement:
    log: str
    fault: bool
    warnings: tuple[str, ...] = ("something to note",)

    def to_dict(self):
        return {"log": self.log, "fault": self.fault}


def judge(path, robot, **options):
    if "converge" in path:
        raise NotConverged(f"{path}: not enough excitation")
    if "crash" in path:
        raise RuntimeError("boom")
    return Judgement(path, "fault" in path)


# run_task takes the registry as a mapping of picklable entries, so it crosses to the workers
FAKE = {"judge": Analysis("judge", "Judge", f"{__name__}:judge", f"{__name__}:Judgement", reads="path",
                          finding="fault")}


def test_run_task_outcomes():
    ok = run_task(BatchTask(0, "judge", "a.csv", fail_on_finding=True), FAKE)
    assert ok.exit_code == 0 and ok.result == {"log": "a.csv", "fault": False}
    assert ok.messages == ("mrrtool: warning: something to note",)
    found = run_task(BatchTask(1, "judge", "fault.csv", fail_on_finding=True), FAKE)
    assert found.exit_code == 1 and found.result["fault"] is True and found.error is None
    nc = run_task(BatchTask(2, "judge", "converge.csv"), FAKE)
    assert nc.exit_code == 4 and nc.error == "converge.csv: not enough excitation" and nc.result is None
    bug = run_task(BatchTask(3, "judge", "crash.csv"), FAKE)
    assert bug.exit_code == 70 and "boom" in bug.error


def test_run_batch_pool_keeps_order_and_worst_code():
    tasks = make_tasks("judge", ["a", "fault", "converge", "b", "crash", "c"], fail_on_finding=True)
    seen = []
    recs = list(run_batch(tasks, jobs=2, on_done=seen.append, table=FAKE))
    assert [r.log for r in recs] == ["a", "fault", "converge", "b", "crash", "c"]
    assert [r.exit_code for r in recs] == [0, 1, 4, 0, 70, 0]
    assert sorted(r.index for r in seen) == list(range(6))
    assert worst_exit_code(r.exit_code for r in recs) == 70
    assert worst_exit_code([0, 1, 0]) == 1 and worst_exit_code([]) == 0


def test_batch_on_a_local_dask_cluster_matches_the_local_pool(logs):
    """The same tasks on a dask.distributed LocalCluster (loopback only): same records, same exit."""
    distributed = pytest.importorskip("dask.distributed", reason="optional extra: pip install '.[dask]'")
    paths = [*logs["good"], logs["bad"]]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:
        on_dask = CliRunner().invoke(cli, ["batch", "inspect", *paths, "--executor", "dask",
                                           "--scheduler", cluster.scheduler_address])
    local = CliRunner().invoke(cli, ["batch", "inspect", *paths, "-j", "2"])
    assert on_dask.exit_code == local.exit_code == 3, on_dask.output
    strip = lambda r: {k: v for k, v in r.items() if k != "seconds"}
    assert [strip(r) for r in _records(on_dask.stdout)] == [strip(r) for r in _records(local.stdout)]
    assert "Dask cluster at tcp://127.0.0.1" in on_dask.stderr


SAMPLE = str(Path(__file__).resolve().parents[1] / "mrrtool" / "samples" / "fault-ramp.csv.gz")


def test_batch_runs_the_library_and_gives_the_commands_json():
    """A batch record's result is what `mrrtool COMMAND LOG --json` prints with the same options
    (parsed by the command itself); --fail-on-fault makes the alarm a finding (exit 1); an option
    the command does not have, or a per-run output, is a usage error before any log runs."""
    args = ["--threshold", "cusum", "--cusum-h", "30", "--gamma", "3,2,2,3", "--adaptation", "normalized"]
    single = CliRunner().invoke(cli, ["detect-faults", SAMPLE, *args, "--json"])
    assert single.exit_code == 0, single.output
    batch = CliRunner().invoke(cli, ["batch", "detect-faults", SAMPLE, "-j", "1", "--args", " ".join(args)])
    (rec,) = _records(batch.stdout)
    assert batch.exit_code == 0 and rec["exit_code"] == 0
    assert rec["result"] == json.loads(single.stdout)
    found = CliRunner().invoke(cli, ["batch", "detect-faults", SAMPLE, "-j", "1", "--args",
                                     "--threshold cusum --fail-on-fault"])
    assert found.exit_code == 1 and _records(found.stdout)[0]["result"]["joints"][1]["alarm"] is True
    wrong = CliRunner().invoke(cli, ["batch", "inspect", SAMPLE, "-j", "1", "--args", "--no-such 3"])
    assert wrong.exit_code == 2 and not wrong.stdout and "No such option '--no-such'" in wrong.stderr
    plot = CliRunner().invoke(cli, ["batch", "detect-faults", SAMPLE, "-j", "1", "--args", "--plot f.png"])
    assert plot.exit_code == 2 and "--plot is not available in batch" in plot.stderr
    bad = CliRunner().invoke(cli, ["batch", "detect-faults", SAMPLE, "-j", "1", "--args", "--gamma 1,2"])
    assert bad.exit_code == 2 and "Invalid value for '--gamma': '1,2': expected 4 comma-separated numbers" in bad.stderr


def test_batch_list_and_text_options_mean_what_the_command_means():
    """Repeatable, list and T0:T1 options reach the library as the command passes them."""
    sweep = str(Path(SAMPLE).with_name("friction-sweep.csv.gz"))
    args = ["--joint", "j1", "--fix", "Fs", "--method", "lsq"]
    single = CliRunner().invoke(cli, ["identify-friction", sweep, *args, "--json"])
    batch = CliRunner().invoke(cli, ["batch", "identify-friction", sweep, "-j", "1", "--args", " ".join(args)])
    (rec,) = _records(batch.stdout)
    assert single.exit_code == 0 and rec["exit_code"] == 0, batch.output
    assert rec["result"]["joints"] == json.loads(single.stdout)["joints"]
    assert [j["name"] for j in rec["result"]["joints"]] == ["j1"]
    door = str(Path(SAMPLE).with_name("door-task.csv.gz"))
    single = CliRunner().invoke(cli, ["estimate-door", door, "--window", "0:3", "--json"])
    batch = CliRunner().invoke(cli, ["batch", "estimate-door", door, "-j", "1", "--args", "--window 0:3"])
    (rec,) = _records(batch.stdout)
    assert rec["exit_code"] == 0 and rec["result"]["radius_m"] == json.loads(single.stdout)["radius_m"]
