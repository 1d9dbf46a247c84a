"""Small environment defects: matplotlib's own lines on an unwritable home, ``--residuals -``,
a batch JSONL cut short by a full disk or a kill."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli

EXCERPT = Path(__file__).resolve().parents[1] / "mrrtool" / "samples" / "formats" / "fault-free-excerpt.mcap"


@pytest.mark.slow
def test_an_unwritable_home_leaves_only_mrrtool_lines_on_stderr(tmp_path):
    (tmp_path / "home").write_text("a file, so no folder can be made in it (even by root)")
    # the kernels from the run's cache (the suite's, else the user's): an unwritable home, not a cold compile
    kernels = os.environ.get("NUMBA_CACHE_DIR") or str(Path.home() / ".cache" / "mrrtool" / "numba")
    env = {**os.environ, "HOME": str(tmp_path / "home"), "NUMBA_CACHE_DIR": kernels}
    for key in ("MPLCONFIGDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME"):
        env.pop(key, None)
    done = subprocess.run([sys.executable, "-m", "mrrtool", "detect-faults", str(EXCERPT), "--plot", "fig.png"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    stray = [line for line in done.stderr.splitlines() if not line.startswith("mrrtool: ")]
    assert stray == [], done.stderr
    assert (tmp_path / "fig.png").read_bytes()[:4] == b"\x89PNG"


def test_residuals_to_stdout_is_refused_and_writes_no_file_named_dash(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(cli, ["detect-faults", str(EXCERPT), "--residuals", "-"])
    assert result.exit_code == 2, result.output
    assert result.stderr.strip() == ("mrrtool: error: --residuals -: the residuals are a file of their own (a CSV "
                                     "with its sidecar, or .mcap/.bag/.db3) while stdout carries the detection; "
                                     "give a file name")
    assert list(tmp_path.iterdir()) == []


def test_a_truncated_line_of_batch_results_is_skipped_with_a_warning(tmp_path):
    runner = CliRunner()
    batch = runner.invoke(cli, ["batch", "inspect", str(EXCERPT), str(EXCERPT), str(EXCERPT), "-j", "1"])
    lines = batch.stdout.splitlines()
    assert len(lines) == 3
    (tmp_path / "n.jsonl").write_text(f"{lines[0]}\n{lines[1][:200]}\n{lines[2]}\n")
    result = runner.invoke(cli, ["report", "--result", str(tmp_path / "n.jsonl"), "-o", str(tmp_path / "rep"),
                                 "--json"])
    assert result.exit_code == 0, result.output
    warning = [line for line in result.stderr.splitlines() if "warning" in line]
    with pytest.raises(json.JSONDecodeError) as cut:  # where the cut line stops being JSON (its paths' lengths vary)
        json.loads(lines[1][:200])
    assert warning == [f"mrrtool: warning: {tmp_path / 'n.jsonl'}: line 2, column {cut.value.colno}: not a JSON record "
                       f"({cut.value.msg}; cut short?); skipped"], result.stderr
    report = json.loads(result.stdout)
    assert len(report["sections"]) == 2


def test_a_file_of_no_json_records_at_all_is_still_refused(tmp_path):
    (tmp_path / "n.jsonl").write_text("not json\n[1, 2\n")
    result = CliRunner().invoke(cli, ["report", "--result", str(tmp_path / "n.jsonl"), "-o", str(tmp_path / "rep")])
    assert result.exit_code == 3, result.output
    assert "neither a JSON result (a command's --json) nor JSON lines (mrrtool batch)" in result.stderr
    assert not (tmp_path / "rep").exists()
