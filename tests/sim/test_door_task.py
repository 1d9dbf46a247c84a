"""The door task end to end (thesis sec. 4.5-4.6): estimation -> estimate-door -> plan-path -> opening."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import InvalidParameter
from mrrtool.experiments.door_task import (
    ComparisonRow,
    DoorTaskConfig,
    comparison_table,
    estimate_covers_truth,
    run_door_task,
    simulate_door_task,
)
from mrrtool.io import read_log
from mrrtool.log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE
from mrrtool.plots.door_task import plot_door_task


@pytest.fixture(scope="module")
def default_run():
    return run_door_task()  # realistic noise, seed 0, full 90 deg opening


@pytest.fixture(scope="module")
def mm_2cm():
    return run_door_task(base_error=0.02, noise="none")


@pytest.fixture(scope="module")
def aa_2cm():
    return run_door_task(base_error=0.02, all_active=True, noise="none")


def test_default_run_opens_the_door(default_run):
    s = default_run.summary
    log = default_run.log
    assert s["success"]
    assert math.degrees(log.truth["door_angle"][-1]) == pytest.approx(90.0, abs=1.5)
    # every joint inside its limits over the whole log
    lo = np.array([j[0] for j in (jj.position_limits for jj in default_run_robot(log))])
    hi = np.array([j[1] for j in (jj.position_limits for jj in default_run_robot(log))])
    assert np.all((log.q >= lo) & (log.q <= hi))
    assert s["joint_limit_margin_deg"] > 1.0


def default_run_robot(log):
    from mrrtool.robot import load_robot

    return load_robot(log.meta["robot"]).joints[:5]


def test_default_peak_wrist_torque_near_the_passive_threshold(default_run):
    """Thesis sec. 4.6: wrist torque < 2.3 N m with a ~2 N m DAUJ threshold. Not reproduced
    (docs/design.md, Chapter 4 numbers): 3.11 N m measured, and most of it is pitch."""
    s = default_run.summary
    thr = s["passive_threshold_nm"]
    assert thr == pytest.approx(2.02)
    # the yaw part (about J4) is J4's breakaway plus its sliding friction, the wrist's inertia and the
    # grasp's damping: 2.38 N m measured; the peak is the pitch part (about J5) at the door's breakaway,
    # where J2 gives way by 0.06 deg under the distributed law (its torque-sensor feed-forward) and the
    # grasp takes ~18 N of J2's load: 2.86 N m, which J5 barely yields to (the log's wrench is what the
    # sensor reads, 0.02 N m of noise)
    log = default_run.log
    w = log.wrench[log.t >= log.meta["phases"]["opening"][0]]
    assert 2.2 <= np.abs(w[:, 3]).max() <= 2.6
    assert 2.6 <= np.abs(w[:, 4]).max() <= 3.1
    assert 2.9 <= s["peak_wrist_torque_nm"] <= 3.3
    # the pull along the approach axis is the large force component over the opening (Fig. 4.10; rms
    # 11.7 N against 8.1 N in the yaw direction, fy, and 2.7 N vertical, fx, measured); the peaks are
    # brief: fx 18 N where J2 gives way (above), fy 17 N at J4's late breakaway (0.15 m lever: tx)
    rms = np.sqrt(np.mean(w[:, :3] ** 2, axis=0))
    assert rms[2] > rms[1] > rms[0]
    # the hinge clamp's 10 N m at r = 0.84 m needs ~12 N of pull
    assert 10.0 < s["peak_pull_force_n"] < 25.0


def test_estimate_within_its_own_ci(default_run):
    est = default_run.estimate
    tr = default_run.log.truth
    assert estimate_covers_truth(default_run)
    assert est.radius == pytest.approx(tr["radius"], abs=2e-3)
    assert est.knob_height == pytest.approx(tr["knob_height"], abs=1e-3)
    np.testing.assert_allclose(est.hinge_in_base, tr["hinge"], atol=2e-3)
    assert est.side == 1 and 10.0 < est.arc_deg < 14.0


def test_log_layout(default_run):
    log = default_run.log
    assert log.joint_names == ("j1", "j2", "j3", "j4", "j5")
    for sig in ("q", "dq", "tau_cmd", "tau_s", "q_des", "mode", "base", "wrench"):
        assert getattr(log, sig) is not None, sig
    ph = log.meta["phases"]
    assert set(ph) >= {"estimation", "opening"}
    est = (log.t >= ph["estimation"][0]) & (log.t <= ph["estimation"][1])
    opening = log.t >= ph["opening"][0]
    # estimation: J2 in torque mode, the others passive; opening: J1, J4, J5 passive, J2/J3 active
    np.testing.assert_array_equal(log.mode[est][0], [MODE_PASSIVE, MODE_TORQUE, MODE_PASSIVE, MODE_PASSIVE, MODE_PASSIVE])
    np.testing.assert_array_equal(log.mode[opening][0], [MODE_PASSIVE, MODE_ACTIVE, MODE_ACTIVE, MODE_PASSIVE, MODE_PASSIVE])
    # the DAUJ (J4, J5) is one unit: the same working mode in every sample
    np.testing.assert_array_equal(log.mode[:, 3], log.mode[:, 4])
    # the door was closed at the start; J2's push (released when J2 has turned as far as 12 deg
    # need) opened it 12 deg plus the coast of the chain after the release, base still
    d = np.degrees(log.truth["door_angle"])
    assert d[0] == 0.0 and 12.0 <= d[est].max() <= 13.0
    assert np.ptp(log.truth["base_true_x"][est]) == 0.0
    # J2/J3 hold the posture the switch reached while opening (the distributed law): J3's q_d is its
    # sensed angle at the switch's end, J2's goes there from theta2d in T_HOLD_POSTURE (min-jerk);
    # that posture is within 1 deg of theta2d/theta3d (0.21 / 0.40 deg measured), and J2/J3 creep
    # by less than 0.2 deg against the grasp (J2 0.06 where it gives way, then 0.01, measured)
    from mrrtool.experiments.door_task import T_HOLD_POSTURE

    held = log.q[~opening & (log.t <= log.meta["phases"]["switch"][1])][-1]
    qd = log.q_des[opening]
    t_open = log.t[opening] - log.t[opening][0]
    assert qd[0, 1] == pytest.approx(default_run.estimate.theta2d, abs=1e-5)
    np.testing.assert_allclose(qd[t_open >= T_HOLD_POSTURE - 1e-9, 1], held[1], atol=1e-12)
    np.testing.assert_allclose(qd[:, 2], held[2], atol=1e-12)
    assert np.degrees(np.abs(held[1:3] - [default_run.estimate.theta2d, default_run.estimate.theta3d])).max() < 1.0
    err = np.degrees(np.abs(log.q[opening][:, 1:3] - qd[:, 1:3]))
    assert err.max() < 1.0
    assert np.degrees(np.ptp(log.q[opening][200:, 1:3], axis=0)).max() < 0.2
    # truth values
    for key in ("radius", "knob_height", "hinge", "estimate", "success", "base_start"):
        assert key in log.truth
    assert log.truth["success"] is True


def test_heading_offset_2deg():
    run = run_door_task(heading_offset_deg=2.0, noise="none")
    s = run.summary
    assert s["success"]
    # thesis: 3 N m. Ours: a base turned about the vertical moves no joint axis (J1 is vertical, the
    # thesis's assumption iii), so the heading error loads the wrist no more than the aligned run
    # (docs/design.md, Chapter 4 numbers): 2.41 N m measured against 2.42 aligned (noise off, so exact)
    assert 2.3 <= s["peak_wrist_torque_nm"] <= 2.5
    # the true path is the plan turned by 2 deg about the hinge: the base ends ~2 deg off
    tr = run.log.truth
    end_true = math.atan2(tr["base_true_y"][-1], tr["base_true_x"][-1])
    end_plan = math.atan2(run.path.y[-1], run.path.x[-1])
    assert math.degrees(end_true - end_plan) == pytest.approx(2.0, abs=0.1)


def test_tilted_dauj_axis_loads_the_wrist_out_of_the_plane(mm_2cm):
    """The spatial opening (door_plant module docstring): noise off, the switch leaves J2 3 deg short
    of theta2d, so J2/J3 hold a posture with J4's axis tilted by q2 + q3 = 2.75 deg; when J4 turns
    about it the grasp is lifted and rolled. A planar opening has no vertical force and no roll torque."""
    log = mm_2cm.log
    opening = log.t >= log.meta["phases"]["opening"][0]
    q, w = log.q[opening], log.wrench[opening]
    assert np.degrees(q[:, 1] + q[:, 2]).min() > 2.0
    turned = int(np.argmax(np.abs(q[:, 3] - q[0, 3]) > 1e-9))
    assert turned > 0
    # before J4 turns nothing loads the wrist out of the plane (the grasp's rest pose is the start pose)
    assert np.abs(w[:turned, [0, 5]]).max() < 1e-2
    # after: vertical force (fx) and roll (tz) and pitch (ty) torques: 3.5 N, 0.54 N m, 0.61 N m measured
    assert np.abs(w[turned:, 0]).max() > 2.0
    assert np.abs(w[turned:, 5]).max() > 0.3
    assert np.abs(w[turned:, 4]).max() > 0.3


@pytest.mark.parametrize("seed", [0, 1])
def test_base_error_10cm(seed):
    run = run_door_task(base_error=0.10, seed=seed, noise="none")
    s = run.summary
    assert s["success"] and s["joints_within_limits"]
    tr = run.log.truth
    belief = run.log.base
    err = np.hypot(tr["base_true_x"] - belief[:, 0], tr["base_true_y"] - belief[:, 1])
    assert err.max() == pytest.approx(0.10, abs=0.01)


def test_all_active_builds_internal_forces(mm_2cm, aa_2cm):
    """Conventional all-active arm with the same 2 cm base error: >= 10x the internal force."""
    mm, aa = mm_2cm.summary, aa_2cm.summary
    assert mm["success"]
    assert aa["peak_lateral_force_n"] >= 10 * mm["peak_lateral_force_n"]
    assert aa["peak_wrist_torque_nm"] >= 10 * mm["peak_wrist_torque_nm"]
    log = aa_2cm.log
    opening = log.t >= log.meta["phases"]["opening"][0]
    assert np.all(log.mode[opening][:, [0, 3]] == MODE_ACTIVE)


def test_comparison_table(default_run, mm_2cm, aa_2cm):
    rows = []
    for name, run in (("multi-mode", default_run), ("multi-mode, base error 2 cm", mm_2cm),
                      ("all-active, base error 2 cm", aa_2cm)):
        s = run.summary
        rows.append(ComparisonRow(name, s["success"], s["final_door_angle_deg"], s["peak_wrist_force_n"],
                                  s["peak_lateral_force_n"], s["peak_wrist_torque_nm"],
                                  s["joint_limit_margin_deg"], estimate_covers_truth(run)))
    table = comparison_table(rows)
    lines = table.splitlines()
    assert len(lines) == 5 and lines[0].startswith("| case |")
    assert "| all-active, base error 2 cm | yes |" in table


def test_reproducible_and_no_noise():
    a = simulate_door_task(noise="none", open_angle_deg=40.0)
    b = simulate_door_task(noise="none", open_angle_deg=40.0)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.wrench, b.wrench)
    assert math.degrees(a.truth["door_angle"][-1]) == pytest.approx(40.0, abs=1.5)


def test_left_hinged_door():
    run = run_door_task(hinge_side="left", open_angle_deg=60.0, noise="none")
    assert run.estimate.side == -1
    assert run.summary["success"]
    assert math.degrees(run.log.truth["door_angle"][-1]) == pytest.approx(60.0, abs=1.5)


def test_plot(default_run):
    fig = plot_door_task(default_run.log)
    axes = fig.get_axes()
    assert len(axes) == 4
    labels = [a.get_ylabel() for a in axes]
    assert "wrist torque (N m)" in labels and "y_G (m)" in labels
    tq = axes[1]
    assert any(line.get_label() == "passive threshold" for line in tq.get_lines())
    assert any(line.get_label() == "base (truth)" for line in axes[3].get_lines())


def test_cli_simulate_and_estimate(tmp_path):
    out = tmp_path / "door.csv"
    runner = CliRunner()
    res = runner.invoke(cli, ["simulate", "door-task", "-o", str(out), "--open-angle-deg", "45", "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["schema"] == "mrrtool.door-task/1" and summary["success"]
    log = read_log(out)
    assert log.meta["phases"]["estimation"][0] == 0.0
    assert log.truth["radius"] == 0.84
    # estimate-door picks the estimation phase by default and finds the simulated door
    res = runner.invoke(cli, ["estimate-door", str(out), "--robot", "mobile-mrr", "--json"])
    assert res.exit_code == 0, res.output
    est = json.loads(res.stdout)
    assert est["radius_m"] == pytest.approx(0.84, abs=2e-3)
    assert est["hinge_in_base_m"] == pytest.approx(log.truth["hinge"], abs=2e-3)
    lo, hi = est["ci95"]["radius_m"]
    assert lo <= 0.84 <= hi


def test_cli_rejects_duration(tmp_path):
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", str(tmp_path / "x.csv"), "--duration", "3"])
    assert res.exit_code == 2


def test_hinge_pose_turned_base():
    """A base turned 5 deg about J1 (the thesis's 'different initial heading'): the estimate finds
    the hinge in {B} and the heading, the plan starts there, the door opens."""
    from mrrtool.experiments.door_task import _robot, hinge_in_base, nominal_start
    from mrrtool.kinematics import arm_base_position
    from mrrtool.sim import door_plant as dp

    robot = _robot("mobile-mrr")
    p0 = nominal_start(robot, dp.DoorModel())
    j1 = arm_base_position(p0, robot.arm.mount)
    yaw = p0[2] + math.radians(5.0)
    pose = np.array([j1[0] - 0.3 * math.cos(yaw), j1[1] - 0.3 * math.sin(yaw), yaw])
    hb = hinge_in_base(pose)
    run = run_door_task(hinge=(hb[0], hb[1], math.degrees(-yaw)), noise="none", open_angle_deg=60.0)
    np.testing.assert_allclose(run.estimate.hinge_in_base, hb, atol=1e-4)
    np.testing.assert_allclose(run.estimate.base_pose, pose, atol=1e-4)
    assert run.summary["success"]


def test_unreachable_hinge_is_bad_input(tmp_path):
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", str(tmp_path / "x.csv"), "--hinge", "1.20,-0.84,90"])
    assert res.exit_code == 3
    assert "along the door's normal" in res.stderr


def test_unreachable_knob_height_and_open_angle(tmp_path):
    """A knob beyond Eq. (4.9)'s reach is bad input (it crashed in asin), an opening beyond 180 deg
    a usage error."""
    out = str(tmp_path / "x.csv")
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", out, "--knob-height", "0.7"])
    assert res.exit_code == 3 and "Eq. (4.9)" in res.stderr
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", out, "--open-angle-deg", "400"])
    assert res.exit_code == 2


def test_bad_settings_name_their_parameter_and_the_command_its_option(tmp_path):
    with pytest.raises(InvalidParameter) as err:
        DoorTaskConfig(open_angle_deg=10.0)
    assert err.value.parameter == "estimation_angle_deg" and "--" not in str(err.value)
    with pytest.raises(InvalidParameter) as err:
        run_door_task(noise="loud")
    assert err.value.parameter == "noise"
    res = CliRunner().invoke(cli, ["simulate", "door-task", "-o", str(tmp_path / "x.csv"), "--open-angle-deg", "10"])
    assert res.exit_code == 2 and "--open-angle-deg" in res.stderr


def test_replay_reproduces_every_joints_command(default_run, tmp_path):
    """The simulator runs control.controller_step on the logged (sensed) signals at the logged
    samples with the logged settings, so replay-controller recomputes every joint's command; the
    only difference left is the CSV's float text (shortest round trip: exact)."""
    from mrrtool.control import MODE_TORQUE
    from mrrtool.io import write_log
    from mrrtool.replay import replay_open_loop
    from mrrtool.robot import load_robot

    log = default_run.log
    assert log.meta["controller"]["gains"]["load_term"] is True
    path = tmp_path / "door.csv"
    write_log(log, path)
    back = read_log(path)
    result = replay_open_loop(back, load_robot("mobile-mrr"))
    rms = np.sqrt(np.mean(log.tau_cmd ** 2, axis=0))
    for i, (j, r) in enumerate(zip(result.joints, rms)):
        torque_mode = back.mode[:, i] == MODE_TORQUE  # J2's push during the estimation only
        assert j.n_compared == int(np.sum(~torque_mode)) and np.sum(torque_mode) < 0.1 * back.n_samples, j.name
        assert j.tau_max_diff <= 1e-9 * r, (j.name, j.tau_max_diff, r)


def test_estimation_is_closed_loop(default_run):
    """J2 in torque mode: its gravity hold plus a push that ramps while J2 is slow and is released
    after J2's travel; the door's motion follows (it starts late, accelerates, coasts to a stop)."""
    log = default_run.log
    est = log.t <= log.meta["phases"]["estimation"][1]
    cmd = log.tau_cmd[est, 1]
    hold = cmd[0]
    assert cmd.max() > hold + 0.2 and cmd[-1] == pytest.approx(hold)
    d = np.degrees(log.truth["door_angle"][est])
    t = log.t[est]
    assert t[np.argmax(d > 0.01)] > 0.3  # the chain's breakaway takes J2's ramp some time
    assert np.all(np.diff(d) >= -1e-9) and np.ptp(d[-20:]) == 0.0  # opened, then stopped by friction
    # the passive joints ran Eq. (3.7): their commands are +-F_m or 0
    from mrrtool.robot import load_robot

    robot = load_robot("mobile-mrr")
    for i in (0, 2, 3, 4):
        fm = robot.joints[i].compensation
        vals = np.unique(np.round(log.tau_cmd[est, i], 12))
        assert set(vals) <= {0.0, round(fm[0], 12), round(-fm[1], 12)}, (i, vals)


def test_unknown_direction_trials_and_estimate_door(tmp_path):
    """Sec. 6.1.1: J2 pushes (the door is pressed into its frame: the force builds up to what J2's
    torque limit gives) and pulls (the door yields at the chain's breakaway) before the trial
    opening; estimate-door finds the pull direction and still recovers the door."""
    out = tmp_path / "door.csv"
    runner = CliRunner()
    res = runner.invoke(cli, ["simulate", "door-task", "-o", str(out), "--open-angle-deg", "30", "--unknown-direction"])
    assert res.exit_code == 0, res.output
    log = read_log(out)
    assert [t["direction"] for t in log.meta["direction_trials"]] == ["push", "pull"]
    assert log.meta["phases"]["estimation"][0] == log.meta["phases"]["direction_trials"][1] > 0
    res = runner.invoke(cli, ["estimate-door", str(out), "--json"])
    assert res.exit_code == 0, res.output
    est = json.loads(res.stdout)
    found = est["opening_direction"]
    assert found["direction"] == "pull"
    push, pull = (t["force_buildup_n"] for t in found["trials"])
    assert push > 1.5 * pull  # 19.0 N against 8.5 N measured (seed 0)
    assert est["radius_m"] == pytest.approx(0.84, abs=2e-3)
    assert est["hinge_in_base_m"] == pytest.approx(log.truth["hinge"], abs=2e-3)


# ------------------------------------------------------------------------------------------
# the pre-opening through the opening's compliant grasp (``compliant_estimation``)


@pytest.fixture(scope="module")
def compliant():
    return run_door_task(compliant_estimation=True, base_error=0.02, noise="none")


def _estimation_deflection(run):
    """The grasp's deflection the encoders show in the estimation (tip by Eq. 4.3-4.5 of the logged
    angles minus the true knob; noise off, so the true angles), and |F|/k from the true wrench."""
    from mrrtool.robot import load_robot
    from mrrtool.sim import door_plant as dp

    log, tr = run.log, run.log.truth
    est = np.flatnonzero(log.t <= log.meta["phases"]["estimation"][1])
    tip, _ = dp.tip_in_door_frame(log.q[est], tr["base_start"], load_robot("mobile-mrr"))
    phi = tr["door_angle"][est]
    knob = np.column_stack([tr["radius"] * np.cos(phi), tr["radius"] * np.sin(phi), np.full(len(phi), tr["knob_height"])])
    f_over_k = np.linalg.norm(log.wrench[est, :3], axis=1) / DoorTaskConfig().grasp.k_trans
    return tip, knob, f_over_k


def test_compliant_estimation_grasp_deflects_by_f_over_k(compliant, mm_2cm):
    """Through the compliant grasp the arm's encoders see the knob only up to the grasp's
    deflection, which is the wrist force over the grasp's stiffness (a sample's angles are read at
    its start, the door angle and the wrench at its end): up to 1.9 mm under 38 N (measured). On the
    rigid chain the tip is on the knob (to the chain's spline, 8 um) whatever the pull."""
    tip, knob, f_over_k = _estimation_deflection(compliant)
    defl = np.linalg.norm(tip[1:] - knob[:-1], axis=1)
    assert 1.0e-3 < defl.max() <= f_over_k.max() + 1e-4 < 2.5e-3
    assert np.median(np.abs(defl - f_over_k[:-1])) < 2e-5  # 6 um measured (the grasp's damping)
    tip, knob, f_over_k = _estimation_deflection(mm_2cm)
    assert np.linalg.norm(tip - knob, axis=1).max() < 2e-5 and f_over_k.max() > 1e-3


def test_compliant_estimation_biases_the_estimate_and_the_grasp_check_refuses_it(compliant, mm_2cm):
    """The same run on the rigid chain and through the compliant grasp (noise off): the wrist's yaw
    lags the door by 5.4 deg (J4, J5 stick and slide against the grasp's 50 N m/rad), so the
    rigid-grasp check refuses the yaw-aided fit (z = +28), and the position-only circle of the
    deflected arc (J4's 2 N m breakaway through the 0.15 m wrist pushes the tip ~0.7 mm along the
    leaf) is 53 mm short (measured; 0.0004 mm on the rigid chain). Not an error of the rigid
    model's size: that is why ``compliant_estimation`` is off by default (docs/design.md)."""
    from mrrtool.kinematics import wrist_direction

    for run, lag in ((mm_2cm, (-1e-3, 1e-3)), (compliant, (4.0, 7.0))):
        log = run.log
        est = log.t <= log.meta["phases"]["estimation"][1]
        yaw = wrist_direction(log.q[est])
        door = log.truth["door_angle"][est]
        assert lag[0] <= math.degrees(door[-1] - (yaw[-1] - yaw[0])) <= lag[1]
    assert abs(mm_2cm.estimate.radius - mm_2cm.log.truth["radius"]) < 1e-5
    est, tr = compliant.estimate, compliant.log.truth
    assert 0.03 < tr["radius"] - est.radius < 0.08
    check = est.grasp_check
    assert not check.rigid and check.z > 10 and check.ratio > 1.2
    assert est.fit == "position-only"
    assert any("does not turn with the door" in w for w in est.warnings)
    # a softer grasp (5e3 N/m, 12.5 N m/rad): J4 never breaks away, the gripper's yaw stays put
    # while the door turns 14 deg (slope -9, z = -68 measured with noise; the radius ~0.1 m short)
    from mrrtool.sim.door_plant import GraspModel

    soft = run_door_task(compliant_estimation=True, noise="none", open_angle_deg=20.0,
                         grasp=GraspModel(k_trans=5e3, c_trans=125.0, k_rot=12.5, c_rot=1.5)).estimate
    assert not soft.grasp_check.rigid and soft.grasp_check.z < -10
    assert tr["radius"] - soft.radius > 0.05


def test_compliant_estimation_replays_every_command(compliant, tmp_path):
    """replay-controller on the compliant pre-opening's log: every command recomputed exactly."""
    from mrrtool.control import MODE_TORQUE
    from mrrtool.io import write_log
    from mrrtool.replay import replay_open_loop
    from mrrtool.robot import load_robot

    path = tmp_path / "door.csv"
    write_log(compliant.log, path)
    back = read_log(path)
    result = replay_open_loop(back, load_robot("mobile-mrr"))
    rms = np.sqrt(np.mean(compliant.log.tau_cmd ** 2, axis=0))
    for i, (j, r) in enumerate(zip(result.joints, rms)):
        assert j.n_compared == int(np.sum(back.mode[:, i] != MODE_TORQUE)), j.name
        assert j.tau_max_diff <= 1e-9 * r, (j.name, j.tau_max_diff, r)
