"""``convert IN OUT.tum`` keeps the full pose of its source: x, y, z and the quaternion of a
nav_msgs/Odometry, PoseStamped, PoseWithCovarianceStamped or TransformStamped topic, or of a /tf
chain, each at its own stamp — not the planar base signal (x, y, yaw) mrrtool analyses with."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from convert_bags import T0, TF, header, odometry, pose, stores, transform, write_messages
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mrrtool.cli import cli
from mrrtool.io.tum import read_tum, tum_pose_text


def run(*args):
    return CliRunner().invoke(cli, ["convert", *map(str, args)])


def trajectory(n=300):
    """A 3-D trajectory: z from -13 to 79 m, roll and pitch far from planar (a drone, a hill)."""
    k = np.arange(n)
    t_ns = T0 + k * 33_333_333
    xyz = np.column_stack([20 * np.cos(k / 50), 15 * np.sin(k / 40), -13 + 92 * k / (n - 1)])
    rot = Rotation.from_euler("xyz", np.column_stack([0.4 * np.sin(k / 20), -0.3 * np.cos(k / 30), k / 25]))
    return t_ns, xyz, rot.as_quat()


def pose_bag(path, kind="odom", with_joints=False):
    store = stores()[0] if path.suffix == ".bag" else stores()[1]
    T = store.types
    seq = (lambda k: k) if path.suffix == ".bag" else (lambda k: None)
    t_ns, xyz, quat = trajectory()
    msgs = []
    for k, ns in enumerate(t_ns):
        stamp = int(ns) - 5_000_000  # the header stamp, 5 ms before the log time
        if kind == "odom":
            msgs.append(("/groundtruth", "nav_msgs/msg/Odometry", int(ns), odometry(T, stamp, xyz[k], quat[k], seq(k))))
        elif kind == "pose":
            msg = T["geometry_msgs/msg/PoseStamped"](header=header(T, stamp, "world", seq(k)), pose=pose(T, xyz[k], quat[k]))
            msgs.append(("/vicon/pose", "geometry_msgs/msg/PoseStamped", int(ns), msg))
        elif kind == "cov":
            cov = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(T, xyz[k], quat[k]), covariance=np.eye(6).ravel())
            msgs.append(("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped", int(ns),
                         T["geometry_msgs/msg/PoseWithCovarianceStamped"](header=header(T, stamp, "map", seq(k)), pose=cov)))
        elif kind == "transform":
            msgs.append(("/mocap", "geometry_msgs/msg/TransformStamped", int(ns),
                         transform(T, stamp, "world", "body", xyz[k], quat[k], seq(k))))
        elif kind == "tf":
            tr = transform(T, stamp, "odom", "base_link", xyz[k], quat[k], seq(k))
            msgs.append(("/tf", TF, int(ns), T[TF](transforms=[tr])))
    if with_joints:
        js = "sensor_msgs/msg/JointState"
        for i in range(0, 1000):
            ns = T0 + i * 10_000_000
            msgs.append(("/joint_states", js, ns, T[js](header=header(T, ns, "", seq(i)), name=["j1"],
                                                        position=np.array([0.001 * i]), velocity=np.zeros(1),
                                                        effort=np.zeros(1))))
    msgs.sort(key=lambda m: m[2])
    return write_messages(path, store, msgs)


@pytest.mark.parametrize("ext", ["bag", "mcap"])
def test_odometry_keeps_z_and_the_quaternion(tmp_path, ext):
    src = pose_bag(tmp_path / f"gt.{ext}")
    out = tmp_path / "gt.tum"
    res = run("--topic", "base=/groundtruth", src, out)
    assert res.exit_code == 0, res.output
    traj = read_tum(out)
    t_ns, xyz, quat = trajectory()
    np.testing.assert_array_equal(traj.xyz, xyz)  # float64 written exactly
    np.testing.assert_array_equal(traj.quat, quat)
    assert traj.xyz[:, 2].min() == pytest.approx(-13) and traj.xyz[:, 2].max() == pytest.approx(79)
    assert traj.t0_ns == t_ns[0] - 5_000_000  # header stamps
    notes = [line for line in res.stderr.splitlines() if "not in the TUM file" in line]
    assert notes == [f"mrrtool: note: {src}: not in the TUM file: the twist and covariances of /groundtruth"]


def test_odometry_found_by_type_and_poses_at_their_own_stamps(tmp_path):
    """No /odom in the file: the one pose topic is found by type; joint states at 100 Hz do not
    resample the 30 Hz poses."""
    src = pose_bag(tmp_path / "gt.bag", with_joints=True)
    out = tmp_path / "gt.tum"
    res = run(src, out)
    assert res.exit_code == 0, res.output
    traj = read_tum(out)
    t_ns, xyz, _ = trajectory()
    assert len(traj.t) == len(t_ns)
    np.testing.assert_array_equal(traj.xyz, xyz)
    assert "/joint_states (sensor_msgs/msg/JointState, 1000 messages)" in res.stderr


@pytest.mark.parametrize("kind, topic", [("pose", "/vicon/pose"), ("cov", "/amcl_pose"), ("transform", "/mocap")])
def test_pose_stamped_types_keep_the_full_pose(tmp_path, kind, topic):
    src = pose_bag(tmp_path / f"{kind}.mcap", kind)
    out = tmp_path / "p.tum"
    res = run("--topic", f"base={topic}", src, out)
    assert res.exit_code == 0, res.output
    traj = read_tum(out)
    _, xyz, quat = trajectory()
    np.testing.assert_array_equal(traj.xyz, xyz)
    np.testing.assert_array_equal(traj.quat, quat)
    if kind == "cov":
        assert "the covariance of /amcl_pose" in res.stderr


@pytest.mark.parametrize("args", [["--topic", "base=/tf:odom>base_link"], []])
def test_a_tf_chain_keeps_the_full_pose(tmp_path, args):
    src = pose_bag(tmp_path / "tf.bag", "tf")
    out = tmp_path / "tf.tum"
    res = run(*args, src, out)
    assert res.exit_code == 0, res.output
    traj = read_tum(out)
    _, xyz, quat = trajectory()
    np.testing.assert_allclose(traj.xyz, xyz, rtol=0, atol=1e-12)
    same = np.sign(np.sum(traj.quat * quat, axis=1))[:, None]  # q and -q are one rotation
    np.testing.assert_allclose(traj.quat * same, quat, rtol=0, atol=1e-12)
    assert "odom -> base_link" in res.stderr


def test_a_csv_log_gives_the_planar_base_and_says_so(tmp_path):
    src = tmp_path / "base.csv"
    src.write_text("time,base/x,base/y,base/yaw\n0,1,2,0.5\n0.1,1.5,2.5,0.6\n")
    res = run(src, tmp_path / "b.tum")
    assert res.exit_code == 0, res.output
    traj = read_tum(tmp_path / "b.tum")
    np.testing.assert_array_equal(traj.xyz[:, 2], 0.0)
    np.testing.assert_allclose(traj.yaw, [0.5, 0.6])
    assert "not in the TUM file: z, roll and pitch" in res.stderr


def test_bad_poses_and_missing_poses_are_one_line_exit_3(tmp_path):
    ros1, _ = stores()
    T = ros1.types
    msgs = [("/odom", "nav_msgs/msg/Odometry", T0 + k, odometry(T, T0 + k, [0, 0, 0], [0, 0, 0, 0.5], k)) for k in range(5)]
    bad = write_messages(tmp_path / "bad.bag", ros1, msgs)
    js = [("/joint_states", "sensor_msgs/msg/JointState", T0 + k,
           T["sensor_msgs/msg/JointState"](header=header(T, T0 + k, "", k), name=["a"], position=np.zeros(1),
                                           velocity=np.zeros(0), effort=np.zeros(0))) for k in range(5)]
    joints = write_messages(tmp_path / "joints.bag", ros1, js)
    for args, expected in (([bad], "not a unit quaternion"), ([joints], "no base pose"),
                           (["--topic", "base=/joint_states", joints], "/joint_states is sensor_msgs/msg/JointState"),
                           (["--topic", "base=/nope", joints], "--topic base=/nope: no such topic")):
        out = tmp_path / "x.tum"
        res = run(*args, out)
        assert res.exit_code == 3, (args, res.output)
        assert res.stderr.count("\n") == 1 and expected in res.stderr and "Traceback" not in res.output
        assert not out.exists()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 10**12), st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
                          st.lists(st.floats(-1, 1), min_size=4, max_size=4)), min_size=1, max_size=30))
def test_pose_lines_read_back_exactly(rows):
    """``tum_pose_text`` writes every float64 and ns stamp exactly: ``read_tum`` gives them back."""
    steps = np.array([r[0] for r in rows], dtype=np.int64)
    t_ns = T0 + np.cumsum(steps)
    xyz = np.array([r[1] for r in rows], dtype=float)
    q = np.array([r[2] for r in rows], dtype=float) + [0, 0, 0, 2.0]  # never the zero quaternion
    q /= np.linalg.norm(q, axis=1)[:, None]
    traj = read_tum_text(tum_pose_text(t_ns, xyz, q))
    assert traj.t0_ns == t_ns[0]
    np.testing.assert_array_equal(traj.t0_ns + np.rint(traj.t * 1e9).astype(np.int64), t_ns)
    np.testing.assert_array_equal(traj.xyz, xyz)
    np.testing.assert_array_equal(traj.quat, q)


def read_tum_text(text):
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "t.tum"
        path.write_text(text)
        return read_tum(path)
