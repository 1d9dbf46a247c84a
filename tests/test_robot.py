import dataclasses

import numpy as np
import pytest

from mrrtool import BadInput, InvalidParameter, JointLog, UsageError, load_robot
from mrrtool.robot import BUILTIN, parse_robot, robot_for_log, robot_to_toml

MINIMAL = """
name = "example"
[[joints]]
name = "j1"
gear_ratio = 101
rotor_inertia = 0.168e-4      # kg m^2
torque_limit = 0.3            # N m, motor side
position_limits = [-3.1416, 3.1416]
[joints.friction]             # nominal values, Eq. (2.22), motor side
B = 0.12
Fc = 0.015
Fs = 0.0152
Ftau = 100.0
g1 = 4.9
g2 = 0.6
[arm]
link_lengths = [0.25, 0.35, 0.35, 0.15]   # l1..l4, m (used by the door robot)
"""


def test_minimal_file_from_the_issue_loads_with_defaults():
    robot = parse_robot(MINIMAL)
    j = robot.joints[0]
    assert robot.name == "example" and robot.joint_names == ("j1",)
    assert j.gear_ratio == 101 and j.M == pytest.approx(0.168e-4 * 101)
    assert j.friction.theta.tolist() == [0.12, 0.015, 0.0152, 100.0]
    assert j.compensation == pytest.approx((0.8 * 0.0302, 0.8 * 0.0302))
    assert robot.arm.link_lengths == (0.25, 0.35, 0.35, 0.15)
    assert robot.base.footprint == (0.90, 0.65)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("gear_ratio = 101", "gear_ratio = \"a\""), r"joints\[0\] \(j1\): key 'gear_ratio' must be a number, got str"),
        (("Fs = 0.0152\n", ""), r"joints\[0\] \(j1\): friction: missing required key 'Fs'"),
        (("position_limits = [-3.1416, 3.1416]", "position_limits = [1, -1]"), r"lower < upper"),
        (("link_lengths = [0.25, 0.35, 0.35, 0.15]", "link_lengths = [0.25, 0.35]"),
         r"\[arm\]: key 'link_lengths' must be a list of 4 positive numbers"),
        (("B = 0.12", "B = 0.12\nBogus = 1"), r"friction: unknown key 'Bogus'"),
        (("name = \"example\"", "name = "), r"not valid TOML"),
    ],
)
def test_wrong_files_get_one_line_naming_the_key(edit, message):
    text = MINIMAL.replace(*edit)
    with pytest.raises(BadInput, match=message) as err:
        parse_robot(text, source="my.toml")
    assert "\n" not in str(err.value) and str(err.value).startswith("my.toml")


@pytest.mark.parametrize("name", BUILTIN)
def test_builtins_round_trip_through_show(name):
    robot = load_robot(name)
    text = robot_to_toml(robot)
    again = parse_robot(text)
    assert robot_to_toml(again) == text
    for a, b in zip(robot.joints, again.joints):
        assert a.friction == b.friction and a.position_limits == b.position_limits
        assert a.compensation == pytest.approx(b.compensation)


@pytest.mark.parametrize("text", ["line one\nline two", 'tab\t"quoted" back\\slash', "ctrl \x01 del \x7f", "° τ"])
def test_show_escapes_strings_so_the_file_parses_back(text):
    robot = dataclasses.replace(load_robot("mrr-2link"), description=text)
    assert parse_robot(robot_to_toml(robot)).description == text


def test_table_values_of_builtins():
    two = load_robot("mrr-2link")
    three = load_robot("mrr-3dof")
    # Table 5.1 = columns 'joint 2' and 'joint 3' of Table 3.2
    assert [j.friction for j in two.joints] == [j.friction for j in three.joints[1:]]
    assert three.joints[0].friction.theta.tolist() == [0.24, 0.025, 0.0324, 85.0]
    assert three.joints[0].friction.g1 == 5.1 and three.joints[2].friction.g2 == 0.8
    mobile = load_robot("mobile-mrr")
    assert mobile.n_joints == 5 and mobile.arm.link_lengths == (0.25, 0.35, 0.35, 0.15)
    # DAUJ residual friction about 2 N m link side (thesis sec. 4.6)
    assert mobile.joint("j4").passive_threshold[0] == pytest.approx(2.0, abs=0.1)
    # Table 3.1: 36.3 N m without compensation; compensation cuts it by ~79 % / ~84 %
    j1 = mobile.joint("j1")
    full = j1.gear_ratio * (j1.friction.Fc + j1.friction.Fs)
    assert full == pytest.approx(36.3, abs=0.2)
    assert 1 - j1.passive_threshold[0] / full == pytest.approx(0.79, abs=0.01)
    assert 1 - j1.passive_threshold[1] / full == pytest.approx(0.84, abs=0.01)


