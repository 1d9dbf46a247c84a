"""The demo's machinery (jobs → sections, failures kept, sample discovery) and the demo itself."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from json_schemas import schema_errors

import mrrtool
from mrrtool import analyses
from mrrtool.analyses import Analysis
from mrrtool.cli import cli
from mrrtool.demo import AnalysisJob, run_job, run_jobs
from mrrtool.errors import BadInput, UsageError
from mrrtool.experiments.samples import find_samples, load_manifest

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "mrrtool" / "samples"


def test_failed_jobs_become_failed_sections(tmp_path):
    missing = str(tmp_path / "missing.csv")
    (sec,), robots = run_job(AnalysisJob("detect-faults", "f", "Fault detection", (missing,)))
    assert sec.status == "failed" and "missing.csv" in sec.error and robots == {}
    assert sec.inputs == ({"path": missing, "sha256": None},)
    (sec,), _ = run_job(AnalysisJob("nonsense", "n", "Nonsense", (missing,)))
    assert sec.status == "failed" and "unknown analysis 'nonsense'" in sec.error
    assert sec.seconds is not None and sec.seconds >= 0


def broken_section(analysis, job):
    raise ZeroDivisionError("boom")


def test_a_bug_in_one_analysis_becomes_a_failed_section(monkeypatch):
    broken = Analysis("broken", "Broken", "builtins:len", "builtins:int", section=f"{__name__}:broken_section")
    monkeypatch.setitem(analyses.ANALYSES, "broken", broken)
    (sec,), robots = run_job(AnalysisJob("broken", "b", "Broken", ()))
    assert sec.status == "failed" and sec.exit_code == 70 and "ZeroDivisionError: boom" in sec.error


def test_run_jobs_pool_keeps_job_order(tmp_path):
    jobs = [AnalysisJob("detect-faults", f"f{k}", f"F{k}", (str(tmp_path / f"x{k}.csv"),)) for k in range(4)]
    sections, _ = run_jobs(jobs, workers=2)
    assert [s.key for s in sections] == ["f0", "f1", "f2", "f3"]
    assert all(f"x{k}.csv" in s.error for k, s in enumerate(sections))


def test_every_demo_analysis_has_a_section():
    kinds = {"identify-friction", "replay-controller", "replay-controller passive", "estimate-door", "door-task",
             "detect-faults", "formats"}
    assert all(analyses.get(kind).section for kind in kinds)


def test_find_samples(tmp_path, monkeypatch):
    monkeypatch.delenv("MRRTOOL_SAMPLES", raising=False)
    with pytest.raises(UsageError):
        find_samples(tmp_path)  # explicit folder without a manifest
    (tmp_path / "manifest.json").write_text(json.dumps({"schema": "mrrtool.samples/1", "samples": []}))
    assert find_samples(tmp_path) == tmp_path
    monkeypatch.setenv("MRRTOOL_SAMPLES", str(tmp_path))
    assert find_samples() == tmp_path
    (tmp_path / "manifest.json").write_text("{}")
    with pytest.raises(BadInput):
        load_manifest(tmp_path)
    monkeypatch.setenv("MRRTOOL_SAMPLES", str(tmp_path / "nowhere"))
    with pytest.raises(UsageError, match=r"\$MRRTOOL_SAMPLES=.*nowhere: no manifest.json there"):
        find_samples()  # a wrong folder is named, not silently replaced by the bundled samples
    monkeypatch.delenv("MRRTOOL_SAMPLES")
    assert find_samples() == mrrtool.samples_dir() == Path(mrrtool.__file__).parent / "samples"


def test_demo_where_prints_the_package_samples_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("MRRTOOL_SAMPLES", raising=False)
    done = subprocess.run([sys.executable, "-m", "mrrtool", "demo", "--where"], capture_output=True, text=True,
                          cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == REPO / "mrrtool" / "samples" and (SAMPLES / "manifest.json").is_file()


@pytest.fixture(scope="module")
def bare_package(tmp_path_factory):
    """A copy of the package without its samples (a build that left out the package data)."""
    root = tmp_path_factory.mktemp("bare")
    shutil.copytree(REPO / "mrrtool", root / "mrrtool", ignore=shutil.ignore_patterns("samples", "__pycache__"))
    return root


def test_demo_without_samples_says_so_and_never_simulates(bare_package, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MRRTOOL_SAMPLES"}
    for args in (["demo", "-o", str(tmp_path / "out")], ["demo", "--where"]):
        done = subprocess.run([sys.executable, "-m", "mrrtool", *args], capture_output=True, text=True,
                              cwd=tmp_path, env={**env, "PYTHONPATH": str(bare_package)})
        assert done.returncode == 3, done.stderr
        assert done.stderr.strip().splitlines() == [
            f"mrrtool: error: {bare_package / 'mrrtool' / 'samples'}: the bundled sample logs are not installed (no "
            "manifest.json there); run `mrrtool demo --simulate` to simulate them"]
    assert not (tmp_path / "out").exists()  # nothing simulated, nothing written


# ------------------------------------------------------------------------------------------
# the demo itself, on the bundled samples (the README's main job)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "demo-out"
    result = CliRunner().invoke(cli, ["demo", "-o", str(out), "--samples", str(SAMPLES), "--json"])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


def _sections(data):
    return {s["key"]: s for s in data["sections"]}


@pytest.mark.slow  # the demo fixture runs every analysis (about 25 s)
def test_demo_runs_every_analysis(demo):
    out, data = demo
    secs = _sections(data)
    expected = {"friction", "replay", "passive", "door", "door-path", "door-task", "fault-free",
                "fault-free-swinging", "fault-ramp", "fault-saturated", "formats"}
    assert set(secs) == expected
    failed = {k: s["error"] for k, s in secs.items() if s["status"] == "failed"}
    assert failed == {}
    # every analysis with a picture has its figures, made by the library's plot functions
    for key in expected - {"formats"}:
        assert secs[key]["figures"], f"{key}: no figure ({secs[key]['notes']})"
    assert data["robots"] == ["mobile-mrr", "mrr-2link"]
    manifest = load_manifest(SAMPLES)
    shas = {str(SAMPLES / e["file"]): e["sha256"] for e in manifest["samples"]}
    assert {i["path"]: i["sha256"] for i in data["inputs"]} == shas


@pytest.mark.slow
def test_demo_findings_match_the_truth(demo):
    _, data = demo
    secs = _sections(data)
    fit = {j["name"]: j for j in secs["friction"]["result"]["joints"]}
    truth = {"j1": {"B": 0.12, "Fc": 0.015, "Fs": 0.0152}, "j2": {"B": 0.1, "Fc": 0.0124, "Fs": 0.0143}}
    for name, params in truth.items():
        for k, v in params.items():
            assert fit[name][k] == pytest.approx(v, rel=0.05), (name, k)
    door = secs["door"]["result"]
    assert door["radius_m"] == pytest.approx(0.84, abs=0.015)
    assert door["knob_height_m"] == pytest.approx(0.40, abs=0.01)
    assert secs["door-path"]["result"]["validation"]["all_valid"] is True
    assert secs["fault-free"]["status"] == "ok"
    assert not any(j["alarm"] for j in secs["fault-free"]["result"]["joints"])
    # the default residual evaluation (glr) finds the bundled faults after 4 / 16 / 2 ms (realistic
    # noise; the ramp grows at 1 N·m/s and needs a few ms more); the thesis reports 2-3 ms noise-free
    for key, joint, fault, within_ms in (("fault-free-swinging", "j1", "free-swinging", 20),
                                         ("fault-ramp", "j2", "ramp", 50), ("fault-saturated", "j1", "saturated", 20)):
        joints = {j["name"]: j for j in secs[key]["result"]["joints"]}
        assert joints[joint]["alarm"] and joints[joint]["fault_type"] == fault, key
        assert 0 <= joints[joint]["delay_ms"] <= within_ms, key
        assert not any(j["alarm"] for n, j in joints.items() if n != joint), key
    replay = secs["replay"]["result"]["joints"]
    assert all(j["tau_max_diff"] < 1e-3 for j in replay)  # rounding of the stored sample only
    assert secs["formats"]["result"]["max_abs_difference"] == 0.0


@pytest.mark.slow
def test_demo_report_json_is_valid_under_its_schema(demo):
    """Every section's result against the schema its "schema" field names, with jsonschema."""
    out, data = demo
    doc = json.loads((out / "report.json").read_text())
    assert doc["schema"] == "mrrtool.report/1" and schema_errors(doc) == []
    assert {s["result"]["schema"] for s in doc["sections"]} == {
        "mrrtool.friction/2", "mrrtool.replay/1", "mrrtool.door/1", "mrrtool.path/1",
        "mrrtool.door-task-logs/1", "mrrtool.detection/1", "mrrtool.formats/1"}


