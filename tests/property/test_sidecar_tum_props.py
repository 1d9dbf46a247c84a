"""Properties of the CSV metadata sidecar and of TUM trajectory files: exact round trips, and
every TUM file mrrtool writes follows evo's rules (8 space-separated fields, increasing stamps)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from log_asserts import assert_same_log
from property.budget import examples

from mrrtool import BadInput, JointLog, read_log, write_log
from mrrtool.io.tum import read_tum, tum_text

names = st.text("abcxyz_", min_size=1, max_size=6)
json_values = st.recursive(st.none() | st.booleans() | st.integers(-2**53, 2**53)
                           | st.floats(allow_nan=False) | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(names, inner, max_size=3),
                           max_leaves=8)


@examples(40)
@given(t0=st.integers(0, 2**63 - 1), truth=st.dictionaries(names, st.floats(allow_nan=False), max_size=3),
       meta=st.dictionaries(names.map(lambda n: "rec_" + n), json_values, max_size=3),
       q=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=5), gz=st.booleans())
def test_sidecar_round_trip_is_exact(tmp_path_factory, t0, truth, meta, q, gz):
    folder = tmp_path_factory.mktemp("sidecar")
    log = JointLog(t=np.arange(len(q)) * 0.01, joint_names=("j1",), q=np.array(q)[:, None], truth=truth,
                   meta=meta, t0_ns=t0)
    back = read_log(write_log(log, folder / ("x.csv.gz" if gz else "x.csv")))
    assert_same_log(log, back)
    assert {k: back.meta[k] for k in meta} == meta


poses = st.lists(st.tuples(st.integers(1, 10**10), st.floats(-1e4, 1e4), st.floats(-1e4, 1e4),
                           st.floats(-math.pi, math.pi)), min_size=1, max_size=30)


@examples(60)
@given(t0=st.integers(0, 2**62), rows=poses)
def test_tum_round_trip_and_evo_rules(tmp_path_factory, t0, rows):
    steps, x, y, yaw = (np.array(c) for c in zip(*rows))
    ns = t0 + np.cumsum(steps) - steps[0]
    t = (ns - t0) / 1e9
    text = tum_text(t0, t, x, y, yaw)
    lines = text.splitlines()
    assert len(lines) == len(rows)
    fields = [line.split(" ") for line in lines]
    assert all(len(f) == 8 for f in fields)
    stamps = [float(f[0]) for f in fields]
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))  # as floats (evo) never decreasing
    path = tmp_path_factory.mktemp("tum") / "x.tum"
    path.write_text(text)
    back = read_tum(path)
    assert back.t0_ns == t0 + int(np.round(t[0] * 1e9))
    np.testing.assert_array_equal(np.round(back.t * 1e9), np.round((t - t[0]) * 1e9))
    np.testing.assert_array_equal(back.xyz[:, 0], x)
    np.testing.assert_array_equal(back.xyz[:, 1], y)
    np.testing.assert_allclose(np.angle(np.exp(1j * (back.yaw - yaw))), 0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(back.quat, axis=1), 1, atol=1e-15)


@pytest.mark.parametrize("text, message", [
    ("0 1 2 3 0 0 0\n", "7 fields, expected 8"),
    ("0,1,2,0,0,0,0,1\n", "1 fields, expected 8"),
    ("1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "line 2: timestamp 1 does not increase"),
    ("0 0 0 0 0 0 0 2\n", "quaternion norm 2"),
    ("0 nan 0 0 0 0 0 1\n", "non-finite"),
    ("# only a comment\n", "no poses"),
])
def test_tum_files_evo_would_refuse_are_bad_input(tmp_path, text, message):
    path = tmp_path / "x.tum"
    path.write_text(text)
    with pytest.raises(BadInput, match=message):
        read_tum(path)