@pytest.mark.parametrize("written, read", [
    ("[0, 1, 1]", (0.0, 0.7071067811865475, 0.7071067811865475)),  # sqrt(0.5), its norm 1 - 1 ulp
    ("[0, 3e-200, 4e-200]", (0.0, 0.6, 0.8)),  # the squares underflow: the axis is scaled first
    ("[0.6, 0.8, 0]", (0.6, 0.8, 0.0)),  # of unit norm to rounding: kept as written
])
def test_axis_is_normalised_once_and_reads_back_to_the_same_bits(written, read):
    joint = parse_robot(MINIMAL.replace("[joints.friction]", f"axis = {written}\n[joints.friction]")).joints[0]
    assert joint.axis == read
    assert parse_robot(robot_to_toml(parse_robot(MINIMAL))).joints[0].axis == (0.0, 0.0, 1.0)
    assert parse_robot(robot_to_toml(dataclasses.replace(parse_robot(MINIMAL), joints=(joint,)))).joints[0].axis == read


def test_unknown_robot_is_a_usage_error():
    with pytest.raises(UsageError, match="neither a built-in robot"):
        load_robot("no-such-robot")
    with pytest.raises(InvalidParameter) as err:
        load_robot("no-such-robot")
    assert err.value.parameter == "robot_spec" and "--" not in str(err.value)


def test_robot_for_log_given_else_recorded_else_default(tmp_path):
    def log(**meta):
        return JointLog(t=np.arange(3.0), joint_names=("j1", "j2"), meta=meta)

    mine = tmp_path / "mine.toml"
    mine.write_text(robot_to_toml(load_robot("mrr-3dof")))
    assert robot_for_log(log(robot="mobile-mrr"), "mrr-2link").name == "mrr-2link"
    assert robot_for_log(log(robot="mobile-mrr"), mine).source == str(mine)
    given = load_robot("mrr-3dof")
    assert robot_for_log(log(robot="mobile-mrr"), given) is given
    assert robot_for_log(log(robot="mobile-mrr")).name == "mobile-mrr"
    with pytest.raises(BadInput, match="names robot 'someone-elses-arm', which is not a built-in"):
        robot_for_log(log(robot="someone-elses-arm"))  # never a built-in in its place
    assert robot_for_log(log(robot="someone-elses-arm"), mine).source == str(mine)
    assert robot_for_log(log(), default="mrr-3dof").name == "mrr-3dof"


def test_a_robot_file_without_arm_geometry_says_so_and_round_trips(tmp_path):
    two = load_robot("mrr-2link")  # states no [arm]: not a door robot
    assert two.unstated == ("arm.link_lengths", "arm.mount")
    with pytest.raises(BadInput, match=r"does not state arm.link_lengths, arm.mount \(\[arm\]\)"):
        two.require_arm("door estimation")
    back = parse_robot(robot_to_toml(two))
    assert back.unstated == two.unstated and back.arm == two.arm
    door = load_robot("mobile-mrr")
    assert door.unstated == () and parse_robot(robot_to_toml(door)).unstated == ()
    door.require_arm("door estimation")


def test_for_joints_reorders_and_reports_mismatch():
    robot = load_robot("mrr-3dof")
    assert robot.for_joints(("j3", "j1")).joint_names == ("j3", "j1")
    with pytest.raises(BadInput, match=r"joint-name mismatch: log joints \['elbow'\]"):
        robot.for_joints(("j1", "elbow"))
    assert dataclasses.replace(robot).name == "mrr-3dof"
