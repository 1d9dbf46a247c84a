"""Door estimation from recorded grasp poses (/tf chains, pose topics) and the pose-aided fit."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from door_poses import HINGE_B, KNOB_Z, RADIUS, grasp_track, write_grasp_log

from mrrtool.cli import cli
from mrrtool.door.estimation import circle_covariance, door_estimate_from_dict, estimate_door_from_poses, fit_circle_geometric
from mrrtool.door.pose_fit import GRASP_Z, check_rigid_grasp, fit_arc_with_yaw
from mrrtool.robot import load_robot

ROBOT = load_robot("mobile-mrr")


def _run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def _errors(est):
    return abs(est.radius - RADIUS), float(np.hypot(*(est.hinge_in_base - HINGE_B)))


# ---------------------------------------------------------------------------------------
# the pose-aided fit on seeded arcs


@pytest.mark.parametrize(("arc", "target"), [(10.0, 2e-3), (15.0, 1e-3)])
def test_pose_aided_fit_meets_its_targets_and_beats_position_only(arc, target):
    """30 arcs, 2000 poses, 1 mm position and 1 mrad yaw noise: median |dr| <= 2 mm at 10 deg, <= 1 mm at 15."""
    pose, position, noise = [], [], []
    for seed in range(30):
        t, pos, rot = grasp_track(arc_deg=arc, seed=seed)
        est = estimate_door_from_poses(t, pos, rot, ROBOT)
        only = estimate_door_from_poses(t, pos, rot, ROBOT, fit="position")
        assert est.fit == "pose-aided" and only.fit == "position-only" and est.grasp_check.rigid
        pose.append(_errors(est)[0])
        position.append(_errors(only)[0])
        noise.append(est.yaw_noise)
    assert np.median(pose) <= target
    assert np.median(position) > 3 * np.median(pose)  # the position-only fit is curvature-limited
    assert np.median(noise) == pytest.approx(1e-3, rel=0.15)  # the orientation noise, from the residuals


def test_pose_aided_intervals_cover_the_truth():
    hits, n = np.zeros(2), 100
    for seed in range(n):
        t, pos, rot = grasp_track(arc_deg=10.0, n=500, seed=100 + seed)
        est = estimate_door_from_poses(t, pos, rot, ROBOT)
        hits += [est.ci95["radius_m"][0] <= RADIUS <= est.ci95["radius_m"][1],
                 est.ci95["hinge_in_base_x_m"][0] <= HINGE_B[0] <= est.ci95["hinge_in_base_x_m"][1]]
    assert np.all(np.abs(hits / n - 0.95) <= 0.05), hits / n


def test_slipping_grasp_warns_and_falls_back_to_position_only():
    for seed in range(10):
        t, pos, rot = grasp_track(arc_deg=15.0, slip_deg=5.0, seed=seed)
        est = estimate_door_from_poses(t, pos, rot, ROBOT)
        only = estimate_door_from_poses(t, pos, rot, ROBOT, fit="position")
        assert est.fit == "position-only" and not est.grasp_check.rigid
        assert est.grasp_check.ratio > 1.25  # 15 deg of arc for 10 deg of yaw (the slip is not linear in the angle)
        assert any("does not turn with the door" in w and "position-only" in w for w in est.warnings)
        assert est.radius == only.radius  # no worse than the position-only fit: it is that fit
        forced = estimate_door_from_poses(t, pos, rot, ROBOT, fit="pose")
        assert forced.fit == "pose-aided" and "using it anyway" in forced.warnings[0]


def test_rigid_grasp_check_passes_on_rigid_grasps_and_scales_with_slip():
    zs = []
    for seed in range(30):
        t, pos, rot = grasp_track(arc_deg=10.0, seed=seed)
        yaw = (rot * rot[0].inv()).as_euler("ZYX")[:, 0]  # increments about z (the tool itself is pitched 90 deg)
        c = fit_circle_geometric(pos[:, :2])
        cov, _ = circle_covariance(pos[:, :2], *c)
        zs.append(check_rigid_grasp(pos[:, :2], yaw, c[:2], cov[:2, :2]).z)
        if seed == 0:
            fit = fit_arc_with_yaw(pos[:, :2], yaw, c)
            assert fit.r == pytest.approx(RADIUS, abs=2e-3) and fit.sigma_position == pytest.approx(1e-3, rel=0.1)
    assert max(abs(z) for z in zs) < GRASP_Z
    assert 0.5 < np.std(zs) < 1.5  # the sigma of the check is the spread it shows


def test_tilted_hinge_warns_with_the_tilt():
    t, pos, rot = grasp_track(arc_deg=15.0, tilt_deg=6.0, seed=1)
    est = estimate_door_from_poses(t, pos, rot, ROBOT)
    assert math.degrees(est.arc_tilt) == pytest.approx(6.0, abs=0.6)
    assert any(w.startswith(f"the arc is tilted {math.degrees(est.arc_tilt):.1f} deg") for w in est.warnings)
    level = estimate_door_from_poses(*grasp_track(arc_deg=15.0, seed=1), ROBOT)
    assert not any("tilted" in w for w in level.warnings) and math.degrees(level.arc_tilt) < 1.0


def test_knob_out_of_the_robots_reach_leaves_theta2d_undefined():
    t, pos, rot = grasp_track(arc_deg=15.0, noise=0.0, yaw_noise=0.0)
    est = estimate_door_from_poses(t, pos + [0, 0, 1.5], rot, ROBOT)
    assert math.isnan(est.theta2d) and "out of reach" in est.warnings[-1]
    assert est.radius == pytest.approx(RADIUS, abs=1e-9)
    with pytest.raises(Exception, match="theta2d_rad is null"):
        door_estimate_from_dict(json.loads(json.dumps(est.to_dict(), default=float).replace("NaN", "null")))


# ---------------------------------------------------------------------------------------
# the command on ROS logs


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_estimate_door_from_tf_meets_the_accuracy_target_and_feeds_plan_path(tmp_path, kind):
    """A 15 deg /tf arc with 1 mm noise: radius within 8 mm, hinge within 10 mm; plan-path reads it."""
    path, t, *_ = write_grasp_log(tmp_path / f"grasp.{'bag' if kind == 'ros1' else 'mcap'}", kind, seed=4)
    est_json = tmp_path / "door.json"
    res = _run(["estimate-door", str(path), "--ee-frame", "tool", "--json", "-o", str(est_json)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["fit"] == "pose-aided" and d["pose_source"] == "/tf base_link -> tool"
    assert abs(d["radius_m"] - RADIUS) <= 8e-3
    assert np.hypot(*(np.array(d["hinge_in_base_m"]) - HINGE_B)) <= 10e-3
    assert d["knob_height_m"] == pytest.approx(KNOB_Z, abs=1e-3)  # in the base frame, not above the robot's mount
    assert d["knob_height_above_floor_m"] is None  # the floor is not in the recorded frames
    assert d["window_s"][0] == pytest.approx(1.0, abs=1e-6)  # the log's time origin: the first joint state
    assert d["grasp_check"]["rigid"] and d["door_angle_end_deg"] == pytest.approx(15.0, abs=0.3)
    assert d["ci95"]["radius_m"][0] < RADIUS < d["ci95"]["radius_m"][1]
    plan = _run(["plan-path", str(est_json), "--mc-runs", "0", "--json"])
    assert plan.exit_code == 0, plan.output
    assert json.loads(plan.stdout)["schema"].startswith("mrrtool.path/")


def test_pose_topic_gives_the_tf_result_and_composes_with_the_base_frame(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "grasp.bag", seed=2)
    via_tf = json.loads(_run(["estimate-door", str(path), "--ee-frame", "/tool", "--base-frame", "base_link",
                              "--json"]).stdout)
    res = _run(["estimate-door", str(path), "--ee-topic", "/tool_pose", "--base-frame", "base_link", "--json"])
    assert res.exit_code == 0, res.output
    via_topic = json.loads(res.stdout)
    assert via_topic["pose_source"] == "/tool_pose in base_link"
    assert via_topic["radius_m"] == pytest.approx(via_tf["radius_m"], abs=1e-9)
    np.testing.assert_allclose(via_topic["hinge_in_base_m"], via_tf["hinge_in_base_m"], atol=1e-9)
    in_torso = json.loads(_run(["estimate-door", str(path), "--ee-topic", "/tool_pose", "--json"]).stdout)
    assert in_torso["pose_source"] == "/tool_pose in torso"
    assert in_torso["radius_m"] == pytest.approx(via_tf["radius_m"], abs=1e-9)  # r does not depend on the frame


def test_batch_and_the_api_estimate_from_tf_as_the_command_does(tmp_path):
    """The pose path is the library's: batch --args and mrrtool.estimate_door give the command's JSON."""
    import mrrtool

    path, *_ = write_grasp_log(tmp_path / "grasp.bag", seed=2)
    single = json.loads(_run(["estimate-door", str(path), "--ee-frame", "tool", "--base-frame", "base_link",
                              "--json"]).stdout)
    batch = _run(["batch", "estimate-door", str(path), "-j", "1", "--args", "--ee-frame tool --base-frame base_link"])
    (record,) = [json.loads(line) for line in batch.stdout.splitlines()]
    assert record["exit_code"] == 0, batch.output
    api = mrrtool.estimate_door(path, ee_frame="tool", base_frame="base_link").to_dict()
    for got in (record["result"], json.loads(json.dumps(mrrtool.output.to_jsonable(api)))):
        assert got["pose_source"] == "/tf base_link -> tool"
        assert {k: v for k, v in got.items() if k != "inputs"} == {k: v for k, v in single.items() if k != "inputs"}
    log = mrrtool.read_log(path)
    with pytest.raises(mrrtool.InvalidParameter, match="needs the recording's file") as err:
        mrrtool.estimate_door(log, ee_frame="tool")
    assert err.value.parameter == "ee_frame"


def test_human_output_names_the_fit_and_the_pose_source(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "grasp.bag", slip_deg=5.0)
    res = CliRunner().invoke(cli, ["estimate-door", str(path), "--ee-frame", "tool"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "door estimate (position-only (geometric)" in res.stdout and "/tf base_link -> tool" in res.stdout
    assert "not rigid" in res.stdout and "does not turn with the door" in res.stderr


@pytest.mark.parametrize(("args", "code", "message"), [
    (["--ee-frame", "gripper"], 3, "frame 'gripper' is not in the recorded transforms; frames present: base_link, "
                                   "tool, torso"),
    (["--ee-frame", "tool", "--base-frame", "odom"], 3, "frame 'odom' is not in the recorded transforms"),
    (["--ee-topic", "/joint_states"], 3, "pose topic '/joint_states': expected geometry_msgs/PoseStamped"),
    (["--ee-frame", "tool", "--ee-topic", "/tool_pose"], 2, "'--ee-topic': give ee_frame (a /tf frame) or ee_topic"),
    (["--base-frame", "torso"], 2, "'--base-frame': needs ee_frame (a /tf frame) or ee_topic (a pose topic)"),
    (["--fit", "circle"], 2, "'circle' is not one of"),
])
def test_bad_pose_options_are_one_line_errors(tmp_path, args, code, message):
    path, *_ = write_grasp_log(tmp_path / "grasp.bag", n=200)
    res = _run(["estimate-door", str(path), *args])
    assert res.exit_code == code, res.output
    assert message in res.stderr and "Traceback" not in res.output


def test_gaps_in_the_pose_stream_are_reported(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "gap.bag", n=400, gap=(100, 150))
    for args in (["--ee-frame", "tool"], ["--ee-topic", "/tool_pose"]):
        res = _run(["estimate-door", str(path), *args])
        assert res.exit_code == 3, res.output
        assert "1 gap(s)" in res.stderr and "5.962-8.519 s (2.556 s long)" in res.stderr  # on the log's time base


def test_broken_chain_says_where_it_breaks(tmp_path):
    from tf_logs import Motion, write_tf_log

    t, pos, rot = grasp_track(n=100)
    t_ns = 10**18 + np.arange(100) * 10_000_000
    path = write_tf_log(tmp_path / "broken.bag", tf=[Motion("torso", "tool", t_ns, pos, rot),
                                                      Motion("odom", "base_link", t_ns, pos * 0, rot)])
    res = _run(["estimate-door", str(path), "--ee-frame", "tool", "--base-frame", "base_link"])
    assert res.exit_code == 3
    assert ("no transform chain from 'base_link' to 'tool': the chain breaks between {base_link, odom} "
            "(connected to 'base_link') and {tool, torso} (connected to 'tool')") in res.stderr


def test_csv_with_ee_frame_is_bad_input(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("t,q_j1\n0,0\n1,1\n")
    res = _run(["estimate-door", str(p), "--ee-frame", "tool"])
    assert res.exit_code == 3 and "transforms are read from ROS logs" in res.stderr


def test_door_plot_has_an_inset_zoomed_onto_the_short_arc():
    from mrrtool.plots.door import plot_door_estimate

    t, pos, rot = grasp_track(arc_deg=10.0, seed=3)
    est = estimate_door_from_poses(t, pos, rot, ROBOT)
    fig = plot_door_estimate(est)
    (main_ax,) = fig.axes
    (inset,) = main_ax.child_axes
    p = est.points_base
    (x0, x1), (y0, y1) = inset.get_xlim(), inset.get_ylim()
    assert x0 < p[:, 0].min() and p[:, 0].max() < x1 and y0 < p[:, 1].min() and p[:, 1].max() < y1
    extent = float(np.max(np.ptp(p, axis=0)))
    assert x1 - x0 == pytest.approx(1.1 * extent) and y1 - y0 == pytest.approx(1.1 * extent)  # same scale in x, y
    assert (x1 - x0) < 0.15 * np.ptp(main_ax.get_xlim())  # a zoom, not the overview again
    # drawn, the inset hides neither the base footprint nor the hinge
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    box = inset.get_window_extent()
    hidden = main_ax.transData.transform([[-0.45, -0.325], [0.45, 0.325], [0.45, -0.325], [-0.45, 0.325],
                                          est.hinge_in_base])
    assert not any(box.contains(x, y) for x, y in hidden)


def test_window_outside_the_poses_is_bad_input(tmp_path):
    path, *_ = write_grasp_log(tmp_path / "grasp.bag", n=200)
    res = _run(["estimate-door", str(path), "--ee-frame", "tool", "--window", "100:200"])
    assert res.exit_code == 3 and "holds no pose; the poses span 1.000:21.000 s" in res.stderr
    inside = _run(["estimate-door", str(path), "--ee-frame", "tool", "--window", "6:21", "--json"])
    assert inside.exit_code == 0 and json.loads(inside.stdout)["window_s"][0] >= 6.0


def test_report_summary_names_the_fit_used():
    from mrrtool.report import door_summary

    t, pos, rot = grasp_track(arc_deg=12.0, seed=5)
    for fit, label in (("auto", "(pose-aided)"), ("position", "(geometric)")):
        _, finding, _ = door_summary(json.loads(json.dumps(estimate_door_from_poses(t, pos, rot, ROBOT, fit=fit).to_dict(),
                                                           default=float)))
        assert finding.split("; warning:")[0].endswith(label), finding  # a warning, if any, follows
