"""``convert`` between ROS formats is lossless: every recorded topic keeps its name, type, message
count, log times and message content — byte for byte within ROS1 or within CDR, field for field
between them (a ROS1 header's seq aside) — on real bags (Jackal odometry + IMU, the PR2 joint
states, rosbag2's and PlotJuggler's ROS2 bags) and synthetic ones (a /tf-only bag, a bag of many
message types); mrrtool's signals are added only with --add-signals, beside the recorded topics.
Everything is read back with rosbags' readers, not mrrtool's."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from click.testing import CliRunner
from convert_bags import T0, TF, decoded, header, odometry, plain, pose, recorded, stores, transform, write_messages

from mrrtool import read_log
from mrrtool.cli import cli

JACKAL_ODOM = "/jackal_velocity_controller/odom"


def run(*args, input=None):
    return CliRunner().invoke(cli, ["convert", *map(str, args)], input=input)


def convert(*args, input=None):
    res = run(*args, input=input)
    assert res.exit_code == 0, res.output
    return res.stderr


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def jackal(external):
    return external / "cra-ros-pkg-robot_localization" / "test2.bag"


@pytest.fixture()
def pr2(external):
    return external / "ros-robot_state_publisher" / "joint_states_indexed.bag"


def assert_same_topics(a, b):
    """Same topic names, types, message counts and log times."""
    ra, rb = recorded(a), recorded(b)
    assert sorted(ra) == sorted(rb)
    for topic in ra:
        assert ra[topic].msgtype == rb[topic].msgtype, topic
        assert [t for t, _ in ra[topic].messages] == [t for t, _ in rb[topic].messages], topic
    return ra, rb


def assert_same_bytes(a, b):
    ra, rb = assert_same_topics(a, b)
    for topic in ra:
        assert ra[topic].messages == rb[topic].messages, topic


def assert_same_fields(a, b):
    """Same topics, and every message field for field (header seq aside)."""
    assert_same_topics(a, b)
    da, db = decoded(a), decoded(b)
    for topic in da:
        assert len(da[topic]) == len(db[topic])
        for (ta, ma), (tb, mb) in zip(da[topic], db[topic]):
            assert ta == tb and ma == mb, (topic, ta, ma, mb)


def test_bag_to_mcap_to_bag_keeps_every_topic(jackal, tmp_path):
    mcap, back = tmp_path / "run.mcap", tmp_path / "back.bag"
    said = convert(jackal, mcap)
    assert "every recorded topic (2)" in said and "zstd chunks" in said
    assert sum("no seq" in line for line in said.splitlines()) == 1  # the ROS2 header has no seq: said once
    convert(mcap, back)
    assert_same_fields(jackal, mcap)
    assert_same_fields(jackal, back)
    got = recorded(back)
    assert {t: len(v.messages) for t, v in got.items()} == {"/imu/data": 3061, JACKAL_ODOM: 3060}
    # the same types: the definitions of the round trip have the original md5 sums
    original = recorded(jackal)
    assert {t: v.connections[0].digest for t, v in got.items()} == {t: v.connections[0].digest for t, v in original.items()}
    # every byte but the seq of each header is the original's
    for topic, t in original.items():
        for (_, a), (_, b) in zip(t.messages, got[topic].messages):
            assert b[:4] == bytes(4) and b[4:] == a[4:]


def test_bag_to_db3_and_mcap_to_db3(jackal, tmp_path):
    db3, mcap, db3b = tmp_path / "run.db3", tmp_path / "run.mcap", tmp_path / "again.db3"
    convert(jackal, db3)
    assert_same_fields(jackal, db3)
    convert(jackal, mcap)
    convert(mcap, db3b)
    assert_same_bytes(mcap, db3b)  # CDR to CDR: the bytes themselves
    assert_same_bytes(db3, db3b)


def test_a_pure_format_change_adds_and_renames_nothing(jackal, tmp_path):
    """The old convert renamed the odometry to /odom (as mrrtool's planar interpretation)."""
    out = tmp_path / "run.mcap"
    convert(jackal, out, "--topic", f"base={JACKAL_ODOM}")  # a reading option alone changes nothing
    assert sorted(recorded(out)) == ["/imu/data", JACKAL_ODOM]
    src = decoded(jackal)[JACKAL_ODOM]
    got = decoded(out)[JACKAL_ODOM]
    assert got == src and any(m["twist"]["twist"]["linear"]["x"] != 0 for _, m in got)  # the twist is kept


@pytest.mark.parametrize("compression", ["lz4", "bz2", "none"])
def test_bag_to_bag_is_byte_exact_with_its_connection_headers(jackal, tmp_path, compression):
    out = tmp_path / "copy.bag"
    convert(jackal, out, "--compression", compression)
    assert_same_bytes(jackal, out)
    a, b = recorded(jackal), recorded(out)
    for topic in a:
        ca, cb = a[topic].connections[0], b[topic].connections[0]
        assert (ca.digest, ca.msgdef.data, ca.ext) == (cb.digest, cb.msgdef.data, cb.ext)


def test_the_pr2_bag_with_an_old_header_definition_round_trips(pr2, tmp_path):
    """rosbags' AnyReader cannot read it (``MSG: roslib/Header``); its md5 is the stock JointState's."""
    mcap, back = tmp_path / "pr2.mcap", tmp_path / "pr2.bag"
    convert(pr2, mcap)
    convert(mcap, back)
    assert sorted(recorded(mcap)) == ["joint_states"]  # no leading slash, as recorded
    assert_same_fields(pr2, mcap)
    assert_same_fields(pr2, back)
    first = decoded(back)["joint_states"][0][1]
    assert len(first["name"]) == 42 and len(first["effort"]) == 42


def test_a_tf_only_bag_keeps_tf_exactly(tmp_path):
    ros1, _ = stores()
    T = ros1.types
    msgs = []
    for k in range(200):
        ns = T0 + k * 10_000_000
        yaw = [0.0, 0.0, np.sin(k / 400), np.cos(k / 400)]
        tr = [transform(T, ns, "odom", "base_link", [0.01 * k, 0.5, 0.02 * np.sin(k / 9)], yaw, seq=k),
              transform(T, ns, "base_link", "laser", [0.2, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0], seq=k)]
        msgs.append(("/tf", TF, ns, T[TF](transforms=tr)))
    src = write_messages(tmp_path / "tf.bag", ros1, msgs)
    before = sha(src)
    mcap, bag = tmp_path / "tf.mcap", tmp_path / "tf2.bag"
    said = convert(src, mcap)
    assert "renamed" not in said and "/odom" not in said
    assert sorted(recorded(mcap)) == ["/tf"]
    assert_same_fields(src, mcap)
    convert(src, bag)
    assert_same_bytes(src, bag)
    assert sha(src) == before  # the input is never modified


def test_a_file_with_no_signal_mrrtool_reads_converts(external, tmp_path):
    """rosbag2's talker: std_msgs/String and rcl_interfaces/Log only (convert used to refuse it)."""
    src = external / "ros2-rosbag2" / "talker_mcap_v4" / "talker.mcap"
    for ext in ("db3", "bag", "mcap"):
        out = tmp_path / f"talker.{ext}"
        convert(src, out)
        got = recorded(out)
        assert {t: len(v.messages) for t, v in got.items()} == {"/rosout": 10, "/parameter_events": 0, "/topic": 10}
        assert_same_fields(src, out)
    assert_same_bytes(src, tmp_path / "talker.db3")


def test_a_rosbag2_folder_whose_metadata_rosbags_cannot_match_is_copied_whole(external, tmp_path):
    """talker_mcap_v4: through its metadata.yaml rosbags yields none of the 20 messages."""
    out = tmp_path / "talker.mcap"
    convert(external / "ros2-rosbag2" / "talker_mcap_v4", out)
    assert_same_bytes(external / "ros2-rosbag2" / "talker_mcap_v4" / "talker.mcap", out)


@pytest.mark.parametrize("folder", ["cdr_test_mcap", "cdr_test_sqlite3"])
def test_every_cdr_primitive_type_round_trips(external, tmp_path, folder):
    """test_msgs/BasicTypes and Arrays: every CDR primitive, fixed and bounded arrays (embedded definitions)."""
    src = external / "ros2-rosbag2" / folder
    storage = next(p for p in src.iterdir() if p.suffix in (".mcap", ".db3"))
    mcap, db3, bag, again = (tmp_path / n for n in ("o.mcap", "o.db3", "o.bag", "again.mcap"))
    for out in (mcap, db3, bag):
        convert(src, out)
    assert_same_bytes(storage, mcap)
    assert_same_bytes(storage, db3)
    assert_same_fields(storage, bag)
    convert(bag, again)
    assert_same_fields(storage, again)


def test_a_ros2_bag_without_definitions_and_a_split_bag(external, tmp_path):
    """PlotJuggler's rosbag2 v2 (no embedded definitions: the stock Humble types) and a bag split
    into three MCAP files without metadata.yaml."""
    pj = external / "plotjuggler-datasamples" / "rosbag2_test"
    mcap, bag = tmp_path / "pj.mcap", tmp_path / "pj.bag"
    convert(pj, mcap)
    convert(pj, bag)
    assert_same_bytes(pj / "rosbag2_test_0.db3", mcap)
    assert_same_fields(pj / "rosbag2_test_0.db3", bag)
    split = external / "ros2-rosbag2" / "multiple_files_mcap_no_metadata"
    out = tmp_path / "joined.mcap"
    convert(split, out)
    got = recorded(out)["/chatter"].messages
    parts = [recorded(p)["/chatter"].messages for p in sorted(split.glob("*.mcap"))]
    assert len(got) == 1324 + 1324 + 529 == sum(map(len, parts))
    assert sorted(got) == sorted(m for part in parts for m in part)


def many_types(tmp_path, n=60):
    """A ROS1 bag of many message types: strings, nested sequences, big arrays, an empty message,
    a latched topic, and one message whose nesting is too deep to convert as a batch."""
    ros1, _ = stores()
    T = ros1.types
    msgs = []
    for k in range(n):
        ns = T0 + k * 20_000_000
        img = T["sensor_msgs/msg/Image"](header=header(T, ns, "cam", k), height=4, width=5 + k % 3, encoding="rgb8",
                                         is_bigendian=0, step=3 * (5 + k % 3),
                                         data=np.arange(4 * 3 * (5 + k % 3), dtype=np.uint8))
        status = [T["diagnostic_msgs/msg/DiagnosticStatus"](
            level=1, name=f"dev{j}", message="ok" * j, hardware_id="hw",
            values=[T["diagnostic_msgs/msg/KeyValue"](key=f"k{i}", value=str(i * k)) for i in range(j)])
            for j in range(k % 4)]
        diag = T["diagnostic_msgs/msg/DiagnosticArray"](header=header(T, ns, "", k), status=status)
        points = [T["geometry_msgs/msg/Point"](x=float(i), y=2.0, z=-1.0) for i in range(k % 5)]
        marker = T["visualization_msgs/msg/Marker"](
            header=header(T, ns, "map", k), ns="m", id=k, type=4, action=0, pose=pose(T, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0]),
            scale=T["geometry_msgs/msg/Vector3"](x=1.0, y=1.0, z=1.0),
            color=T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=1, nanosec=5), frame_locked=bool(k % 2), points=points,
            colors=[], text="", mesh_resource="", mesh_use_embedded_materials=False)
        msgs += [("/camera/image", "sensor_msgs/msg/Image", ns, img),
                 ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", ns + 1, diag),
                 ("/marker", "visualization_msgs/msg/Marker", ns + 2, marker),
                 ("/chatter", "std_msgs/msg/String", ns + 3, T["std_msgs/msg/String"](data="é" * (k % 3))),
                 ("/heartbeat", "std_msgs/msg/Empty", ns + 4, T["std_msgs/msg/Empty"]())]
    big = T["visualization_msgs/msg/MarkerArray"](markers=[msgs[2][3]] * 3000)  # too deep for one batch walk
    msgs.append(("/markers", "visualization_msgs/msg/MarkerArray", T0 + n * 20_000_000, big))
    msgs.append(("/map_meta", "std_msgs/msg/String", T0, T["std_msgs/msg/String"](data="latched")))
    return write_messages(tmp_path / "many.bag", ros1, msgs, latched=("/map_meta",))


