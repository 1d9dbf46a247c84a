"""Every file under tests/data/external/ is read correctly or refused with one BadInput line.

Values are checked against an independent decode (rosbags' reader and deserialiser, pandas on
the matching CSV). The files are never modified; truncation tests work on copies in tmp_path.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, read_log
from mrrtool.io import read_raw

from ..conftest import EXTERNAL

PR2 = "ros-robot_state_publisher/joint_states_indexed.bag"
FAKE = "plotjuggler-datasamples/fake_joint_state.bag"
JACKAL = "cra-ros-pkg-robot_localization/test2.bag"
R2 = "ros2-rosbag2"


def counts(raw) -> dict[str, int]:
    return {t["topic"]: t["count"] for t in raw.meta["topics"]}


def rosbags_ros1(path: Path, topic: str):
    """(log ns, message) via rosbags' ROS1 reader and the stock Noetic store (the README's fallback)."""
    from rosbags.rosbag1 import Reader

    store = get_typestore(Stores.ROS1_NOETIC)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, store.deserialize_ros1(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


def test_pr2_bag_with_unresolvable_embedded_definitions(external):
    path = external / PR2
    raw = read_raw(path)
    assert raw.meta["format"] == "ros1" and raw.meta["skipped"] == []
    assert counts(raw) == {"joint_states": 1598}
    log = read_log(path)  # default /joint_states matches the bag's "joint_states"
    assert log.n_samples == 1598 and log.n_joints == 42
    ref = rosbags_ros1(path, "joint_states")
    assert len(ref) == 1598
    for k in (0, 777, 1597):
        msg = ref[k][1]
        assert tuple(msg.name) == log.joint_names
        np.testing.assert_array_equal(log.q[k], msg.position)
        np.testing.assert_array_equal(log.dq[k], msg.velocity)
        np.testing.assert_array_equal(log.tau_s[k], msg.effort)
    first = ref[0][1].header.stamp
    assert log.t0_ns == first.sec * 1_000_000_000 + first.nanosec
    assert 290 < log.t0_ns / 1e9 < 293  # robot time, not the epoch
    assert log.duration == pytest.approx(16.0, abs=0.2)
    assert log.meta["topics_used"] == {"q": "joint_states:position", "dq": "joint_states:velocity",
                                       "tau_s": "joint_states:effort"}


def test_fake_joint_state_bag_equals_its_rostopic_csv_except_two_spikes(external):
    bag = external / FAKE
    assert counts(read_raw(bag)) == {"/fake_joints_state": 2725}
    log = read_log(bag, topics={"q": "/fake_joints_state", "dq": "/fake_joints_state:velocity",
                                "tau_s": "/fake_joints_state:effort"})
    assert log.n_samples == 2725 and log.joint_names == tuple(f"joint_{i}" for i in range(6))
    csv = pd.read_csv(external / "plotjuggler-datasamples/fake_joints.csv")
    pos = csv[[f"field.position{i}" for i in range(6)]].to_numpy()
    stamps = csv["field.header.stamp"].to_numpy(np.int64)
    np.testing.assert_array_equal(log.t0_ns + np.rint(log.t * 1e9).astype(np.int64), stamps)
    diff = np.argwhere(np.abs(log.q - pos) > 1e-10)  # rostopic printed 12 significant digits
    seq = csv["field.header.seq"].to_numpy()
    assert [(int(seq[r]), int(c)) for r, c in diff] == [(183, 0), (1594, 3)]
    r183 = int(np.flatnonzero(seq == 183)[0])
    assert log.q[r183, 0] == pytest.approx(1.0875, abs=1e-4) and pos[r183, 0] == pytest.approx(5.0875, abs=1e-4)
    assert not log.dq.any() and not log.tau_s.any()


def test_jackal_odometry_as_base(external):
    path = external / JACKAL
    raw = read_raw(path)
    assert counts(raw) == {"/imu/data": 3061, "/jackal_velocity_controller/odom": 3060}
    log = read_log(path, topics={"base": "/jackal_velocity_controller/odom"})
    assert log.base.shape == (3060, 3) and log.joint_names == ()
    ref = rosbags_ros1(path, "/jackal_velocity_controller/odom")
    for k in (0, 1500, 3059):
        p = ref[k][1].pose.pose
        o = p.orientation
        yaw = np.arctan2(2 * (o.w * o.z + o.x * o.y), 1 - 2 * (o.y ** 2 + o.z ** 2))
        np.testing.assert_allclose(log.base[k], [p.position.x, p.position.y, yaw], atol=1e-12)
    assert log.duration == pytest.approx(61.2, abs=0.2)
    assert log.meta["time_base"].startswith("base")


def test_rosbag2_metadata_v2_without_type_definitions(external):
    path = external / "plotjuggler-datasamples/rosbag2_test"
    raw = read_raw(path)
    assert {k: v for k, v in counts(raw).items() if v} == {"/imu": 1565, "/battery": 1565, "/pose": 1565}
    log = read_log(path, topics={"base": "/pose"})
    assert log.n_samples == 1565
    from rosbags.rosbag2 import Reader

    store = get_typestore(Stores.ROS2_FOXY)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == "/pose"]
        msgs = [store.deserialize_cdr(r, c.msgtype) for c, _, r in reader.messages(connections=conns)]
    for k in (0, 1564):
        np.testing.assert_array_equal(log.base[k, :2], [msgs[k].pose.position.x, msgs[k].pose.position.y])


@pytest.mark.parametrize("folder", ["talker_mcap_v4", "talker_sqlite3_v4"])
def test_rosbag2_metadata_that_yields_nothing_falls_back_to_the_storage_file(external, folder):
    path = external / R2 / folder
    raw = read_raw(path, topics={"meta": "/topic"})
    assert counts(raw) == {"/topic": 10, "/rosout": 10, "/parameter_events": 0}
    assert raw.meta["message_counts"] == {"/topic": 10}  # really read, not just listed
    assert any("yields none" in n for n in raw.meta["reader_notes"])
    assert any("not JSON" in s for s in raw.meta["skipped"])  # "Hello World: N" is not our meta
    with pytest.raises(BadInput, match="no recognised signal.*/rosout"):
        read_log(path)


def test_split_bag_without_metadata(external):
    path = external / R2 / "multiple_files_mcap_no_metadata"
    raw = read_raw(path, topics={"meta": "/chatter"})
    assert counts(raw) == {"/chatter": 1324 + 1324 + 529}
    assert raw.meta["message_counts"] == {"/chatter": 3177}
    assert any("no metadata.yaml" in n for n in raw.meta["reader_notes"])


def test_undecodable_service_event_channels_are_skipped(external):
    for path in (external / R2 / "service_events_mcap",
                 external / R2 / "service_events_mcap/bag_with_topics_and_service_events.mcap"):
        raw = read_raw(path, topics={"meta": "/test_topic1"})
        c = counts(raw)
        assert c["/test_service1/_service_event"] == 4 and c["/test_topic1"] == 1
        bad = sorted(s.split(" ")[0] for s in raw.meta["skipped"] if "does not parse" in s)
        assert bad == ["/test_service1/_service_event", "/test_service2/_service_event"]
        assert raw.meta["message_counts"] == {"/test_topic1": 1}


@pytest.mark.parametrize("rel", ["cdr_test_mcap", "cdr_test_sqlite3", "cdr_test_mcap/cdr_test_0.mcap",
                                 "cdr_test_sqlite3/cdr_test_0.db3"])
def test_cdr_test_bags_list_their_topics(external, rel):
    raw = read_raw(external / R2 / rel)
    assert counts(raw) == {"/array_topic": 4, "/test_topic": 3}
    assert {t["type"] for t in raw.meta["topics"]} == {"test_msgs/msg/Arrays", "test_msgs/msg/BasicTypes"}
    with pytest.raises(BadInput, match="no recognised signal"):
        read_log(external / R2 / rel)


def test_conformance_mcaps_are_listed_and_refused(external):
    files = sorted((external / "foxglove-mcap-conformance").glob("*.mcap"))
    assert len(files) == 6
    for path in files:
        raw = read_raw(path)
        assert raw.meta["format"] == "mcap"
        assert raw.meta["topics"] == [{"topic": "example", "type": "Example", "count": 10, "rate_hz": 1e9}]
        assert raw.meta["skipped"] == ["example (schema Example): message encoding 'a' is not JSON; skipped"]
        with pytest.raises(BadInput, match="no recognised signal"):
            read_log(path)


def _every_external_input():
    items = [p for p in sorted(EXTERNAL.rglob("*")) if p.is_file()]
    items += [p for p in sorted(EXTERNAL.rglob("*")) if p.is_dir()]
    return [pytest.param(p, id=str(p.relative_to(EXTERNAL))) for p in items]


@pytest.mark.parametrize("path", _every_external_input())
def test_no_external_file_crashes(path):
    """read_raw and read_log either succeed or raise one-line BadInput, for every file/folder."""
    for fn in (read_raw, read_log):
        try:
            fn(path)
        except BadInput as err:
            assert "\n" not in str(err)


@pytest.mark.parametrize("rel", [PR2, JACKAL, FAKE, f"{R2}/talker_mcap_v4/talker.mcap",
                                 f"{R2}/cdr_test_sqlite3/cdr_test_0.db3",
                                 "foxglove-mcap-conformance/TenMessages-ch-chx-mx-st-sum.mcap"])
def test_truncated_copies_are_refused(external, tmp_path, rel):
    src = external / rel
    for frac in (0.5, 0.9):
        cut = tmp_path / f"cut{int(frac * 10)}{src.suffix}"
        data = src.read_bytes()
        cut.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(BadInput) as err:
            read_raw(cut)
        assert str(cut) in str(err.value) and "\n" not in str(err.value)


def test_external_files_are_untouched(external, tmp_path):
    """Reading never writes next to the inputs (no side files, no temp folders)."""
    before = sorted(p.relative_to(external) for p in external.rglob("*"))
    copy = tmp_path / "copy"
    shutil.copytree(external / "ros2-rosbag2/talker_mcap_v4", copy)
    read_raw(copy)
    read_raw(external / PR2)
    assert sorted(p.relative_to(external) for p in external.rglob("*")) == before
    assert sorted(p.name for p in copy.iterdir()) == ["metadata.yaml", "talker.mcap"]
