"""ROS1/ROS2 bag reading and writing (mrrtool.io ros1bag, rosbag2, signals, writers) and the
columnar JointState codec (mrrtool.io.codec)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from log_asserts import assert_same_log
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, JointLog, read_log, write_log
from mrrtool.io import codec as col
from mrrtool.io import mcap_chunks, read_raw, ros1bag
from mrrtool.io.csvlog import parse_float_csv
from mrrtool.io.errors import FormatError, JointOrderUnknown
from mrrtool.io.signals import quat_to_yaw
from mrrtool.io.typestore import deserializer
from mrrtool.io.writers import yaw_to_quat

TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)
JS = "sensor_msgs/msg/JointState"


# ------------------------------------------------------------------------------------------
# building messages with rosbags
# ------------------------------------------------------------------------------------------
def joint_state(store, stamp_ns, names, pos=(), vel=(), eff=(), frame_id="", seq=0):
    T = store.types
    hdr_kw = {"seq": seq} if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__ else {}
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return T[JS](header=T["std_msgs/msg/Header"](**hdr_kw, stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                                  frame_id=frame_id),
                 name=list(names), position=np.array(pos, float), velocity=np.array(vel, float),
                 effort=np.array(eff, float))


def varied_messages(store, n, rng):
    """Many JointStates: repeated layouts, other joint counts, name orders, frame ids, empty arrays."""
    pool = ["j1", "j2", "j3", "elbow", "wrist_roll", "ü_joint", "x" * 13, "a"]
    layouts = []
    for _ in range(12):
        k = int(rng.integers(0, 7))
        names = list(rng.choice(pool, size=k, replace=False))
        fields = [bool(rng.integers(0, 2)) or k == 0 for _ in range(3)]
        frame = str(rng.choice(["", "base", "odom_frame", "ab"]))
        layouts.append((names, fields, frame))
    msgs = []
    for i in range(n):
        names, fields, frame = layouts[int(rng.integers(0, len(layouts)))] if rng.random() < 0.97 else layouts[0]
        if rng.random() < 0.02:  # a name order change mid-stream
            names = list(reversed(names))
        k = len(names)
        vals = [rng.normal(size=k) if f else np.zeros(0) for f in fields]
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 10**9))
        msgs.append(joint_state(store, stamp, names, *vals, frame_id=frame, seq=i))
    return msgs


def check_groups(groups, msgs, skip=()):
    seen = np.zeros(len(msgs), dtype=int)
    for g in groups:
        for r, i in enumerate(g.index):
            m = msgs[i]
            seen[i] += 1
            assert g.names == tuple(m.name)
            assert g.stamp_ns[r] == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            for f in col.FIELDS:
                ref = getattr(m, f)
                if len(ref):
                    np.testing.assert_array_equal(g.values[f][r], ref)
                else:
                    assert f not in g.values or len(m.name) == 0
    expected = np.ones(len(msgs), dtype=int)
    expected[list(skip)] = 0
    np.testing.assert_array_equal(seen, expected)


@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_columnar_decode_matches_rosbags_on_varied_messages(encoding):
    store = TS2 if encoding == "cdr" else TS1
    rng = np.random.default_rng(3)
    msgs = varied_messages(store, 3000, rng)
    ser = store.serialize_cdr if encoding == "cdr" else store.serialize_ros1
    raws = [bytes(ser(m, JS)) for m in msgs]
    # every message decoded by rosbags from the same bytes is what we compare against
    deser = store.deserialize_cdr if encoding == "cdr" else store.deserialize_ros1
    ref = [deser(r, JS) for r in raws]
    report = col.DecodeReport()
    batch = col.RawBatch.from_messages(raws, list(range(len(raws))))
    groups = col.decode_joint_states(batch, encoding, lambda b: deser(b, JS), report)
    check_groups(groups, ref)
    assert report.columnar > 2500 and report.undecodable == 0


def test_columnar_falls_back_per_message_for_big_endian_and_skips_garbage():
    rng = np.random.default_rng(4)
    msgs = varied_messages(TS2, 200, rng)
    raws = [bytes(TS2.serialize_cdr(m, JS)) for m in msgs]
    big = [5, 17, 100]
    for i in big:
        raws[i] = bytes(TS2.serialize_cdr(msgs[i], JS, little_endian=False))
    raws[50] = raws[50][:9]  # truncated garbage
    report = col.DecodeReport()
    batch = col.RawBatch.from_messages(raws, list(range(len(raws))))
    groups = col.decode_joint_states(batch, "cdr", deserializer(TS2.deserialize_cdr, JS), report)
    check_groups(groups, msgs, skip=[50])
    assert report.per_message >= len(big) and report.undecodable == 1 and report.first_error


def test_assembler_matches_joints_by_name_across_layouts():
    names_a, names_b = ("a", "b", "c"), ("c", "a", "b", "d")
    msgs = [joint_state(TS2, (i + 1) * 1000, names_a if i < 5 else names_b,
                        np.arange(len(names_a if i < 5 else names_b)) + 10 * i) for i in range(10)]
    raws = [bytes(TS2.serialize_cdr(m, JS)) for m in msgs]
    asm = col.Assembler(4)  # too small on purpose: it grows
    for lo in (0, 3, 7):
        hi = {0: 3, 3: 7, 7: 10}[lo]
        batch = col.RawBatch.from_messages(raws[lo:hi], [1000 * (i + 1) for i in range(lo, hi)])
        asm.add(batch.log_ns, col.decode_joint_states(batch, "cdr", None))
    cols = asm.finish()
    assert cols.names == ("a", "b", "c", "d")
    pos = cols.values["position"]
    np.testing.assert_array_equal(pos[2], [20, 21, 22, np.nan])
    np.testing.assert_array_equal(pos[6], [61, 62, 60, 63])  # c,a,b,d = 60..63
    assert "velocity" not in cols.values and cols.carried["position"].all()


@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_columnar_encoder_is_byte_identical_to_rosbags(encoding):
    store = TS2 if encoding == "cdr" else TS1
    ser = store.serialize_cdr if encoding == "cdr" else store.serialize_ros1
    rng = np.random.default_rng(5)
    names = ("j1", "joint_two", "ü")
    stamps = np.array([0, 1, 1_700_000_000_123_456_789, 2**31 * 10**9 - 1], dtype=np.int64)
    pos, eff = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    block, length = col.encode_joint_states(stamps, names, {"position": pos, "effort": eff}, encoding)
    for i in range(4):
        ref = bytes(ser(joint_state(store, stamps[i], names, pos[i], (), eff[i]), JS))
        assert block[i].tobytes() == ref and length == len(ref)


@pytest.mark.parametrize("yaw", [np.linspace(-np.pi, np.pi, 20001),
                                 np.random.default_rng(6).uniform(-np.pi, np.pi, 50000)])
def test_yaw_survives_the_quaternion_exactly(yaw):
    z, w = yaw_to_quat(yaw)
    np.testing.assert_array_equal(quat_to_yaw(0.0, 0.0, z, w), yaw)
    assert np.abs(np.hypot(z, w) - 1).max() < 1e-15


def test_yaw_formula_for_general_quaternions():
    # q = q_z(yaw) * q_x(roll): the Z-Y-X yaw of a rolled frame is still ``yaw``
    r, y = 0.3, 2.0
    cr, sr, cy, sy = np.cos(r / 2), np.sin(r / 2), np.cos(y / 2), np.sin(y / 2)
    assert quat_to_yaw(cy * sr, sy * sr, cr * sy, cy * cr) == pytest.approx(y, abs=1e-12)
    # a pure-yaw quaternion that is not normalised, and its negation, give the same yaw
    assert quat_to_yaw(0.0, 0.0, 3 * sy, 3 * cy) == pytest.approx(y, abs=1e-15)
    assert quat_to_yaw(0.0, 0.0, -sy, -cy) == pytest.approx(y, abs=1e-15)


# ------------------------------------------------------------------------------------------
# round trips through the writers
# ------------------------------------------------------------------------------------------
def test_csv_bag_mcap_csv_round_trip_is_exact(tmp_path, full_log):
    a = write_log(full_log, tmp_path / "a.csv")
    b = write_log(read_log(a), tmp_path / "b.bag")
    c = write_log(read_log(b), tmp_path / "c.mcap")
    d = write_log(read_log(c), tmp_path / "d.csv")
    e = write_log(read_log(d), tmp_path / "e.db3")
    for p in (b, c, d, e):
        back = read_log(p)
        assert_same_log(full_log, back)
        assert back.meta["scenario"] == "unit-test" and back.meta["phases"] == {"estimation": [0.0, 0.1]}
        assert back.truth_values["friction"] == {"j1": {"B": 0.12}}
    # the bag stores ns stamps t0_ns + t*1e9 on every topic
    raw = read_raw(b)
    assert raw.t0_ns == full_log.t0_ns
    assert raw.meta["format"] == "ros1" and raw.meta["skipped"] == []
    assert {t["topic"] for t in raw.meta["topics"]} == {
        "/joint_states", "/joint_commands", "/joint_references", "/joint_modes", "/odom",
        "/wrist/wrench", "/truth", "/mrrtool/meta"}
    js = next(t for t in raw.meta["topics"] if t["topic"] == "/joint_states")
    assert js["count"] == full_log.n_samples and js["rate_hz"] == pytest.approx(1000.0)
    assert raw.meta["topics_used"]["tau_cmd"] == "/joint_commands:effort"


@pytest.mark.parametrize("ext", ["bag", "mcap", "db3"])
def test_writer_leaves_exactly_one_file(tmp_path, full_log, ext):
    out = tmp_path / "out"
    out.mkdir()
    write_log(full_log, out / f"log.{ext}")
    assert [p.name for p in out.iterdir()] == [f"log.{ext}"]
    assert (out / f"log.{ext}").is_file()


def test_partial_log_writes_only_present_signals(tmp_path):
    t = np.arange(50) / 100.0
    log = JointLog(t=t, joint_names=("a", "b"), q=np.outer(t, [1.0, -2.0]), t0_ns=5)
    back_raw = read_raw(write_log(log, tmp_path / "p.mcap"))
    assert set(back_raw.streams) == {"q"}
    assert {t["topic"] for t in back_raw.meta["topics"]} == {"/joint_states", "/mrrtool/meta"}
    back = read_log(tmp_path / "p.mcap")
    np.testing.assert_array_equal(back.q, log.q)
    assert back.dq is None and back.t0_ns == 5


def test_our_mcap_decodes_with_mcap_ros2_and_our_bag_with_rosbags(tmp_path, full_log):
    mcap_ros2 = pytest.importorskip("mcap_ros2.decoder")
    from mcap.reader import make_reader

    p = write_log(full_log, tmp_path / "x.mcap")
    seen = {}
    with open(p, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[mcap_ros2.DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, []).append((message.log_time, msg))
    js = seen["/joint_states"]
    assert len(js) == full_log.n_samples
    np.testing.assert_array_equal(np.array([m.position for _, m in js]), full_log.q)
    assert list(js[0][1].name) == list(full_log.joint_names)
    odom = seen["/odom"]
    yaw = np.array([2 * np.arctan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for _, m in odom])
    np.testing.assert_allclose(yaw, full_log.base[:, 2], atol=1e-15)

    from rosbags.highlevel import AnyReader

    b = write_log(full_log, tmp_path / "x.bag")
    with AnyReader([b]) as reader:
        conns = [c for c in reader.connections if c.topic == "/wrist/wrench"]
        rows = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    got = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                     m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in rows])
    np.testing.assert_array_equal(got, full_log.wrench)


# ------------------------------------------------------------------------------------------
# bags written by hand with rosbags: names, orders, stamps, Float64MultiArray
# ------------------------------------------------------------------------------------------
def write_ros2(path: Path, topics: dict[str, tuple[str, list]], storage="mcap"):
    """topics: {topic: (msgtype, [(log_ns, msg), ...])}; returns the bare storage file."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    folder = path.with_suffix("")
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(folder, version=9, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, mt, typestore=TS2) for t, (mt, _) in topics.items()}
        items = sorted((ts, t, m) for t, (_, ms) in topics.items() for ts, m in ms)
        for ts, t, m in items:
            w.write(conns[t], ts, TS2.serialize_cdr(m, topics[t][0]))
    f = next(folder.glob(f"*.{storage if storage == 'mcap' else 'db3'}"))
    shutil.move(f, path)
    shutil.rmtree(folder)
    return path


