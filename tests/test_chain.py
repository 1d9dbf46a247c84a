"""The kinematic chain a robot file keeps from a URDF: forward kinematics checked against the Panda's
published Denavit-Hartenberg table and against Pinocchio, the inertials folded as Pinocchio folds
them, and the chain read back from the robot TOML."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.chain import ChainJoint, Inertial, KinematicChain, pose
from mrrtool.cli import cli
from mrrtool.errors import BadInput, InvalidParameter
from mrrtool.robot import load_robot, parse_robot, robot_to_toml
from mrrtool.urdf import auto_chain, kinematic_chain, read_urdf, urdf_to_robot_toml

DATA = Path(__file__).resolve().parent / "data" / "urdf"
PANDA, UR5, DOOR_ARM = DATA / "panda.urdf", DATA / "ur5_robot.urdf", DATA / "door_arm.urdf"
RNG = np.random.default_rng(23)


def urdf_chain(path):
    urdf = read_urdf(path)
    ends, _ = auto_chain(urdf)
    return kinematic_chain(urdf, *ends, path)


def _rx(a):
    return pose(rpy=(a, 0, 0))


def _rz(a):
    return pose(rpy=(0, 0, a))


def _tx(x):
    return pose((x, 0, 0))


def _tz(z):
    return pose((0, 0, z))


# Franka Emika's published kinematics (modified DH, Craig): a, d, alpha per joint, then the flange
PANDA_DH = ((0, 0.333, 0), (0, 0, -math.pi / 2), (0, 0.316, math.pi / 2), (0.0825, 0, math.pi / 2),
            (-0.0825, 0.384, -math.pi / 2), (0, 0, math.pi / 2), (0.088, 0, math.pi / 2))


def panda_dh(q):
    """Base -> hand TCP by the DH table: flange d = 0.107, hand turned -45 deg, TCP 0.1034 m ahead."""
    out = np.eye(4)
    for (a, d, alpha), theta in zip(PANDA_DH, q):
        out = out @ _rx(alpha) @ _tx(a) @ _rz(theta) @ _tz(d)
    return out @ _tz(0.107) @ _rz(-math.pi / 4) @ _tz(0.1034)


def test_panda_forward_kinematics_equal_the_published_dh_table():
    chain = urdf_chain(PANDA)
    assert (chain.base, chain.tip) == ("panda_link0", "panda_hand_tcp")
    configs = [np.zeros(7), np.array([0, -math.pi / 4, 0, -3 * math.pi / 4, 0, math.pi / 2, math.pi / 4]),
               *RNG.uniform(-2.5, 2.5, (5, 7))]
    batch = chain.forward(np.array(configs))
    for q, fk in zip(configs, batch):
        assert np.abs(chain.forward(q) - panda_dh(q)).max() < 1e-9
        assert np.array_equal(fk, chain.forward(q))
    # at q = 0 the TCP is 0.088 m ahead and 0.333 + 0.316 + 0.384 - 0.107 - 0.1034 m up, pointing down
    assert np.allclose(chain.forward(np.zeros(7))[:3, 3], (0.088, 0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034), atol=1e-12)


@pytest.mark.parametrize("path", [PANDA, UR5])
def test_forward_kinematics_and_inertials_equal_pinocchios(path):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    chain = urdf_chain(path)
    n = chain.n_joints
    for q in RNG.uniform(-2.0, 2.0, (6, model.nq)):
        pin.framesForwardKinematics(model, data, q)
        expected = data.oMf[model.getFrameId(chain.tip)].homogeneous
        assert np.abs(chain.forward(q[:n]) - expected).max() < 1e-9
        pin.computeJointJacobians(model, data, q)
        frames = chain.joint_frames(q[:n])
        for i in range(n):
            assert np.abs(frames[i] - data.oMi[i + 1].homogeneous).max() < 1e-9
    for i, joint in enumerate(chain.joints, start=1):
        inertia = model.inertias[i]
        for k in range(n + 1, model.njoints):  # gripper fingers, at q = 0, ride on the last chain link
            if model.parents[k] == i:
                inertia = inertia + model.jointPlacements[k].act(model.inertias[k])
        assert joint.inertial.mass == pytest.approx(inertia.mass, abs=1e-12)
        assert np.abs(np.array(joint.inertial.com) - inertia.lever).max() < 1e-12
        assert np.abs(joint.inertial.matrix - inertia.inertia).max() < 1e-12


def test_jacobian_is_the_derivative_of_forward_kinematics():
    chain = urdf_chain(UR5)
    q = RNG.uniform(-2, 2, 6)
    jac = chain.jacobian(q)
    step = 1e-6
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = step
        plus, minus = chain.forward(q + dq), chain.forward(q - dq)
        assert np.abs((plus[:3, 3] - minus[:3, 3]) / (2 * step) - jac[:3, k]).max() < 1e-8
        spin = (plus[:3, :3] - minus[:3, :3]) / (2 * step) @ chain.forward(q)[:3, :3].T
        assert np.abs(np.array([spin[2, 1], spin[0, 2], spin[1, 0]]) - jac[3:, k]).max() < 1e-8


def test_prismatic_joint_moves_along_its_axis():
    slide = ChainJoint("slide", "prismatic", pose((0, 0, 1.0), (0, math.pi / 2, 0)), (0, 0, 1))
    turn = ChainJoint("turn", "revolute", np.eye(4), (0, 0, 1))
    chain = KinematicChain("base", "tip", (turn, slide), pose((0.0, 0.0, 0.5)))
    # J1 turns 90 deg about z; the slide's axis (z after a pitch of 90 deg) is then the base's y
    tip = chain.forward([math.pi / 2, 0.3])
    assert np.allclose(tip[:3, 3], (0.0, 0.8, 1.0), atol=1e-12)
    assert np.allclose(chain.jacobian([math.pi / 2, 0.3])[:, 1], (0, 1, 0, 0, 0, 0), atol=1e-12)
    with pytest.raises(InvalidParameter, match="q: expected shape .2,. or .N, 2. for the joints turn, slide"):
        chain.forward([0.0, 0.0, 0.0])


def test_parallel_axis_theorem_folds_two_point_masses():
    # two 1 kg points 1 m either side of the origin on x: 2 kg at the origin, 2 kg m^2 about y and z
    both = Inertial(1.0, (1.0, 0, 0)) + Inertial(1.0, (-1.0, 0, 0))
    assert both.mass == 2 and both.com == (0, 0, 0) and both.inertia == (0, 0, 0, 2, 0, 2)
    # moved by a quarter turn about z, the axis of the pair is y
    assert np.allclose(both.moved(pose(rpy=(0, 0, math.pi / 2))).matrix, np.diag([2, 0, 2]), atol=1e-12)


@pytest.mark.parametrize("path", [PANDA, UR5])
def test_robot_file_keeps_the_chain_forward_kinematics_to_1e_12(tmp_path, path):
    out = tmp_path / "robot.toml"
    result = CliRunner().invoke(cli, ["robot", "from-urdf", str(path), "-o", str(out)])
    assert result.exit_code == 0, result.output
    robot = load_robot(out)
    direct = urdf_chain(path)
    assert robot.chain is not None and robot.chain.joint_names == direct.joint_names
    assert robot.chain.urdf_sha256 == direct.urdf_sha256 and len(direct.urdf_sha256) == 64
    q = RNG.uniform(-2.5, 2.5, (50, direct.n_joints))
    assert np.abs(robot.chain.forward(q) - direct.forward(q)).max() < 1e-12
    for mine, theirs in zip(robot.chain.joints, direct.joints):
        assert (mine.kind, mine.child, mine.lower, mine.upper, mine.velocity, mine.effort) == (
            theirs.kind, theirs.child, theirs.lower, theirs.upper, theirs.velocity, theirs.effort)
        assert mine.inertial == theirs.inertial
    # `robot show` writes the same chain back: the text is a fixed point
    text = robot_to_toml(robot)
    assert robot_to_toml(parse_robot(text)) == text
    assert f"[chain] {direct.base} -> {direct.tip}" in out.read_text()


def test_chain_choice_is_said_and_gripper_joints_are_noted_one_each():
    text = urdf_to_robot_toml(PANDA)
    assert ("[chain] panda_link0 -> panda_hand_tcp (7 joints: panda_joint1, panda_joint2, panda_joint3, panda_joint4, "
            "panda_joint5, panda_joint6, panda_joint7): from the root link 'panda_link0' down the one branch with "
            "movable joints") in text
    assert "# left out of [chain]: joint 'panda_finger_joint1' (prismatic): a gripper or tool joint." in text
    assert "# left out of [chain]: joint 'panda_finger_joint2' (prismatic, mimic): a gripper or tool joint." in text
    ur5 = urdf_to_robot_toml(UR5)
    assert "the tip is link 'wrist_3_link': the frames fixed to it (ee_link, tool0) are several" in ur5
    # the door arm's tree branches at its base (the head and the arm): no chain without the arm chain
    assert parse_robot(urdf_to_robot_toml(DOOR_ARM)).chain is None
    assert "no [chain]: the tree branches at link 'base_link' (joints head_pan, mount)" in urdf_to_robot_toml(DOOR_ARM)
    chained = parse_robot(text := urdf_to_robot_toml(DOOR_ARM, ("base_link", "gripper_tip")))
    assert chained.chain is not None and chained.chain.joint_names == ("turret", "shoulder", "elbow", "wrist_yaw",
                                                                       "wrist_pitch")
    assert "left out of [chain]: joint 'head_pan' (revolute): off the chain." in text


def test_an_arm_chain_through_a_prismatic_joint_keeps_it():
    robot = parse_robot(urdf_to_robot_toml(DOOR_ARM, ("base_link", "finger_left")))
    assert robot.chain is not None and robot.chain.joints[-1].kind == "prismatic"
    assert "finger_left_joint" not in robot.joint_names  # a robot-file joint is a rotary drive
    tip0 = robot.chain.forward(np.zeros(6))
    tip1 = robot.chain.forward(np.r_[np.zeros(5), 0.04])
    assert np.allclose(tip1[:3, 3] - tip0[:3, 3], 0.04 * tip0[:3, 2], atol=1e-12)  # along the finger's z


def test_a_panda_arm_chain_does_not_state_the_thesis_arm():
    """The 145 mm error: a 7-joint arm chain kept the thesis's link lengths as if the file stated them."""
    robot = parse_robot(urdf_to_robot_toml(PANDA, ("panda_link0", "panda_hand_tcp")))
    assert robot.unstated == ("arm.link_lengths", "arm.mount")


