"""convert between ROS formats copies every recorded topic, compresses, and says what it left out
(a real multi-topic bag: Jackal odometry + IMU). More in test_convert_lossless.py."""

import numpy as np
import pytest
from click.testing import CliRunner
from log_asserts import assert_same_log
from rosbags.highlevel import AnyReader

from mrrtool import read_log
from mrrtool.cli import cli
from mrrtool.io.tum import read_tum

ODOM = "/jackal_velocity_controller/odom"


def messages(path, topic):
    """(log time, raw bytes) of every message on ``topic``."""
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, bytes(data)) for _, t, data in reader.messages(connections=conns)]


def topic_counts(path):
    with AnyReader([path]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def convert(*args):
    res = CliRunner().invoke(cli, ["convert", *map(str, args)])
    assert res.exit_code == 0, res.output
    return res.stderr


@pytest.fixture()
def jackal(external):
    return external / "cra-ros-pkg-robot_localization" / "test2.bag"


def test_bag_to_mcap_and_back_keeps_every_topic(jackal, tmp_path):
    mcap, back = tmp_path / "run.mcap", tmp_path / "back.bag"
    said = convert(jackal, mcap)
    assert "renamed" not in said and "every recorded topic (2)" in said and "zstd chunks" in said
    convert(mcap, back)
    original = messages(jackal, "/imu/data")
    assert topic_counts(mcap) == {"/imu/data": 3061, ODOM: 3060}
    assert topic_counts(back) == topic_counts(mcap)
    returned = messages(back, "/imu/data")
    assert [t for t, _ in returned] == [t for t, _ in original]
    assert sum(len(b) for _, b in returned) == sum(len(b) for _, b in original)
    # ROS2 headers have no seq: it comes back as 0, every other byte is the original's
    assert all(b[4:] == a[4:] and b[:4] == bytes(4) for (_, a), (_, b) in zip(original, returned))
    # the signal read from the odometry is the same through both files
    first = read_log(jackal, topics={"base": ODOM})
    np.testing.assert_array_equal(read_log(back, topics={"base": ODOM}).base, first.base)


@pytest.mark.parametrize("ext, compression", [("bag", "lz4"), ("bag", "bz2"), ("bag", "none")])
def test_same_format_copy_is_byte_exact(jackal, tmp_path, ext, compression):
    out = tmp_path / f"copy.{ext}"
    convert(jackal, out, "--compression", compression)
    assert messages(out, "/imu/data") == messages(jackal, "/imu/data")
    assert messages(out, ODOM) == messages(jackal, ODOM)


def test_compressed_output_is_not_larger_than_the_input(jackal, tmp_path):
    """The input has bz2 chunks: a bz2 copy is its size, zstd MCAP about it, lz4 within 25 %;
    uncompressed chunks are 6.6x."""
    sizes = {}
    for name, compression in (("a.mcap", "auto"), ("a.bag", "auto"), ("b.bag", "bz2"), ("raw.mcap", "none")):
        convert(jackal, tmp_path / name, "--compression", compression)
        sizes[name] = (tmp_path / name).stat().st_size / jackal.stat().st_size
    assert sizes["a.mcap"] < 1.1 and sizes["a.bag"] < 1.25 and sizes["b.bag"] < 1.01
    assert sizes["a.mcap"] < sizes["raw.mcap"] / 5


def test_only_signals_drops_and_says_so(jackal, tmp_path):
    out = tmp_path / "odom.mcap"
    said = convert(jackal, out, "--topic", f"base={ODOM}", "--only-signals")
    assert "not in the output: /imu/data (sensor_msgs/msg/Imu, 3061 messages)" in said
    assert "joints , signals" not in said and "no joints, signals base" in said
    assert topic_counts(out) == {"/odom": 3060, "/mrrtool/meta": 1}


def test_ros2_copy_between_mcap_and_db3_is_byte_exact(jackal, tmp_path):
    mcap, db3, again = tmp_path / "a.mcap", tmp_path / "a.db3", tmp_path / "b.mcap"
    convert(jackal, mcap)
    convert(mcap, db3)
    convert(db3, again)
    for topic in ("/imu/data", ODOM):
        assert messages(db3, topic) == messages(mcap, topic) == messages(again, topic)
    assert topic_counts(db3) == topic_counts(again) == topic_counts(mcap)


def test_mcap_with_zstd_chunks_reads_back_exactly(tmp_path):
    src = "mrrtool/samples/formats/fault-free-excerpt.mcap"
    out = tmp_path / "z.mcap"
    convert(src, out)
    assert b"zstd" in out.read_bytes()
    assert_same_log(read_log(src), read_log(out))


def test_compression_the_writer_lacks_is_a_usage_error(jackal, tmp_path):
    res = CliRunner().invoke(cli, ["convert", str(jackal), str(tmp_path / "x.db3"), "--compression", "zstd"])
    assert res.exit_code == 2 and "--compression zstd is not available for ros2-db3" in res.output
    assert not (tmp_path / "x.db3").exists()


def test_base_pose_to_tum(jackal, tmp_path):
    out = tmp_path / "base.tum"
    convert(jackal, out, "--topic", f"base={ODOM}")
    traj = read_tum(out)
    log = read_log(jackal, topics={"base": ODOM})
    assert traj.t0_ns == log.t0_ns
    np.testing.assert_array_equal(traj.xyz[:, 0], log.base[:, 0])
    np.testing.assert_allclose(traj.yaw, log.base[:, 2], atol=1e-12)
    assert all(len(line.split(" ")) == 8 for line in out.read_text().splitlines())
