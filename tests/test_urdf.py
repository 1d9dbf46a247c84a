"""Robot files from URDF: ``mrrtool robot from-urdf`` and the placeholders analyses refuse."""

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog
from mrrtool.cli import cli
from mrrtool.errors import BadInput
from mrrtool.io import write_log
from mrrtool.robot import PLACEHOLDER, PLACEHOLDER_KEYS, load_robot, parse_robot, robot_to_toml
from mrrtool.urdf import urdf_to_robot_toml

URDF = Path(__file__).resolve().parent / "data" / "urdf" / "door_arm.urdf"
CHAIN = ("base_link", "gripper_tip")


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture
def robot_file(tmp_path):
    out = tmp_path / "door_bot.toml"
    result = run("robot", "from-urdf", URDF, "--arm-chain", *CHAIN, "-o", out)
    assert result.exit_code == 0, result.output
    return out


def _urdf_joints():
    """The URDF's joints' type and <limit> attributes, read with ElementTree (independently of mrrtool.urdf)."""
    import xml.etree.ElementTree as ET
    from types import SimpleNamespace

    out = {}
    for j in ET.parse(URDF).getroot().findall("joint"):
        limit = j.find("limit")
        values = {k: float(limit.get(k)) if limit is not None and limit.get(k) else None
                  for k in ("lower", "upper", "effort", "velocity")}
        out[j.get("name")] = SimpleNamespace(type=j.get("type"), limit=SimpleNamespace(**values))
    return out


def test_round_trip_names_and_limits_equal_the_urdf(robot_file):
    robot = load_robot(robot_file)
    # the arm chain's joints first, in chain order; then the others; no prismatic, fixed or mimic joint
    assert robot.joint_names == ("turret", "shoulder", "elbow", "wrist_yaw", "wrist_pitch", "head_pan")
    urdf = _urdf_joints()
    for joint in robot.joints:
        limit = urdf[joint.name].limit
        if urdf[joint.name].type == "continuous":
            assert joint.position_limits == (-math.pi, math.pi)
        else:
            assert joint.position_limits == (limit.lower, limit.upper)
        assert joint.velocity_limit == limit.velocity
        assert joint.effort_limit == limit.effort
        assert joint.placeholders == PLACEHOLDER_KEYS
        assert math.isnan(joint.gear_ratio) and math.isnan(joint.friction.Fc)
    # l1..l4 and the mount the file's comment states (J4 and J5 share the wrist point)
    assert robot.arm.link_lengths == (0.25, 0.35, 0.35, 0.15)
    assert robot.arm.mount == (0.3, 0.0, 0.55)
    # `robot show` writes the placeholders back: the text is a fixed point
    text = robot_to_toml(robot)
    assert text.count(f'"{PLACEHOLDER}"') == len(PLACEHOLDER_KEYS) * robot.n_joints
    assert robot_to_toml(parse_robot(text)) == text


def test_header_says_where_each_value_came_from(robot_file):
    text = robot_file.read_text()
    assert "joint 'turret' (continuous): continuous, position_limits are one turn [-pi, pi]" in text
    assert ("left out (a robot-file joint is an actuated rotary drive): finger_left_joint (prismatic), "
            "finger_right_joint (prismatic, mimic)") in text
    assert "[arm] link_lengths and mount from the chain base_link -> gripper_tip at q = 0" in text
    assert 'gear_ratio = "FILL IN"  # PLACEHOLDER, fill in:' in text


def test_chains_the_door_kinematics_cannot_use_keep_the_default_arm_and_say_why():
    five_short = parse_robot(text := urdf_to_robot_toml(URDF, ("arm_mount", "hand")))
    assert five_short.arm.link_lengths == (0.25, 0.35, 0.35, 0.15) and "has zero length" in text  # default
    # ... and unstated: the door analyses of the thesis's arm refuse the defaults for this arm
    assert five_short.unstated == ("arm.link_lengths", "arm.mount")
    text = urdf_to_robot_toml(URDF, ("base_link", "forearm"))
    assert "the chain base_link -> forearm has 3 rotary joints; the door arm of Eq. (4.3)-(4.5) has 5" in text
    assert parse_robot(text).joint_names[:3] == ("turret", "shoulder", "elbow")
    text = urdf_to_robot_toml(URDF, ("base_link", "finger_left"))
    assert "has non-rotary joints (finger_left_joint)" in text
    assert "give the arm chain" in urdf_to_robot_toml(URDF)


