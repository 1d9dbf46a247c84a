"""The bundled samples in mrrtool/samples/: present, as the manifest says, small, every format,
readable, carrying the truth their scenario promises, and reproducible from the script."""

from pathlib import Path

import numpy as np
import pytest

from mrrtool import read_log
from mrrtool.experiments.samples import compare_logs, load_manifest, make_samples, sample_specs
from mrrtool.results import sha256_of

SAMPLES = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"
MAX_TOTAL_BYTES = 4_000_000


@pytest.fixture(scope="module")
def manifest():
    return load_manifest(SAMPLES)


def test_manifest_matches_the_files(manifest):
    entries = manifest["samples"]
    assert [e["file"] for e in entries] == [s.file for s in sample_specs(manifest["seed"])]
    for e in entries:
        path = SAMPLES / e["file"]
        assert path.is_file(), f"{e['file']} listed in the manifest is missing"
        assert path.stat().st_size == e["bytes"]
        assert sha256_of(path) == e["sha256"], f"{e['file']} changed since scripts/make_samples.py wrote it"
        if e["file"].endswith((".csv", ".csv.gz")):  # a CSV's metadata is in its sidecar
            side = SAMPLES / e["sidecar"]["file"]
            assert sha256_of(side) == e["sidecar"]["sha256"], f"{side.name} changed since scripts/make_samples.py wrote it"
    listed = {e["file"] for e in entries} | {e["sidecar"]["file"] for e in entries if "sidecar" in e} | {"manifest.json"}
    on_disk = {str(p.relative_to(SAMPLES)) for p in SAMPLES.rglob("*") if p.is_file()}
    assert on_disk == listed, f"files not in the manifest: {sorted(on_disk - listed)}"


def test_samples_are_small_and_cover_every_format(manifest):
    total = sum(e["bytes"] for e in manifest["samples"])
    assert total <= MAX_TOTAL_BYTES, f"samples take {total / 1e6:.2f} MB"
    suffixes = {"".join(Path(e["file"]).suffixes[-2:]) if e["file"].endswith(".gz") else Path(e["file"]).suffix
                for e in manifest["samples"]}
    assert {".csv", ".csv.gz", ".bag", ".mcap", ".db3"} <= suffixes
    roles = [r for e in manifest["samples"] for r in e["roles"]]
    for role in ("friction", "replay", "passive", "door", "formats"):
        assert role in roles
    assert roles.count("door-task") == 2  # multi-mode and all-active


def test_fault_samples_carry_their_truth(manifest):
    kinds = set()
    for e in manifest["samples"]:
        if "faults" not in e["roles"]:
            continue
        log = read_log(SAMPLES / e["file"])
        fault = e["params"].get("fault")
        tv = log.truth_values
        assert tv["fault_type"] == (fault or "none")
        if fault:
            kinds.add(fault)
            assert tv["fault_joint"] == e["params"]["fault_joint"]
            assert tv["fault_time"] == pytest.approx(e["params"]["fault_time"])
            # the fault is near the end, with at least 0.5 s of faulty data after it
            assert log.t[-1] - tv["fault_time"] >= 0.5
        assert log.rate_hz == pytest.approx(1000.0, rel=1e-6)
        assert set(log.signals) >= {"q", "dq", "tau_cmd", "tau_s"}
    assert kinds == {"free-swinging", "ramp", "saturated"}


def test_door_samples_carry_the_door_truth(manifest):
    for e in manifest["samples"]:
        if "door-task" in e["roles"]:
            log = read_log(SAMPLES / e["file"])
            assert log.truth_values["radius"] == pytest.approx(0.84)
            assert "door_angle" in log.truth_series and log.wrench is not None and log.base is not None
            assert "estimation" in str(log.meta.get("phases"))


def test_every_format_holds_the_same_excerpt(manifest):
    files = [SAMPLES / e["file"] for e in manifest["samples"] if "formats" in e["roles"]]
    logs = [read_log(f) for f in files]
    for f, log in zip(files[1:], logs[1:]):
        assert compare_logs(log, logs[0]) == 0.0, f"{f.name} differs from {files[0].name}"
    assert logs[0].n_samples == 201 and logs[0].joint_names == ("j1", "j2")


def test_samples_are_reproducible(manifest, tmp_path):
    """Regenerating a sample with the script's seed gives the bundled data, up to a flip of the
    last stored decimal in a few samples (a last-bit difference landing on a rounding boundary).
    If this fails, the simulator changed: re-run scripts/make_samples.py."""
    specs = [s for s in sample_specs(manifest["seed"]) if s.file == "passive-test.csv.gz"]
    made = make_samples(tmp_path, seed=manifest["seed"], specs=specs)
    assert made["samples"][0]["file"] == "passive-test.csv.gz"
    again, bundled = read_log(tmp_path / "passive-test.csv.gz"), read_log(SAMPLES / "passive-test.csv.gz")
    assert np.array_equal(again.t, bundled.t) and again.joint_names == bundled.joint_names
    for name, decimals in manifest["decimals"].items():
        a, b = getattr(again, name), getattr(bundled, name)
        assert (a is None) == (b is None), name
        if a is None:
            continue
        diff = np.abs(a - b)
        assert diff.max() <= 1.001 * 10.0 ** -decimals, f"{name} differs by {diff.max():.3g}"
        assert np.count_nonzero(diff) <= 1e-3 * diff.size, f"{name}: {np.count_nonzero(diff)} samples differ"
    assert again.truth_values == bundled.truth_values