def write_ros1(path: Path, topics: dict[str, tuple[str, list]]):
    from rosbags.rosbag1 import Writer

    with Writer(path) as w:
        conns = {t: w.add_connection(t, mt, typestore=TS1) for t, (mt, _) in topics.items()}
        for ts, t, m in sorted((ts, t, m) for t, (_, ms) in topics.items() for ts, m in ms):
            w.write(conns[t], ts, TS1.serialize_ros1(m, topics[t][0]))
    return path


def float_array(store, values):
    T = store.types
    return T["std_msgs/msg/Float64MultiArray"](
        layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0), data=np.asarray(values, float))


@pytest.mark.parametrize("kind", ["mcap", "db3", "bag"])
def test_joint_names_matched_by_name_between_topics_and_mid_stream(tmp_path, kind):
    store = TS1 if kind == "bag" else TS2
    n = 40
    t_ns = 1_000_000_000 + np.arange(n) * 10_000_000
    q = np.arange(n * 3, dtype=float).reshape(n, 3)  # columns a, b, c
    js = []
    for i in range(n):
        order = [0, 1, 2] if i < n // 2 else [2, 0, 1]  # the order changes mid-stream
        names = [("a", "b", "c")[k] for k in order]
        js.append((int(t_ns[i]), joint_state(store, t_ns[i], names, q[i, order], -q[i, order], q[i, order] * 2)))
    cmd = [(int(t_ns[i]), joint_state(store, t_ns[i], ["c", "b", "a"], (), (), q[i, ::-1] + 0.5)) for i in range(n)]
    topics = {"/joint_states": (JS, js), "/joint_commands": (JS, cmd)}
    p = tmp_path / f"names.{kind}"
    write_ros1(p, topics) if kind == "bag" else write_ros2(p, topics, kind)
    log = read_log(p)
    assert log.joint_names == ("a", "b", "c")
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.dq, -q)
    np.testing.assert_array_equal(log.tau_s, 2 * q)
    np.testing.assert_array_equal(log.tau_cmd, q + 0.5)
    assert log.t0_ns == t_ns[0]
    np.testing.assert_array_equal(log.t, (t_ns - t_ns[0]) / 1e9)