def test_analyses_refuse_placeholders_naming_the_key(robot_file, tmp_path):
    t = np.arange(3000) * 0.001
    names = load_robot(robot_file).joint_names
    wave = np.tile(np.sin(t)[:, None], (1, len(names)))
    log = JointLog(t=t, joint_names=names, q=wave, dq=np.cos(t)[:, None] + 0 * wave, tau_cmd=0.1 * wave, tau_s=wave,
                   q_des=wave)
    path = write_log(log, tmp_path / "arm.csv")
    expected = (f"{robot_file}: joint 'turret': gear_ratio, rotor_inertia, torque_limit, friction.B, friction.Fc, "
                f'friction.Fs, friction.Ftau are still "{PLACEHOLDER}"; {{}} needs them: fill them in the robot file')
    for args, what in ((["detect-faults", path], "fault detection"),
                       (["identify-friction", path], "friction identification"),
                       (["replay-controller", path], "controller replay")):
        out = run(*args, "--robot", robot_file)
        assert out.exit_code == 3, out.output
        assert expected.format(what) in out.output and "Traceback" not in out.output
    sim = run("simulate", "friction-sweep", "--robot", robot_file, "-o", tmp_path / "s.csv")
    assert sim.exit_code == 3 and "simulation needs them" in sim.output, sim.output
    assert not (tmp_path / "s.csv").exists()


def test_filled_in_values_are_used_and_a_single_placeholder_is_named(robot_file):
    text = robot_file.read_text()
    values = {"gear_ratio": "101", "rotor_inertia": "1.7e-5", "torque_limit": "2.0", "B": "0.4", "Fc": "0.08",
              "Fs": "0.1"}
    filled = text
    for key, value in values.items():
        filled = filled.replace(f'{key} = "FILL IN"', f"{key} = {value}")
    one_left = parse_robot(filled, source="arm.toml")
    with pytest.raises(BadInput, match="arm.toml: joint 'turret': friction.Ftau is still \"FILL IN\"; simulation needs it"):
        one_left.require_values("simulation")
    robot = parse_robot(filled.replace('Ftau = "FILL IN"', "Ftau = 90"))
    robot.require_values("simulation")
    assert robot.joint("elbow").M == pytest.approx(101 * 1.7e-5) and robot.joint("elbow").effort_limit == 151.5
    assert robot.joint("elbow").compensation == pytest.approx((0.8 * 0.18, 0.8 * 0.18))


def test_placeholder_only_where_a_urdf_cannot_say():
    text = robot_to_toml(load_robot("mrr-2link")).replace("velocity_limit = 3.0", 'velocity_limit = "FILL IN"', 1)
    with pytest.raises(BadInput, match="key 'velocity_limit' must be a number"):
        parse_robot(text)


