"""JointState messages with an empty ``name`` array (franka_ros, many drivers) read by position:
names from the robot model, the profile, the recorded robot, else ``joint1..N`` (noted); a joint
count the robot does not have is one line naming both counts; unnamed and named messages on one
topic; position-only and velocity-only topics joined by joint name. Real files written with
rosbags; the values read back are the values written, bit for bit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, read_log
from mrrtool.cli import cli
from mrrtool.io import codec, read_raw
from mrrtool.io.errors import JointCountMismatch
from mrrtool.robot import load_robot, parse_robot

from .test_discovery import JS, write_bag
from .test_rosbag import joint_state

TS1 = get_typestore(Stores.ROS1_NOETIC)
TS2 = get_typestore(Stores.ROS2_HUMBLE)
PANDA = tuple(f"panda_joint{i}" for i in range(1, 8))
N = 60
T_NS = 1_700_000_000 * 10**9 + np.arange(N) * 10**6  # 1 kHz, as franka_ros publishes
STORES = {".bag": TS1, ".mcap": TS2, ".db3": TS2}
CONTAINERS = pytest.mark.parametrize("suffix", [".bag", ".mcap", ".db3"])


def robot_toml(names, profile: str | None = None) -> str:
    joint = """
[[joints]]
name = "{name}"
gear_ratio = 100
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
    head = f'name = "arm{len(names)}"\n' + (f'profile = "{profile}"\n' if profile else "")
    return head + "".join(joint.format(name=n) for n in names)


@pytest.fixture
def panda_file(tmp_path) -> Path:
    path = tmp_path / "panda.toml"
    path.write_text(robot_toml(PANDA))
    return path


def values(k: int, n: int = N, seed: int = 0) -> dict[str, np.ndarray]:
    """Distinct, non-round float64 values per field (exactness is checked bit for bit)."""
    rng = np.random.default_rng(seed)
    return {"q": rng.normal(size=(n, k)), "dq": rng.normal(size=(n, k)) * 3, "tau_s": rng.normal(size=(n, k)) * 40}


def franka_like(store, k: int = 7, names=(), fields=("q", "dq", "tau_s"), seed: int = 0, stamps=T_NS):
    """A FrankaState-like joint_states run: ``k`` joints, ``names`` (empty: none), the fields given."""
    v = values(k, stamps.size, seed)
    msgs = [(int(t), joint_state(store, t, list(names), *(v[f][i] if f in fields else () for f in ("q", "dq", "tau_s"))))
            for i, t in enumerate(stamps)]
    return msgs, v


def assert_exact(got: np.ndarray, want: np.ndarray) -> None:
    np.testing.assert_array_equal(np.asarray(got).view(np.uint64), np.ascontiguousarray(want).view(np.uint64))


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


# ------------------------------------------------------------------------------------------
# names from the robot, the profile, the recorded robot, else joint1..N
# ------------------------------------------------------------------------------------------
@CONTAINERS
def test_empty_names_read_with_a_seven_joint_robot_give_its_joints_and_the_exact_values(tmp_path, panda_file, suffix):
    msgs, want = franka_like(STORES[suffix])
    path = write_bag(tmp_path / f"franka{suffix}", STORES[suffix], {"/joint_states": (JS, msgs)})
    log = read_log(path, robot=load_robot(panda_file))
    assert log.joint_names == PANDA and log.n_samples == N and log.t0_ns == T_NS[0]
    for s in ("q", "dq", "tau_s"):
        assert_exact(getattr(log, s), want[s])
    note = [n for n in log.meta["reader_notes"] if n.startswith("/joint_states:")]
    assert note == ["/joint_states: JointState messages name no joints; their 7 values are read by position as the "
                    f"joints of robot arm7 ({', '.join(PANDA)})"]
    assert log.meta["skipped"] == [] and log.meta["signal_origins"]["q"] == "default name"


