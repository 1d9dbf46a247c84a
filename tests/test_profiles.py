"""Profiles: built-ins and files, signals placed by a profile, torques brought to the log's side of
the gear, franka_ros FrankaState read from the definitions embedded in a ROS1 bag and an MCAP."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mrrtool import BadInput, read_log
from mrrtool.errors import InvalidParameter
from mrrtool.io import read_raw
from mrrtool.io.errors import AmbiguousTopic, ProfileTopicMissing
from mrrtool.log import TOPIC_SIGNALS
from mrrtool.profiles import BUILTIN_PROFILES, UNITS, Profile, TorqueSide, load_profile, parse_profile
from mrrtool.robot import load_robot, parse_robot, robot_to_toml

from .io.test_discovery import ARRAY, JS, T_NS, build, float_array, header, write_bag
from .io.test_rosbag import joint_state

ROOT = Path(__file__).resolve().parents[1]
FRANKA_MSGS = Path(__file__).resolve().parent / "data" / "franka_msgs"
FRANKA = "franka_msgs/msg/FrankaState"
STATES = "/franka_state_controller/franka_states"
PANDA = tuple(f"panda_joint{i}" for i in range(1, 8))
GEARS = (100, 100, 100, 100, 50, 50, 50)
N = len(T_NS)


def franka_store(stores: Stores):
    """A stock store with franka_ros's FrankaState and Errors registered from the .msg files."""
    store = get_typestore(stores)
    types = {}
    types.update(get_types_from_msg((FRANKA_MSGS / "Errors.msg").read_text(), "franka_msgs/msg/Errors"))
    types.update(get_types_from_msg((FRANKA_MSGS / "FrankaState.msg").read_text(), FRANKA))
    store.register(types)
    return store


def franka_values(i: int) -> dict[str, np.ndarray]:
    j = np.arange(1, 8, dtype=float)
    return {"q": 0.01 * i * j, "dq": 0.1 * j, "q_d": 0.01 * i * j + 0.001, "tau_J": -j * i, "tau_J_d": 2.0 * j + i}


def franka_topics(store) -> dict:
    return {STATES: (FRANKA, [(int(t), build(store, FRANKA, header=header(store, t), **franka_values(i)))
                              for i, t in enumerate(T_NS)])}


def panda_robot() -> str:
    joint = """
[[joints]]
name = "{name}"
gear_ratio = {gear}
rotor_inertia = 1e-4
torque_limit = 1.0
position_limits = [-2.8, 2.8]
[joints.friction]
B = 0.1
Fc = 0.01
Fs = 0.012
Ftau = 100.0
g1 = 0.0
g2 = 0.0
"""
    return 'name = "panda-test"\nprofile = "franka"\n' + "".join(joint.format(name=n, gear=g) for n, g in zip(PANDA, GEARS))


@pytest.fixture
def panda(tmp_path):
    path = tmp_path / "panda.toml"
    path.write_text(panda_robot())
    return load_robot(path)


# ------------------------------------------------------------------------------------------
# FrankaState from embedded definitions
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix, stores", [(".bag", Stores.ROS1_NOETIC), (".mcap", Stores.ROS2_HUMBLE)])
def test_franka_state_reads_with_the_franka_profile(tmp_path, panda, suffix, stores):
    path = write_bag(tmp_path / f"panda{suffix}", franka_store(stores), franka_topics(franka_store(stores)))
    log = read_log(path, robot=panda)  # the robot file names the profile
    assert log.joint_names == PANDA and log.n_samples == N and log.t0_ns == T_NS[0]
    want = {k: np.vstack([franka_values(i)[k] for i in range(N)]) for k in franka_values(0)}
    np.testing.assert_array_equal(log.q, want["q"])
    np.testing.assert_array_equal(log.dq, want["dq"])
    np.testing.assert_array_equal(log.q_des, want["q_d"])
    np.testing.assert_array_equal(log.tau_s, want["tau_J"])  # link side, as a JointLog keeps it
    np.testing.assert_allclose(log.tau_cmd, want["tau_J_d"] / np.array(GEARS), rtol=1e-15)  # to the motor side
    assert log.meta["profile"] == "franka"
    assert log.meta["signal_origins"] == dict.fromkeys(("q", "dq", "tau_s", "tau_cmd", "q_des"), "profile franka")
    assert log.meta["topics_used"]["tau_cmd"] == f"{STATES}:tau_J_d"
    note = [n for n in log.meta["reader_notes"] if n.startswith("tau_cmd")]
    assert note == [f"tau_cmd: {STATES} (profile franka): link-side torque divided by the gear ratio of robot "
                    "panda-test (panda_joint1 100, panda_joint2 100, panda_joint3 100, panda_joint4 100, "
                    "panda_joint5 50, panda_joint6 50, panda_joint7 50) to the motor side"]
    assert not [s for s in log.meta["skipped"] if "tau_J" in s]


