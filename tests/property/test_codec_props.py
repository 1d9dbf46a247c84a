"""JointState codec (``mrrtool.io.codec``) against rosbags' serializers, on generated messages.

Joint counts 0-12, names of any unicode (or plain ASCII), each of position/velocity/effort
empty or full length, float64 values as arbitrary bit patterns (subnormals, ±0, huge, NaN with
any payload), random stamps; compared bit for bit (NaN-aware: the uint64 patterns).
"""

import struct

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from property.budget import examples
from rosbags.typesys import Stores, get_typestore

from mrrtool import BadInput, JointLog, read_log, write_log
from mrrtool.io import codec

STORES = {"cdr": get_typestore(Stores.ROS2_HUMBLE), "ros1": get_typestore(Stores.ROS1_NOETIC)}
JS = "sensor_msgs/msg/JointState"
HEADER_SEC = {"cdr": (-(2**31), 2**31), "ros1": (0, 2**32)}  # header.stamp.sec on the wire: int32 / uint32
# where rosbags serializes it too (its ROS1 Time is an int32 as well)
SEC_RANGE = {"cdr": HEADER_SEC["cdr"], "ros1": (0, 2**31)}
ENCODINGS = pytest.mark.parametrize("encoding", ["cdr", "ros1"])

texts = st.one_of(st.text(st.characters(codec="ascii"), max_size=24),
                  st.text(st.characters(exclude_categories=("Cs",)), max_size=24))  # UTF-8 encodable
bits = st.one_of(st.integers(0, 2**64 - 1),
                 st.floats(width=64).map(lambda f: struct.unpack("<Q", struct.pack("<d", f))[0]))


def stamps(encoding):
    lo, hi = SEC_RANGE[encoding]
    return st.integers(lo * 10**9, hi * 10**9 - 1)


@st.composite
def layouts(draw, encoding, max_messages=4):
    """``(stamps (n,), names, {field: (n, K) float64 or None}, frame_id)``: n same-layout messages."""
    k = draw(st.integers(0, 12))
    names = tuple(draw(st.lists(texts, min_size=k, max_size=k)))
    n = draw(st.integers(1, max_messages))
    t = np.array(draw(st.lists(stamps(encoding), min_size=n, max_size=n)), dtype=np.int64)
    arrays = {}
    for f in codec.FIELDS:
        if draw(st.booleans()):
            raw = draw(st.lists(bits, min_size=n * k, max_size=n * k))
            arrays[f] = np.array(raw, dtype=np.uint64).view(np.float64).reshape(n, k)
        else:
            arrays[f] = None
    return t, names, arrays, draw(texts)


def rosbags_message(encoding, stamp_ns, names, values, frame_id, seq=0):
    """The rosbags JointState with these fields (``values[field]`` a (K,) array or None)."""
    T = STORES[encoding].types
    sec, nsec = divmod(int(stamp_ns), 10**9)
    header = T["std_msgs/msg/Header"](**({"seq": seq} if encoding == "ros1" else {}),
                                      stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                                      frame_id=frame_id)
    arrays = {f: np.zeros(0) if values[f] is None else values[f] for f in codec.FIELDS}
    return T[JS](header=header, name=list(names), **arrays)


def serialize(encoding, msg) -> bytes:
    store = STORES[encoding]
    return bytes(store.serialize_cdr(msg, JS) if encoding == "cdr" else store.serialize_ros1(msg, JS))


def deserialize(encoding, raw: bytes):
    store = STORES[encoding]
    return store.deserialize_cdr(raw, JS) if encoding == "cdr" else store.deserialize_ros1(raw, JS)


def bits_of(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.uint64)


def decoded_rows(groups):
    """``{message index: (stamp_ns, names, {field: uint64 bits})}`` from decoded groups."""
    rows = {}
    for g in groups:
        for r, i in enumerate(g.index.tolist()):
            assert i not in rows, f"message {i} decoded twice"
            rows[i] = (int(g.stamp_ns[r]), g.names, {f: bits_of(v[r]) for f, v in g.values.items()})
    return rows


def expected_row(msg):
    """What the decoder must give for a rosbags-deserialized message: the fields it carries in full."""
    names = tuple(msg.name)
    carried = {f: bits_of(getattr(msg, f)) for f in codec.FIELDS if len(getattr(msg, f)) and len(names)}
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, names, carried