def test_many_message_types_round_trip_field_for_field(tmp_path):
    src = many_types(tmp_path)
    mcap, db3, back = tmp_path / "many.mcap", tmp_path / "many.db3", tmp_path / "back.bag"
    convert(src, mcap)
    convert(src, db3)
    convert(mcap, back)
    for out in (mcap, db3, back):
        assert_same_fields(src, out)
    assert_same_bytes(mcap, db3)
    latch = {t: v.connections[0].ext for t, v in recorded(back).items()}
    assert latch["/map_meta"].latching == 1 and latch["/chatter"].latching == 0  # latching -> durability -> latching


def test_add_signals_writes_mrrtools_topics_beside_the_recorded_ones(jackal, tmp_path):
    out = tmp_path / "with.mcap"
    said = convert(jackal, out, "--add-signals", "--topic", f"base={JACKAL_ODOM}")
    assert "added /odom, /mrrtool/meta" in said
    got = recorded(out)
    assert sorted(got) == sorted(["/imu/data", JACKAL_ODOM, "/odom", "/mrrtool/meta"])
    recorded_only = tmp_path / "plain.mcap"
    convert(jackal, recorded_only)
    for topic in ("/imu/data", JACKAL_ODOM):  # the recorded topics exactly as without --add-signals
        assert got[topic].messages == recorded(recorded_only)[topic].messages
    # mrrtool's own base on /odom reads back without --topic, as read from the recorded topic
    np.testing.assert_array_equal(read_log(out).base, read_log(jackal, topics={"base": JACKAL_ODOM}).base)