def test_franka_state_in_a_ros1_mcap_from_its_ros1msg_schema(tmp_path, panda):
    """An MCAP with the ros1 profile (what ``mcap convert`` makes of a ROS1 bag)."""
    from mcap.writer import Writer

    store = franka_store(Stores.ROS1_NOETIC)
    path = tmp_path / "panda-ros1.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros1", library="test")
        sid = w.register_schema(name="franka_msgs/FrankaState", encoding="ros1msg",
                                data=store.generate_msgdef(FRANKA)[0].encode())
        cid = w.register_channel(topic=STATES, message_encoding="ros1", schema_id=sid)
        for ts, msg in franka_topics(store)[STATES][1]:
            w.add_message(cid, log_time=ts, publish_time=ts, data=bytes(store.serialize_ros1(msg, FRANKA)))
        w.finish()
    log = read_log(path, robot=panda)
    assert log.meta["format"] == "mcap" and log.joint_names == PANDA
    np.testing.assert_array_equal(log.q[5], franka_values(5)["q"])
    np.testing.assert_allclose(log.tau_cmd[5], franka_values(5)["tau_J_d"] / np.array(GEARS), rtol=1e-15)
    assert read_raw(path).meta["topics"][0]["type"] == "franka_msgs/FrankaState"


def test_franka_state_without_a_robot_keeps_link_torque_and_says_so(tmp_path):
    store = franka_store(Stores.ROS1_NOETIC)
    path = write_bag(tmp_path / "panda.bag", store, franka_topics(store))
    log = read_log(path, profile="franka")
    assert log.joint_names == PANDA  # franka_ros's own joint names
    np.testing.assert_array_equal(log.tau_cmd[3], franka_values(3)["tau_J_d"])
    assert any(s.startswith("tau_cmd:") and "stays so: no robot gives the gear ratio" in s for s in log.meta["skipped"])
    plain = read_raw(path)  # without the profile nothing of FrankaState is a signal
    assert plain.streams == {} and plain.meta["topics"][0]["type"] == FRANKA


def test_franka_joint_states_alternative(tmp_path):
    topics = {"/franka_state_controller/joint_states": (JS, [(int(t), joint_state(get_typestore(Stores.ROS2_HUMBLE), t,
                                                                                  PANDA, np.full(7, i), [], []))
                                                             for i, t in enumerate(T_NS)])}
    path = write_bag(tmp_path / "js.mcap", get_typestore(Stores.ROS2_HUMBLE), topics)
    log = read_log(path, profile="franka")
    assert log.meta["topics_used"] == {"q": "/franka_state_controller/joint_states:position"}
    np.testing.assert_array_equal(log.q[:, 6], np.arange(N))


