"""The transform graph (``mrrtool.io.tf``) on generated chains, against 4 x 4 matrix products.

Chains of 1-4 edges, each static (on /tf_static) or moving (on /tf, one stamp grid shared by the
moving edges), drawn in random directions (so a chain walks some edges backwards), arbitrary
unit quaternions (random signs and tiny components included) and translations up to 100 m,
written to a ROS1 bag or an MCAP file and read back.
"""

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

from mrrtool.io.poses import open_log_container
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
