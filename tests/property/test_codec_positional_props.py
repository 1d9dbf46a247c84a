"""JointStates without joint names (``codec`` and ``signals.name_positional``), on generated
messages: any joint count 1-16, each of position/velocity/effort empty or full length, float64
values as arbitrary bit patterns, unnamed messages alone or interleaved with named ones,
serialized by rosbags in CDR and ROS1; the columnar decoder, the per-message deserialiser and
the naming give back exactly the bits written, and a robot of another joint count is refused."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples
from property.test_codec_props import ENCODINGS, bits, bits_of, deserialize, rosbags_message, serialize, stamps

from mrrtool.io import codec
from mrrtool.io.errors import JointCountMismatch
from mrrtool.io.signals import JointNaming, joint_state_signals
from mrrtool.io.topics import DEFAULT_TOPICS
from mrrtool.robot import parse_robot

SIGNAL_OF = {"position": "q", "velocity": "dq", "effort": "tau_s"}


def robot(names):
    joint = ('[[joints]]\nname = "{}"\ngear_ratio = 1\nrotor_inertia = 1e-4\ntorque_limit = 1.0\n'
             'position_limits = [-1, 1]\n[joints.friction]\nB = 0\nFc = 0\nFs = 0\nFtau = 1\ng1 = 0\ng2 = 0\n')
    return parse_robot('name = "gen"\n' + "".join(joint.format(n) for n in names))


@st.composite
def unnamed_runs(draw, encoding):
    """``(stamps (n,), k, {field: (n, k) float64 or None}, frame_id)``: n messages without names."""
    k = draw(st.integers(1, 16))
    n = draw(st.integers(1, 6))
    t = np.array(draw(st.lists(stamps(encoding), min_size=n, max_size=n)), dtype=np.int64)
    present = draw(st.sets(st.sampled_from(codec.FIELDS), min_size=1))
    arrays = {}
    for f in codec.FIELDS:
        raw = draw(st.lists(bits, min_size=n * k, max_size=n * k)) if f in present else None
        arrays[f] = None if raw is None else np.array(raw, dtype=np.uint64).view(np.float64).reshape(n, k)
    return t, k, arrays, draw(st.text(max_size=6))


def decode(encoding, raws, per_message_every=0):
    """Columns of ``raws`` through the columnar decoder (every ``per_message_every``-th message
    through rosbags' deserialiser instead: the per-message path)."""
    report = codec.DecodeReport()
    batch = codec.RawBatch.from_messages(raws, list(range(1, len(raws) + 1)))
    if per_message_every:
        rows = np.arange(len(raws))
        fallback = rows[rows % per_message_every == 0]
        columnar = rows[rows % per_message_every != 0]
        groups = codec.decode_per_message(batch, fallback, lambda r: deserialize(encoding, r), report)
        if columnar.size:
            sub = codec.RawBatch(batch.buf, batch.offsets[columnar], batch.lengths[columnar], batch.log_ns[columnar])
            for g in codec.decode_joint_states(sub, encoding, None, report):
                g.index = columnar[g.index]
                groups.append(g)
    else:
        groups = codec.decode_joint_states(batch, encoding, None, report)
    asm = codec.Assembler(len(raws))
    asm.add(batch.log_ns, groups)
    return asm.finish(), report


def requests(fields):
    return [(SIGNAL_OF[f], DEFAULT_TOPICS[SIGNAL_OF[f]]) for f in fields]


@ENCODINGS
@examples(60)
@given(data=st.data())
def test_unnamed_messages_read_back_bit_exact_under_the_robots_names(encoding, data):
    t, k, arrays, frame_id = data.draw(unnamed_runs(encoding))
    raws = [serialize(encoding, rosbags_message(encoding, t[i], (), {f: None if a is None else a[i]
                                                                    for f, a in arrays.items()}, frame_id))
            for i in range(t.size)]
    cols, report = decode(encoding, raws, per_message_every=data.draw(st.sampled_from([0, 1, 2])))
    assert report.undecodable == 0 and not report.bad_arrays
    assert cols.widths == (k,) and cols.unnamed is not None and cols.unnamed.all()
    present = [f for f, a in arrays.items() if a is not None]
    names = tuple(f"j_{i}" for i in range(k))
    skipped: list[str] = []
    naming = JointNaming("gen.bag", robot(names))
    out = joint_state_signals(cols, requests(present), "/joint_states", skipped, naming)
    assert sorted(out) == sorted(SIGNAL_OF[f] for f in present) and skipped == []
    for f in present:  # in log-time order, which is the order written
        s = out[SIGNAL_OF[f]]
        assert s.names == names
        np.testing.assert_array_equal(bits_of(s.values), bits_of(arrays[f]))
    generic = joint_state_signals(cols, requests(present), "/joint_states", [], JointNaming())
    assert all(s.names == tuple(f"joint{i}" for i in range(1, k + 1)) for s in generic.values())


@ENCODINGS
@examples(40)
@given(data=st.data())
def test_a_robot_with_another_joint_count_is_refused_naming_both(encoding, data):
    t, k, arrays, frame_id = data.draw(unnamed_runs(encoding))
    other = data.draw(st.integers(1, 16).filter(lambda m: m != k))
    raws = [serialize(encoding, rosbags_message(encoding, t[i], (), {f: None if a is None else a[i]
                                                                    for f, a in arrays.items()}, frame_id))
            for i in range(t.size)]
    cols, _ = decode(encoding, raws)
    present = [f for f, a in arrays.items() if a is not None]
    naming = JointNaming("gen.bag", robot([f"r{i}" for i in range(other)]))
    with pytest.raises(JointCountMismatch) as err:
        joint_state_signals(cols, requests(present), "/joint_states", [], naming)
    msg = str(err.value)
    assert msg.startswith("gen.bag: /joint_states: ") and f"carry {k} values" in msg
    assert f"has {other} joints" in msg and "\n" not in msg


@ENCODINGS
@examples(40)
@given(data=st.data())
def test_unnamed_and_named_messages_on_one_topic_merge_by_the_robots_names(encoding, data):
    """Named messages list the joints in any order; unnamed ones are in the robot's order."""
    k = data.draw(st.integers(1, 10))
    n = data.draw(st.integers(2, 8))
    names = tuple(f"joint_{i}" for i in range(k))
    values = np.array(data.draw(st.lists(bits, min_size=n * k, max_size=n * k)), dtype=np.uint64).view(np.float64)
    values = values.reshape(n, k)
    t = np.array(data.draw(st.lists(stamps(encoding), min_size=n, max_size=n)), dtype=np.int64)
    unnamed = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    raws = []
    for i in range(n):
        if unnamed[i]:
            msg = rosbags_message(encoding, t[i], (), {"position": values[i], "velocity": None, "effort": None}, "")
        else:
            perm = data.draw(st.permutations(range(k)))
            msg = rosbags_message(encoding, t[i], tuple(names[j] for j in perm),
                                  {"position": values[i][list(perm)], "velocity": None, "effort": None}, "")
        raws.append(serialize(encoding, msg))
    cols, _ = decode(encoding, raws)
    out = joint_state_signals(cols, requests(["position"]), "/joint_states", [], JointNaming("x", robot(names)))
    q = out["q"]
    assert set(q.names) == set(names) and len(q.names) == k
    idx = [q.names.index(nm) for nm in names]
    np.testing.assert_array_equal(bits_of(q.values[:, idx]), bits_of(values))
    left = joint_state_signals(cols, requests(["position"]), "/joint_states", skipped := [], JointNaming("x"))
    if all(unnamed):
        assert left["q"].names == tuple(f"joint{i}" for i in range(1, k + 1))
    elif any(unnamed):
        assert left["q"].values.shape[0] == n - sum(unnamed) and "left out" in skipped[0]
