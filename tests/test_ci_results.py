"""Results CI systems read: JUnit XML (--junit) and GitHub annotations (--annotate github) from
detect-faults and batch, batch --fail-on-fault, findings counted in the batch summary, and
report --result keeping each log's exit code."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

import mrrtool
from mrrtool.ci import LogOutcome, github_annotations, junit_xml
from mrrtool.cli import cli

S = mrrtool.samples_dir()
ROOT = Path(__file__).resolve().parents[1]
RAMP, FREE = str(S / "fault-ramp.csv.gz"), str(S / "fault-free.csv.gz")


def _cases(xml_text: str) -> dict[tuple[str, str], str]:
    """(suite, case) → "ok" / "failure: MESSAGE" / "error: MESSAGE"."""
    root = ET.fromstring(xml_text)
    out = {}
    for suite in root.iter("testsuite"):
        for case in suite.iter("testcase"):
            failure, error = case.find("failure"), case.find("error")
            out[(suite.get("name"), case.get("name"))] = (
                f"failure: {failure.get('message')}" if failure is not None else
                f"error: {error.get('message')}" if error is not None else "ok")
    return out


def test_detect_faults_junit_and_annotations(tmp_path):
    junit = tmp_path / "faults.xml"
    res = CliRunner().invoke(cli, ["detect-faults", RAMP, "--threshold", "cusum", "--fail-on-fault",
                                   "--junit", str(junit), "--annotate", "github", "--json"])
    assert res.exit_code == 1, res.output
    doc = json.loads(res.stdout)  # stdout stays the JSON: the annotations go to stderr
    first = next(j for j in doc["joints"] if j["name"] == "j2")["first_alarm_s"]
    assert _cases(junit.read_text()) == {(RAMP, "j1"): "ok",
                                         (RAMP, "j2"): f"failure: ramp fault, first alarm at {first:.3f} s"}
    root = ET.fromstring(junit.read_text())
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("2", "1", "0")
    assert [ln for ln in res.stderr.splitlines() if ln.startswith("::")] == [
        f"::error file={RAMP},title=mrrtool detect-faults%3A j2::ramp fault, first alarm at {first:.3f} s"]


def test_detect_faults_junit_without_a_fault_has_no_failure(tmp_path):
    junit = tmp_path / "free.xml"
    res = CliRunner().invoke(cli, ["detect-faults", FREE, "--threshold", "cusum", "--junit", str(junit)])
    assert res.exit_code == 0, res.output
    assert _cases(junit.read_text()) == {(FREE, "j1"): "ok", (FREE, "j2"): "ok"}


def test_junit_refuses_to_overwrite_the_input(tmp_path):
    log = tmp_path / "run.csv"
    log.write_bytes((S / "formats" / "fault-free-excerpt.csv").read_bytes())
    (tmp_path / "run.csv.json").write_bytes((S / "formats" / "fault-free-excerpt.csv.json").read_bytes())
    before = log.read_bytes()
    res = CliRunner().invoke(cli, ["detect-faults", str(log), "--junit", str(log)])
    assert res.exit_code == 2 and log.read_bytes() == before


@pytest.fixture(scope="module")
def batch_run(tmp_path_factory):
    """A real batch (worker processes) over a fault, a fault-free log and a missing one."""
    folder = tmp_path_factory.mktemp("batch")
    missing = str(folder / "missing.csv")
    junit = folder / "batch.xml"
    done = subprocess.run([sys.executable, "-m", "mrrtool", "batch", "detect-faults", RAMP, FREE, missing,
                           "--fail-on-fault", "--junit", str(junit), "--annotate", "github", "-j", "2",
                           "--args", "--threshold cusum"], capture_output=True, text=True, cwd=folder)
    (folder / "n.jsonl").write_text(done.stdout)
    return done, junit, missing, folder


@pytest.mark.slow
def test_batch_fail_on_fault_is_an_option_and_findings_are_counted(batch_run):
    done, _, missing, _ = batch_run
    records = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["exit_code"] for r in records] == [1, 0, 3]
    assert done.returncode == 3  # the worst: the unreadable log
    assert "mrrtool: batch: 1 ok, 1 with findings, 1 failed; exit code 3" in done.stderr.splitlines()


@pytest.mark.slow
def test_batch_junit_has_a_case_per_log_and_joint(batch_run):
    _, junit, missing, _ = batch_run
    cases = _cases(junit.read_text())
    assert cases[(RAMP, "j1")] == "ok" and cases[(RAMP, "j2")].startswith("failure: ramp fault, first alarm at ")
    assert cases[(FREE, "j1")] == cases[(FREE, "j2")] == "ok"
    assert cases[(missing, missing)] == f"error: {missing}: no such file or directory"
    assert len(cases) == 5


@pytest.mark.slow
def test_batch_annotations(batch_run):
    done, _, missing, _ = batch_run
    lines = [ln for ln in done.stderr.splitlines() if ln.startswith("::")]
    assert len(lines) == 2
    assert lines[0].startswith(f"::error file={RAMP},title=mrrtool detect-faults%3A j2::ramp fault, first alarm at")
    assert lines[1] == (f"::error file={missing},title=mrrtool detect-faults%3A not analysed (exit 3)::"
                        f"{missing}: no such file or directory")


@pytest.mark.slow
def test_report_result_keeps_each_logs_exit_code(batch_run, tmp_path):
    _, _, _, folder = batch_run
    lines = (folder / "n.jsonl").read_text().splitlines()
    (tmp_path / "finding.jsonl").write_text(lines[0] + "\n")
    (tmp_path / "clean.jsonl").write_text(lines[1] + "\n")
    for name, code in (("finding", 1), ("clean", 0)):
        res = CliRunner().invoke(cli, ["report", "--result", str(tmp_path / f"{name}.jsonl"), "-o",
                                       str(tmp_path / name), "--json"])
        assert res.exit_code == code, res.output
        assert json.loads(res.stdout)["exit_code"] == code
    res = CliRunner().invoke(cli, ["report", "--result", str(folder / "n.jsonl"), "-o", str(tmp_path / "all")])
    assert res.exit_code == 3


def test_annotation_values_are_escaped():
    outcome = LogOutcome("runs/a,b:c.csv", 3, error="line 1\nline 2: 100% bad")
    assert github_annotations([outcome], "detect-faults") == [
        "::error file=runs/a%2Cb%3Ac.csv,title=mrrtool detect-faults%3A not analysed (exit 3)::line 1%0Aline 2: 100%25 bad"]
    xml = junit_xml([outcome, LogOutcome("b.csv", 0, {"schema": "mrrtool.inspect/2"})], "inspect")
    assert _cases(xml) == {("runs/a,b:c.csv", "runs/a,b:c.csv"): "error: line 1\nline 2: 100% bad",
                           ("b.csv", "b.csv"): "ok"}


@pytest.mark.slow
def test_the_github_actions_step_of_the_docs_runs(tmp_path):
    """docs/cli.md's step, run by bash as the runner would: the exit code, the JUnit file, the summary."""
    import os
    import re
    import shutil

    text = (ROOT / "docs" / "cli.md").read_text()
    step = re.search(r"```yaml\n(.*?)```", text[text.index("### Results for CI"):], flags=re.S).group(1)
    script = step[step.index("run: |") + len("run: |"):]
    (tmp_path / "logs").mkdir()
    shutil.copy(S / "formats" / "fault-free-excerpt.mcap", tmp_path / "logs" / "a.mcap")
    (tmp_path / "logs" / "b.mcap").write_bytes(b"not an mcap")
    summary = tmp_path / "summary.md"
    env = {**os.environ, "GITHUB_STEP_SUMMARY": str(summary),
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 3, done.stderr  # b.mcap cannot be read
    assert "# " in summary.read_text() and "a.mcap" in summary.read_text()
    cases = _cases((tmp_path / "faults.xml").read_text())
    assert cases[("logs/a.mcap", "j1")] == "ok" and cases[("logs/b.mcap", "logs/b.mcap")].startswith("error: logs/b.mcap")
