"""Non-ROS MCAP with JSON messages (mrrtool.io.mcap_json)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.writer import Writer

from mrrtool import BadInput, read_log
from mrrtool.io import detect_format, read_raw
from mrrtool.io.errors import JointOrderUnknown

N = 50
T0 = 1_650_000_000_000_000_000


def stamp(ns):
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def write_json_mcap(path, with_stamps=True, extra=None, chunked=True):
    rng = np.random.default_rng(11)
    q = rng.normal(size=(N, 3))
    base = np.column_stack([rng.normal(size=N), rng.normal(size=N), rng.uniform(-3, 3, N)])
    wrench = rng.normal(size=(N, 6))
    t_ns = T0 + np.arange(N) * 20_000_000
    with open(path, "wb") as fh:
        w = Writer(fh, use_chunking=chunked)
        w.start(profile="", library="mrrtool-tests")
        s = w.register_schema(name="JointState", encoding="jsonschema", data=b"{}")
        js = w.register_channel(topic="/joint_states", message_encoding="json", schema_id=s)
        cmd = w.register_channel(topic="/joint_commands", message_encoding="json", schema_id=0)
        odom = w.register_channel(topic="/odom", message_encoding="json", schema_id=0)
        wr = w.register_channel(topic="/wrist/wrench", message_encoding="json", schema_id=0)
        meta = w.register_channel(topic="/mrrtool/meta", message_encoding="json", schema_id=0)
        img = w.register_channel(topic="/camera", message_encoding="protobuf", schema_id=0)
        doc = {"truth": {"B": 0.12}, "meta": {"scenario": "json-test"}}
        w.add_message(meta, log_time=int(t_ns[0]), publish_time=int(t_ns[0]),
                      data=json.dumps({"data": json.dumps(doc)}).encode())
        for i, t in enumerate(t_ns):
            t = int(t)
            hdr = {"header": {"stamp": stamp(t), "frame_id": ""}} if with_stamps else {}
            order = [0, 1, 2] if i % 2 else [2, 1, 0]  # joint order differs from message to message
            w.add_message(js, log_time=t + 7, publish_time=t, data=json.dumps({
                **hdr, "name": [("a", "b", "c")[k] for k in order],
                "position": q[i, order].tolist(), "velocity": (-q[i, order]).tolist(), "effort": []}).encode())
            w.add_message(cmd, log_time=t + 7, publish_time=t, data=json.dumps({
                **hdr, "name": ["c", "a", "b"], "effort": (10 * q[i, [2, 0, 1]]).tolist()}).encode())
            yaw = base[i, 2]
            orientation = {"x": 0.0, "y": 0.0, "z": np.sin(yaw / 2), "w": np.cos(yaw / 2)}
            w.add_message(odom, log_time=t + 7, publish_time=t, data=json.dumps({
                **hdr, "pose": {"pose": {"position": {"x": base[i, 0], "y": base[i, 1], "z": 0.0},
                                         "orientation": orientation}}}).encode())
            w.add_message(wr, log_time=t + 7, publish_time=t, data=json.dumps({
                **hdr, "wrench": {"force": dict(zip("xyz", wrench[i, :3])), "torque": dict(zip("xyz", wrench[i, 3:]))}}).encode())
            w.add_message(img, log_time=t + 7, publish_time=t, data=b"\x08\x01")
        for topic, payload in (extra or {}).items():
            ch = w.register_channel(topic=topic, message_encoding="json", schema_id=0)
            for i, t in enumerate(t_ns):
                w.add_message(ch, log_time=int(t), publish_time=int(t), data=payload(i))
        w.finish()
    return t_ns, q, base, wrench


@pytest.mark.parametrize("chunked", [True, False])
def test_json_mcap_reads_every_signal_by_name(tmp_path, chunked):
    p = tmp_path / "log.mcap"
    t_ns, q, base, wrench = write_json_mcap(p, chunked=chunked)
    assert detect_format(p) == "mcap"
    log = read_log(p)
    assert log.joint_names == ("c", "b", "a")  # first message's order
    order = [2, 1, 0]
    np.testing.assert_array_equal(log.q, q[:, order])
    np.testing.assert_array_equal(log.dq, -q[:, order])
    assert log.tau_s is None  # empty effort arrays carry nothing
    np.testing.assert_array_equal(log.tau_cmd, 10 * q[:, order])
    np.testing.assert_array_equal(log.base[:, :2], base[:, :2])
    np.testing.assert_allclose(log.base[:, 2], base[:, 2], atol=1e-15)
    np.testing.assert_array_equal(log.wrench, wrench)
    assert log.t0_ns == t_ns[0]  # header stamps, not the log times (+7 ns)
    np.testing.assert_array_equal(log.t, (t_ns - t_ns[0]) / 1e9)
    assert log.truth_values == {"B": 0.12} and log.meta["scenario"] == "json-test"
    listing = {t["topic"]: t for t in log.meta["topics"]}
    assert listing["/camera"]["count"] == N and listing["/joint_states"]["count"] == N
    assert listing["/joint_states"]["rate_hz"] == pytest.approx(50.0)
    assert listing["/joint_states"]["type"] == "JointState"
    assert any("/camera" in s and "'protobuf' is not JSON" in s for s in log.meta["skipped"])
    assert log.meta["format"] == "mcap" and log.meta["topics_used"]["base"] == "/odom:pose"


def test_log_time_when_there_is_no_header(tmp_path):
    p = tmp_path / "nohdr.mcap"
    t_ns, q, _, _ = write_json_mcap(p, with_stamps=False)
    log = read_log(p)
    assert log.t0_ns == t_ns[0] + 7
    np.testing.assert_array_equal(log.t, (t_ns - t_ns[0]) / 1e9)


def _json_joint_states(path, log_times):
    """A JSON MCAP of one joint whose messages carry ``log_times`` (ns) in file order."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="mrrtool-tests")
        js = w.register_channel(topic="/joint_states", message_encoding="json", schema_id=0)
        for i, t in enumerate(log_times):
            w.add_message(js, log_time=int(t), publish_time=int(t), data=json.dumps(
                {"name": ["a"], "position": [float(i)], "velocity": [0.0], "effort": []}).encode())
        w.finish()