# ------------------------------------------------------------------------------------------
# ros2_control
# ------------------------------------------------------------------------------------------
def test_ros2_control_profile_picks_the_forward_effort_controller(tmp_path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    topics = {"/joint_states": (JS, [(int(t), joint_state(store, t, ("j1", "j2"), [i, -i], [0, 0], [1, 1]))
                                     for i, t in enumerate(T_NS)]),
              "/forward_effort_controller/commands": (ARRAY, [(int(t), float_array(store, [0.5 * i, 3.0]))
                                                              for i, t in enumerate(T_NS)])}
    path = write_bag(tmp_path / "r2c.mcap", store, topics)
    robot = load_robot("mrr-2link")  # gear ratio 101
    log = read_log(path, robot=robot, profile="ros2_control")
    assert log.meta["signal_origins"]["tau_cmd"] == "profile ros2_control"
    np.testing.assert_allclose(log.tau_cmd[:, 1], 3.0 / 101)
    topics["/effort_controller/commands"] = topics["/forward_effort_controller/commands"]
    two = write_bag(tmp_path / "two.mcap", store, topics)
    with pytest.raises(AmbiguousTopic, match=r"profile ros2_control tau_cmd=/\*effort\*/commands:data: tau_cmd: 2 topics"):
        read_log(two, robot=robot, profile="ros2_control")


CONTROL_MSGS = Path(__file__).resolve().parent / "data" / "control_msgs"


def control_store():
    """ROS2 Humble with ros2_control's control_msgs registered from the .msg files."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name in ("InterfaceValue", "DynamicJointState", "JointTrajectoryControllerState"):
        types.update(get_types_from_msg((CONTROL_MSGS / f"{name}.msg").read_text(), f"control_msgs/msg/{name}"))
    store.register(types)
    return store


def test_ros2_control_dynamic_joint_states_and_controller_state(tmp_path):
    store = control_store()
    T = store.types
    names = ["j2", "j1"]

    def dynamic(i, t):
        ivs = [T["control_msgs/msg/InterfaceValue"](interface_names=["effort", "position", "velocity"],
                                                     values=np.array([10.0 * i + k, i + k, -k], float))
               for k in range(2)]
        return T["control_msgs/msg/DynamicJointState"](header=header(store, t), joint_names=names, interface_values=ivs)

    def point(values):
        return build(store, "trajectory_msgs/msg/JointTrajectoryPoint", positions=np.asarray(values, float))

    def state(i, t):
        return build(store, "control_msgs/msg/JointTrajectoryControllerState", header=header(store, t), joint_names=names,
                     reference=point([2.0 * i, 3.0]), feedback=point([i, 0.0]))

    topics = {"/dynamic_joint_states": ("control_msgs/msg/DynamicJointState",
                                        [(int(t), dynamic(i, t)) for i, t in enumerate(T_NS)]),
              "/arm_controller/controller_state": ("control_msgs/msg/JointTrajectoryControllerState",
                                                   [(int(t), state(i, t)) for i, t in enumerate(T_NS)])}
    path = write_bag(tmp_path / "r2c.mcap", store, topics)
    k = np.arange(N)
    log = read_log(path, profile="ros2_control")  # no /joint_states: the dynamic joint states
    assert log.joint_names == ("j2", "j1")
    np.testing.assert_array_equal(log.q, np.column_stack([k, k + 1]))
    np.testing.assert_array_equal(log.dq, np.tile([0.0, -1.0], (N, 1)))
    np.testing.assert_array_equal(log.tau_s, np.column_stack([10.0 * k, 10.0 * k + 1]))
    np.testing.assert_array_equal(log.q_des, np.column_stack([2.0 * k, np.full(N, 3.0)]))
    assert log.meta["topics_used"]["q_des"] == "/arm_controller/controller_state:reference"
    plain = read_log(path, topics={"q": "/dynamic_joint_states"})  # q_des found by type, its reference
    np.testing.assert_array_equal(plain.q_des[:, 0], 2.0 * k)
    assert plain.meta["signal_origins"]["q_des"] == "found by type"
    feedback = read_log(path, topics={"q": "/dynamic_joint_states", "q_des": "/arm_controller/controller_state:feedback"})
    np.testing.assert_array_equal(feedback.q_des[:, 0], k)


# ------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------
def test_unknown_profile_and_absent_profile_topic(tmp_path, external):
    with pytest.raises(InvalidParameter, match="'nope' is neither a built-in profile"):
        read_raw(external / "plotjuggler-datasamples/fake_joint_state.bag", profile="nope")
    with pytest.raises(ProfileTopicMissing, match=r"profile franka needs q from /franka_state_controller/franka_states:q "
                                                  r"or .*; none is in the file \(decodable topics: /fake_joints_state\)"):
        read_raw(external / "plotjuggler-datasamples/fake_joint_state.bag", profile="franka")
    robot = tmp_path / "r.toml"
    robot.write_text(panda_robot().replace('profile = "franka"', 'profile = "franka-x"'))
    with pytest.raises(BadInput, match=r"r.toml: profile 'franka-x' is neither"):
        read_raw(external / "plotjuggler-datasamples/fake_joint_state.bag", robot=load_robot(robot))


@pytest.mark.parametrize("text, match", [
    ('name = "x"\n[topics]\nspeed = "/a"', "key 'speed' is not a signal"),
    ('name = "x"\n[topics]\nq = []', "topics.q must be"),
    ('name = "x"\n[topics]\nq = ":position"', "topics.q must be"),
    ('name = "x"\nrequired = ["dq"]\n[topics]\nq = "/a"', "required must list signals of"),
    ('name = "x"\n[torques.tau_cmd]\nside = "gear"', "torques.tau_cmd.side: expected one of link, motor"),
    ('name = "x"\n[torques.tau_s]\nunit = "kNm"', "torques.tau_s.unit: expected one of"),
    ('name = "x"\n[torques.q]\nside = "link"', "not a torque signal"),
    ('name = ""', "name must be a non-empty string"),
    ('name = "x"\ntopic = 1', r"unknown key\(s\) \['topic'\]"),
    ("name = ", "not valid TOML"),
])
def test_bad_profile_files_are_refused_naming_the_key(text, match):
    with pytest.raises(BadInput, match=match):
        parse_profile(text, "p.toml")


def test_builtins_parse_and_are_package_data():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["mrrtool"]
    assert "profiles/*.toml" in data
    assert sorted(p.stem for p in (ROOT / "mrrtool" / "profiles").glob("*.toml")) == sorted(BUILTIN_PROFILES)
    franka = load_profile("franka")
    assert franka.topics["tau_cmd"] == (f"{STATES}:tau_J_d",) and franka.required == ("q",)
    assert franka.conversions() == {"tau_cmd": TorqueSide("link", "N.m")}  # tau_s is link side already
    assert load_profile("mrrtool").conversions() == {}


def test_robot_file_profile_key_round_trips(panda):
    assert panda.profile == "franka"
    again = parse_robot(robot_to_toml(panda))
    assert again.profile == "franka" and robot_to_toml(again) == robot_to_toml(panda)
    with pytest.raises(BadInput, match="key 'profile' must be a str"):
        parse_robot(panda_robot().replace('profile = "franka"', "profile = 3"))


# ------------------------------------------------------------------------------------------
# the parser, property-tested: any valid profile renders and parses back to itself
# ------------------------------------------------------------------------------------------
_topic = st.from_regex(r"/[a-z_*]{1,8}(/[a-z_]{1,8})?(:[a-z_]{1,6})?", fullmatch=True)


@st.composite
def profiles(draw):
    topics = draw(st.dictionaries(st.sampled_from(TOPIC_SIGNALS), st.lists(_topic, min_size=1, max_size=3), max_size=5))
    required = draw(st.lists(st.sampled_from(sorted(topics)), unique=True)) if topics else []
    torques = draw(st.dictionaries(st.sampled_from(("tau_cmd", "tau_s")),
                                   st.builds(TorqueSide, st.sampled_from(("link", "motor")), st.sampled_from(sorted(UNITS)))))
    name = draw(st.from_regex(r"[a-z][a-z0-9_-]{0,10}", fullmatch=True))
    return Profile(name, draw(st.text(max_size=20)), {k: tuple(v) for k, v in topics.items()}, tuple(required), torques)


def render(p: Profile) -> str:
    import json

    def dumps(v):  # a TOML basic string or array: JSON's escapes are TOML's
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")

    lines = [f"name = {dumps(p.name)}", f"description = {dumps(p.description)}",
             f"required = {dumps(list(p.required))}", "[topics]"]
    lines += [f"{s} = {dumps(list(alts))}" for s, alts in p.topics.items()]
    for s, t in p.torques.items():
        lines += [f"[torques.{s}]", f"side = {dumps(t.side)}", f"unit = {dumps(t.unit)}"]
    return "\n".join(lines) + "\n"


@given(profiles())
def test_profile_parser_round_trip(p):
    back = parse_profile(render(p), "gen.toml")
    assert (back.name, back.description, back.topics, back.required, back.torques) == (
        p.name, p.description, p.topics, p.required, p.torques)