def test_float64multiarray_commands_need_the_robot_order(tmp_path):
    from mrrtool.robot import load_robot

    robot = load_robot("mrr-2link")
    names = robot.joint_names
    n = 20
    t_ns = 10**9 + np.arange(n) * 10**6
    q = np.random.default_rng(8).normal(size=(n, len(names)))
    topics = {
        "/joint_states": (JS, [(int(t), joint_state(TS2, t, names[::-1], q[i, ::-1])) for i, t in enumerate(t_ns)]),
        "/joint_commands": ("std_msgs/msg/Float64MultiArray", [(int(t), float_array(TS2, q[i] * 3)) for i, t in enumerate(t_ns)]),
    }
    p = write_ros2(tmp_path / "cmd.mcap", topics)
    with pytest.raises(JointOrderUnknown, match=r"Float64MultiArray.*robot="):
        read_log(p)
    log = read_log(p, robot=robot)
    assert log.joint_names == names
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.tau_cmd, q * 3)


def test_zero_header_stamp_uses_log_time_and_override_topics(tmp_path):
    n = 30
    log_ns = 5 * 10**9 + np.arange(n) * 2 * 10**6
    msgs = [(int(t), joint_state(TS2, 0, ["x"], [float(i)], [1.0], [2.0])) for i, t in enumerate(log_ns)]
    p = write_ros2(tmp_path / "zero.mcap", {"/arm/js": (JS, msgs)})
    with pytest.raises(BadInput, match=r"/nope: no such topic; topics present: /arm/js"):
        read_log(p, topics={"q": "/nope"})
    log = read_log(p, topics={"q": "/arm/js", "tau_s": "/arm/js:velocity"})
    assert log.t0_ns == log_ns[0]
    np.testing.assert_array_equal(log.t, (log_ns - log_ns[0]) / 1e9)
    np.testing.assert_array_equal(log.q[:, 0], np.arange(n))
    np.testing.assert_array_equal(log.tau_s[:, 0], np.ones(n))  # velocity field on request
    # dq's default /joint_states is absent: the one JointState topic carries it
    assert log.meta["topics_used"] == {"q": "/arm/js:position", "dq": "/arm/js:velocity", "tau_s": "/arm/js:velocity"}
    assert log.meta["signal_origins"] == {"q": "mapped by the user", "dq": "found by type", "tau_s": "mapped by the user"}
    with pytest.raises(BadInput, match="no field 'speed'"):
        read_log(p, topics={"q": "/arm/js:speed"})


