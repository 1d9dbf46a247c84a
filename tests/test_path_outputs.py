"""plan-path outputs: ``time`` as the CSV's time column (older ``t`` files still read), and a TUM
trajectory in the odometry frame and clock of the estimate's log (``--frame odom``)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import mrrtool
from mrrtool.cli import cli
from mrrtool.io.pathfile import read_path_csv
from mrrtool.io.tum import read_tum

DOOR_LOG = mrrtool.samples_dir() / "door-task.csv.gz"


def _run(*args):
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exit_code == 0, res.output
    return res


@pytest.fixture(scope="module")
def odom_log(tmp_path_factory):
    """The door-task sample with its odometry in another frame and clock: the base poses turned by
    0.7 rad and moved by (5, -2) m, the stamps starting at a Unix time."""
    folder = tmp_path_factory.mktemp("odom")
    log = mrrtool.read_log(DOOR_LOG)
    phi, shift = 0.7, np.array([5.0, -2.0])
    c, s = math.cos(phi), math.sin(phi)
    xy = log.base[:, :2] @ np.array([[c, s], [-s, c]]) + shift
    base = np.column_stack([xy, np.angle(np.exp(1j * (log.base[:, 2] + phi)))])
    moved = log.replace(base=base, t0_ns=1_700_000_000_000_000_000)
    path = folder / "door-odom.csv"
    mrrtool.write_log(moved, path)
    door = folder / "door.json"
    door.write_text(_run("estimate-door", path, "--json").stdout)
    return moved, door, (phi, shift), folder


def test_path_csv_has_a_time_column_and_old_files_still_read(odom_log, tmp_path):
    _, door, _, _ = odom_log
    _run("plan-path", door, "--mc-runs", "0", "-o", tmp_path / "p.csv")
    text = (tmp_path / "p.csv").read_text()
    assert text.startswith("time,x,y,yaw,v,omega,door_angle,q1,q4\n")
    new = read_path_csv(tmp_path / "p.csv")
    old = tmp_path / "old.csv"  # the layout before: a comment line, then a header with t
    old.write_text("# mrrtool.path/1 {}\n" + text.replace("time,", "t,", 1))
    assert set(read_path_csv(old)) == set(new) and np.array_equal(read_path_csv(old)["time"], new["time"])
    bad = tmp_path / "bad.csv"
    bad.write_text(text.replace("time,x", "time,z", 1))
    with pytest.raises(mrrtool.BadInput, match="expected the columns time,x,y,yaw"):
        read_path_csv(bad)


def test_tum_in_the_odometry_frame_and_clock(odom_log, tmp_path):
    log, door, (phi, shift), _ = odom_log
    _run("plan-path", door, "--mc-runs", "0", "-o", tmp_path / "door.tum")
    _run("plan-path", door, "--mc-runs", "0", "--frame", "odom", "-o", tmp_path / "odom.tum")
    in_door, in_odom = read_tum(tmp_path / "door.tum"), read_tum(tmp_path / "odom.tum")
    t_end = json.loads(door.read_text())["window_s"][1]
    # the clock: the log's, from the end of the estimation window
    assert in_door.t0_ns == 0 and in_odom.t0_ns == log.t0_ns + round(t_end * 1e9)
    np.testing.assert_array_equal(in_odom.t, in_door.t)
    # the first pose is the recorded odometry there
    recorded = np.array([np.interp(t_end, log.t, log.base[:, k]) for k in range(3)])
    np.testing.assert_allclose(in_odom.xyz[0, :2], recorded[:2], atol=1e-6)
    assert abs(np.angle(np.exp(1j * (in_odom.yaw[0] - recorded[2])))) < 1e-6
    # every pose: the door-frame path moved by the odometry's transform of the door frame (the
    # sample's base was in the door frame: the transform is the one applied above), up to the
    # estimate's own error: its base pose is 2.7 mm from the recorded one at the window's end
    c, s = math.cos(phi), math.sin(phi)
    expected = in_door.xyz[:, :2] @ np.array([[c, s], [-s, c]]) + shift
    np.testing.assert_allclose(in_odom.xyz[:, :2], expected, atol=4e-3)
    np.testing.assert_allclose(np.angle(np.exp(1j * (in_odom.yaw - in_door.yaw - phi))), 0, atol=2e-3)


def test_frame_odom_needs_a_tum_output_and_a_base(odom_log, tmp_path):
    _, door, _, folder = odom_log
    res = CliRunner().invoke(cli, ["plan-path", str(door), "--frame", "odom", "-o", str(tmp_path / "p.csv")])
    assert res.exit_code == 2 and "--frame odom writes a TUM trajectory (.tum, for evo), not csv" in res.stderr
    no_base = folder / "no-base.csv"
    log = mrrtool.read_log(folder / "door-odom.csv")
    mrrtool.write_log(log.replace(base=None), no_base)
    doc = json.loads(door.read_text())
    doc["inputs"] = [{"path": str(no_base), "sha256": None}]
    (tmp_path / "d.json").write_text(json.dumps(doc))
    res = CliRunner().invoke(cli, ["plan-path", str(tmp_path / "d.json"), "--mc-runs", "0", "--frame", "odom",
                                   "-o", str(tmp_path / "p.tum")])
    assert res.exit_code == 3 and f"{no_base}: no base pose (odometry, /odom)" in res.stderr
    assert not (tmp_path / "p.tum").exists()


def test_start_time_stamps_the_tum(odom_log, tmp_path):
    _, door, _, _ = odom_log
    _run("plan-path", door, "--mc-runs", "0", "--start-time", "1700000123.5", "-o", tmp_path / "p.tum")
    assert read_tum(tmp_path / "p.tum").t0_ns == 1_700_000_123_500_000_000