def test_add_signals_refuses_a_topic_name_a_recorded_topic_holds(tmp_path):
    ros1, _ = stores()
    T = ros1.types
    msgs = []
    for k in range(50):
        ns = T0 + k * 20_000_000
        msgs.append(("/odom", "nav_msgs/msg/Odometry", ns, odometry(T, ns, [k * 0.1, 0.0, 0.0], [0, 0, 0, 1], seq=k)))
        msgs.append(("/gps/odom", "nav_msgs/msg/Odometry", ns, odometry(T, ns, [k * 0.2, 1.0, 0.0], [0, 0, 0, 1], seq=k)))
    src = write_messages(tmp_path / "two.bag", ros1, msgs)
    out = tmp_path / "out.mcap"
    res = run(src, out, "--add-signals", "--topic", "base=/gps/odom")
    assert res.exit_code == 2, res.output
    assert res.stderr.count("\n") == 1 and "/odom is a recorded topic" in res.stderr and "Traceback" not in res.output
    assert not out.exists() and not list(tmp_path.glob(".out*"))
    # the base read from /odom itself is there already: nothing to refuse, /odom stays as recorded
    said = convert(src, out, "--add-signals")
    assert "/odom already holds base" in said
    assert sorted(recorded(out)) == ["/gps/odom", "/mrrtool/meta", "/odom"]
    assert decoded(out)["/odom"] == decoded(src)["/odom"]