@pytest.mark.slow
def test_demo_report_files(demo):
    out, data = demo
    page = (out / "report.html").read_text()
    n_figures = sum(len(s["figures"]) for s in data["sections"])
    assert page.count("<img ") == n_figures
    assert not re.search(r'(src|href)="(?!data:|#)', page)  # self-contained
    md = (out / "report.md").read_text()
    assert md.count("![") == n_figures
    assert all((out / m).is_file() for m in re.findall(r"\]\((report-figures/[^)]+)\)", md))
    assert json.loads((out / "report.json").read_text())["sections"] == data["sections"]


@pytest.mark.slow
def test_demo_report_in_headless_browser(demo):
    from mrrtool.report import browser_check, find_browser

    if find_browser() is None:
        pytest.skip("no chromium/chrome found (apt-get install -y chromium, or set MRRTOOL_BROWSER)")
    out, data = demo
    check = browser_check(out / "report.html")
    assert check.console == ()
    assert check.figures_decoded == sum(len(s["figures"]) for s in data["sections"]) and check.ok


def test_make_samples_pool_and_excerpt(tmp_path):
    """Simulations on a pool, excerpts cut from the written files, manifest in spec order."""
    from mrrtool import read_log
    from mrrtool.experiments.samples import SampleSpec, compare_logs, make_samples

    specs = [
        SampleSpec("a.csv.gz", ("faults",), "a", "fault_experiment", dict(duration=0.6, seed=4, pulses=False)),
        SampleSpec("cut/a.mcap", ("formats",), "cut", "excerpt", dict(of="a.csv.gz", seconds=0.2), rate_hz=100.0),
        SampleSpec("b.csv", ("passive",), "b", "fault_experiment",
                   dict(duration=0.4, seed=5, fault="saturated", fault_time=0.2)),
    ]
    manifest = make_samples(tmp_path, specs=specs, workers=2)
    assert [e["file"] for e in manifest["samples"]] == ["a.csv.gz", "cut/a.mcap", "b.csv"]
    assert load_manifest(tmp_path) == json.loads(json.dumps(manifest))
    a, cut = read_log(tmp_path / "a.csv.gz"), read_log(tmp_path / "cut" / "a.mcap")
    assert a.n_samples == 601 and cut.n_samples == 21
    assert compare_logs(cut, a.window(0.0, 0.2).select(slice(0, None, 10))) == 0.0
    assert read_log(tmp_path / "b.csv").truth_values["fault_type"] == "saturated"
    assert a.meta["sample"]["decimals"]["tau_s"] == 5
    assert np.array_equal(np.round(a.tau_s, 5), a.tau_s) and not np.array_equal(np.round(a.tau_s, 4), a.tau_s)
