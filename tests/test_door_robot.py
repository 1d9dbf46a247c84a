"""estimate-door never reads an arm it was not given: the robot's own joints by name, link lengths
the robot file states."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from door_logs import synth_log

from mrrtool.door.estimation import estimate_door
from mrrtool.errors import BadInput
from mrrtool.log import JointLog
from mrrtool.robot import load_robot, parse_robot, robot_to_toml

ROBOT = load_robot("mobile-mrr")


def test_the_arm_joints_are_taken_by_name_not_by_position():
    log = synth_log(q_noise=1e-5)
    reference = estimate_door(log, ROBOT)
    # two extra joints in front (a torso, a lift): the arm's five are still found by name
    extra = np.zeros((log.n_samples, 2))
    wider = JointLog(t=log.t, joint_names=("lift", "torso", *log.joint_names), q=np.column_stack([extra, log.q]),
                     t0_ns=log.t0_ns, meta=log.meta)
    assert estimate_door(wider, ROBOT).radius == reference.radius


def test_a_log_of_other_joints_is_refused_naming_both():
    log = synth_log(q_noise=1e-5)
    panda = log.replace(joint_names=tuple(f"panda_joint{k}" for k in range(1, log.n_joints + 1)))
    with pytest.raises(BadInput, match="needs the five arm joints of robot mobile-mrr .*panda_joint1.*robot from-urdf"):
        estimate_door(panda, ROBOT)


def test_a_robot_file_that_states_no_arm_is_refused():
    text = robot_to_toml(ROBOT).replace("\nlink_lengths = ", "\n# link_lengths = ")
    without = parse_robot(text, "panda.toml")
    assert "arm.link_lengths" in without.unstated
    with pytest.raises(BadInput, match="panda.toml: robot mobile-mrr does not state arm.link_lengths"):
        estimate_door(synth_log(q_noise=1e-5), without)


def test_a_robot_file_from_a_urdf_without_its_arm_chain_states_no_arm(tmp_path):
    """`robot from-urdf` without --arm-chain leaves [arm] unstated, so the door analyses refuse it
    instead of applying the thesis arm's link lengths to another arm."""
    from mrrtool.urdf import urdf_to_robot_toml

    urdf = Path(__file__).parent / "data" / "urdf" / "door_arm.urdf"
    robot = parse_robot(urdf_to_robot_toml(urdf), "arm.toml")
    assert robot.unstated == ("arm.link_lengths", "arm.mount")
    with pytest.raises(BadInput, match="does not state arm.link_lengths"):
        robot.require_arm("door estimation")
