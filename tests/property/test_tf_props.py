"""The transform graph (``mrrtool.io.tf``) on generated chains, against 4 x 4 matrix products.

Chains of 1-4 edges, each static (on /tf_static) or moving (on /tf, one stamp grid shared by the
moving edges), drawn in random directions (so a chain walks some edges backwards), arbitrary
unit quaternions (random signs and tiny components included) and translations up to 100 m,
written to a ROS1 bag or an MCAP file and read back.
"""

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

from mrrtool.io.poses import open_log_container
from mrrtool.io.tf import Edge
from mrrtool.io.tf_read import read_transforms

T0 = 1_600_000_000_000_000_000
N = 6  # stamps of the moving edges
coord = st.floats(-100, 100, allow_nan=False)
quat = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1)


@st.composite
def chains(draw):
    """[(parent, child, static, positions (k, 3), quaternions (k, 4))], frames f0 -> f1 -> ... in
    order, each edge recorded as parent -> child or child -> parent (``reversed``)."""
    n = draw(st.integers(1, 4))
    edges = []
    for i in range(n):
        static = draw(st.booleans())
        k = 1 if static else N
        pos = np.array(draw(st.lists(st.lists(coord, min_size=3, max_size=3), min_size=k, max_size=k)))
        q = np.array(draw(st.lists(quat, min_size=k, max_size=k)))
        names = (f"f{i}", f"f{i + 1}")
        if draw(st.booleans()):
            names = names[::-1]
        edges.append((names[0], names[1], static, pos, q))
    return edges


def _matrix(pos, rot):
    m = np.tile(np.eye(4), (len(pos), 1, 1))
    m[:, :3, :3] = rot.as_matrix()
    m[:, :3, 3] = pos
    return m


@given(chains(), st.sampled_from(["ros1", "mcap"]))
@examples(25)
def test_chain_is_the_product_of_its_edges(edges, kind):
    t_ns = T0 + np.arange(N) * 10_000_000
    moving = [Motion(p, c, t_ns, pos, Rotation.from_quat(q)) for p, c, s, pos, q in edges if not s]
    static = [Motion(p, c, t_ns[:1], pos, Rotation.from_quat(q)) for p, c, s, pos, q in edges if s]
    with tempfile.TemporaryDirectory() as d:
        path = write_tf_log(Path(d) / f"g.{'bag' if kind == 'ros1' else 'mcap'}", kind, tf=moving, static=static)
        with open_log_container(path) as cont:
            graph = read_transforms(cont, str(path))
    last = f"f{len(edges)}"
    track = graph.chain("f0", last)
    k = N if moving else 1
    want = np.tile(np.eye(4), (k, 1, 1))
    for p, c, _, pos, q in edges:
        m = _matrix(np.broadcast_to(pos, (k, 3)) if len(pos) == 1 else pos, Rotation.from_quat(np.broadcast_to(q, (k, 4))))
        want = want @ (m if p < c else np.linalg.inv(m))  # f_i -> f_{i+1}: forward when recorded so
    scale = 1 + np.abs(want).max()
    assert np.max(np.abs(_matrix(track.position, track.rotation) - want)) <= 1e-9 * scale
    back = graph.chain(last, "f0")
    assert np.max(np.abs(_matrix(back.position, back.rotation) @ want - np.eye(4))) <= 1e-9 * scale


# ---------------------------------------------------------------------------------------
# gaps: only what the window uses counts

STEP = 10_000_000  # the fast edge's step, ns; the slow edge's is 4 x
LAST = 600  # fast stamps 0..LAST (6 s), slow stamps every 4th of them


def _edge(parent, child, idx, keep, bad, value):
    """An edge on the stamps ``idx`` x STEP from T0 (those in ``keep``), NaN at ``bad``; ``value(k)``
    gives [x, y, z, qx, qy, qz, qw] at index k."""
    samples = []
    for k in idx[keep]:
        row = value(int(k))
        if k in bad:
            row[0] = float("nan")
        samples.append((T0 + int(k) * STEP, "/tf", row))
    return Edge.from_samples((parent, child), samples, False)


def _fast(k):
    q = Rotation.from_euler("z", 0.001 * k).as_quat()
    return [0.001 * k, 0.0, 0.0, *q]


def _slow(k):
    return [0.0, 0.0005 * k, 0.0, 0.0, 0.0, 0.0, 1.0]