def test_fast_paths_and_their_fallbacks_agree(tmp_path, full_log, monkeypatch):
    m = write_log(full_log, tmp_path / "f.mcap")
    b = write_log(full_log, tmp_path / "f.bag")
    fast_m, fast_b = read_log(m), read_log(b)

    def broken(*args, **kwargs):
        raise FormatError("simulated")
        yield  # pragma: no cover

    monkeypatch.setattr(mcap_chunks, "mcap_batches", broken)

    class NoIndex(ros1bag.Ros1Bag):
        def __init__(self, *a, **k):
            raise FormatError("simulated")

    monkeypatch.setattr(ros1bag, "Ros1Bag", NoIndex)
    slow_m, slow_b = read_log(m), read_log(b)
    assert_same_log(fast_m, slow_m)
    assert_same_log(fast_b, slow_b)
    assert any("fast MCAP decode not possible" in n for n in slow_m.meta["reader_notes"])
    assert any("read with rosbags" in n for n in slow_b.meta["reader_notes"])


def test_progress_callback_reaches_the_total(tmp_path, full_log):
    p = write_log(full_log, tmp_path / "g.mcap")
    calls = []
    read_raw(p, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1] and calls[-1][1] >= full_log.n_samples


@pytest.mark.parametrize("ext", ["bag", "mcap", "db3"])
def test_truncated_files_are_refused_in_one_line(tmp_path, full_log, ext):
    p = write_log(full_log, tmp_path / f"t.{ext}")
    data = p.read_bytes()
    for frac in (0.5, 0.97):
        cut = tmp_path / f"cut{int(frac * 100)}.{ext}"
        cut.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(BadInput) as err:
            read_log(cut)
        msg = str(err.value)
        assert "\n" not in msg and str(cut) in msg


