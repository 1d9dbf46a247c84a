"""The chunk-level bulk writer with variable-length messages (``rosbags_internals.BulkWriter.
write_messages``, what ``convert`` copies through): byte-identical to rosbags' own per-message
``writer.write``, for ROS1 bags and MCAP files, uncompressed or with chunk compression, whatever
the message sizes (chunk breaks included)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore

from mrrtool.io.rosbags_internals import bulk_writer, store_crcs

ROS1, ROS2 = get_typestore(Stores.ROS1_NOETIC), get_typestore(Stores.ROS2_HUMBLE)
TYPES = ["std_msgs/msg/String", "sensor_msgs/msg/Image", "std_msgs/msg/UInt8MultiArray"]


@st.composite
def message_sets(draw):
    n = draw(st.integers(1, 60))
    sizes = draw(st.lists(st.one_of(st.integers(0, 300), st.integers(100_000, 420_000)), min_size=n, max_size=n))
    which = draw(st.lists(st.integers(0, len(TYPES) - 1), min_size=n, max_size=n))
    steps = draw(st.lists(st.integers(0, 10**9), min_size=n, max_size=n))  # repeated stamps too
    return np.array(sizes, dtype=np.int64), np.array(which, dtype=np.int64), 10**18 + np.cumsum(steps)


def _write(path, kind, compression, sizes, which, ts, bulk):
    rng = np.random.default_rng(int(sizes.sum()) % 1000)
    buf = rng.integers(0, 256, size=int(sizes.sum()), dtype=np.uint8)
    off = np.zeros(sizes.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=off[1:])
    if kind == "bag":
        writer = Ros1Writer(path)
        if compression != "none":
            writer.set_compression(Ros1Writer.CompressionFormat[compression.upper()])
    else:
        writer = Ros2Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == "zstd":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        if kind != "bag":
            store_crcs(writer)
        conns = [writer.add_connection(f"/t{k}", t, typestore=ROS1 if kind == "bag" else ROS2) for k, t in enumerate(TYPES)]
        if bulk:
            b = bulk_writer(writer)
            assert b is not None
            b.write_messages(conns, ts, which, buf, off, sizes)
        else:
            for t, k, a, n in zip(ts.tolist(), which.tolist(), off.tolist(), sizes.tolist()):
                writer.write(conns[k], t, buf[a:a + n].tobytes())
    return path.read_bytes() if kind == "bag" else next(path.glob("*.mcap")).read_bytes()


@pytest.mark.parametrize("kind, compression", [("bag", "none"), ("bag", "lz4"), ("mcap", "none"), ("mcap", "zstd")])
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=message_sets())
def test_variable_length_bulk_writes_equal_rosbags_per_message_writes(tmp_path_factory, kind, compression, case):
    sizes, which, ts = case
    name = "x.bag" if kind == "bag" else "x"  # one name: an MCAP file records its bag's name
    fast = _write(tmp_path_factory.mktemp("fast") / name, kind, compression, sizes, which, ts, bulk=True)
    slow = _write(tmp_path_factory.mktemp("slow") / name, kind, compression, sizes, which, ts, bulk=False)
    assert fast == slow
