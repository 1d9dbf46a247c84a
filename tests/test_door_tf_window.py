"""estimate-door from /tf and pose topics: only the window is read, gaps in it and --max-gap,
Odometry and PoseWithCovarianceStamped topics, static chains, results in the frames given."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from door_poses import HINGE_B, KNOB_Z, RADIUS, TOOL_IN_TORSO, grasp_track, write_grasp_log
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

from mrrtool.cli import cli
from mrrtool.door_source import estimate_door_from_source
from mrrtool.robot import load_robot

ROBOT = load_robot("mobile-mrr")
N = 2000
T = np.linspace(0.0, 20.0, N)  # grasp_track's times; the log's time base is 1 s (lead_s) earlier


def _run(*args):
    return CliRunner().invoke(cli, ["estimate-door", *map(str, args)], catch_exceptions=False)


def _json(*args):
    res = _run(*args, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _span(i, j):
    """The gap left by dropping poses i..j-1, as the messages give it (log time: 1 s lead)."""
    a, b = T[i - 1] + 1.0, T[j] + 1.0
    return f"{a:.3f}-{b:.3f} s ({b - a:.3f} s long)"


def _accurate(d):
    """The accuracy targets of the /tf path (tests/test_door_poses.py): r within 8 mm, hinge within 10 mm."""
    assert abs(d["radius_m"] - RADIUS) <= 8e-3
    assert np.hypot(*(np.array(d["hinge_in_base_m"]) - HINGE_B)) <= 10e-3
    assert d["knob_height_m"] == pytest.approx(KNOB_Z, abs=1e-3)


# ---------------------------------------------------------------------------------------
# only the window is read


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_a_gap_outside_the_window_does_not_matter(tmp_path, kind):
    ext = "bag" if kind == "ros1" else "mcap"
    gappy, *_ = write_grasp_log(tmp_path / f"gap.{ext}", kind, gaps=[(50, 150), (1900, 1950)], seed=4)
    clean, *_ = write_grasp_log(tmp_path / f"clean.{ext}", kind, seed=4)
    for args in (["--ee-frame", "tool"], ["--ee-topic", "/tool_pose", "--base-frame", "base_link"]):
        whole = _run(gappy, *args)
        assert whole.exit_code == 3 and "2 gap(s)" in whole.stderr  # the whole track holds both gaps
        d = _json(gappy, *args, "--window", "3:19.5")  # both gaps outside
        assert d["window_s"][0] >= 3.0 and d["window_s"][1] <= 19.5 and d["warnings"] == []
        _accurate(d)
        same = _json(clean, *args, "--window", "3:19.5")
        for key in ("radius_m", "knob_height_m", "theta2d_rad", "n_samples", "window_s"):
            assert d[key] == pytest.approx(same[key], abs=1e-12), key  # as if the gaps were not there
        np.testing.assert_allclose(d["hinge_in_base_m"], same["hinge_in_base_m"], atol=1e-12)


def test_the_estimation_phase_is_the_window_when_none_is_given(tmp_path):
    """A log recording phases.estimation: a gap outside the phase does not matter, one inside does."""
    from mrrtool.io.poses import phase_window

    phase = {"phases": {"estimation": [3.0, 19.5]}}
    outside, *_ = write_grasp_log(tmp_path / "out.bag", gaps=[(50, 150)], meta=phase, seed=4)
    d = _json(outside, "--ee-frame", "tool")
    assert d["window_s"][0] >= 3.0 and d["window_s"][1] <= 19.5 and d["warnings"] == []
    _accurate(d)
    inside, *_ = write_grasp_log(tmp_path / "in.bag", gaps=[(800, 900)], meta=phase, seed=4)
    res = _run(inside, "--ee-topic", "/tool_pose")
    assert res.exit_code == 3 and f"1 gap(s) in the estimation window 3.000:19.500 s: pose topic /tool_pose " \
                                  f"{_span(800, 900)}" in res.stderr
    assert phase_window({"phases": {"estimation": "bad"}}) is None and phase_window({}) is None


def test_a_gap_inside_the_window_names_its_span_and_max_gap_accepts_it(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "gap.bag", gaps=[(800, 900)], seed=4)  # 1.01 s of poses missing mid-arc
    span = _span(800, 900)
    for args in (["--ee-frame", "tool"], ["--ee-topic", "/tool_pose"]):
        res = _run(path, *args, "--window", "2:18")
        assert res.exit_code == 3, res.output
        assert len(res.stderr.splitlines()) == 1
        assert "1 gap(s) in the estimation window 2.000:18.000 s: " in res.stderr and span in res.stderr
        assert "max_gap (s) accepts" in res.stderr
        short = _run(path, *args, "--max-gap", "1")
        assert short.exit_code == 3 and "longer than max_gap = 1 s" in short.stderr and span in short.stderr
    d = _json(path, "--ee-frame", "tool", "--max-gap", "1.5")
    _accurate(d)
    assert d["n_samples"] == N - 100
    assert d["warnings"] == [f"max_gap = 1.5 s: accepted 1 gap(s) without poses (the fit uses the poses either side): "
                             f"transform torso -> tool (/tf) {span}"]
    res = _run(path, "--ee-topic", "/tool_pose", "--base-frame", "base_link", "--max-gap", "1.5")
    assert res.exit_code == 0 and f"warning: {path}: max_gap = 1.5 s: accepted 1 gap(s)" in res.stderr
    assert f"pose topic /tool_pose {span}" in res.stderr


def test_a_window_starting_inside_a_gap_reports_it(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "gap.bag", gaps=[(800, 900)], n=N)
    res = _run(path, "--ee-frame", "tool", "--window", f"{T[850] + 1.0:.3f}:18")  # 0.5 s without a pose, then poses
    assert res.exit_code == 3 and _span(800, 900) in res.stderr
    assert _run(path, "--ee-frame", "tool", "--window", f"{T[900] + 1.0:.4f}:18").exit_code == 0  # 2 us before: fine
    assert _run(path, "--ee-frame", "tool", "--window", f"6:{T[803] + 1.0:.3f}").exit_code == 0  # 40 ms of it: fine


def test_an_interpolated_edge_gap_in_the_window_is_noted_as_interpolated(tmp_path):
    """base_link -> torso recorded on /tf at 5 Hz with a gap: the chain interpolates it across the gap."""
    t, pos, rot = grasp_track(seed=4)
    t_ns = 10**18 + np.rint(t * 1e9).astype(np.int64)
    off, r_off = TOOL_IN_TORSO
    slow_t = t_ns[::20]  # 5 Hz, torso still in fact (so the estimate stays exact) but recorded as moving
    keep = np.ones(len(slow_t), bool)
    keep[40:50] = False  # from slow_t[39] to slow_t[50]: 7.80 s to 10.01 s
    span = f"{T[780]:.3f}-{T[1000]:.3f} s ({T[1000] - T[780]:.3f} s long)"  # the log starts with the poses
    torso = Motion("base_link", "torso", slow_t[keep], np.tile(off, (int(keep.sum()), 1)) + 1e-6 * keep[keep, None],
                   Rotation.from_quat(np.tile(r_off.as_quat(), (int(keep.sum()), 1))))
    inv = r_off.inv()
    tool = Motion("torso", "tool", t_ns, inv.apply(pos - off), inv * rot)
    path = write_tf_log(tmp_path / "slow.bag", tf=[tool, torso], joint_t_ns=t_ns)
    res = _run(path, "--ee-frame", "tool")
    assert res.exit_code == 3 and f"transform base_link -> torso (/tf) {span}" in res.stderr
    assert _run(path, "--ee-frame", "tool", "--window", "11:20").exit_code == 0  # not interpolated there
    d = _json(path, "--ee-frame", "tool", "--max-gap", "3")
    assert d["warnings"] == [f"max_gap = 3 s: interpolated across 1 gap(s): transform base_link -> torso (/tf) {span}"]
    _accurate(d)


# ---------------------------------------------------------------------------------------
# pose topic types


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_odometry_and_pose_with_covariance_give_the_transformstamped_result(tmp_path, kind):
    path, *_ = write_grasp_log(tmp_path / f"g.{'bag' if kind == 'ros1' else 'mcap'}", kind, topics=True, seed=3)
    for base in ([], ["--base-frame", "base_link"]):
        ref = _json(path, "--ee-topic", "/tool_tf", *base)
        for topic in ("/tool_odom", "/tool_pose_cov"):
            d = _json(path, "--ee-topic", topic, *base)
            assert d["pose_source"] == ref["pose_source"].replace("/tool_tf", topic)
            for key in ("radius_m", "knob_height_m", "theta2d_rad", "arc_deg", "rms_m", "n_samples",
                        "orientation_noise_rad"):
                assert d[key] == pytest.approx(ref[key], abs=1e-9), (topic, key)
            np.testing.assert_allclose(d["hinge_in_base_m"], ref["hinge_in_base_m"], atol=1e-9)
            for key, (lo, hi) in ref["ci95"].items():
                assert d["ci95"][key] == pytest.approx([lo, hi], abs=1e-9)
        assert d["fit"] == "pose-aided"
    _accurate(ref)  # in base_link


# ---------------------------------------------------------------------------------------
# static chains


def _static_log(tmp_path):
    t_ns = 10**18 + np.arange(300) * 10_000_000
    still = Motion("torso", "tool", t_ns, np.tile([0.5, 0.0, 0.3], (300, 1)), Rotation.identity(300))
    mount = Motion("base_link", "torso", t_ns[:1], [[0.2, 0.0, 0.6]], Rotation.identity(1))
    cam = Motion("base_link", "camera", t_ns[:1], [[0.1, 0.0, 1.0]], Rotation.identity(1))
    return write_tf_log(tmp_path / "static.bag", tf=[still], static=[mount, cam], poses={"/still": still},
                        joint_t_ns=t_ns + 928_800_000_000)  # joint states start 928.8 s after the transforms


@pytest.mark.parametrize(("args", "why"), [
    (["--ee-frame", "camera"], "the /tf chain base_link -> camera is static: it holds only static transforms: "
                               "base_link -> camera (/tf_static, one sample)"),
    (["--ee-frame", "torso", "--base-frame", "torso"], "the /tf chain torso -> torso is static: it joins a frame to itself"),
    (["--ee-frame", "base_link"], "the /tf chain base_link -> base_link is static"),  # the default base: itself
    (["--ee-frame", "tool"], "the /tf chain base_link -> tool is static: its transforms never change: "
                             "torso -> tool (/tf, 300 equal samples)"),
    (["--ee-topic", "/still"], "pose topic /still is static: it never changes (300 equal poses)"),
    (["--ee-topic", "/still", "--base-frame", "camera"], "pose topic /still is static"),
])
def test_a_static_chain_says_so_in_one_line_and_exits_3(tmp_path, args, why):
    res = _run(_static_log(tmp_path), *args)
    assert res.exit_code == 3, res.output
    (line,) = res.stderr.splitlines()
    assert why in line and "moving in the base frame" in line
    assert "window" not in line and "poses" not in line.split("static")[0]


# ---------------------------------------------------------------------------------------
# results in the frames given


def test_knob_height_and_hinge_are_in_the_base_frame_whatever_the_robot_mount(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "g.bag", seed=5)
    high = dataclasses.replace(ROBOT, arm=dataclasses.replace(ROBOT.arm, mount=(0.1, 0.05, 0.9)))
    ests = [estimate_door_from_source(str(path), robot, ee_frame="tool", base_frame="base_link") for robot in (ROBOT, high)]
    for est in ests:
        assert est.knob_height == pytest.approx(KNOB_Z, abs=1e-3)
        lo, hi = est.ci95["knob_height_m"]
        assert lo < est.knob_height < hi and lo == pytest.approx(est.knob_height - 1.96 * est.sigma["knob_height_m"], rel=1e-2)
        assert est.to_dict()["knob_height_above_floor_m"] is None
    a, b = ests
    assert b.knob_height == pytest.approx(a.knob_height, abs=1e-12)  # not above the robot file's mount
    np.testing.assert_allclose(b.hinge_in_base, a.hinge_in_base, atol=1e-12)
    assert b.radius == pytest.approx(a.radius, abs=1e-12)
    assert a.theta2d != pytest.approx(b.theta2d)  # the robot file still sets theta2d (its mount height)
    # in another base frame (torso: 0.2 m ahead, 0.6 m up, turned 0.3 rad), the same door seen from there
    torso = estimate_door_from_source(str(path), ROBOT, ee_frame="tool", base_frame="torso")
    off, r_off = TOOL_IN_TORSO
    want = r_off.inv().apply(np.append(a.hinge_in_base, 0.0) - off)[:2]
    np.testing.assert_allclose(torso.hinge_in_base, want, atol=1e-9)
    assert torso.knob_height == pytest.approx(a.knob_height - off[2], abs=1e-9)


def test_without_joint_states_times_start_at_the_tracks_first_pose(tmp_path):
    t, pos, rot = grasp_track(seed=2)
    t_ns = 10**18 + 500_000_000 + np.rint(t * 1e9).astype(np.int64)
    tool = Motion("base_link", "tool", t_ns, pos, rot)
    path = write_tf_log(tmp_path / "nojoints.mcap", "mcap", tf=[tool], odometry={"/tool_odom": tool})
    for args in (["--ee-frame", "tool"], ["--ee-topic", "/tool_odom"], ["--ee-topic", "/tool_odom", "--base-frame", "base_link"]):
        d = _json(path, *args, "--window", "2:")
        assert d["window_s"][0] == pytest.approx(T[T >= 2.0][0], abs=1e-9) and d["window_s"][1] == pytest.approx(20.0)
        _accurate(d)


@pytest.mark.parametrize("topics", [False, True])
def test_a_broken_base_chain_elsewhere_in_the_file_does_not_matter(tmp_path, topics):
    """odom -> base_link with a gap (and, with ``topics``, two topics that could carry the base):
    read_log refuses the file's base signal, the grasp track, which needs none, does not."""
    from mrrtool.errors import BadInput
    from mrrtool.io import read_log

    t, pos, rot = grasp_track(seed=6)
    t_ns = 10**18 + np.rint(t * 1e9).astype(np.int64)
    keep = np.ones(N, bool)
    keep[500:700] = False
    odom = Motion("odom", "base_link", t_ns[keep], np.zeros((int(keep.sum()), 3)), Rotation.identity(int(keep.sum())))
    tool = Motion("base_link", "tool", t_ns, pos, rot)
    extra = {"poses": {"/a": tool}, "odometry": {"/b": tool}} if topics else {}
    path = write_tf_log(tmp_path / "base.bag", tf=[odom, tool], joint_t_ns=t_ns, **extra)
    with pytest.raises(BadInput, match="2 topics of a type that carries it" if topics else
                       "transform odom -> base_link .* 4.992-7.004 s"):
        read_log(path)
    for args in (["--ee-frame", "tool"], ["--ee-topic", "/b"]) if topics else (["--ee-frame", "tool"],):
        _accurate(_json(path, *args))
