"""The MCAP chunk path and the column-wise JointState decode read exactly, by the faster means.

The structural bytes of a layout are compared 8 at a time (``codec._matching``): a message that
differs from its group's first message in any one of them must leave the group, and one that
differs only in its stamp or values must stay. The values are read through unaligned views of
the batch, evenly spaced or not. Integers are read at any byte (``u16_at`` .. ``u64_at``). A zstd
chunk of one frame is inflated in one call; a chunk of two frames, or of a frame that does not
record its size, is read whole through ``container.inflate`` as before.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
import zstandard
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from mrrtool import BadInput, read_log
from mrrtool.io import codec, mcap_chunks

T0 = 1_700_000_000 * 10**9
COMPRESS = zstandard.compress  # the real one, whatever a test writes its chunks with
NAMES = ("shoulder", "elbow", "wrist")


def messages(encoding: str, n: int = 4) -> tuple[np.ndarray, codec.Layout]:
    """``n`` same-layout JointStates (``(n, L)`` uint8) and their layout."""
    stamps = T0 + np.arange(n, dtype=np.int64) * 1_000_037
    values = np.arange(n * 3, dtype=float).reshape(n, 3) * 0.25 + 0.125
    rows, _ = codec.encode_joint_states(stamps, NAMES, {"position": values, "velocity": -values, "effort": None},
                                        encoding, frame_id="base")
    layout = (codec.layout_cdr if encoding == "cdr" else codec.layout_ros1)(rows[0].tobytes())
    assert layout is not None
    return rows, layout


def batch_of(rows: np.ndarray, gaps: bool = False) -> codec.RawBatch:
    """The messages of ``rows`` in one buffer, back to back or with 1..n odd gaps between them."""
    datas = [r.tobytes() for r in rows]
    if not gaps:
        return codec.RawBatch.from_messages(datas, np.arange(len(datas)))
    buf, offsets = b"", []
    for i, d in enumerate(datas):
        buf += b"\xa5" * (2 * i + 1)
        offsets.append(len(buf))
        buf += d
    lengths = np.array([len(d) for d in datas], dtype=np.int64)
    return codec.RawBatch(np.frombuffer(buf, dtype=np.uint8), np.array(offsets, dtype=np.int64), lengths,
                          np.arange(len(datas), dtype=np.int64))


def template_group(rows: np.ndarray, gaps: bool, encoding: str) -> list[int]:
    """The rows decoded with the first message's layout."""
    groups = codec.decode_joint_states(batch_of(rows, gaps), encoding, None, views=True)
    return sorted(groups[0].index.tolist()) if groups else []


@pytest.mark.parametrize("gaps", [False, True], ids=["evenly-spaced", "uneven"])
@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_a_message_differing_in_any_one_structural_byte_leaves_the_group(encoding, gaps):
    rows, layout = messages(encoding)
    structural = {k for a, b in layout.structural() for k in range(a, b)}
    assert len(structural) > 40
    for k in range(layout.length):
        changed = rows.copy()
        changed[2, k] ^= 0x10
        expected = [0, 1, 3] if k in structural else [0, 1, 2, 3]
        assert template_group(changed, gaps, encoding) == expected, f"byte {k}"


@pytest.mark.parametrize("gaps", [False, True], ids=["evenly-spaced", "uneven"])
@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_values_and_stamps_read_through_views_equal_the_encoded_ones(encoding, gaps):
    rows, _ = messages(encoding, n=7)
    for views in (True, False):
        (group,) = codec.decode_joint_states(batch_of(rows, gaps), encoding, None, views=views)
        values = np.arange(21, dtype=float).reshape(7, 3) * 0.25 + 0.125
        assert group.names == NAMES and set(group.values) == {"position", "velocity"}
        assert np.array_equal(group.values["position"], values) and np.array_equal(group.values["velocity"], -values)
        assert np.array_equal(group.stamp_ns, T0 + np.arange(7) * 1_000_037)
        if not views:  # arrays of their own: writable, not tied to the batch's buffer
            assert group.values["position"].flags.writeable and group.values["position"].flags.c_contiguous