def test_skips_channels_it_cannot_decode_and_keeps_the_rest(tmp_path):
    """A ROS1 connection whose type resolves neither from the stock store nor its definition."""
    from rosbags.rosbag1 import Writer

    n = 10
    p = tmp_path / "odd.bag"
    with Writer(p) as w:
        good = w.add_connection("/joint_states", JS, typestore=TS1)
        odd = w.add_connection("/odd", "my_msgs/msg/Thing", msgdef="MSG: nope/Missing\nthis is not a msg\n",
                               md5sum="0" * 32)
        for i in range(n):
            w.write(good, 10**9 + i * 10**6, TS1.serialize_ros1(joint_state(TS1, 10**9 + i * 10**6, ["a"], [i]), JS))
            w.write(odd, 10**9 + i * 10**6, b"\x01\x02")
    raw = read_raw(p, topics={"wrench": "/odd"})
    assert any(s.startswith("/odd (my_msgs/msg/Thing)") for s in raw.meta["skipped"])
    assert {t["topic"]: t["count"] for t in raw.meta["topics"]} == {"/joint_states": n, "/odd": n}
    np.testing.assert_array_equal(read_log(p).q[:, 0], np.arange(n))


def test_compressed_mcap_chunks_zstd_rosbags_and_lz4_mcap_writer(tmp_path):
    """The chunk reader handles zstd (rosbags' storage compression) and lz4 chunks (mcap's
    writer, a foreign ROS2 MCAP with interleaved topics), giving rosbags' values."""
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    n = 3000
    t_ns = 10**9 + np.arange(n) * 10**6
    q = np.random.default_rng(12).normal(size=(n, 2))
    msgs = [bytes(TS2.serialize_cdr(joint_state(TS2, t, ["a", "b"], q[i], -q[i]), JS)) for i, t in enumerate(t_ns)]
    z = tmp_path / "z"
    w = Writer(z, version=9, storage_plugin=StoragePlugin.MCAP)
    w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS2)
        for t, m in zip(t_ns, msgs):
            w.write(c, int(t), m)
    lz = tmp_path / "lz4.mcap"
    with open(lz, "wb") as fh:
        mw = McapWriter(fh, compression=CompressionType.LZ4, chunk_size=20000)
        mw.start(profile="ros2", library="test")
        sid = mw.register_schema(name=JS, encoding="ros2msg", data=TS2.generate_msgdef(JS, ros_version=2)[0].encode())
        other = mw.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
        cid = mw.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        sc = mw.register_channel(topic="/chatter", message_encoding="cdr", schema_id=other)
        for i, (t, m) in enumerate(zip(t_ns, msgs)):
            mw.add_message(cid, log_time=int(t), publish_time=int(t), data=m, sequence=i)
            if i % 3 == 0:
                s = TS2.types["std_msgs/msg/String"](data=f"msg {i}")
                mw.add_message(sc, log_time=int(t), publish_time=int(t), data=bytes(TS2.serialize_cdr(s, "std_msgs/msg/String")))
        mw.finish()
    for path in (z, next(z.glob("*.mcap")), lz):
        raw = read_raw(path)
        assert "reader_notes" not in raw.meta  # the fast chunk path was used, no fallback
        log = read_log(path)
        np.testing.assert_array_equal(log.q, q)
        np.testing.assert_array_equal(log.dq, -q)
        np.testing.assert_array_equal(log.t, (t_ns - t_ns[0]) / 1e9)