def test_add_signals_and_only_signals(jackal, tmp_path):
    res = run(jackal, tmp_path / "x.mcap", "--add-signals", "--only-signals")
    assert res.exit_code == 2 and "exclude each other" in res.stderr
    res = run(jackal, tmp_path / "x.csv", "--add-signals")
    assert res.exit_code == 2 and "--add-signals adds topics to a ROS output" in res.stderr
    out = tmp_path / "only.mcap"
    said = convert(jackal, out, "--only-signals", "--topic", f"base={JACKAL_ODOM}")
    assert sorted(recorded(out)) == ["/mrrtool/meta", "/odom"]
    assert f"not in the output: /imu/data (sensor_msgs/msg/Imu, 3061 messages); in part: {JACKAL_ODOM}" in said


def test_csv_output_names_what_it_cannot_hold_in_one_line(jackal, tmp_path):
    said = convert(jackal, tmp_path / "run.csv", "--topic", f"base={JACKAL_ODOM}")
    notes = [line for line in said.splitlines() if "not in the CSV" in line]
    assert notes == [f"mrrtool: note: {jackal}: not in the CSV: /imu/data (sensor_msgs/msg/Imu, 3061 messages); in part: "
                     f"{JACKAL_ODOM} (nav_msgs/msg/Odometry: x, y and yaw of the pose only)"]
    res = run(jackal, "-", "--topic", f"base={JACKAL_ODOM}")  # stdout: the same note on stderr
    assert res.exit_code == 0 and res.stdout.startswith("time,base/x")
    assert sum("not in the CSV" in line for line in res.stderr.splitlines()) == 1