@CONTAINERS
def test_empty_names_without_a_robot_are_joint1_to_n_with_a_note(tmp_path, suffix):
    msgs, want = franka_like(STORES[suffix])
    path = write_bag(tmp_path / f"franka{suffix}", STORES[suffix], {"/joint_states": (JS, msgs)})
    log = read_log(path)
    assert log.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    for s in ("q", "dq", "tau_s"):
        assert_exact(getattr(log, s), want[s])
    assert ("/joint_states: JointState messages name no joints; their 7 values are named joint1..joint7 by position "
            "(no robot model, profile or recorded robot names them: a robot model with 7 joints gives the real "
            "names)") in log.meta["reader_notes"]


def test_the_cli_prints_the_note_and_uses_the_robot(tmp_path, panda_file):
    msgs, want = franka_like(TS1)
    path = write_bag(tmp_path / "franka.bag", TS1, {"/joint_states": (JS, msgs)})
    res = run("convert", path, tmp_path / "out.csv", "--topic", "q=/joint_states", "--robot", panda_file)
    assert res.exit_code == 0, res.output
    assert f"mrrtool: {path}: /joint_states: JointState messages name no joints; their 7 values are read by " \
           "position as the joints of robot arm7" in res.stderr
    back = read_log(tmp_path / "out.csv")
    assert back.joint_names == PANDA
    assert_exact(back.q, want["q"])
    plain = run("convert", path, tmp_path / "plain.csv")
    assert plain.exit_code == 0 and "named joint1..joint7 by position" in plain.stderr


def test_the_profile_names_them_when_no_robot_is_given(tmp_path):
    msgs, want = franka_like(TS1)
    path = write_bag(tmp_path / "franka.bag", TS1, {"/franka_state_controller/joint_states": (JS, msgs)})
    log = read_log(path, profile="franka")
    assert log.joint_names == PANDA and log.meta["signal_origins"]["q"] == "profile franka"
    assert_exact(log.dq, want["dq"])
    assert any("read by position as the joints of profile franka" in n for n in log.meta["reader_notes"])
    # a robot given wins over the profile, and a robot file naming the profile works the same
    other = tuple(f"fr3_joint{i}" for i in range(1, 8))
    robot = parse_robot(robot_toml(other, profile="franka"))
    assert read_log(path, robot=robot).joint_names == other


def test_a_profile_with_another_joint_count_falls_back_to_joint1_n(tmp_path):
    msgs, want = franka_like(TS2, k=9)
    path = write_bag(tmp_path / "nine.mcap", TS2, {"/joint_states": (JS, msgs)})
    log = read_log(path, profile="franka")
    assert log.joint_names == tuple(f"joint{i}" for i in range(1, 10))
    assert_exact(log.q, want["q"])


def test_the_robot_the_log_records_names_them(tmp_path):
    """"The robot file" of the log: the built-in robot its /mrrtool/meta records (robot_for_log's rule)."""
    msgs, want = franka_like(TS2, k=2)
    doc = json.dumps({"meta": {"robot": "mrr-2link", "scenario": "x"}, "truth": {}, "t0_ns": int(T_NS[0])})
    meta = TS2.types["std_msgs/msg/String"](data=doc)
    path = write_bag(tmp_path / "rec.mcap", TS2, {"/joint_states": (JS, msgs),
                                                  "/mrrtool/meta": ("std_msgs/msg/String", [(int(T_NS[-1]), meta)])})
    log = read_log(path)
    assert log.joint_names == ("j1", "j2") and log.meta["robot"] == "mrr-2link"
    assert_exact(log.tau_s, want["tau_s"])
    assert any("joints of robot mrr-2link, which the log records" in n for n in log.meta["reader_notes"])


# ------------------------------------------------------------------------------------------
# a joint count the robot does not have
# ------------------------------------------------------------------------------------------
@CONTAINERS
def test_nine_values_for_a_seven_joint_robot_is_one_line_naming_both_counts_and_the_topic(tmp_path, panda_file,
                                                                                          suffix):
    msgs, _ = franka_like(STORES[suffix], k=9)
    path = write_bag(tmp_path / f"nine{suffix}", STORES[suffix], {"/joint_states": (JS, msgs)})
    with pytest.raises(JointCountMismatch) as err:
        read_log(path, robot=load_robot(panda_file))
    assert isinstance(err.value, BadInput)
    assert str(err.value) == (f"{path}: /joint_states: JointState messages without joint names carry 9 values, but "
                              f"robot arm7 has 7 joints ({', '.join(PANDA)}); expected 7 values per message")
    res = run("detect-faults", path, "--robot", panda_file)
    assert res.exit_code == 3 and "Traceback" not in res.output
    assert res.stderr.strip().splitlines() == [f"mrrtool: error: {err.value}"]


