"""``inspect`` describes a readable file instead of refusing it: signals several topics could
carry are listed with the exact ``--topic`` flag of each candidate (exit 0), while the analyses
still refuse the ambiguity naming the flags (exit 3); a message type a built-in profile reads
suggests ``--profile``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from rosbags.typesys import Stores, get_typestore

from mrrtool.cli import cli
from mrrtool.io import read_log, read_raw
from mrrtool.io.errors import AmbiguousTopic, ProfileTopicMissing
from mrrtool.schema import check

from .io.test_discovery import ARRAY, JS, T_NS, float_array, write_bag
from .io.test_rosbag import joint_state
from .test_profiles import STATES, franka_store, franka_topics
from .test_schemas import schema_of

TS1 = get_typestore(Stores.ROS1_NOETIC)
TS2 = get_typestore(Stores.ROS2_HUMBLE)
ARMS = ("/arm_a/joint_states", "/arm_b/joint_states", "/arm_c/joint_states")
FIELDS = {"q": "position", "dq": "velocity", "tau_s": "effort"}


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def three_arms(tmp_path, suffix=".bag"):
    """Three JointState topics, none the default /joint_states: each could carry q, dq, tau_s."""
    store = TS1 if suffix == ".bag" else TS2
    topics = {topic: (JS, [(int(t), joint_state(store, t, ("j1", "j2"), [k, i], [k + 0.5, -i], [10 * k, i]))
                           for i, t in enumerate(T_NS)]) for k, topic in enumerate(ARMS)}
    return write_bag(tmp_path / f"arms{suffix}", store, topics)


@pytest.mark.parametrize("suffix", [".bag", ".mcap"])
def test_inspect_lists_every_candidate_with_its_flag_and_exits_0(tmp_path, suffix):
    path = three_arms(tmp_path, suffix)
    res = run("inspect", path, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    want = [{"signal": s, "topic": t, "type": JS, "field": f, "why": "found by type", "mapping": f"{s}={t}:{f}",
             "flag": f"--topic {s}={t}:{f}"} for s, f in FIELDS.items() for t in ARMS]
    assert doc["ambiguous"] == want
    assert doc["problems"][0] == ("q, dq, tau_s: 3 topics could carry them (" + ", ".join(f"{t} ({JS})" for t in ARMS)
                                  + "); not read until one is chosen")
    assert doc["sources"] == {} and doc["topics"][0]["topic"] == ARMS[0]
    assert check(doc, schema_of("mrrtool.inspect/2")) == []
    table = run("inspect", path)
    assert table.exit_code == 0
    assert "ambiguous  (not read: several topics could carry the signal; pick one with its flag)" in table.stdout
    for c in want:
        assert f"  {c['signal']:16s} {c['topic']:48s} {c['flag']}  ({JS})" in table.stdout


def test_each_listed_flag_reads_its_topic(tmp_path):
    path = three_arms(tmp_path)
    doc = json.loads(run("inspect", path, "--json").stdout)
    for k, topic in enumerate(ARMS):
        flags = [c["flag"].split(" ", 1)[1] for c in doc["ambiguous"] if c["topic"] == topic]
        args = [a for f in flags for a in ("--topic", f)]
        out = tmp_path / f"arm{k}.csv"
        res = run("convert", path, out, *args)
        assert res.exit_code == 0, res.output
        log = read_log(out)
        np.testing.assert_array_equal(log.q[:, 0], k)
        np.testing.assert_array_equal(log.dq[:, 0], k + 0.5)
        np.testing.assert_array_equal(log.tau_s[:, 0], 10 * k)
    # the q flag alone is enough: dq and tau_s follow q's JointState topic
    res = run("inspect", path, "--topic", f"q={ARMS[1]}:position", "--json")
    sources = json.loads(res.stdout)["sources"]
    assert {s: v["topic"] for s, v in sources.items()} == {s: f"{ARMS[1]}:{f}" for s, f in FIELDS.items()}


@pytest.mark.parametrize("command", [["convert", "OUT"], ["detect-faults"], ["identify-friction"]])
def test_analyses_still_refuse_the_ambiguity_naming_the_flags(tmp_path, command):
    path = three_arms(tmp_path)
    args = [str(tmp_path / "o.csv") if a == "OUT" else a for a in command]
    res = run(args[0], path, *args[1:])
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 3 and len(lines) == 1 and "Traceback" not in res.output, res.output
    assert lines[0].startswith(f"mrrtool: error: {path}: q, dq, tau_s: 3 topics of a type that carries them")
    assert ("choose one: " + " or ".join(f"--topic q={t} --topic dq={t} --topic tau_s={t}" for t in ARMS)) in lines[0]


def test_the_library_raises_unless_asked_to_describe(tmp_path):
    path = three_arms(tmp_path)
    with pytest.raises(AmbiguousTopic):
        read_raw(path)
    raw = read_raw(path, describe=True)
    assert raw.streams == {}
    assert [(c["signal"], c["topic"]) for c in raw.meta["ambiguous"]] == [(s, t) for s in FIELDS for t in ARMS]
    assert "ambiguous" not in read_log(path, topics={"q": ARMS[0]}).meta


def test_a_profile_pattern_matching_several_topics_is_described(tmp_path):
    robot = "mrr-2link"
    topics = {"/joint_states": (JS, [(int(t), joint_state(TS2, t, ("j1", "j2"), [i, -i])) for i, t in enumerate(T_NS)]),
              "/left_effort_controller/commands": (ARRAY, [(int(t), float_array(TS2, [1, 2])) for t in T_NS]),
              "/right_effort_controller/commands": (ARRAY, [(int(t), float_array(TS2, [3, 4])) for t in T_NS])}
    path = write_bag(tmp_path / "two.mcap", TS2, topics)
    with pytest.raises(AmbiguousTopic, match=r"profile ros2_control tau_cmd=/\*effort\*/commands:data"):
        read_raw(path, profile="ros2_control")
    res = run("inspect", path, "--profile", "ros2_control", "--robot", robot, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [(c["topic"], c["flag"], c["why"]) for c in doc["ambiguous"]] == [
        (t, f"--topic tau_cmd={t}:data", "profile ros2_control tau_cmd=/*effort*/commands:data")
        for t in ("/left_effort_controller/commands", "/right_effort_controller/commands")]
    assert "tau_cmd" not in doc["signals"] and doc["signals"]["q"] == ["j1", "j2"]
    res = run("detect-faults", path, "--profile", "ros2_control", "--robot", robot)
    assert res.exit_code == 3 and "--topic tau_cmd=/left_effort_controller/commands" in res.stderr


def test_a_required_profile_topic_missing_is_a_problem_in_inspect(tmp_path):
    topics = {"/other": (JS, [(int(t), joint_state(TS1, t, ("a",), [i])) for i, t in enumerate(T_NS)])}
    path = write_bag(tmp_path / "o.bag", TS1, topics)
    with pytest.raises(ProfileTopicMissing):
        read_raw(path, profile="franka")
    doc = json.loads(run("inspect", path, "--profile", "franka", "--json").stdout)
    assert any(p.startswith("skipped: q: profile franka needs q from") for p in doc["problems"])


@pytest.mark.parametrize("stores", [Stores.ROS1_NOETIC, Stores.ROS2_HUMBLE])
def test_a_franka_state_topic_suggests_the_franka_profile(tmp_path, stores):
    store = franka_store(stores)
    path = write_bag(tmp_path / ("panda.bag" if stores == Stores.ROS1_NOETIC else "panda.mcap"), store,
                     franka_topics(store))
    res = run("inspect", path, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [(p["profile"], p["topic"], p["flag"]) for p in doc["suggested_profiles"]] == [
        ("franka", STATES, "--profile franka")]
    assert doc["suggested_profiles"][0]["type"].startswith("franka_msgs/")
    table = run("inspect", path).stdout
    assert f"suggest    --profile franka: {STATES} is franka_msgs/msg/FrankaState" in table
    used = json.loads(run("inspect", path, "--profile", "franka", "--json").stdout)
    assert used["suggested_profiles"] == [] and used["profile"] == "franka"
    assert used["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]


def test_a_plain_file_suggests_nothing_and_lists_no_ambiguity(external):
    doc = json.loads(run("inspect", external / "ros-robot_state_publisher/joint_states_indexed.bag", "--json").stdout)
    assert doc["ambiguous"] == [] and doc["suggested_profiles"] == []