@pytest.mark.parametrize("body, message", [
    ("not xml at all", "not a URDF robot description (not well-formed XML: syntax error: line 1, column 0)"),
    ("<robot><link name='a'/></robot>", "not a URDF robot description (a <robot> lacks its required attribute 'name')"),
    ("<robot name='r'/>", "not a URDF robot description (no <link> in a <robot> element)"),
    ("<robot name='r'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/>"
     "<limit lower='0' upper='1' effort='1' velocity='1'/></joint></robot>",
     "joint 'j': child link 'b' is not a <link> of the URDF; links are ['a']"),
    ("<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "joint 'j' (revolute): expected <limit lower=... upper=...> with lower < upper, "
                                          "found no <limit>"),
    ("<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='fixed'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "the URDF has no revolute or continuous joint (types found: ['fixed'])"),
    ("<robot name='r'><link name='a'/><link name='b'/><joint name='j,k' type='continuous'><parent link='a'/>"
     "<child link='b'/></joint></robot>", "key 'name' must be a non-empty name without commas"),
])
def test_bad_urdf_is_one_line_exit_3(tmp_path, body, message):
    path = tmp_path / "bad.urdf"
    path.write_text(body)
    out = tmp_path / "out.toml"
    result = run("robot", "from-urdf", path, "-o", out)
    assert result.exit_code == 3, result.output
    assert message in result.output and len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_chain_links_missing_or_not_in_line(tmp_path):
    out = run("robot", "from-urdf", URDF, "--arm-chain", "base", "gripper_tip")
    assert out.exit_code == 3
    assert ("arm chain link 'base' not in the URDF; links are ['base_link', 'head', 'arm_mount', 'turret_link', "
            "'upper_arm', 'forearm', 'wrist_link', 'hand', 'gripper_tip', 'finger_left', 'finger_right']") in out.output
    across = run("robot", "from-urdf", URDF, "--arm-chain", "head", "hand")
    assert across.exit_code == 3
    assert ("link 'hand' is not below link 'head' (from 'hand' up to the root the links are ['hand', 'wrist_link', "
            "'forearm', 'upper_arm', 'turret_link', 'arm_mount', 'base_link'])") in across.output


def test_output_that_cannot_be_written_or_is_the_input(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    out = run("robot", "from-urdf", URDF, "-o", blocker / "robot.toml")
    assert out.exit_code == 74 and "cannot write in" in out.output
    readonly = tmp_path / "robot.toml"
    readonly.write_text("keep")
    readonly.chmod(0o444)
    out = run("robot", "from-urdf", URDF, "-o", readonly)
    assert out.exit_code == 74 and readonly.read_text() == "keep"
    same = run("robot", "from-urdf", URDF, "-o", URDF)
    assert same.exit_code == 2 and "is the input file" in same.output
    missing = run("robot", "from-urdf", tmp_path / "nope.urdf")
    assert missing.exit_code == 3 and "nope.urdf: no such file" in missing.output


def test_stdout_by_default_and_the_urdf_is_left_alone():
    before = URDF.read_bytes()
    out = run("robot", "from-urdf", URDF)
    assert out.exit_code == 0 and parse_robot(out.output).name == "door_bot"
    assert URDF.read_bytes() == before


TREE = "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>{}</robot>"


def _joint(name, parent, child):
    return (f"<joint name='{name}' type='revolute'><parent link='{parent}'/><child link='{child}'/>"
            "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>")


@pytest.mark.parametrize("joints, message", [
    (_joint("j1", "a", "b") + _joint("j2", "b", "b"), "joint 'j2' joins link 'b' to itself; a URDF's joints form a tree"),
    (_joint("j1", "a", "c") + _joint("j2", "b", "c"),
     "link 'c' has two parents (joints 'j1' and 'j2'); a URDF's joints form a tree"),
    (_joint("j1", "a", "b") + _joint("j2", "b", "c") + _joint("j3", "c", "a"),
     "the joints 'j3', 'j2', 'j1' form a cycle through link 'a'; a URDF's joints form a tree"),
    (_joint("j1", "a", "b"), "links 'a', 'c' have no parent joint; a URDF has one root link"),
])
def test_joints_that_do_not_form_a_tree_are_refused_naming_them(tmp_path, joints, message):
    """These URDFs were accepted (a cycle, a self-loop and a link with two parents)."""
    path = tmp_path / "bad.urdf"
    path.write_text(TREE.format(joints))
    result = run("robot", "from-urdf", path, "-o", tmp_path / "out.toml")
    assert result.exit_code == 3, result.output
    assert message in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "out.toml").exists()


@pytest.mark.parametrize("prolog", [
    '<!DOCTYPE robot [<!ENTITY arm SYSTEM "file:///etc/passwd">]>',
    '<!DOCTYPE robot [<!ENTITY lol "lol">]>',
    '<!DOCTYPE robot SYSTEM "robot.dtd">',
])
def test_entities_are_refused_before_any_expansion(tmp_path, prolog):
    """An external entity got a misleading error; now every DTD is refused, saying so."""
    path = tmp_path / "entity.urdf"
    path.write_text(f"<?xml version='1.0'?>\n{prolog}\n<robot name='r'><link name='&lol;'/></robot>")
    result = run("robot", "from-urdf", path)
    assert result.exit_code == 3, result.output
    assert (f"{path}: the URDF declares a DOCTYPE or ENTITY (line 2); entities are not allowed in a URDF read by "
            "mrrtool") in result.output and len(result.output.strip().splitlines()) == 1


def test_nested_joint_tags_of_transmissions_are_not_joints():
    """The UR5's <transmission> elements hold <joint name=...>: only <robot>'s own children are joints."""
    robot = parse_robot(urdf_to_robot_toml(URDF.parent / "ur5_robot.urdf"))
    assert robot.joint_names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                 "wrist_2_joint", "wrist_3_joint")


@pytest.mark.parametrize("command", [["robot", "show", "{}"], ["identify-friction", "{log}", "--robot", "{}"]])
def test_a_robot_file_that_is_not_utf8_is_exit_3(tmp_path, command):
    """A Latin-1 robot TOML was exit 70."""
    path = tmp_path / "latin1.toml"
    path.write_bytes(robot_to_toml(load_robot("mrr-2link")).replace("mrr-2link", "caf\u00e9").encode("latin-1"))
    t = np.arange(200) * 0.01
    log = write_log(JointLog(t=t, joint_names=("j1", "j2"), q=np.zeros((200, 2))), tmp_path / "log.csv")
    result = run(*(a.format(path, log=log) for a in command))
    assert result.exit_code == 3, result.output
    assert f"{path}: a robot file is UTF-8 TOML; byte 0xe9 at offset" in result.output
    assert len(result.output.strip().splitlines()) == 1