def test_a_bag_on_stdin_is_copied_whole(jackal, tmp_path):
    out = tmp_path / "piped.mcap"
    convert("-", out, input=jackal.read_bytes())
    assert_same_fields(jackal, out)


def test_damaged_input_is_one_line_exit_3_and_no_output(jackal, tmp_path):
    broken = tmp_path / "broken.bag"
    data = bytearray(jackal.read_bytes())
    data[len(data) // 2: len(data) // 2 + 4096] = bytes(4096)  # zeros in the middle of a chunk
    broken.write_bytes(bytes(data))
    before = sha(broken)
    for ext in ("mcap", "bag", "db3"):
        out = tmp_path / f"out.{ext}"
        res = run(broken, out)
        assert res.exit_code == 3, res.output
        assert res.stderr.count("\n") == 1 and str(broken) in res.stderr and "Traceback" not in res.output
        assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]
    assert sha(broken) == before


def test_a_type_that_cannot_be_reserialized_is_refused_naming_the_topic(external, tmp_path):
    src = external / "ros2-rosbag2" / "service_events_mcap"
    out = tmp_path / "events.bag"
    res = run(src, out)
    assert res.exit_code == 3 and res.stderr.count("\n") == 1
    assert "_service_event (test_msgs/srv/BasicTypes_Event) cannot be re-serialized for a ROS1 bag" in res.stderr
    assert not out.exists()
    convert(src, tmp_path / "events.mcap")  # in its own serialization it is copied as it is


@pytest.mark.parametrize("ext, compression", [("bag", "lz4"), ("bag", "bz2"), ("mcap", "zstd"), ("mcap", "none"),
                                              ("bag", "none")])
def test_bulk_copies_are_byte_identical_to_rosbags_per_message_writes(jackal, tmp_path, monkeypatch, ext, compression):
    """The chunk-level bulk writer (also with chunk compression) writes what rosbags' own
    ``writer.write`` would, byte for byte (several chunks: the 534 kB bag, plus added signals)."""
    from mrrtool.io import writers

    fast, slow = tmp_path / f"fast.{ext}", tmp_path / f"slow.{ext}"
    args = ("--compression", compression, "--add-signals", "--topic", f"base={JACKAL_ODOM}")
    convert(jackal, fast, *args)
    monkeypatch.setattr(writers, "BULK_WRITE", False)
    convert(jackal, slow, *args)
    assert fast.read_bytes() == slow.read_bytes()
    assert {t: len(v.messages) for t, v in recorded(fast).items()}["/odom"] == 3060


def test_the_seq_note_is_said_once_and_only_going_to_ros2(jackal, tmp_path):
    said = convert(jackal, tmp_path / "a.mcap")
    assert [line for line in said.splitlines() if "no seq" in line] == [
        f"mrrtool: note: {jackal}: ROS2 headers have no seq field: the header seq of /imu/data, {JACKAL_ODOM} is not "
        "kept (a ROS1 bag made from the output has seq 0)"]
    assert "no seq" not in convert(tmp_path / "a.mcap", tmp_path / "b.bag")
    assert "no seq" not in convert(jackal, tmp_path / "c.bag")


def test_plain_helper_compares_fields_not_seq():
    ros1, _ = stores()
    T = ros1.types
    a, b = header(T, 5, "x", 1), header(T, 5, "x", 2)
    assert plain(a) == plain(b) and plain(a, keep_seq=True) != plain(b, keep_seq=True)


