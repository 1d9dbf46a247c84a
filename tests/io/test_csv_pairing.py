"""A CSV and its sidecar are one pair: the sidecar records the size and sha256 of its CSV, the two
are renamed sidecar first, and a reader that finds another run's sidecar beside a CSV warns and
does not use it. The input's sha256 of a result is the one taken while the CSV was read."""

import hashlib
import json
import multiprocessing
import os
import subprocess
import sys

import numpy as np
import pytest

from mrrtool import JointLog, read_log, write_log
from mrrtool.digests import sha256_of
from mrrtool.io import read_raw
from mrrtool.io.csvlog import sidecar_path

ROUNDS = 40


def _log(writer: int, n: int = 300) -> JointLog:
    """A log whose values and start time say which writer made it."""
    t = np.arange(n) / 1000.0
    q = np.full((n, 2), float(writer)) + t[:, None]
    return JointLog(t=t, joint_names=("j1", "j2"), q=q, t0_ns=1_000_000_000 * (writer + 1),
                    truth={"writer": writer}, meta={"scenario": f"writer-{writer}"})


def _writer(writer: int, target: str, barrier, rounds: int) -> None:
    log = _log(writer, 300 + 700 * writer)  # files of different sizes, written at different speeds
    for _ in range(rounds):
        barrier.wait()
        write_log(log, target)
        barrier.wait()


@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz"])
def test_two_concurrent_writers_never_leave_a_pair_that_reads_as_one(tmp_path, name):
    """Two processes write the same CSV at the same moment, round after round. Whatever pair is
    left, a read either uses the metadata of the run whose rows it read, or warns and uses none."""
    target = tmp_path / name
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(3)
    writers = [ctx.Process(target=_writer, args=(k, str(target), barrier, ROUNDS)) for k in (0, 1)]
    for p in writers:
        p.start()
    outcomes = []
    try:
        for _ in range(ROUNDS):
            barrier.wait()  # both write
            barrier.wait()  # both done
            raw = read_raw(target)
            q = raw.streams["q"].values
            writer = int(q[0, 0])  # the rows are one writer's, whole
            assert q.shape[0] == 300 + 700 * writer
            np.testing.assert_array_equal(q, _log(writer, q.shape[0]).q)
            if raw.meta.get("skipped"):
                assert raw.t0_ns == 0 and raw.truth_values == {}
                assert raw.meta["skipped"] == [
                    f"the metadata in {sidecar_path(target)} does not describe {target} (written by another "
                    f"run?); not used{raw.meta['skipped'][0].split('not used', 1)[1]}"]
                outcomes.append("warned")
            else:
                assert raw.t0_ns == 1_000_000_000 * (writer + 1) and raw.truth_values == {"writer": writer}
                outcomes.append("paired")
    except BaseException:
        barrier.abort()  # writers still waiting for a failed round stop instead of waiting forever
        raise
    finally:
        for p in writers:
            p.join(timeout=60)
    assert all(p.exitcode == 0 for p in writers)
    assert "paired" in outcomes  # the check is not vacuous
    assert sorted(os.listdir(tmp_path)) == sorted([target.name, sidecar_path(target).name])  # no part files