def assert_rows_equal(got, want):
    assert got[0] == want[0] and got[1] == want[1]
    assert sorted(got[2]) == sorted(want[2])
    for f in want[2]:
        np.testing.assert_array_equal(got[2][f], want[2][f])


@ENCODINGS
@examples(60)
@given(data=st.data())
def test_encoder_bytes_equal_rosbags_serializer(encoding, data):
    t, names, arrays, frame_id = data.draw(layouts(encoding))
    block, length = codec.encode_joint_states(t, names, arrays, encoding, frame_id)
    assert block.shape == (t.size, length)
    for i in range(t.size):
        row = {f: None if a is None else a[i] for f, a in arrays.items()}
        assert block[i].tobytes() == serialize(encoding, rosbags_message(encoding, t[i], names, row, frame_id))


@ENCODINGS
@examples(60)
@given(data=st.data())
def test_columnar_decoder_equals_rosbags_deserializer(encoding, data):
    """Messages of 1-3 layouts, interleaved, serialized by rosbags: the columnar decoder gives
    for every message what rosbags' deserializer gives (ROS1: random ``seq`` too)."""
    msgs = []
    for _ in range(data.draw(st.integers(1, 3))):
        t, names, arrays, frame_id = data.draw(layouts(encoding))
        for i in range(t.size):
            row = {f: None if a is None else a[i] for f, a in arrays.items()}
            seq = data.draw(st.integers(0, 2**32 - 1))
            msgs.append(rosbags_message(encoding, t[i], names, row, frame_id, seq))
    msgs = data.draw(st.permutations(msgs))
    raws = [serialize(encoding, m) for m in msgs]
    report = codec.DecodeReport()
    batch = codec.RawBatch.from_messages(raws, list(range(len(raws))))
    groups = codec.decode_joint_states(batch, encoding, lambda raw: deserialize(encoding, raw), report)
    rows = decoded_rows(groups)
    assert sorted(rows) == list(range(len(raws))) and report.undecodable == 0
    for i, raw in enumerate(raws):
        assert_rows_equal(rows[i], expected_row(deserialize(encoding, raw)))


@ENCODINGS
@examples(60)
@given(data=st.data())
def test_encode_decode_round_trip_is_bit_exact(encoding, data):
    """Our encoder's messages decode column-wise (no per-message fallback) to the same bits."""
    t, names, arrays, frame_id = data.draw(layouts(encoding, max_messages=8))
    block, length = codec.encode_joint_states(t, names, arrays, encoding, frame_id)
    batch = codec.RawBatch(block.reshape(-1), np.arange(t.size, dtype=np.int64) * length,
                           np.full(t.size, length, dtype=np.int64), t)
    report = codec.DecodeReport()
    rows = decoded_rows(codec.decode_joint_states(batch, encoding, None, report))
    assert report.per_message == 0 and report.undecodable == 0 and sorted(rows) == list(range(t.size))
    for i in range(t.size):
        carried = {f: bits_of(a[i]) for f, a in arrays.items() if a is not None and names}
        assert_rows_equal(rows[i], (int(t[i]), names, carried))


@ENCODINGS
@examples(20)
@given(data=st.data())
def test_encoder_refuses_stamps_its_header_cannot_hold(encoding, data):
    lo, hi = HEADER_SEC[encoding]
    stamp = data.draw(st.one_of(st.integers(hi * 10**9, 2**63 - 1), st.integers(-(2**63), lo * 10**9 - 1)))
    with pytest.raises((ValueError, BadInput)):
        codec.encode_joint_states(np.array([stamp]), ("j1",), {"position": np.zeros((1, 1))}, encoding)


@pytest.mark.parametrize("ext", ["mcap", "bag"])
@examples(10)
@given(t0_ns=st.integers(0, 2**63 - 10**9))
@example(t0_ns=2**32 * 10**9)  # 2106-02-07: past both the int32 and the uint32 second
def test_written_bag_times_read_back_or_are_refused(tmp_path_factory, ext, t0_ns):
    """A log whose absolute times ``write_log`` accepts reads back on the same times."""
    t = np.arange(4) * 0.25
    log = JointLog(t=t, joint_names=("j1",), q=np.zeros((4, 1)), t0_ns=t0_ns)
    path = tmp_path_factory.mktemp("bag") / f"log.{ext}"
    try:
        write_log(log, path)
    except BadInput:
        return
    back = read_log(path)
    assert back.t0_ns == t0_ns
    np.testing.assert_array_equal(back.t, t)