@pytest.mark.parametrize("threads", [1, 3])
def test_parallel_float_csv_parse_is_exact(tmp_path, threads):
    rng = np.random.default_rng(13)
    n, cols = 5000, ["time", "j1/q", "j1/dq", "j2/q"]
    groups = [[0], [1, 3], [2]]  # time; q of j1, j2 (not adjacent in the file); dq
    data = rng.normal(size=(n, 4)) * 10.0 ** rng.integers(-300, 300, size=(n, 4))
    data[:5] = [[5e-324, -0.0, 1.7976931348623157e308, 1.0], [0.1, 0.2, 0.30000000000000004, 7.0],
                [1e22, -1e-22, 123456789012345678.0, 2.0], [3.0, 4.0, 5.0, 6.0], [2.5, 2.5, 2.5, 2.5]]
    body = "".join(",".join(repr(float(v)) for v in row) + "\n" for row in data)
    path = tmp_path / "f.csv"
    path.write_text("# header line\n" + ",".join(cols) + "\n" + body)
    start = len("# header line\n" + ",".join(cols) + "\n")
    out = parse_float_csv(str(path), start, cols, groups, threads=threads, min_split=0)
    assert [b.shape for b in out] == [(n, 1), (n, 2), (n, 1)]
    for block, g in zip(out, groups):
        np.testing.assert_array_equal(block, data[:, g])  # bit-exact, each signal's joints together
        assert block.flags.c_contiguous
    lines = body.splitlines()
    for k in (4000, 2500, 2500, 10):  # blank lines (skipped, as the general reader does) in every range
        lines.insert(k, "")
    path.write_text(",".join(cols) + "\n" + "\n".join(lines))  # the last line without its newline
    gaps = parse_float_csv(str(path), len(",".join(cols)) + 1, cols, groups, threads=threads, min_split=0)
    for block, g in zip(gaps, groups):
        np.testing.assert_array_equal(block, data[:, g])
    from_bytes = parse_float_csv(path.read_bytes(), len(",".join(cols)) + 1, cols, groups)
    np.testing.assert_array_equal(from_bytes[1], data[:, [1, 3]])
    first_longer = tmp_path / "first.csv"
    first_longer.write_text(",".join(cols) + "\n1,2,3,4,5\n" + body)
    assert parse_float_csv(str(first_longer), len(",".join(cols)) + 1, cols, groups, threads=threads,
                           min_split=0) is None
    for bad in ("nan", "", "x", "1,2", "1,2,3,4,5", "1,2,3,4"):  # the last two: 5, 3 fields
        broken = tmp_path / "b.csv"
        lines = body.splitlines()
        lines[4000] = bad if "," in bad else ",".join([bad, "1", "2", "3"])
        lines[4001] = "1,2,3" if bad == "1,2,3,4" else lines[4001]
        broken.write_text(",".join(cols) + "\n" + "\n".join(lines) + "\n")
        assert parse_float_csv(str(broken), len(",".join(cols)) + 1, cols, groups, threads=threads,
                               min_split=0) is None
    lines = body.splitlines()
    lines[10] = "inf,-inf,1e999,1"  # what the general path does too: infinities (JointLog reports them)
    broken.write_text(",".join(cols) + "\n" + "\n".join(lines) + "\n")
    out = parse_float_csv(str(broken), len(",".join(cols)) + 1, cols, groups, threads=threads, min_split=0)
    assert out[0][10, 0] == np.inf and out[1][10, 0] == -np.inf and out[2][10, 0] == np.inf


def test_float_csv_blocks_grow_when_the_first_lines_were_long(tmp_path):
    """Row capacity guessed from the first MB (long lines) falls short for the short lines after
    it: the blocks grow, across many parser chunks, and every value stays exact."""
    rng = np.random.default_rng(2)
    cols, groups = ["time", "j1/q", "j2/q", "j1/dq"], [[0], [1, 2], [3]]
    data = np.vstack([rng.normal(size=(20000, 4)) * 1e-300, rng.integers(0, 9, size=(40000, 4)) + 0.5])
    path = tmp_path / "g.csv"
    path.write_text(",".join(cols) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in data.tolist()))
    out = parse_float_csv(str(path), len(",".join(cols)) + 1, cols, groups, threads=1)
    for block, g in zip(out, groups):
        np.testing.assert_array_equal(block, data[:, g])


def test_canonical_csv_signals_are_read_into_their_blocks_without_a_second_copy(tmp_path):
    """Each signal's joints are parsed into one block that the JointLog keeps (no column stack, no
    copy in the log); the values are the file's exactly."""
    rng = np.random.default_rng(5)
    n = 3000
    t = np.arange(n) * 1e-3
    q, dq = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 1e-7
    base = rng.normal(size=(n, 3))
    log = JointLog(t=t, joint_names=("a", "b", "c"), q=q, dq=dq, base=base)
    back = read_log(write_log(log, tmp_path / "run.csv"))
    for name in ("q", "dq", "base"):
        arr = getattr(back, name)
        np.testing.assert_array_equal(arr, getattr(log, name))
        assert arr.flags.c_contiguous and not arr.flags.writeable
    np.testing.assert_array_equal(back.t, t)
    assert not np.shares_memory(back.q, back.dq)
    assert back.q.base is not None and back.q.base.shape[1] == 3  # the parse block itself, rows trimmed