def test_another_runs_sidecar_is_one_warning_and_not_used(tmp_path):
    a = write_log(_log(0), tmp_path / "a.csv")
    b = write_log(_log(1), tmp_path / "b.csv")
    os.replace(sidecar_path(b), sidecar_path(a))  # a.csv with the sidecar of b.csv's run: same columns
    back = read_log(a)
    np.testing.assert_array_equal(back.q, _log(0).q)
    assert back.t0_ns == 0 and "writer" not in back.truth and "scenario" not in back.meta
    out = subprocess.run([sys.executable, "-m", "mrrtool", "convert", str(a), str(tmp_path / "a.mcap")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    warnings = [line for line in out.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and warnings[0].startswith(
        f"mrrtool: warning: {a}: the metadata in {sidecar_path(a)} does not describe {a} (written by another run?); "
        "not used")
    assert read_log(tmp_path / "a.mcap").t0_ns == 0  # the stale start time did not travel on


def test_a_csv_changed_after_it_was_written_keeps_its_rows_and_loses_the_stale_metadata(tmp_path):
    path = write_log(_log(0), tmp_path / "run.csv")
    path.write_bytes(path.read_bytes().replace(b"0.001,", b"0.0011,", 1))  # an edit: same columns, same size + 1
    raw = read_raw(path)
    assert raw.meta["skipped"][0].startswith(f"the metadata in {sidecar_path(path)} does not describe")
    assert raw.streams["q"].t[1] == pytest.approx(0.0011)


def test_a_sidecar_of_other_columns_is_not_used_with_the_warning(tmp_path, full_log):
    import pandas as pd

    path = write_log(full_log, tmp_path / "log.csv")
    pd.read_csv(path).drop(columns=["j1/dq"]).to_csv(path, index=False)
    raw = read_raw(path)
    assert "it lists the columns" in raw.meta["skipped"][0] and raw.t0_ns == 0


def test_the_sidecar_records_the_size_and_sha256_of_its_csv(tmp_path, full_log):
    for name in ("log.csv", "log.csv.gz"):
        path = write_log(full_log, tmp_path / name)
        side = json.loads(sidecar_path(path).read_text())
        data = path.read_bytes()
        assert side["csv_bytes"] == len(data) and side["csv_sha256"] == hashlib.sha256(data).hexdigest()


def test_an_older_sidecar_without_the_hash_is_used_without_a_warning(tmp_path, full_log):
    path = write_log(full_log, tmp_path / "log.csv")
    side = json.loads(sidecar_path(path).read_text())
    del side["csv_bytes"], side["csv_sha256"]
    sidecar_path(path).write_text(json.dumps(side))
    raw = read_raw(path)
    assert "skipped" not in raw.meta and raw.t0_ns == full_log.t0_ns


def test_a_path_csv_sidecar_records_its_csv(tmp_path):
    import math

    from mrrtool.door.estimation import DoorEstimate
    from mrrtool.io.pathfile import path_csv_text, write_path
    from mrrtool.planning.planner import plan_path
    from mrrtool.robot import load_robot

    est = DoorEstimate(  # the planner's docstring example: radius 0.84 m, hinged on the right
        method="geometric", radius=0.84, knob_height=0.4, hinge_in_base=np.array([1.125, -0.84]),
        hinge_in_arm=np.array([-0.84, -0.825]), base_in_door_frame=np.array([0.84, 0.825]),
        base_pose=np.array([0.84, 1.125, -math.pi / 2]), side=1, door_angle_start=0.0,
        door_angle_end=math.radians(12.0), grasp_yaw=0.0, theta2d=0.443, theta3d=-0.443,
        arc_deg=12.0, rms=0.0, n_samples=0, window=(0.0, 3.0))
    bp = plan_path(est, load_robot("mobile-mrr"), open_angle_deg=60.0, mc_runs=0)
    out = write_path(bp, tmp_path / "path.csv")
    side = json.loads(sidecar_path(out).read_text())
    assert out.read_text() == path_csv_text(bp)
    assert side["csv_bytes"] == out.stat().st_size
    assert side["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz"])
def test_the_input_sha256_is_the_one_taken_while_reading(tmp_path, name):
    """After a read, ``sha256_of`` does not read the file again: rewritten in place with the same
    size and modification time, it still gives the digest of the bytes that were read."""
    path = write_log(_log(0), tmp_path / name)
    data = path.read_bytes()
    read_log(path)
    st = path.stat()
    with open(path, "r+b") as fh:  # same inode, same size
        fh.write(bytes(len(data)))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert sha256_of(path) == hashlib.sha256(data).hexdigest()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1))  # changed, as far as the file system tells: hashed anew
    assert sha256_of(path) == hashlib.sha256(bytes(len(data))).hexdigest()


@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz"])
def test_the_json_input_hash_is_the_files(tmp_path, name):
    path = write_log(_log(1), tmp_path / name)
    out = subprocess.run([sys.executable, "-m", "mrrtool", "inspect", str(path), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    inputs = json.loads(out.stdout)["inputs"]
    assert inputs == [{"path": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}]
