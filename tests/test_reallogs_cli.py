"""Real logs on the command line: signals found by type (said on stderr), ambiguous topics and bad
profiles refused in one line with the exit code (``inspect`` describes them instead), ``profile
list|show``, and what ``inspect`` says."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from rosbags.typesys import Stores

from mrrtool.cli import cli
from mrrtool.profiles import BUILTIN_PROFILES, parse_profile

from .io.test_discovery import ODOM, T_NS, odometry, robot_topics, write_bag
from .test_profiles import franka_store, franka_topics, panda_robot

FAKE = "plotjuggler-datasamples/fake_joint_state.bag"
PR2 = "ros-robot_state_publisher/joint_states_indexed.bag"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def one_line_error(result, code: int) -> str:
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == code, (result.exit_code, result.output)
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    return lines[0]


def test_found_by_type_is_said_on_stderr_in_one_line(external, tmp_path):
    result = run("convert", external / FAKE, tmp_path / "fake.csv")
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines()[:1] == [
        f"mrrtool: {external / FAKE}: q, dq, tau_s: read from /fake_joints_state (sensor_msgs/msg/JointState), "
        "found by type; /joint_states is not in the file"]


def test_ambiguous_topics_exit_3_with_the_exact_flags(tmp_path):
    """An analysis refuses the ambiguity naming the flags; inspect describes it (exit 0)."""
    store = franka_store(Stores.ROS1_NOETIC)
    topics = robot_topics(store)
    topics["/gps/odom"] = (ODOM, [(int(t), odometry(store, t, 5.0, 5.0, 0.0)) for t in T_NS])
    path = write_bag(tmp_path / "two.bag", store, topics)
    line = one_line_error(run("convert", path, tmp_path / "two.csv"), 3)
    assert line.endswith("choose one: --topic base=/gps/odom or --topic base=/robot/odom")
    assert str(path) in line
    described = run("inspect", path)
    assert described.exit_code == 0, described.output
    assert "  base             /gps/odom" in described.stdout and "--topic base=/gps/odom:pose" in described.stdout
    assert run("inspect", path, "--topic", "base=/gps/odom").exit_code == 0


def test_unknown_profile_exits_2_and_absent_profile_topic_exits_3(external):
    line = one_line_error(run("inspect", external / FAKE, "--profile", "nope"), 2)
    assert "--profile" in line and "'nope' is neither a built-in profile (mrrtool, ros2_control, franka)" in line
    line = one_line_error(run("detect-faults", external / FAKE, "--profile", "nope"), 2)
    assert "--profile" in line
    line = one_line_error(run("convert", external / FAKE, "-", "--profile", "franka"), 3)
    assert "profile franka needs q from /franka_state_controller/franka_states:q" in line
    described = run("inspect", external / FAKE, "--profile", "franka")  # described, not refused
    assert described.exit_code == 0 and "problem    skipped: q: profile franka needs q from" in described.stdout


def test_profile_list_and_show():
    listed = run("profile", "list")
    assert listed.exit_code == 0 and [ln.split()[0] for ln in listed.stdout.splitlines()] == list(BUILTIN_PROFILES)
    for name in BUILTIN_PROFILES:
        shown = run("profile", "show", name)
        assert shown.exit_code == 0 and parse_profile(shown.stdout).name == name
    missing = run("profile", "show", "nope")  # a click usage error, like robot show
    assert missing.exit_code == 2
    assert missing.stderr.strip().splitlines()[-1] == ("Error: Invalid value for 'NAME|FILE': 'nope' is neither a "
                                                       "built-in profile (mrrtool, ros2_control, franka) nor a profile "
                                                       "TOML file")


def test_profile_show_validates_a_file(tmp_path):
    good = tmp_path / "mine.toml"
    good.write_text(run("profile", "show", "franka").stdout.replace('name = "franka"', 'name = "mine"'))
    assert parse_profile(run("profile", "show", good).stdout).name == "mine"
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[topics]\nspeed = "/a"\n')
    assert "key 'speed' is not a signal" in one_line_error(run("profile", "show", bad), 3)


def test_inspect_json_says_where_everything_came_from(external):
    data = json.loads(run("inspect", external / FAKE, "--json").stdout)
    assert data["schema"] == "mrrtool.inspect/2"
    assert data["size_bytes"] == (external / FAKE).stat().st_size and data["compression"] == "none"
    assert data["messages"] == 2725 and data["unix_time"] is True
    assert data["file_start"] == "2017-02-08T13:05:06.139+00:00" and data["file_end"] == "2017-02-08T13:05:08.863+00:00"
    assert data["sources"] == {"q": {"topic": "/fake_joints_state:position", "origin": "found by type"},
                               "dq": {"topic": "/fake_joints_state:velocity", "origin": "found by type"},
                               "tau_s": {"topic": "/fake_joints_state:effort", "origin": "found by type"}}
    assert data["topics"] == [{"topic": "/fake_joints_state", "type": "sensor_msgs/msg/JointState", "count": 2725,
                               "rate_hz": pytest.approx(1000.2, abs=0.05)}]


def test_inspect_text_of_a_sim_time_bz2_bag(external):
    out = run("inspect", external / PR2).stdout
    assert "format     ros1, compression: bz2" in out
    assert "messages   1598, from 291.538 s (sim time, not Unix time) to 307.537 s (sim time, not Unix time)" in out
    assert "size       778.9 kB (778888 bytes)" in out
    assert "  q                joint_states:position" in out and "default name" in out


def test_inspect_names_user_and_profile_origins(tmp_path, external):
    out = run("inspect", external / FAKE, "--topic", "q=/fake_joints_state").stdout
    lines = [ln.split() for ln in out.splitlines() if ln.startswith("  q ") or ln.startswith("  dq ")]
    assert ["q", "/fake_joints_state:position", "mapped", "by", "the", "user"] in lines
    assert ["dq", "/fake_joints_state:velocity", "found", "by", "type"] in lines
    store = franka_store(Stores.ROS2_HUMBLE)
    path = write_bag(tmp_path / "panda.mcap", store, franka_topics(store))
    data = json.loads(run("inspect", path, "--profile", "franka", "--json").stdout)
    assert data["profile"] == "franka" and data["sources"]["tau_cmd"]["origin"] == "profile franka"
    assert [p for p in data["problems"] if "no robot gives the gear ratio" in p] == [
        f"skipped: tau_cmd: /franka_state_controller/franka_states is link-side torque (profile franka) and stays so: "
        f"no robot gives the gear ratio of {', '.join(data['joint_names'])}"]
    assert data["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]


def test_identify_friction_states_the_torque_conversion(tmp_path):
    store = franka_store(Stores.ROS1_NOETIC)
    path = write_bag(tmp_path / "panda.bag", store, franka_topics(store))
    robot = tmp_path / "panda.toml"
    robot.write_text(panda_robot())  # profile = "franka"
    result = run("identify-friction", path, "--robot", robot)
    assert any(ln.startswith(f"mrrtool: {path}: tau_cmd: /franka_state_controller/franka_states (profile franka): "
                             "link-side torque divided by the gear ratio of robot panda-test (panda_joint1 100,")
               for ln in result.stderr.splitlines()), result.stderr
    data = json.loads(run("inspect", path, "--robot", robot, "--json").stdout)
    assert any("divided by the gear ratio" in n for n in data["notes"])


def test_batch_reads_with_the_profile(tmp_path):
    store = franka_store(Stores.ROS2_HUMBLE)
    path = write_bag(tmp_path / "panda.mcap", store, franka_topics(store))
    result = run("batch", "inspect", path, "--args", "--profile franka")
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout.splitlines()[0])
    assert record["result"]["sources"]["q_des"] == {"topic": "/franka_state_controller/franka_states:q_d",
                                                    "origin": "profile franka"}