def test_mcap_without_message_indexes_is_still_read(tmp_path):
    """A ROS2 MCAP whose chunks carry no message indexes: the chunk reader cannot locate the
    messages and notices the shortfall against the recorded count; rosbags yields none either
    (it relies on the indexes too), so the mcap stream reader reads them."""
    from mcap.writer import IndexType
    from mcap.writer import Writer as McapWriter

    n = 500
    t_ns = 10**9 + np.arange(n) * 10**6
    q = np.random.default_rng(14).normal(size=(n, 2))
    p = tmp_path / "nomx.mcap"
    with open(p, "wb") as fh:
        mw = McapWriter(fh, chunk_size=4000, index_types=IndexType.CHUNK)
        mw.start(profile="ros2", library="test")
        sid = mw.register_schema(name=JS, encoding="ros2msg", data=TS2.generate_msgdef(JS, ros_version=2)[0].encode())
        cid = mw.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        for i, t in enumerate(t_ns):
            mw.add_message(cid, log_time=int(t), publish_time=int(t),
                           data=bytes(TS2.serialize_cdr(joint_state(TS2, t, ["a", "b"], q[i]), JS)))
        mw.finish()
    log = read_log(p)
    np.testing.assert_array_equal(log.q, q)
    assert any("fast MCAP decode not possible" in s for s in log.meta["reader_notes"])
    assert any("mcap stream reader" in s for s in log.meta["reader_notes"])


def test_joint_name_mismatch_between_topics_is_refused(tmp_path):
    t_ns = 10**9 + np.arange(10) * 10**6
    topics = {
        "/joint_states": (JS, [(int(t), joint_state(TS2, t, ["a", "b", "c"], [1.0, 2.0, 3.0])) for t in t_ns]),
        "/joint_commands": (JS, [(int(t), joint_state(TS2, t, ["a", "b", "x"], (), (), [1.0, 2.0, 3.0])) for t in t_ns]),
    }
    p = write_ros2(tmp_path / "mismatch.mcap", topics)
    with pytest.raises(BadInput, match=r"joint-name mismatch: /joint_commands carries \['a', 'b', 'x'\]"):
        read_log(p)


@pytest.mark.parametrize("ext", ["bag", "mcap"])
def test_bulk_writer_output_is_byte_identical_to_rosbags_per_message_writes(tmp_path, full_log, monkeypatch, ext):
    from mrrtool.io import rosbags_internals, writers

    n = 6000  # > 1 MiB of messages: several chunks, so chunk breaks are compared too
    t = np.arange(n) / 1000.0
    rng = np.random.default_rng(15)
    big = JointLog(t=t, joint_names=("j1", "j2", "j3"), q=rng.normal(size=(n, 3)), dq=rng.normal(size=(n, 3)),
                   tau_s=rng.normal(size=(n, 3)), base=rng.normal(size=(n, 3)), wrench=rng.normal(size=(n, 6)),
                   truth={"x": 1.0}, meta={"k": "v"}, t0_ns=123)
    m = 20000  # one topic only: chunks after the first hold a single topic (the other code path)
    single = JointLog(t=np.arange(m) / 1000.0, joint_names=("a", "b"), q=rng.normal(size=(m, 2)), t0_ns=10**18)
    cls = rosbags_internals.Ros1BulkWriter if ext == "bag" else rosbags_internals.McapBulkWriter
    calls = []
    real_put = cls.put
    monkeypatch.setattr(cls, "put", lambda self, *a: (calls.append(1), real_put(self, *a)))
    for log, name in ((full_log, "small"), (big, "big"), (single, "single")):
        # uncompressed, so the sizes below count the messages' bytes (chunk breaks are by those)
        fast = write_log(log, tmp_path / f"{name}_fast.{ext}", compression="none")
        assert calls, "the bulk path was not taken"
        calls.clear()
        monkeypatch.setattr(writers, "BULK_WRITE", False)
        slow = write_log(log, tmp_path / f"{name}_slow.{ext}", compression="none")
        monkeypatch.setattr(writers, "BULK_WRITE", True)
        assert fast.read_bytes() == slow.read_bytes()
    assert (tmp_path / f"big_fast.{ext}").stat().st_size > 3 * 2**20
    assert (tmp_path / f"single_fast.{ext}").stat().st_size > 1.5 * 2**20
    np.testing.assert_array_equal(read_log(tmp_path / f"single_fast.{ext}").q, single.q)


