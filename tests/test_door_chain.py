"""Door estimation through the kinematic chain of a robot file made from a real URDF (Panda, UR5):
the grasp point's path is the chain's forward kinematics of the logged joints."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.door import estimate_door
from mrrtool.door.estimation import door_estimate_from_dict
from mrrtool.errors import BadInput
from mrrtool.io import write_log
from mrrtool.log import JointLog
from mrrtool.output import dumps
from mrrtool.robot import load_robot

DATA = Path(__file__).resolve().parent / "data" / "urdf"
# typical configurations: the Panda's "ready" pose, the UR5 reaching forward with the tool down
ARMS = {
    "panda": (DATA / "panda.urdf", (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8)),
    "ur5": (DATA / "ur5_robot.urdf", (0.0, -1.2, 1.6, -1.97, -1.57, 0.0)),
}
SWEEP_DEG, RATE_HZ, DURATION_S, NOISE_RAD = 18.0, 500.0, 2.0, 2e-5


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def robot_file(tmp_path, urdf):
    out = tmp_path / f"{urdf.stem}.toml"
    result = run("robot", "from-urdf", urdf, "-o", out)
    assert result.exit_code == 0, result.output
    return out


def swept_log(robot, q0, seed=0):
    """Joint 1 sweeps SWEEP_DEG (a smooth ramp), the others hold ``q0``, all with encoder noise."""
    t = np.arange(int(DURATION_S * RATE_HZ)) / RATE_HZ
    q = np.tile(np.asarray(q0, dtype=float), (len(t), 1))
    q[:, 0] += math.radians(SWEEP_DEG) * 0.5 * (1 - np.cos(np.pi * t / DURATION_S))
    q += np.random.default_rng(seed).normal(0.0, NOISE_RAD, q.shape)
    return JointLog(t=t, joint_names=robot.chain.joint_names, q=q)


@pytest.mark.parametrize("arm", ARMS)
def test_an_arc_swept_by_joint_1_gives_its_axis_and_reach(tmp_path, arm):
    urdf, q0 = ARMS[arm]
    path = robot_file(tmp_path, urdf)
    robot = load_robot(path)
    log = write_log(swept_log(robot, q0), tmp_path / f"{arm}.csv")
    result = run("estimate-door", log, "--robot", path, "--json")
    assert result.exit_code == 0, result.output
    est = json.loads(result.stdout)
    # truth from the chain at q0: joint 1's axis (vertical) through its origin, the tip's distance from it
    directions, points = robot.chain.axes(np.asarray(q0))
    assert np.allclose(directions[0], (0, 0, 1), atol=1e-12)
    tip = robot.chain.forward(np.asarray(q0))[:3, 3]
    radius = math.hypot(*(tip[:2] - points[0][:2]))
    assert abs(est["radius_m"] - radius) < 0.003, (est["radius_m"], radius)
    assert math.hypot(*(np.array(est["hinge_in_base_m"]) - points[0][:2])) < 0.005, est["hinge_in_base_m"]
    assert est["knob_height_m"] == pytest.approx(tip[2], abs=0.002)
    assert est["knob_height_above_floor_m"] is None  # the chain's base frame: where the floor lies is not known
    assert est["fit"] == "pose-aided" and est["pose_source"].startswith(f"chain {robot.chain.base} -> ")
    assert est["theta2d_rad"] is None
    assert any("theta2d, theta3d (Eq. (4.9)) are the thesis door arm's" in w for w in est["warnings"])
    assert est["hinge_side"] == "right" and est["arc_deg"] == pytest.approx(SWEEP_DEG, abs=0.1)


def test_the_thesis_arm_kinematics_would_miss_the_panda_by_far(tmp_path):
    """What the fix changes: the thesis's 5-link arm on the Panda's first five joints is far off."""
    urdf, q0 = ARMS["panda"]
    robot = load_robot(robot_file(tmp_path, urdf))
    log = swept_log(robot, q0)
    chain_est = estimate_door(log, robot)
    tip = robot.chain.forward(np.asarray(q0))[:3, 3]
    assert abs(chain_est.radius - math.hypot(*tip[:2])) < 0.003
    thesis = load_robot("mobile-mrr")
    renamed = log.replace(joint_names=thesis.joint_names + log.joint_names[5:])
    assert abs(estimate_door(renamed, thesis).radius - chain_est.radius) > 0.05


def test_a_log_missing_a_chain_joint_is_exit_3_naming_it(tmp_path):
    urdf, q0 = ARMS["ur5"]
    path = robot_file(tmp_path, urdf)
    robot = load_robot(path)
    full = swept_log(robot, q0)
    names = full.joint_names
    short = JointLog(t=full.t, joint_names=names[:4] + names[5:], q=np.delete(full.q, 4, axis=1))
    with pytest.raises(BadInput, match="door estimation by the forward kinematics of the chain world -> wrist_3_link "
                                       "needs its joints shoulder_pan_joint, shoulder_lift_joint, elbow_joint, "
                                       "wrist_1_joint, wrist_2_joint, wrist_3_joint; the log lacks wrist_2_joint"):
        estimate_door(short, robot)
    log = write_log(short, tmp_path / "short.csv")
    result = run("estimate-door", log, "--robot", path, "--json")  # the reader already names it
    assert result.exit_code == 3, result.output
    assert "['wrist_2_joint'] are expected" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not result.stdout.startswith("{")


def test_plan_path_refuses_a_chain_estimate_saying_why(tmp_path):
    urdf, q0 = ARMS["panda"]
    path = robot_file(tmp_path, urdf)
    text = dumps(estimate_door(swept_log(load_robot(path), q0), load_robot(path)).to_dict())
    with pytest.raises(BadInput, match=r"theta2d_rad is null: theta2d, theta3d \(Eq. \(4.9\)\) are the thesis door "
                                       r"arm's set points: robot panda does not state arm.link_lengths"):
        door_estimate_from_dict(json.loads(text), "door.json")
    door = tmp_path / "door.json"
    door.write_text(text)
    result = run("plan-path", door, "--robot", path, "-o", tmp_path / "path.csv")
    assert result.exit_code == 3, result.output
    assert "theta2d_rad is null" in result.output and not (tmp_path / "path.csv").exists()


def test_chain_joints_are_taken_by_name_among_others_in_any_order(tmp_path):
    urdf, q0 = ARMS["panda"]
    robot = load_robot(robot_file(tmp_path, urdf))
    log = swept_log(robot, q0)
    reference = estimate_door(log, robot)
    order = [6, 2, 0, 5, 1, 4, 3]
    fingers = np.full((log.n_samples, 2), 0.02)
    mixed = JointLog(t=log.t, joint_names=("panda_finger_joint1", *(log.joint_names[k] for k in order),
                                           "panda_finger_joint2"),
                     q=np.column_stack([fingers[:, 0], log.q[:, order], fingers[:, 1]]))
    again = estimate_door(mixed, robot)
    assert again.radius == reference.radius and np.array_equal(again.hinge_in_base, reference.hinge_in_base)


def test_a_missing_angle_is_refused_naming_the_joint_and_time(tmp_path):
    urdf, q0 = ARMS["panda"]
    robot = load_robot(robot_file(tmp_path, urdf))
    log = swept_log(robot, q0)
    q = log.q.copy()
    q[500, 3] = np.nan
    with pytest.raises(BadInput, match=r"signal q has 1 non-finite samples \(first: q\[panda_joint4\] at t=1.000000 s"):
        estimate_door(log.replace(q=q), robot)