def test_a_clock_that_steps_back_is_refused_not_sorted(tmp_path):
    """Messages keep their recorded order: a 1 h step back mid-log is bad input without ``sort``
    (it used to be re-sorted silently, moving the second half before the first)."""
    p = tmp_path / "step.mcap"
    t = T0 + np.arange(200) * 10_000_000
    t[100:] -= 3600 * 10**9
    _json_joint_states(p, t)
    with pytest.raises(BadInput, match=r"step\.mcap: q .*decreasing timestamps .*sample 100"):
        read_log(p)
    log = read_log(p, sort=True)
    assert log.n_samples == 200
    np.testing.assert_array_equal(log.q[:100, 0], np.arange(100, 200))  # sorted only when asked


def test_float_arrays_need_a_robot_and_bad_json_is_skipped(tmp_path):
    from mrrtool.robot import load_robot

    robot = load_robot("mrr-3dof")
    k = len(robot.joint_names)
    p = tmp_path / "arr.mcap"
    t_ns, *_ = write_json_mcap(p, extra={
        "/refs": lambda i: json.dumps({"data": [float(i + j) for j in range(k)]}).encode(),
        "/broken": lambda i: b"{not json" if i == 3 else b"{}",
    })
    with pytest.raises(JointOrderUnknown, match="robot="):
        read_raw(p, topics={"q_des": "/refs"})
    raw = read_raw(p, robot=robot, topics={"q_des": "/refs", "wrench": "/broken"})
    st = raw.streams["q_des"]
    assert st.names == tuple(robot.joint_names)
    np.testing.assert_array_equal(st.values[:, 0], np.arange(N))
    np.testing.assert_array_equal(st.t, (t_ns - t_ns[0]) / 1e9)
    assert any(s.startswith("/broken: 1 messages are not valid JSON") for s in raw.meta["skipped"])


def test_truncated_json_mcap_is_refused(tmp_path):
    p = tmp_path / "log.mcap"
    write_json_mcap(p)
    data = p.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(BadInput) as err:
        read_log(cut)
    assert str(cut) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("sec", ["x", 1e30, -5])
def test_unusable_header_stamps_fall_back_to_the_log_time(tmp_path, sec):
    path = tmp_path / "odd.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="mrrtool-tests")
        ch = w.register_channel(topic="/joint_states", message_encoding="json", schema_id=0)
        for i in range(3):
            t = T0 + i * 10_000_000
            w.add_message(ch, log_time=t, publish_time=t, data=json.dumps({
                "header": {"stamp": {"sec": sec, "nanosec": 0}}, "name": ["a"], "position": [float(i)]}).encode())
        w.finish()
    log = read_log(path)
    assert log.t0_ns == T0 and np.allclose(log.t, [0.0, 0.01, 0.02])
    assert log.q[:, 0].tolist() == [0.0, 1.0, 2.0]