def test_inspect_describes_the_count_mismatch(tmp_path, panda_file):
    msgs, _ = franka_like(TS1, k=9)
    path = write_bag(tmp_path / "nine.bag", TS1, {"/joint_states": (JS, msgs)})
    res = run("inspect", path, "--robot", panda_file, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["joint_names"] == [f"joint{i}" for i in range(1, 10)]
    assert any("carry 9 values, but robot arm7 has 7 joints" in p for p in doc["problems"])


def test_messages_of_varying_counts_name_every_count(tmp_path, panda_file):
    a, _ = franka_like(TS1, k=7, stamps=T_NS[:30])
    b, _ = franka_like(TS1, k=9, stamps=T_NS[30:])
    path = write_bag(tmp_path / "vary.bag", TS1, {"/joint_states": (JS, a + b)})
    with pytest.raises(JointCountMismatch, match=r"carry 7 or 9 values, but robot arm7 has 7 joints"):
        read_log(path, robot=load_robot(panda_file))
    raw = read_raw(path)  # without a robot: joint1..9, the 7-value messages lacking joints 8, 9 (absent, not 0)
    q = raw.streams["q"]
    assert q.names == tuple(f"joint{i}" for i in range(1, 10))
    assert np.isnan(q.values[:30, 7:]).all() and np.isfinite(q.values[30:]).all()


# ------------------------------------------------------------------------------------------
# unnamed and named messages on one topic
# ------------------------------------------------------------------------------------------
def mixed_topic(store):
    """Even messages name no joints, odd ones name them in reversed order."""
    v = values(7)
    msgs = []
    for i, t in enumerate(T_NS):
        if i % 2:
            msgs.append((int(t), joint_state(store, t, PANDA[::-1], v["q"][i][::-1], v["dq"][i][::-1], v["tau_s"][i][::-1])))
        else:
            msgs.append((int(t), joint_state(store, t, [], v["q"][i], v["dq"][i], v["tau_s"][i])))
    return msgs, v


@pytest.mark.parametrize("suffix", [".bag", ".mcap"])
def test_mixed_topic_with_a_robot_merges_the_unnamed_messages_by_its_joint_names(tmp_path, panda_file, suffix):
    msgs, want = mixed_topic(STORES[suffix])
    path = write_bag(tmp_path / f"mixed{suffix}", STORES[suffix], {"/joint_states": (JS, msgs)})
    log = read_log(path, robot=load_robot(panda_file))
    assert log.joint_names == PANDA and log.n_samples == N
    for s in ("q", "dq", "tau_s"):
        assert_exact(getattr(log, s), want[s])
    assert any(n.startswith("/joint_states: 30 of 60 JointState messages name no joints; their 7 values are read by "
                            "position as the joints of robot arm7") for n in log.meta["reader_notes"])


def test_mixed_topic_without_a_robot_leaves_the_unnamed_messages_out(tmp_path):
    msgs, want = mixed_topic(TS1)
    path = write_bag(tmp_path / "mixed.bag", TS1, {"/joint_states": (JS, msgs)})
    log = read_log(path)
    assert log.joint_names == PANDA[::-1] and log.n_samples == N // 2
    assert_exact(log.q, want["q"][1::2][:, ::-1])
    assert ("/joint_states: 30 of 60 JointState messages name no joints while the others name theirs; left out (no "
            "robot model, profile or recorded robot with that many joints names them)") in log.meta["skipped"]


# ------------------------------------------------------------------------------------------
# position-only and velocity-only topics
# ------------------------------------------------------------------------------------------
@CONTAINERS
def test_position_only_and_velocity_only_topics_combine_by_name(tmp_path, suffix):
    store = STORES[suffix]
    names = ("shoulder", "elbow", "wrist")
    pos, _ = franka_like(store, 3, names, fields=("q",), seed=1)
    vel, _ = franka_like(store, 3, names[::-1], fields=("dq",), seed=2)  # another joint order
    want_q, want_dq = values(3, seed=1)["q"], values(3, seed=2)["dq"][:, ::-1]
    path = write_bag(tmp_path / f"split{suffix}", store, {"/joint_states": (JS, pos), "/joint_velocities": (JS, vel)})
    log = read_log(path)
    assert log.joint_names == names
    assert_exact(log.q, want_q)
    assert_exact(log.dq, want_dq)
    assert log.meta["topics_used"] == {"q": "/joint_states:position", "dq": "/joint_velocities:velocity"}
    assert log.meta["signal_origins"] == {"q": "default name", "dq": "found by type"}
    assert log.meta["discovery"] == ["dq: read from /joint_velocities (sensor_msgs/msg/JointState), found by type; "
                                     "/joint_states carries no velocity values"]
    assert "tau_s: /joint_states carries no effort values" in log.meta["skipped"]


def test_unnamed_position_and_velocity_topics_combine_with_the_robot(tmp_path, panda_file):
    pos, want = franka_like(TS1, fields=("q",))
    vel, _ = franka_like(TS1, fields=("dq",))
    path = write_bag(tmp_path / "split.bag", TS1, {"/joint_states": (JS, pos), "/joint_velocities": (JS, vel)})
    log = read_log(path, robot=load_robot(panda_file))
    assert log.joint_names == PANDA
    assert_exact(log.q, want["q"])
    assert_exact(log.dq, want["dq"])


def test_without_the_default_topic_each_field_comes_from_the_topic_that_has_it(tmp_path):
    names = ("a", "b")
    pos, _ = franka_like(TS2, 2, names, fields=("q",), seed=3)
    vel, _ = franka_like(TS2, 2, names, fields=("dq", "tau_s"), seed=4)
    path = write_bag(tmp_path / "arm.mcap", TS2, {"/arm/positions": (JS, pos), "/arm/velocities": (JS, vel)})
    log = read_log(path)
    assert log.meta["topics_used"] == {"q": "/arm/positions:position", "dq": "/arm/velocities:velocity",
                                       "tau_s": "/arm/velocities:effort"}
    assert_exact(log.q, values(2, seed=3)["q"])
    assert_exact(log.tau_s, values(2, seed=4)["tau_s"])


def test_a_velocity_carried_by_two_other_topics_is_ambiguous(tmp_path):
    from mrrtool.io.errors import AmbiguousTopic

    names = ("a", "b")
    pos, _ = franka_like(TS2, 2, names, fields=("q",))
    vel, _ = franka_like(TS2, 2, names, fields=("dq",))
    path = write_bag(tmp_path / "two.mcap", TS2, {"/joint_states": (JS, pos), "/v1": (JS, vel), "/v2": (JS, vel)})
    with pytest.raises(AmbiguousTopic, match=r"dq: 2 topics .*/v1.*/v2"):
        read_log(path)
    assert read_log(path, topics={"dq": "/v2"}).meta["topics_used"]["dq"] == "/v2:velocity"


# ------------------------------------------------------------------------------------------
# JSON MCAP, inspect, the decoder's pieces
# ------------------------------------------------------------------------------------------
def test_json_mcap_joint_states_without_names(tmp_path, panda_file):
    from mcap.writer import Writer

    want = values(7)
    path = tmp_path / "franka.json.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema(name="sensor_msgs/JointState", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/joint_states", message_encoding="json", schema_id=sid)
        for i, t in enumerate(T_NS):
            doc = {"header": {"stamp": {"sec": int(t // 10**9), "nanosec": int(t % 10**9)}}, "name": [],
                   "position": want["q"][i].tolist(), "velocity": want["dq"][i].tolist(), "effort": []}
            w.add_message(cid, log_time=int(t), publish_time=int(t), data=json.dumps(doc).encode())
        w.finish()
    log = read_log(path, robot=load_robot(panda_file))
    assert log.meta["format"] == "mcap" and log.joint_names == PANDA
    assert_exact(log.q, want["q"])  # JSON's repr of a float64 is exact
    assert_exact(log.dq, want["dq"])
    assert sum("name no joints" in n for n in log.meta["reader_notes"]) == 1


def test_inspect_lists_the_joints_in_json_and_in_the_table(tmp_path, panda_file):
    msgs, _ = franka_like(TS1)
    path = write_bag(tmp_path / "franka.bag", TS1, {"/joint_states": (JS, msgs)})
    res = run("inspect", path, "--robot", panda_file, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["joint_names"] == list(PANDA) and doc["signals"]["q"] == list(PANDA)
    assert any("read by position as the joints of robot arm7" in n for n in doc["notes"])
    table = run("inspect", path)
    assert table.exit_code == 0
    assert "joints     joint1, joint2, joint3, joint4, joint5, joint6, joint7" in table.stdout
    assert "named joint1..joint7 by position" in table.stdout


def test_slots_equal_no_joint_name():
    slots = codec.slot_names(3)
    assert slots == codec.slot_names(3) and [codec.slot_position(s) for s in slots] == [1, 2, 3]
    assert "#1" != slots[0] and slots[0] != "#1" and {"#1": 0}.get(slots[0]) is None
    with pytest.raises(ValueError):
        codec.slot_position("#1")


def test_assembler_keeps_rows_of_a_batch_when_a_later_group_adds_joints():
    """A layout with new joint names after another layout of the same batch: the earlier rows
    keep their values (they once were left unwritten memory)."""
    a, b = ("x", "y"), ("y", "x", "z")
    msgs = [joint_state(TS2, 1000 + i, a if i < 3 else b, np.arange(len(a if i < 3 else b)) + 10.0 * i)
            for i in range(6)]
    raws = [bytes(TS2.serialize_cdr(m, JS)) for m in msgs]
    batch = codec.RawBatch.from_messages(raws, [1000 + i for i in range(6)])
    asm = codec.Assembler(6)
    asm.add(batch.log_ns, codec.decode_joint_states(batch, "cdr", None))
    cols = asm.finish()
    assert cols.names == ("x", "y", "z")
    np.testing.assert_array_equal(cols.values["position"][:3], [[0, 1, np.nan], [10, 11, np.nan], [20, 21, np.nan]])
    np.testing.assert_array_equal(cols.values["position"][3], [31, 30, 32])


def test_big_endian_unnamed_messages_decode_per_message_by_position():
    want = values(4, 5)
    msgs = [joint_state(TS2, 1000 + i, [], want["q"][i], (), want["tau_s"][i]) for i in range(5)]
    raws = [bytes(TS2.serialize_cdr(m, JS, little_endian=i % 2 == 0)) for i, m in enumerate(msgs)]
    batch = codec.RawBatch.from_messages(raws, list(range(5)))
    report = codec.DecodeReport()
    groups = codec.decode_joint_states(batch, "cdr", lambda raw: TS2.deserialize_cdr(raw, JS), report)
    assert report.per_message == 2 and report.columnar == 3 and all(g.positional for g in groups)
    asm = codec.Assembler(5)
    asm.add(batch.log_ns, groups)
    cols = asm.finish()
    assert cols.widths == (4,) and cols.unnamed is not None and cols.unnamed.all()
    assert_exact(cols.values["position"], want["q"])
    assert_exact(cols.values["effort"], want["tau_s"])


@pytest.mark.parametrize("text, match", [
    ('name = "x"\njoints = "a"', "joints must be a list of distinct non-empty strings"),
    ('name = "x"\njoints = ["a", "a"]', "joints must be a list of distinct non-empty strings"),
    ('name = "x"\ntypes = ["FrankaState"]', "types: 'FrankaState' is not a message type"),
])
def test_profile_joints_and_types_are_validated(text, match):
    from mrrtool.profiles import parse_profile

    with pytest.raises(BadInput, match=match):
        parse_profile(text, "p.toml")
    ok = parse_profile('name = "x"\njoints = ["a", "b"]\ntypes = ["my_msgs/ArmState"]', "p.toml")
    assert ok.joints == ("a", "b") and ok.types == ("my_msgs/ArmState",)