PANDA_TOML = urdf_to_robot_toml(PANDA)


@pytest.mark.parametrize("old, new, message", [
    ('type = "revolute"  #', 'type = "fixed"  #', "chain.joints[0] (panda_joint1): key 'type' must be one of revolute, "
                                                   "continuous, prismatic, got 'fixed'"),
    ("axis = [0.0, 0.0, 1.0]  # unit", "axis = [0.0, 0.0, 2.0]  # unit",
     "chain.joints[0] (panda_joint1): key 'axis' must be a unit vector"),
    ("xyz = [0.0, 0.0, 0.333]", "xyz = [0.0, nan, 0.333]", "chain.joints[0] (panda_joint1): key 'xyz' must be a list of "
                                                             "3 finite numbers"),
    ("mass = 4.970684", "mass = -1.0", "chain.joints[0] (panda_joint1): key 'mass' must be >= 0"),
    ("lower = -2.8973", "lower = 3.0", "chain.joints[0] (panda_joint1): lower must be <= upper"),
    ('[[chain.joints]]\nname = "panda_joint2"', '[[chain.joints]]\nname = "panda_joint1"', "[chain]: duplicate joint names"),
    ('tip = "panda_hand_tcp"', 'tip = "panda_hand_tcp"\nreach = 1.0', "[chain]: unknown key 'reach'"),
    ('child = "panda_link1"', 'chield = "panda_link1"', "chain.joints[0] (panda_joint1): missing required key 'child'"),
])
def test_a_damaged_chain_table_is_one_line_naming_the_key(old, new, message):
    assert old in PANDA_TOML
    with pytest.raises(BadInput, match=re.escape(f"panda.toml: {message}")):
        parse_robot(PANDA_TOML.replace(old, new, 1), source="panda.toml")


def test_a_chain_robot_refuses_the_thesis_arm_analyses_naming_its_chain():
    robot = parse_robot(PANDA_TOML, source="panda.toml")
    with pytest.raises(BadInput, match=re.escape(
            "panda.toml: robot panda does not state arm.link_lengths, arm.mount ([arm]); base path planning needs the "
            "door arm's geometry (Eq. (4.3)-(4.5)): give it in the robot file (its [chain] panda_link0 -> panda_hand_tcp "
            "gives the door estimate by forward kinematics")):
        robot.require_arm("base path planning")


@pytest.mark.parametrize("ends, message", [
    (("base_link", "finger_right"), "arm chain base_link -> finger_right: joint 'finger_right_joint' is mimic; a "
                                    "chain's joints are independent revolute, continuous, prismatic joints"),
    (("base_link", "arm_mount"), "arm chain base_link -> arm_mount has no movable joint"),
])
def test_a_chain_that_cannot_be_one_is_exit_3(tmp_path, ends, message):
    result = CliRunner().invoke(cli, ["robot", "from-urdf", str(DOOR_ARM), "--arm-chain", *ends,
                                      "-o", str(tmp_path / "r.toml")])
    assert result.exit_code == 3, result.output
    assert message in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "r.toml").exists()
