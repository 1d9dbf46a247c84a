"""The transform graph of a log: chains composed from /tf and /tf_static, pose streams, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

from mrrtool.errors import BadInput
from mrrtool.io import read_log
from mrrtool.io.poses import open_log_container
from mrrtool.io.tf import Edge, TransformGraph, gap_notes
from mrrtool.io.tf_read import base_track, pose_edge, pose_stream, read_transforms

T0 = 1_700_000_000_000_000_000


def _matrix(pos, rot):
    """4x4 homogeneous matrices (N, 4, 4) of a position/rotation pair."""
    m = np.tile(np.eye(4), (len(pos), 1, 1))
    m[:, :3, :3] = rot.as_matrix()
    m[:, :3, 3] = pos
    return m


def _arm(n=200, rate=100.0):
    """world -> base (static), base -> link (turning about z, /tf), link -> tool (static offset,
    tilted), and an odom -> base_link pair that is not connected to the arm."""
    t = T0 + np.rint(np.arange(n) / rate * 1e9).astype(np.int64)
    ang = np.linspace(0.0, 0.6, n)
    link = Motion("base", "link", t, np.column_stack([0.1 * ang, np.zeros(n), np.full(n, 0.3)]),
                  Rotation.from_euler("z", ang[:, None]))
    world = Motion("world", "base", t[:1], [[1.0, 2.0, 0.0]], Rotation.from_euler("z", [0.5]))
    tool = Motion("link", "tool", t[:1], [[0.5, 0.0, 0.1]], Rotation.from_euler("xz", [[0.2, -0.3]]))
    odom = Motion("odom", "base_link", t, np.column_stack([0.01 * np.arange(n), np.zeros(n), np.zeros(n)]),
                  Rotation.from_euler("z", 0.002 * np.arange(n)[:, None]))
    return t, link, world, tool, odom


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_chain_composes_static_and_moving_edges_as_homogeneous_matrices(tmp_path, kind):
    t, link, world, tool, odom = _arm()
    path = write_tf_log(tmp_path / f"arm.{'bag' if kind == 'ros1' else 'mcap'}", kind,
                        tf=[link, odom], static=[world, tool])
    with open_log_container(path) as cont:
        graph = read_transforms(cont, str(path))
    assert graph.frames == ["base", "base_link", "link", "odom", "tool", "world"]
    track = graph.chain("world", "tool")
    want = _matrix(world.pos, world.rot) @ _matrix(link.pos, link.rot) @ _matrix(tool.pos, tool.rot)
    got = _matrix(track.position, track.rotation)
    assert np.array_equal(track.t_ns, t)
    assert np.max(np.abs(got - want)) < 1e-12
    back = graph.chain("/tool", "world")  # a leading slash is ignored; the inverse chain
    assert np.max(np.abs(_matrix(back.position, back.rotation) - np.linalg.inv(want))) < 1e-12


def test_slow_edges_are_interpolated_onto_the_stamps_of_the_moving_edge(tmp_path):
    n = 201
    fast = T0 + np.arange(n) * 10_000_000  # 100 Hz
    slow = fast[::4]  # 25 Hz, same span
    m = len(slow)
    a = Motion("map", "odom", slow, np.column_stack([0.002 * np.arange(m), np.zeros(m), np.zeros(m)]),
               Rotation.from_euler("z", 0.004 * np.arange(m)[:, None]))
    b = Motion("odom", "base", fast, np.zeros((n, 3)), Rotation.identity(n))
    path = write_tf_log(tmp_path / "slow.bag", tf=[a, b])
    with open_log_container(path) as cont:
        track = read_transforms(cont, str(path)).chain("map", "base")
    assert np.array_equal(track.t_ns, fast)
    k = np.arange(n) / 4  # the slow edge moves linearly per sample: interpolation is exact
    assert np.allclose(track.position[:, 0], 0.002 * k, atol=1e-12)
    assert np.allclose(track.rotation.as_euler("ZYX")[:, 0], 0.004 * k, atol=1e-9)  # slerp about a fixed axis is linear in angle


def test_absent_frame_lists_the_frames_present(tmp_path):
    _, link, world, tool, odom = _arm(20)
    path = write_tf_log(tmp_path / "arm.bag", tf=[link], static=[world, tool])
    with open_log_container(path) as cont, pytest.raises(BadInput) as err:
        read_transforms(cont, str(path)).chain("world", "gripper")
    assert str(err.value) == (f"{path}: frame 'gripper' is not in the recorded transforms; "
                              "frames present: base, link, tool, world")


def test_broken_chain_says_which_frames_each_side_reaches(tmp_path):
    _, link, world, tool, odom = _arm(20)
    path = write_tf_log(tmp_path / "arm.bag", tf=[link, odom], static=[tool])
    with open_log_container(path) as cont, pytest.raises(BadInput) as err:
        read_transforms(cont, str(path)).chain("odom", "tool")
    assert ("no transform chain from 'odom' to 'tool': the chain breaks between {base_link, odom} "
            "(connected to 'odom') and {base, link, tool} (connected to 'tool')") in str(err.value)


def test_gaps_in_a_moving_edge_are_reported_with_their_times(tmp_path):
    t, link, world, tool, odom = _arm(300)
    keep = np.r_[0:100, 150:300]  # 0.5 s missing after 0.99 s
    gappy = Motion("base", "link", t[keep], link.pos[keep], link.rot[keep])
    path = write_tf_log(tmp_path / "gap.mcap", "mcap", tf=[gappy], static=[tool])
    with open_log_container(path) as cont, pytest.raises(BadInput) as err:
        read_transforms(cont, str(path)).chain("base", "tool")
    msg = str(err.value)
    assert ("1 gap(s) in the samples used: transform base -> link (/tf) 0.990-1.500 s (0.510 s long) "
            "(from its first stamp)") in msg  # no time origin given: from the edge's own first stamp


def test_base_track_gives_planar_pose_from_odom_chain(tmp_path):
    _, link, world, tool, odom = _arm(50)
    path = write_tf_log(tmp_path / "odom.bag", tf=[odom])
    with open_log_container(path) as cont:
        t_ns, base = base_track(cont, str(path), "odom", "base_link")
    assert np.array_equal(t_ns, odom.t_ns)
    assert np.allclose(base[:, 0], 0.01 * np.arange(50)) and np.allclose(base[:, 2], 0.002 * np.arange(50))


def test_base_track_defaults_to_map_and_base_footprint_when_those_are_recorded(tmp_path):
    _, _, _, _, odom = _arm(30)
    pose = Motion("map", "base_footprint", odom.t_ns, odom.pos, odom.rot)
    path = write_tf_log(tmp_path / "map.mcap", "mcap", tf=[pose])
    with open_log_container(path) as cont:
        t_ns, base = base_track(cont, str(path))
        with pytest.raises(BadInput, match="frame 'odom' is not in the recorded transforms"):
            base_track(cont, str(path), parent="odom")
    assert np.allclose(base[:, 0], 0.01 * np.arange(30)) and np.allclose(base[:, 2], 0.002 * np.arange(30))


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_pose_stream_reads_posestamped_on_the_time_origin_of_read_log(tmp_path, kind):
    n = 40
    t = T0 + 500_000_000 + np.arange(n) * 20_000_000
    rot = Rotation.from_euler("zy", np.column_stack([np.linspace(0, 0.3, n), np.full(n, 0.1)]))
    pose = Motion("panda_link0", "ee", t, np.column_stack([np.arange(n) * 1e-3, np.ones(n), np.zeros(n)]), rot)
    joint_t = T0 + np.arange(100) * 10_000_000
    path = write_tf_log(tmp_path / f"p.{'bag' if kind == 'ros1' else 'mcap'}", kind, poses={"/ee_pose": pose},
                        joint_t_ns=joint_t)
    with open_log_container(path) as cont:
        track = pose_stream(cont, str(path), "ee_pose")
    assert (track.parent, track.child) == ("panda_link0", "/ee_pose")
    assert np.allclose(track.position, pose.pos) and np.allclose(track.rotation.as_quat(), rot.as_quat())
    log = read_log(path)
    assert np.allclose(track.times(log.t0_ns), 0.5 + np.arange(n) * 0.02)


def test_pose_stream_refuses_a_topic_of_another_type(tmp_path):
    _, link, *_ = _arm(10)
    path = write_tf_log(tmp_path / "p.bag", tf=[link], transforms={"/tool_tf": link})
    with open_log_container(path) as cont:
        with pytest.raises(BadInput, match=r"pose topic '/tf': expected .* it is tf2_msgs/msg/TFMessage; "
                                           r"pose topics present: /tool_tf"):
            pose_stream(cont, str(path), "/tf")
        track = pose_stream(cont, str(path), "/tool_tf")
    assert (track.parent, track.child) == ("base", "link") and np.allclose(track.position, link.pos)


def test_csv_holds_no_transforms(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("t,q_j1\n0,0\n1,1\n")
    with pytest.raises(BadInput, match="transforms are read from ROS logs"):
        open_log_container(p)


# ---------------------------------------------------------------------------------------
# only what a window uses is checked


def _gappy(n=400, drop=(150, 200), slow_drop=None):
    """base -> link at 100 Hz with the samples ``drop`` missing, link -> tool at 25 Hz (moving,
    interpolated onto the fast stamps) with ``slow_drop`` missing; stamps from T0."""
    t = T0 + np.arange(n) * 10_000_000
    keep = np.ones(n, bool)
    keep[slice(*drop)] = False
    ang = np.linspace(0.0, 0.6, n)
    fast = Motion("base", "link", t[keep], np.column_stack([0.1 * ang, np.zeros(n), np.full(n, 0.3)])[keep],
                  Rotation.from_euler("z", ang[keep, None]))
    ts = t[::4]
    k = np.ones(len(ts), bool)
    if slow_drop:
        k[slice(*slow_drop)] = False
    slow = Motion("link", "tool", ts[k], np.column_stack([np.full(len(ts), 0.5), 0.001 * np.arange(len(ts)),
                                                           np.zeros(len(ts))])[k], Rotation.identity(int(k.sum())))
    return fast, slow


def _graph(tmp_path, *motions, name="w.mcap"):
    path = write_tf_log(tmp_path / name, "mcap", tf=list(motions))
    with open_log_container(path) as cont:
        return read_transforms(cont, str(path))


def test_a_gap_outside_the_window_does_not_matter_and_inside_is_refused_with_its_span(tmp_path):
    fast, slow = _gappy()  # fast edge missing 1.50-1.99 s: its samples 1.49 s and 2.00 s either side
    graph = _graph(tmp_path, fast, slow)
    track = graph.chain("base", "tool", window=(2.5, 3.5), t0_ns=T0)
    assert track.gaps == () and track.times(T0)[0] == pytest.approx(2.5) and track.times(T0)[-1] == pytest.approx(3.5)
    clean = _graph(tmp_path, *_gappy(drop=(0, 0)), name="clean.mcap").chain("base", "tool", window=(2.5, 3.5), t0_ns=T0)
    np.testing.assert_allclose(track.position, clean.position, atol=1e-12)  # the same poses as without the gap
    for window in ((2.0, 5.0), (3.7, 5.0), (2.5, 3.8)):  # across, starting inside it, ending inside it
        with pytest.raises(BadInput) as err:
            graph.chain("base", "tool", window=window, t0_ns=T0 - 2 * 10**9)  # a log starting 2 s earlier
        assert (f"1 gap(s) in the estimation window {window[0]:.3f}:{window[1]:.3f} s: transform base -> link (/tf) "
                "3.490-4.000 s (0.510 s long)") in str(err.value)
    for window in ((2.0, 3.55), (3.95, 5.0)):  # 60 ms, 50 ms of the gap in the window: less than 10 steps
        assert graph.chain("base", "tool", window=window, t0_ns=T0 - 2 * 10**9).gaps == ()
    ok = graph.chain("base", "tool", window=(0.0, 3.0), t0_ns=T0, max_gap=0.6)
    assert [(g.start_ns - T0, g.end_ns - T0, g.interpolated) for g in ok.gaps] == [(1_490_000_000, 2_000_000_000, False)]
    assert gap_notes(ok.gaps, 0.6, T0) == (
        "max_gap = 0.6 s: accepted 1 gap(s) without poses (the fit uses the poses either side): "
        "transform base -> link (/tf) 1.490-2.000 s (0.510 s long)",)
    with pytest.raises(BadInput, match=r"longer than max_gap = 0.5 s"):
        graph.chain("base", "tool", window=(0.0, 3.0), t0_ns=T0, max_gap=0.5)


def test_a_gap_in_an_interpolated_edge_counts_where_it_is_interpolated_across(tmp_path):
    fast, slow = _gappy(drop=(0, 0), slow_drop=(50, 60))  # slow edge: 1.96 s to 2.40 s missing
    graph = _graph(tmp_path, fast, slow)
    assert graph.chain("base", "tool", window=(2.5, 3.9), t0_ns=T0).gaps == ()
    with pytest.raises(BadInput, match=r"transform link -> tool \(/tf\) 1.960-2.400 s \(0.440 s long\)"):
        graph.chain("base", "tool", window=(1.0, 2.2), t0_ns=T0)
    ok = graph.chain("base", "tool", window=(1.0, 2.2), t0_ns=T0, max_gap=1.0)
    assert gap_notes(ok.gaps, 1.0, T0) == ("max_gap = 1 s: interpolated across 1 gap(s): "
                                           "transform link -> tool (/tf) 1.960-2.400 s (0.440 s long)",)
    clean = _graph(tmp_path, *_gappy(drop=(0, 0)), name="clean.mcap").chain("base", "tool", window=(1.0, 2.2), t0_ns=T0)
    np.testing.assert_allclose(ok.position, clean.position, atol=1e-12)  # the slow edge is linear: exact across


def test_bad_samples_matter_only_inside_the_window(tmp_path):
    n = 300
    t = T0 + np.arange(n) * 10_000_000
    samples = [(int(ns), "/tf", [0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]) for k, ns in enumerate(t)]
    samples[20][2][0] = float("nan")  # at 0.20 s
    samples[250][2][3:] = [0.0, 0.0, 0.0, 0.0]  # a zero quaternion at 2.50 s
    graph = TransformGraph([Edge.from_samples(("a", "b"), samples, False)], "g")
    track = graph.chain("a", "b", window=(0.5, 2.0), t0_ns=T0)
    np.testing.assert_allclose(track.position[:, 0], 0.01 * np.arange(50, 201), atol=1e-12)
    with pytest.raises(BadInput, match=r"g: transform a -> b \(/tf\): 1 sample\(s\) with a non-finite value .* "
                                       r"first at 2.500 s"):
        graph.chain("a", "b", window=(2.0, 2.9), t0_ns=T0)
    with pytest.raises(BadInput, match="2 sample"):
        graph.chain("a", "b")  # no window: the whole recording is used


def test_static_chains_say_why(tmp_path):
    _, link, world, tool, _ = _arm(20)
    still = Motion("link", "tip", link.t_ns, np.tile([0.1, 0.0, 0.0], (20, 1)), Rotation.identity(20))
    graph = _graph(tmp_path, link, still)
    once = Motion("base", "link", link.t_ns[:1], link.pos[:1], link.rot[:1])  # on /tf, one sample
    with open_log_container(write_tf_log(tmp_path / "s.bag", tf=[still, once], static=[world, tool])) as cont:
        statics = read_transforms(cont, "s")
    assert statics.static_reason("world", "tool") == (
        "it holds only static transforms: world -> base (/tf_static, one sample), base -> link (/tf, one sample), "
        "link -> tool (/tf_static, one sample)")
    assert statics.static_reason("link", "tip") == "its transforms never change: link -> tip (/tf, 20 equal samples)"
    assert graph.static_reason("tip", "tip") == "it joins a frame to itself"
    assert graph.static_reason("base", "tip") is None  # link moves


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_odometry_and_pose_with_covariance_topics_read_as_posestamped(tmp_path, kind):
    n = 30
    t = T0 + np.arange(n) * 20_000_000
    rot = Rotation.from_euler("zx", np.column_stack([np.linspace(0, 0.4, n), np.full(n, 0.2)]))
    m = Motion("odom", "tool", t, np.column_stack([np.arange(n) * 1e-3, np.ones(n), np.full(n, 0.5)]), rot)
    path = write_tf_log(tmp_path / f"o.{'bag' if kind == 'ros1' else 'mcap'}", kind, poses={"/ps": m},
                        pose_covs={"/pwcs": m}, odometry={"/odom_tool": m}, transforms={"/ts": m})
    with open_log_container(path) as cont:
        tracks = {name: pose_stream(cont, str(path), name) for name in ("/ps", "/pwcs", "/odom_tool", "/ts")}
        edge = pose_edge(cont, str(path), "/odom_tool")
        with pytest.raises(BadInput, match=r"expected geometry_msgs/PoseStamped, PoseWithCovarianceStamped, "
                                           r"TransformStamped or nav_msgs/Odometry, no such topic; pose topics "
                                           r"present: /odom_tool, /ps, /pwcs, /ts"):
            pose_edge(cont, str(path), "/nope")
    assert (edge.parent, edge.child, edge.label) == ("odom", "tool", "pose topic /odom_tool")
    assert (tracks["/pwcs"].parent, tracks["/pwcs"].child) == ("odom", "/pwcs")
    for name, track in tracks.items():
        assert np.array_equal(track.t_ns, t), name
        assert np.max(np.abs(_matrix(track.position, track.rotation) - _matrix(m.pos, rot))) < 1e-12, name