def test_structural_words_cover_every_span_byte_and_no_other():
    for spans in ([(0, 4), (12, 76), (124, 132)], [(0, 1), (3, 10), (10, 13), (20, 27)], [(5, 6)], [(0, 17)]):
        covered = set()
        for at, dtype in codec._words(spans):
            size = np.dtype(dtype).itemsize
            piece = set(range(at, at + size))
            assert any(piece <= set(range(a, b)) for a, b in spans), (spans, at, dtype)
            covered |= piece
        assert covered == {k for a, b in spans for k in range(a, b)}


@pytest.mark.parametrize(("read", "fmt"), [(codec.u16_at, "<H"), (codec.u32_at, "<I"), (codec.u64_at, "<q")])
def test_integers_at_any_byte_equal_struct_and_past_the_end_raise(read, fmt):
    raw = bytes(np.random.default_rng(1).integers(0, 256, 101, dtype=np.uint8))
    buf = np.frombuffer(raw, dtype=np.uint8)
    size = struct.calcsize(fmt)
    at = np.arange(0, buf.size - size + 1)
    assert read(buf, at).tolist() == [struct.unpack_from(fmt, raw, int(p))[0] for p in at]
    assert read(buf[1:], np.array([3])).tolist() == [struct.unpack_from(fmt, raw, 4)[0]]  # not at an aligned start
    with pytest.raises(IndexError):
        read(buf, np.array([buf.size - size + 1]))


def write_mcap(path, compress, monkeypatch) -> list[float]:
    """A ROS2 MCAP of 300 JointStates in zstd chunks whose compressed data ``compress`` makes
    (the mcap package's writer, its compressor swapped)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    js = "sensor_msgs/msg/JointState"
    positions = [0.001 * i for i in range(300)]
    monkeypatch.setattr(zstandard, "compress", compress)
    try:
        with open(path, "wb") as fh:
            mw = McapWriter(fh, compression=CompressionType.ZSTD, chunk_size=4096)
            mw.start(profile="ros2", library="test")
            sid = mw.register_schema(name=js, encoding="ros2msg", data=store.generate_msgdef(js, ros_version=2)[0].encode())
            cid = mw.register_channel(topic="/joint_states", message_encoding="cdr", schema_id=sid)
            msg = store.types[js]
            hdr, tm = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
            for i, p in enumerate(positions):
                t = T0 + i * 10**6
                m = msg(hdr(tm(t // 10**9, t % 10**9), "base"), ["a"], np.array([p]), np.array([]), np.array([]))
                mw.add_message(cid, log_time=t, publish_time=t, data=bytes(store.serialize_cdr(m, js)))
            mw.finish()
    finally:
        monkeypatch.undo()
    return positions


def two_frames(data: bytes) -> bytes:
    half = len(data) // 2
    return COMPRESS(data[:half]) + COMPRESS(data[half:])


def no_recorded_size(data: bytes) -> bytes:
    return zstandard.ZstdCompressor(write_content_size=False).compress(data)


@pytest.mark.parametrize("compress", [COMPRESS, two_frames, no_recorded_size],
                         ids=["one-frame", "two-frames", "no-recorded-size"])
def test_zstd_chunks_of_one_frame_several_or_without_a_size_read_whole(tmp_path, compress, monkeypatch):
    path = tmp_path / "z.mcap"
    positions = write_mcap(path, compress, monkeypatch)
    with open(path, "rb") as fh:
        summary = mcap_chunks.read_summary(fh)
        assert len(summary.chunk_indexes) > 3
        first = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[0]
        fh.seek(first.chunk_start_offset)
        chunk = fh.read(first.chunk_length)
    clen = struct.unpack_from("<I", chunk, 37)[0]
    records = struct.unpack_from("<Q", chunk, 41 + clen)[0]
    data = memoryview(chunk)[49 + clen : 49 + clen + records]
    # only a single frame recording the chunk's size is inflated in one call
    assert (mcap_chunks._one_frame(data, first.uncompressed_size) is not None) == (compress is COMPRESS)
    log = read_log(path)
    assert log.q[:, 0].tolist() == positions


def test_a_zstd_chunk_whose_frame_records_another_size_is_refused_naming_the_chunk(tmp_path, monkeypatch):
    def shorter(data: bytes) -> bytes:  # a valid frame of fewer bytes than the chunk declares
        return COMPRESS(data[:-7])

    path = tmp_path / "short.mcap"
    write_mcap(path, shorter, monkeypatch)
    with pytest.raises(BadInput, match=r"short\.mcap.*chunk at byte \d+: zstd data inflates to \d+ bytes, not its declared"):
        read_log(path)