@pytest.mark.parametrize("compression", ["LZ4", "BZ2"])
def test_compressed_ros1_chunks_use_the_index_reader(tmp_path, compression):
    from rosbags.rosbag1 import Writer

    p = tmp_path / f"{compression}.bag"
    w = Writer(p)
    w.set_compression(getattr(Writer.CompressionFormat, compression))
    n = 3000
    with w:
        c = w.add_connection("/joint_states", JS, typestore=TS1)
        for i in range(n):
            w.write(c, 10**9 + i * 10**6, TS1.serialize_ros1(joint_state(TS1, 10**9 + i * 10**6, ["a"], [float(i)]), JS))
    log = read_log(p)
    np.testing.assert_array_equal(log.q[:, 0], np.arange(n))
    assert "reader_notes" not in log.meta  # no fallback to rosbags' reader


@pytest.mark.parametrize("suffix", [".bag", ".mcap", ".db3"])
def test_times_a_bag_cannot_hold_are_refused_naming_the_output(tmp_path, suffix):
    src = tmp_path / "neg.csv"
    src.write_text("time,j1/q\n-1,1\n0,2\n")
    out = tmp_path / f"out{suffix}"
    with pytest.raises(BadInput, match=rf"^{re.escape(str(out))}: absolute times .* outside"):
        write_log(read_log(src), out)
    assert not out.exists() and not list(tmp_path.glob(".out*"))


@pytest.mark.parametrize("ext", ["bag", "mcap"])
def test_rosbags_private_writer_state_is_still_there(tmp_path, ext):
    """The bulk writers fill rosbags' open chunks directly: fail loudly when a rosbags release
    changes that private state (writing would silently fall back to the slow per-message path)."""
    import rosbags
    from rosbags.rosbag1 import Writer as Ros1Writer
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Ros2Writer

    from mrrtool.io import rosbags_internals

    if ext == "bag":
        writer = Ros1Writer(tmp_path / "probe.bag")
    else:
        writer = Ros2Writer(tmp_path / "probe", version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        writer.add_connection("/joint_states", JS, typestore=TS1 if ext == "bag" else TS2)
        missing = rosbags_internals.missing_state(writer)
        assert not missing, (
            f"rosbags {getattr(rosbags, '__version__', '?')} no longer has the writer state "
            f"mrrtool/io/rosbags_internals.py fills ({', '.join(missing)}): update that module and the "
            "rosbags bound in pyproject.toml")
        assert rosbags_internals.bulk_writer(writer) is not None, "the bulk writer was refused"


def test_a_writer_without_the_known_private_state_gets_no_bulk_writer():
    from types import SimpleNamespace

    from mrrtool.io import rosbags_internals

    odd = SimpleNamespace(chunks=[], chunk_threshold=1)
    assert "writer.write_chunk" in rosbags_internals.missing_state(odd)
    assert rosbags_internals.bulk_writer(odd) is None  # writing falls back to writer.write


def test_assembler_fills_what_messages_do_not_carry_with_nan():
    """Columns are allocated unwritten: every row must still read NaN where its message carried
    no such joint or field — a field first seen in a later group, joints first seen later, rows
    of undecodable messages dropped."""
    g = col.Group
    asm = col.Assembler(2)  # grows twice
    asm.add(np.array([1, 2, 3]), [g(np.array([0, 2]), np.array([10, 30]), ("a",), {"position": np.array([[1.0], [3.0]])})])
    asm.add(np.array([4, 5]), [
        g(np.array([0]), np.array([40]), ("a", "b"), {"position": np.array([[4.0, 44.0]])}),
        g(np.array([1]), np.array([50]), ("b",), {"position": np.array([[55.0]]), "velocity": np.array([[5.5]])}),
    ])
    cols = asm.finish()
    assert cols.names == ("a", "b") and cols.stamp_ns.tolist() == [10, 30, 40, 50]
    np.testing.assert_array_equal(cols.values["position"], [[1, np.nan], [3, np.nan], [4, 44], [np.nan, 55]])
    np.testing.assert_array_equal(cols.values["velocity"], [[np.nan, np.nan]] * 3 + [[np.nan, 5.5]])
    assert cols.carried["velocity"].tolist() == [False, False, False, True]
    assert cols.carried["position"].all()
