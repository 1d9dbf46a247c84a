"""Signals found by message type when their default topic is absent, and refused when ambiguous.

Real files from tests/data/external/ read without any mapping and give the same values as the
explicit mapping; synthetic files written with rosbags cover every container and message type.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, read_log
from mrrtool.io import read_raw
from mrrtool.io.discover import base_candidates, candidates
from mrrtool.io.errors import AmbiguousTopic, NoSignal
from mrrtool.io.signals import quat_to_yaw
from mrrtool.robot import load_robot

from ..conftest import EXTERNAL
from .test_rosbag import joint_state

TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)
JS = "sensor_msgs/msg/JointState"
ODOM = "nav_msgs/msg/Odometry"
WRENCH = "geometry_msgs/msg/WrenchStamped"
TF = "geometry_msgs/msg/TransformStamped"
TRAJ = "trajectory_msgs/msg/JointTrajectory"
ARRAY = "std_msgs/msg/Float64MultiArray"


# ------------------------------------------------------------------------------------------
# writing files with rosbags, in any container, any store
# ------------------------------------------------------------------------------------------
def write_bag(path: Path, store, topics: dict[str, tuple[str, list]]) -> Path:
    """topics: {topic: (msgtype, [(log_ns, msg), ...])}; ``.bag`` ROS1, ``.mcap`` / ``.db3`` ROS2."""
    items = sorted(((ts, t, m) for t, (_, ms) in topics.items() for ts, m in ms), key=lambda x: (x[0], x[1]))
    if path.suffix == ".bag":
        from rosbags.rosbag1 import Writer

        with Writer(path) as w:
            conns = {t: w.add_connection(t, mt, typestore=store) for t, (mt, _) in topics.items()}
            for ts, t, m in items:
                w.write(conns[t], ts, store.serialize_ros1(m, topics[t][0]))
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    folder = path.with_suffix("")
    plugin = StoragePlugin.MCAP if path.suffix == ".mcap" else StoragePlugin.SQLITE3
    with Writer(folder, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, mt, typestore=store) for t, (mt, _) in topics.items()}
        for ts, t, m in items:
            w.write(conns[t], ts, store.serialize_cdr(m, topics[t][0]))
    return folder


def build(store, msgtype: str, **values):
    """A message of ``msgtype`` with zeros everywhere except ``values`` (header: ``stamp_ns``)."""
    from rosbags.typesys.base import Nodetype

    fields = {}
    for name, (kind, detail) in store.fielddefs[msgtype][1]:
        if name in values:
            fields[name] = values[name]
        elif kind == Nodetype.NAME and detail == "std_msgs/msg/Header":
            fields[name] = header(store, values.get("stamp_ns", 0))
        elif kind == Nodetype.NAME:
            fields[name] = build(store, detail)
        elif kind == Nodetype.ARRAY:
            fields[name] = np.zeros(detail[1], dtype=np.float64 if detail[0][1][0] == "float64" else np.uint8)
        elif kind == Nodetype.SEQUENCE:
            fields[name] = [] if detail[0][0] == Nodetype.NAME or detail[0][1][0] == "string" else np.zeros(0)
        else:
            fields[name] = {"bool": False, "string": ""}.get(detail[0], 0.0 if "float" in detail[0] else 0)
    return store.types[msgtype](**fields)


def header(store, stamp_ns: int, frame_id: str = ""):
    T = store.types
    extra = {"seq": 0} if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__ else {}
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return T["std_msgs/msg/Header"](**extra, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                    frame_id=frame_id)


def pose(store, x, y, yaw):
    T = store.types
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](
                                           x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)))


def odometry(store, stamp_ns, x, y, yaw):
    T = store.types
    msg = build(store, ODOM, stamp_ns=stamp_ns)
    cov = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(store, x, y, yaw), covariance=np.zeros(36))
    return T[ODOM](header=msg.header, child_frame_id="base_link", pose=cov, twist=msg.twist)


def transform(store, stamp_ns, x, y, yaw):
    T = store.types
    tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                                          rotation=T["geometry_msgs/msg/Quaternion"](
                                              x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)))
    return T[TF](header=header(store, stamp_ns, "odom"), child_frame_id="base_link", transform=tr)


def wrench(store, stamp_ns, values):
    T = store.types
    v = [T["geometry_msgs/msg/Vector3"](x=a, y=b, z=c) for a, b, c in (values[:3], values[3:])]
    return T[WRENCH](header=header(store, stamp_ns), wrench=T["geometry_msgs/msg/Wrench"](force=v[0], torque=v[1]))


def trajectory(store, stamp_ns, names, positions):
    T = store.types
    dur = T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)
    point = T["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=np.asarray(positions, float), velocities=np.zeros(0), accelerations=np.zeros(0),
        effort=np.zeros(0), time_from_start=dur)
    return T[TRAJ](header=header(store, stamp_ns), joint_names=list(names), points=[point])


def float_array(store, values):
    T = store.types
    return T[ARRAY](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0), data=np.asarray(values, float))


N = 40
T_NS = 1_700_000_000 * 10**9 + np.arange(N) * 10**7  # 100 Hz, Unix time
NAMES = ("j1", "j2")


def robot_topics(store) -> dict[str, tuple[str, list]]:
    """JointState, Odometry and WrenchStamped on names that are none of the defaults."""
    k = np.arange(N)
    return {
        "/arm/joint_states": (JS, [(int(t), joint_state(store, t, NAMES, [0.1 * i, -0.1 * i], [1.0, 2.0], [i, 2 * i]))
                                   for i, t in zip(k, T_NS)]),
        "/robot/odom": (ODOM, [(int(t), odometry(store, t, 0.01 * i, 0.02 * i, 0.003 * i)) for i, t in zip(k, T_NS)]),
        "/ft_sensor": (WRENCH, [(int(t), wrench(store, t, [i, 0, 1, 0, 0, -i])) for i, t in zip(k, T_NS)]),
    }


def check_found(raw, log):
    k = np.arange(N)
    assert raw.meta["topics_used"] == {"q": "/arm/joint_states:position", "dq": "/arm/joint_states:velocity",
                                       "tau_s": "/arm/joint_states:effort", "base": "/robot/odom:pose",
                                       "wrench": "/ft_sensor:wrench"}
    assert set(raw.meta["signal_origins"].values()) == {"found by type"}
    assert len(raw.meta["discovery"]) == 3
    np.testing.assert_allclose(log.q, np.column_stack([0.1 * k, -0.1 * k]))
    np.testing.assert_allclose(log.tau_s[:, 1], 2 * k)
    np.testing.assert_allclose(log.base, np.column_stack([0.01 * k, 0.02 * k, 0.003 * k]), atol=1e-12)
    np.testing.assert_allclose(log.wrench[:, [0, 5]], np.column_stack([k, -k]))
    assert log.t0_ns == T_NS[0]


# ------------------------------------------------------------------------------------------
# real files
# ------------------------------------------------------------------------------------------
def test_fake_joint_state_bag_reads_without_a_mapping(external):
    path = external / "plotjuggler-datasamples/fake_joint_state.bag"
    found = read_log(path)
    mapped = read_log(path, topics={"q": "/fake_joints_state", "dq": "/fake_joints_state",
                                    "tau_s": "/fake_joints_state"})
    assert found.n_samples == 2725 and found.joint_names == mapped.joint_names
    for s in ("q", "dq", "tau_s"):
        np.testing.assert_array_equal(getattr(found, s), getattr(mapped, s))
    assert found.meta["signal_origins"] == dict.fromkeys(("q", "dq", "tau_s"), "found by type")
    assert found.meta["discovery"] == ["q, dq, tau_s: read from /fake_joints_state (sensor_msgs/msg/JointState), "
                                       "found by type; /joint_states is not in the file"]


@pytest.mark.parametrize("rel, topic, n", [("cra-ros-pkg-robot_localization/test2.bag", "/jackal_velocity_controller/odom", 3060),
                                           ("plotjuggler-datasamples/rosbag2_test", "/pose", 1565)])
def test_real_odometry_and_pose_read_as_base_without_a_mapping(external, rel, topic, n):
    found = read_log(external / rel)
    mapped = read_log(external / rel, topics={"base": topic})
    assert found.base.shape == (n, 3)
    np.testing.assert_array_equal(found.base, mapped.base)
    assert found.meta["topics_used"] == {"base": f"{topic}:pose"}
    assert found.meta["signal_origins"] == {"base": "found by type"}


def test_pr2_default_name_is_not_discovery(external):
    log = read_log(external / "ros-robot_state_publisher/joint_states_indexed.bag")
    assert log.meta["signal_origins"] == dict.fromkeys(("q", "dq", "tau_s"), "default name")
    assert log.meta["discovery"] == []


def _carrying(path: Path) -> list[str]:
    """Signals some topic of the file carries by its type (what discovery may find)."""
    raw = read_raw(path)
    types = {t["topic"]: t["type"] for t in raw.meta["topics"]}
    return [s for s in ("q", "dq", "tau_s", "tau_cmd", "q_des", "base", "wrench") if candidates(s, types)]


@pytest.mark.parametrize("path", [p for p in sorted(EXTERNAL.rglob("*.bag")) + sorted(EXTERNAL.rglob("*.db3"))
                                  + sorted(EXTERNAL.rglob("*.mcap"))], ids=lambda p: str(p.relative_to(EXTERNAL)))
def test_every_external_file_with_one_carrier_reads_it_without_a_mapping(path):
    """A file in which exactly one topic carries a signal gives that signal without --topic; a
    file in which none does is refused saying so and listing its topics."""
    signals = _carrying(path)
    if not signals:
        raw = read_raw(path)
        with pytest.raises(NoSignal, match=r"no recognised signal in the file \(topics/columns present: "
                                           + re.escape(raw.meta["topics_present"][0])):
            read_log(path)
        return
    log = read_log(path)
    assert set(signals) <= set(log.signals) | ({"base"} if log.base is not None else set())


# ------------------------------------------------------------------------------------------
# every container, every carrier type
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".bag", ".mcap", ".db3"])
def test_found_by_type_in_every_ros_container(tmp_path, suffix):
    store = TS1 if suffix == ".bag" else TS2
    path = write_bag(tmp_path / f"robot{suffix}", store, robot_topics(store))
    raw = read_raw(path)
    check_found(raw, read_log(path))


def test_found_by_type_in_json_mcap(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "robot.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        ids = {}
        for topic, schema in (("/arm/joint_states", "sensor_msgs/JointState"), ("/robot/odom", "nav_msgs/Odometry"),
                              ("/ft_sensor", "geometry_msgs/msg/WrenchStamped")):
            sid = w.register_schema(name=schema, encoding="jsonschema", data=b"{}")
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for i, t in enumerate(T_NS):
            stamp = {"sec": int(t // 10**9), "nanosec": int(t % 10**9)}
            q = np.sin(0.003 * i / 2), np.cos(0.003 * i / 2)
            docs = {"/arm/joint_states": {"header": {"stamp": stamp}, "name": list(NAMES), "position": [0.1 * i, -0.1 * i],
                                          "velocity": [1.0, 2.0], "effort": [i, 2 * i]},
                    "/robot/odom": {"header": {"stamp": stamp}, "pose": {"pose": {
                        "position": {"x": 0.01 * i, "y": 0.02 * i, "z": 0},
                        "orientation": {"x": 0, "y": 0, "z": q[0], "w": q[1]}}}},
                    "/ft_sensor": {"header": {"stamp": stamp}, "wrench": {"force": {"x": i, "y": 0, "z": 1},
                                                                           "torque": {"x": 0, "y": 0, "z": -i}}}}
            for topic, doc in docs.items():
                w.add_message(ids[topic], log_time=int(t), publish_time=int(t), data=json.dumps(doc).encode())
        w.finish()
    raw = read_raw(path)
    assert raw.meta["format"] == "mcap"
    check_found(raw, read_log(path))


def test_transform_stamped_and_joint_trajectory(tmp_path):
    k = np.arange(N)
    topics = robot_topics(TS2)
    del topics["/robot/odom"]
    topics["/base_pose"] = (TF, [(int(t), transform(TS2, t, 1.0 + i, -2.0, 0.5 - 0.01 * i)) for i, t in zip(k, T_NS)])
    topics["/arm/trajectory"] = (TRAJ, [(int(t), trajectory(TS2, t, NAMES[::-1], [i, -i])) for i, t in zip(k, T_NS)])
    path = write_bag(tmp_path / "tf.mcap", TS2, topics)
    log = read_log(path)
    np.testing.assert_allclose(log.base, np.column_stack([1.0 + k, np.full(N, -2.0), 0.5 - 0.01 * k]), atol=1e-12)
    np.testing.assert_allclose(log.q_des, np.column_stack([-k, k]))  # by joint name: j2 first in the message
    assert log.meta["signal_origins"]["q_des"] == "found by type"


def test_float64multiarray_commands_are_found_only_with_a_robot(tmp_path):
    topics = robot_topics(TS2)
    topics["/effort_controller/commands"] = (ARRAY, [(int(t), float_array(TS2, [i, -i])) for i, t in enumerate(T_NS)])
    topics["/position_controller/commands"] = (ARRAY, [(int(t), float_array(TS2, [0.5, i])) for i, t in enumerate(T_NS)])
    topics["/velocity_controller/commands"] = (ARRAY, [(int(t), float_array(TS2, [9, 9])) for t in T_NS])
    path = write_bag(tmp_path / "cmd.mcap", TS2, topics)
    alone = read_raw(path)
    assert "tau_cmd" not in alone.streams and "q_des" not in alone.streams
    assert any("/effort_controller/commands" in s and "robot model" in s for s in alone.meta["skipped"])
    log = read_log(path, robot=load_robot("mrr-2link"))
    assert log.meta["topics_used"]["tau_cmd"] == "/effort_controller/commands:effort"
    assert log.meta["topics_used"]["q_des"] == "/position_controller/commands:position"
    np.testing.assert_allclose(log.tau_cmd[:, 1], -np.arange(N))
    np.testing.assert_allclose(log.q_des[:, 1], np.arange(N))


# ------------------------------------------------------------------------------------------
# ambiguity
# ------------------------------------------------------------------------------------------
def test_several_candidates_are_refused_listing_them(tmp_path):
    topics = robot_topics(TS1)
    topics["/gps/odom"] = (ODOM, [(int(t), odometry(TS1, t, 5.0, 5.0, 0.0)) for t in T_NS])
    path = write_bag(tmp_path / "two.bag", TS1, topics)
    with pytest.raises(AmbiguousTopic) as err:
        read_raw(path)
    msg = str(err.value)
    assert ("base: 2 topics of a type that carries it "
            "(/gps/odom (nav_msgs/msg/Odometry), /robot/odom (nav_msgs/msg/Odometry))") in msg
    assert "choose one: topics={'base': '/gps/odom'} or topics={'base': '/robot/odom'}" in msg
    assert err.value.signals == ("base",) and "\n" not in msg
    log = read_log(path, topics={"base": "/gps/odom"})  # the remedy works
    np.testing.assert_allclose(log.base[:, :2], 5.0)


def test_two_joint_state_topics_follow_the_mapped_q(tmp_path):
    topics = robot_topics(TS2)
    topics["/arm/desired"] = (JS, [(int(t), joint_state(TS2, t, NAMES, [7.0, 7.0], [8.0, 8.0], [9.0, 9.0]))
                                   for t in T_NS])
    path = write_bag(tmp_path / "js.mcap", TS2, topics)
    with pytest.raises(AmbiguousTopic, match=r"q, dq, tau_s: 2 topics .*/arm/desired.*/arm/joint_states"):
        read_raw(path)
    log = read_log(path, topics={"q": "/arm/desired"})
    assert log.meta["topics_used"]["dq"] == "/arm/desired:velocity"
    np.testing.assert_array_equal(log.tau_s, 9.0)


def test_candidates_by_type_and_name():
    types = {"/odom_a": ODOM, "/pose": "geometry_msgs/msg/PoseStamped", "/tf_base": TF, "/imu": "sensor_msgs/msg/Imu",
             "/x/commands": ARRAY, "/forward_position_controller/commands": ARRAY,
             "/forward_velocity_controller/commands": ARRAY}
    assert base_candidates(types) == ["/odom_a", "/pose", "/tf_base"]
    assert candidates("tau_cmd", types) == ["/x/commands"]
    assert candidates("q_des", types) == ["/forward_position_controller/commands"]
    assert candidates("q", types) == [] and candidates("wrench", types) == []


def test_a_mapped_absent_topic_is_still_refused(tmp_path):
    path = write_bag(tmp_path / "r.bag", TS1, robot_topics(TS1))
    with pytest.raises(BadInput, match="topics base=/nope: no such topic"):
        read_raw(path, topics={"base": "/nope"})


def test_yaw_of_found_odometry_matches_the_quaternion(tmp_path):
    path = write_bag(tmp_path / "r.mcap", TS2, robot_topics(TS2))
    log = read_log(path)
    k = np.arange(N)
    expected = quat_to_yaw(0.0, 0.0, np.sin(0.003 * k / 2), np.cos(0.003 * k / 2))
    np.testing.assert_array_equal(log.base[:, 2], expected)


def test_joint_state_fields_are_consulted_only_among_several_joint_state_topics():
    """A file with one JointState topic is never peeked at (the common read pays nothing); with
    several, a default topic lacking a field passes it to the one that has it."""
    from mrrtool.io.discover import resolve
    from mrrtool.io.topics import topic_map

    calls = []

    def once(topic):
        calls.append(topic)
        return frozenset({"position"})

    res = resolve(topic_map(), {"/joint_states": JS, "/odom": ODOM}, "f.bag", carried=once)
    assert calls == [] and res.mapping["dq"].topic == "/joint_states" and res.notes == []
    fields = {"/joint_states": {"position"}, "/joint_velocities": {"velocity"}, "/joint_efforts": {"effort"}}
    res = resolve(topic_map(), dict.fromkeys(fields, JS), "f.bag", carried=lambda t: frozenset(fields[t]))
    assert {s: (res.mapping[s].topic, res.mapping[s].origin) for s in ("q", "dq", "tau_s")} == {
        "q": ("/joint_states", "default name"), "dq": ("/joint_velocities", "found by type"),
        "tau_s": ("/joint_efforts", "found by type")}
    assert res.notes == ["dq: read from /joint_velocities (sensor_msgs/msg/JointState), found by type; /joint_states "
                         "carries no velocity values",
                         "tau_s: read from /joint_efforts (sensor_msgs/msg/JointState), found by type; /joint_states "
                         "carries no effort values"]
    both = {"/a": {"position"}, "/b": {"position", "velocity"}}
    assert candidates("q", dict.fromkeys(both, JS), lambda t: frozenset(both[t])) == ["/a", "/b"]
    assert candidates("dq", dict.fromkeys(both, JS), lambda t: frozenset(both[t])) == ["/b"]
    assert candidates("dq", {"/a": JS}, lambda t: frozenset()) == ["/a"]  # a single topic is not filtered


def test_describe_lists_the_ambiguity_instead_of_raising(tmp_path):
    topics = robot_topics(TS1)
    topics["/gps/odom"] = (ODOM, [(int(t), odometry(TS1, t, 5.0, 5.0, 0.0)) for t in T_NS])
    path = write_bag(tmp_path / "two.bag", TS1, topics)
    raw = read_raw(path, describe=True)
    assert "base" not in raw.streams and "q" in raw.streams
    assert raw.meta["ambiguous"] == [
        {"signal": "base", "topic": t, "type": ODOM, "field": "pose", "why": "found by type"}
        for t in ("/gps/odom", "/robot/odom")]
