"""The batch ROS1 ⇄ CDR transcoder (``mrrtool/io/transcode.py``) against rosbags' own converters:
generated message types (primitives, strings, fixed arrays, sequences, nested types, headers)
and generated messages, byte for byte in both directions; damaged messages are refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mrrtool.io.codec import RawBatch, UndecodableMessage
from mrrtool.io.transcode import CDR_TO_ROS1, ROS1_TO_CDR, Transcoder, ros2_header_store

PRIMITIVES = ["bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64"]
DTYPES = {"bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
          "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64, "float32": np.float32,
          "float64": np.float64}


@st.composite
def message_types(draw):
    """A ROS1 message definition (with its nested types) as ``{type name: definition text}``."""
    n_types = draw(st.integers(1, 3))
    defs: dict[str, str] = {"test_msgs/Empty": "int32 ONLY_A_CONSTANT=1\n"}  # no field: one byte in CDR
    for k in reversed(range(n_types)):  # type k may use types k+1.. (no cycles)
        inner = [f"test_msgs/T{j}" for j in range(k + 1, n_types)]
        elements = st.sampled_from([*PRIMITIVES, "string", "Header", "time", "duration", "test_msgs/Empty", *inner])
        lines = []
        for f in range(draw(st.integers(1, 6))):
            typ = draw(elements)
            shape = draw(st.sampled_from(["", "", "[]", f"[{draw(st.integers(1, 3))}]"]))
            lines.append(f"{typ}{shape} f{f}")
        defs[f"test_msgs/T{k}"] = "\n".join(lines) + "\n"
    return defs


def ros1_store(defs: dict[str, str]):
    store = get_typestore(Stores.ROS1_NOETIC)
    types = {}
    for name, text in defs.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def value(draw, store, desc):
    kind, detail = desc[0].name, desc[1]
    if kind == "BASE":
        typ = detail[0]
        if typ == "string":
            return draw(st.text(st.characters(codec="ascii", exclude_characters="\x00"), max_size=7))
        return _scalar(draw, typ)
    if kind == "NAME":
        return message(draw, store, detail)
    sub, size = detail
    n = size if kind == "ARRAY" else draw(st.integers(0, 4))
    if sub[0].name == "BASE" and sub[1][0] != "string":
        return np.array([_scalar(draw, sub[1][0]) for _ in range(n)], dtype=DTYPES[sub[1][0]])
    return [value(draw, store, sub) for _ in range(n)]


def _scalar(draw, typ):
    if typ == "bool":
        return draw(st.booleans())
    if typ.startswith("float"):
        return draw(st.floats(width=32 if typ == "float32" else 64, allow_nan=False))
    info = np.iinfo(DTYPES[typ])
    return draw(st.integers(int(info.min), int(info.max)))


def message(draw, store, msgtype):
    fields = store.fielddefs[msgtype][1]
    return store.types[msgtype](**{name: value(draw, store, desc) for name, desc in fields})


@st.composite
def batches(draw):
    defs = draw(message_types())
    store = ros1_store(defs)
    msgs = [message(draw, store, "test_msgs/msg/T0") for _ in range(draw(st.integers(1, 6)))]
    return store, [bytes(store.serialize_ros1(m, "test_msgs/msg/T0")) for m in msgs]


def convert(transcoder, datas):
    b = RawBatch.from_messages(datas, list(range(len(datas))))
    out, off, length = transcoder.convert(b.buf, b.offsets, b.lengths)
    return [out[a:a + n].tobytes() for a, n in zip(off.tolist(), length.tolist())]


@pytest.mark.slow
@examples(100)  # each example builds two typestores (about 0.2 s)
@given(batches())
def test_generated_types_convert_like_rosbags_both_ways(case):
    store, datas = case
    ros2 = ros2_header_store(store)  # what rosbags' converter converts with
    forward, backward = Transcoder(store, "test_msgs/msg/T0", ROS1_TO_CDR), Transcoder(ros2, "test_msgs/msg/T0", CDR_TO_ROS1)
    cdr = convert(forward, datas)
    assert cdr == [bytes(ros2.ros1_to_cdr(d, "test_msgs/msg/T0")) for d in datas]
    back = convert(backward, cdr)
    assert back == [bytes(ros2.cdr_to_ros1(c, "test_msgs/msg/T0")) for c in cdr]
    assert forward.fallbacks == backward.fallbacks == 0  # converted as a batch, not message by message
    # one message many times: a batch of one layout (converted through one byte map)
    many = datas[:1] * 5
    assert convert(forward, many) == cdr[:1] * 5 and convert(backward, cdr[:1] * 5) == back[:1] * 5
    # field for field: the original message, with every header seq 0
    for original, again in zip(datas, back):
        assert plain(store.deserialize_ros1(original, "test_msgs/msg/T0"), zero_seq=True) == \
            plain(store.deserialize_ros1(again, "test_msgs/msg/T0"))


def plain(msg, zero_seq=False):
    """A message as nested dicts and lists (every header seq 0 with ``zero_seq``)."""
    import dataclasses

    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [plain(x, zero_seq) for x in msg]
    if not dataclasses.is_dataclass(msg):
        return msg
    out = {f.name: plain(getattr(msg, f.name), zero_seq) for f in dataclasses.fields(msg)}
    if zero_seq and type(msg).__msgtype__ == "std_msgs/msg/Header":
        out["seq"] = 0
    return out


def test_stock_types_of_a_robot_bag_match_rosbags():
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    ros2 = ros2_header_store(ros1)
    T = ros1.types
    rng = np.random.default_rng(3)
    header = [T["std_msgs/msg/Header"](seq=i, stamp=T["builtin_interfaces/msg/Time"](sec=i, nanosec=7 * i),
                                       frame_id="odom" if i % 2 else "") for i in range(50)]
    js = [T["sensor_msgs/msg/JointState"](header=h, name=[f"joint_{k}" for k in range(i % 4)],
                                          position=rng.normal(size=i % 4), velocity=rng.normal(size=(i % 4) * (i % 2)),
                                          effort=np.zeros(0)) for i, h in enumerate(header)]
    datas = [bytes(ros1.serialize_ros1(m, "sensor_msgs/msg/JointState")) for m in js]
    cdr = convert(Transcoder(ros1, "sensor_msgs/msg/JointState", ROS1_TO_CDR), datas)
    assert cdr == [bytes(ros2.ros1_to_cdr(d, "sensor_msgs/msg/JointState")) for d in datas]
    humble = get_typestore(Stores.ROS2_HUMBLE)
    for c, m in zip(cdr, js):
        back = humble.deserialize_cdr(c, "sensor_msgs/msg/JointState")
        assert back.name == m.name and np.array_equal(back.position, m.position)
        assert back.header.stamp == m.header.stamp and back.header.frame_id == m.header.frame_id


def test_a_message_that_does_not_fit_its_type_is_refused():
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    T = ros1.types
    msg = T["std_msgs/msg/String"](data="hello")
    good = bytes(ros1.serialize_ros1(msg, "std_msgs/msg/String"))
    tc = Transcoder(ros1, "std_msgs/msg/String", ROS1_TO_CDR)
    assert convert(tc, [good]) == [bytes(ros2_header_store(ros1).ros1_to_cdr(good, "std_msgs/msg/String"))]
    with pytest.raises(UndecodableMessage, match="message 1 of the batch"):
        convert(tc, [good, good[:-2]])  # a string that runs past its message
    with pytest.raises(UndecodableMessage):
        convert(tc, [b"\xff\xff\xff\x7fabc"])