@pytest.mark.parametrize("index", ["full", "no message indexes"])
def test_mcap_files_of_other_writers_are_copied_whole(tmp_path, index):
    """An MCAP written by the mcap library (lz4 chunks, publish times of their own) with or
    without message indexes: without them the chunk path cannot locate the messages and the
    copy starts again through the stream reader."""
    from mcap.writer import CompressionType, IndexType
    from mcap.writer import Writer as McapWriter

    _, ros2 = stores()
    T = ros2.types
    js = "sensor_msgs/msg/JointState"
    src = tmp_path / "other.mcap"
    with open(src, "wb") as fh:
        mw = McapWriter(fh, chunk_size=4000, compression=CompressionType.LZ4,
                        index_types=IndexType.ALL if index == "full" else IndexType.CHUNK)
        mw.start(profile="ros2", library="test")
        sid = mw.register_schema(name=js, encoding="ros2msg", data=ros2.generate_msgdef(js, ros_version=2)[0].encode())
        cid = mw.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
        for k in range(700):
            ns = T0 + k * 1_000_000
            msg = T[js](header=header(T, ns, "", None), name=["a", "b"], position=np.array([k, -k], float),
                        velocity=np.zeros(0), effort=np.zeros(0))
            mw.add_message(cid, log_time=ns, publish_time=ns - 1000, data=bytes(ros2.serialize_cdr(msg, js)))
        mw.finish()
    out, bag = tmp_path / "copy.mcap", tmp_path / "copy.bag"
    said = convert(src, out)
    assert "700 MCAP message(s) whose publish time differs from their log time" in said
    convert(src, bag)
    got = recorded(out)["/joint_states"].messages
    assert len(got) == 700 and [t for t, _ in got] == [T0 + k * 1_000_000 for k in range(700)]
    if index == "full":
        assert_same_bytes(src, out)
    assert_same_fields(out, bag)


def test_connections_of_one_topic_with_other_caller_ids(tmp_path):
    """Two publishers on one topic: two ROS1 connections, kept in a bag; one ROS2 connection
    (ROS2 has no caller id, said once)."""
    from rosbags.rosbag1 import Writer

    ros1, _ = stores()
    T = ros1.types
    src = tmp_path / "two.bag"
    with Writer(src) as w:
        a = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ros1, callerid="/talker_a")
        b = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ros1, callerid="/talker_b")
        for k in range(20):
            msg = T["std_msgs/msg/String"](data=f"m{k}")
            w.write(a if k % 2 else b, T0 + k, bytes(ros1.serialize_ros1(msg, "std_msgs/msg/String")))
    bag, mcap = tmp_path / "copy.bag", tmp_path / "copy.mcap"
    convert(src, bag)
    assert sorted(c.ext.callerid for c in recorded(bag)["/chatter"].connections) == ["/talker_a", "/talker_b"]
    assert_same_bytes(src, bag)
    said = convert(src, mcap)
    assert "the caller ids of 2 ROS1 connection(s) are not kept" in said
    assert len(recorded(mcap)["/chatter"].connections) == 1
    assert_same_fields(src, mcap)


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB file system (a real ENOSPC)."""
    import subprocess

    folder = tmp_path / "tiny"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield folder
    subprocess.run(["umount", "--lazy", str(folder)], check=True)


@pytest.mark.parametrize("ext", ["bag", "mcap", "db3"])
def test_disk_full_while_copying_is_exit_74_and_leaves_nothing(jackal, tiny_fs, ext):
    target = tiny_fs / f"run.{ext}"
    res = run(jackal, target)
    assert res.exit_code == 74, res.output
    assert res.stderr.count("\n") == 1 and f"cannot write {target}" in res.stderr
    assert list(tiny_fs.iterdir()) == []


def test_mrrtools_own_logs_survive_a_chain_of_conversions(full_log, tmp_path):
    """Every signal, truth and recorded metadata through CSV -> .bag -> .mcap -> .db3 -> .bag -> CSV."""
    from log_asserts import assert_same_log

    from mrrtool import write_log

    path = write_log(full_log, tmp_path / "a.csv")
    for name in ("b.bag", "c.mcap", "d.db3", "e.bag", "f.csv"):
        convert(path, tmp_path / name)
        path = tmp_path / name
        assert_same_log(read_log(tmp_path / "a.csv"), read_log(path))