@st.composite
def gappy_chains(draw):
    """Fast a -> b (100 Hz) with 0-2 gaps, slow b -> c (25 Hz) with 0-1 gap, a few NaN samples, and a
    window 1-3 s long whose ends fall between stamps."""
    fast_gaps = []
    for half in range(draw(st.integers(0, 2))):  # one per half, so they never touch
        start = draw(st.integers(1 + half * 300, 250 + half * 300))
        fast_gaps.append((start, start + draw(st.integers(12, 40))))
    slow_gaps = []
    if draw(st.booleans()):
        start = draw(st.integers(1, 130))
        slow_gaps.append((start, start + draw(st.integers(10, 14))))
    bad_fast = set(draw(st.lists(st.integers(1, LAST - 1), max_size=2)))
    bad_slow = {4 * k for k in draw(st.lists(st.integers(1, LAST // 4 - 1), max_size=1))}
    lo = draw(st.integers(0, LAST - 300)) + 0.5
    hi = lo + draw(st.integers(100, 300))
    return fast_gaps, slow_gaps, bad_fast, bad_slow, (lo * STEP / 1e9, hi * STEP / 1e9)


def _expected_gaps(idx, keep, window_ns, interpolated, eval_ns):
    """The gaps the window must see, from the construction: runs of dropped stamps, kept either side."""
    kept = idx[keep] * STEP + T0
    out = []
    for a, b in zip(kept[:-1], kept[1:]):
        if b - a <= 10 * (4 * STEP if interpolated else STEP):  # a regular step, or a NaN sample or two left out
            continue
        if interpolated:  # interpolated across when it lies within the span the eval stamps need
            hit = b >= eval_ns[0] and a <= eval_ns[-1]
        else:  # the part inside the window is itself a gap
            hit = min(b, window_ns[1]) - max(a, window_ns[0]) > 10 * STEP
        if hit:
            out.append((int(a), int(b), interpolated))
    return out


@given(gappy_chains())
@examples(60)
def test_only_the_gaps_and_bad_samples_a_window_uses_count(case):
    from mrrtool.errors import BadInput
    from mrrtool.io.tf import TransformGraph

    fast_gaps, slow_gaps, bad_fast, bad_slow, window = case
    fi, si = np.arange(LAST + 1), np.arange(0, LAST + 1, 4)
    fkeep, skeep = np.ones(len(fi), bool), np.ones(len(si), bool)
    for a, b in fast_gaps:
        fkeep[a:b] = False
    for a, b in slow_gaps:
        skeep[a:b] = False
    graph = TransformGraph([_edge("a", "b", fi, fkeep, bad_fast, _fast), _edge("b", "c", si, skeep, bad_slow, _slow)], "g")
    clean = TransformGraph([_edge("a", "b", fi, np.ones(len(fi), bool), set(), _fast),
                            _edge("b", "c", si, np.ones(len(si), bool), set(), _slow)], "g")
    w_ns = (T0 + window[0] * 1e9, T0 + window[1] * 1e9)
    good_fast = fi[fkeep & ~np.isin(fi, list(bad_fast))] * STEP + T0
    eval_ns = good_fast[(good_fast >= w_ns[0]) & (good_fast <= w_ns[1])]
    good_slow = si[skeep & ~np.isin(si, list(bad_slow))] * STEP + T0
    s_lo = good_slow[good_slow < eval_ns[0]].max() if (good_slow < eval_ns[0]).any() else good_slow[0]
    s_hi = good_slow[good_slow > eval_ns[-1]].min() if (good_slow > eval_ns[-1]).any() else good_slow[-1]
    fast_bad_used = any(w_ns[0] <= T0 + k * STEP <= w_ns[1] for k in bad_fast if fkeep[k])
    slow_bad_used = any(s_lo <= T0 + k * STEP <= s_hi for k in bad_slow if skeep[k // 4])
    # a NaN sample dropped next to a gap widens it by a step: keep the expectation exact by building it
    # from the samples that remain (finite ones)
    fkeep_good, skeep_good = fkeep & ~np.isin(fi, list(bad_fast)), skeep & ~np.isin(si, list(bad_slow))
    want = (_expected_gaps(fi, fkeep_good, w_ns, False, eval_ns)
            + _expected_gaps(si, skeep_good, w_ns, True, eval_ns))
    if fast_bad_used or slow_bad_used:
        with pytest.raises(BadInput, match="non-finite value"):
            graph.chain("a", "c", window=window, t0_ns=T0)
        return
    if want:
        with pytest.raises(BadInput) as err:
            graph.chain("a", "c", window=window, t0_ns=T0)
        msg = str(err.value)
        assert f"{len(want)} gap(s) in the estimation window" in msg
        for a, b, _ in want:
            assert f"{(a - T0) / 1e9:.3f}-{(b - T0) / 1e9:.3f} s" in msg
    longest = max(((b - a) / 1e9 for a, b, _ in want), default=0.0)
    track = graph.chain("a", "c", window=window, t0_ns=T0, max_gap=longest + 0.001)
    assert sorted((g.start_ns, g.end_ns, g.interpolated) for g in track.gaps) == sorted(want)
    assert np.array_equal(track.t_ns, eval_ns)  # the fast edge's own stamps in the window, no more
    same = clean.chain("a", "c", at_ns=track.t_ns)  # both edges are linear in time: interpolation is exact
    np.testing.assert_allclose(track.position, same.position, atol=1e-9)
    assert np.max((track.rotation.inv() * same.rotation).magnitude()) < 1e-9
