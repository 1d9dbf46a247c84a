"""Synthetic grasp pose tracks of a trial opening with known truth: the tool held on the knob of a
door whose hinge is (near) vertical, in the base frame {B}, with position and yaw noise, a grasp
that may slip and a hinge that may be tilted; and the same track written to a ROS log as /tf."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation
from tf_logs import Motion, write_tf_log

HINGE_B = np.array([1.11, -0.84])  # the door of tests/door_logs.py seen from the base: knob ahead
RADIUS = 0.84
KNOB_Z = 0.95  # mobile-mrr: 0.40 m above the arm mount at 0.55 m
T0 = 1_700_000_000_000_000_000
TOOL_IN_TORSO = (np.array([0.2, 0.0, 0.6]), Rotation.from_euler("z", 0.3))  # static base_link -> torso


def grasp_track(arc_deg=15.0, n=2000, noise=1e-3, yaw_noise=1e-3, slip_deg=0.0, tilt_deg=0.0, seed=0):
    """(t (N,) s, position (N, 3) m, Rotation of N) of the tool in {B}: the knob at RADIUS about
    HINGE_B, opening ccw by ``arc_deg`` (minimum-jerk), the tool's yaw = door angle + const minus
    ``slip_deg`` spread over the arc; the hinge tilted by ``tilt_deg`` about {B}'s y axis."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 20.0, n)
    s = t / t[-1]
    phi = math.radians(arc_deg) * (3 * s**2 - 2 * s**3)
    a = math.pi / 2 + phi
    knob = np.column_stack([RADIUS * np.cos(a), RADIUS * np.sin(a), np.zeros(n)])
    knob = Rotation.from_euler("y", math.radians(tilt_deg)).apply(knob)
    pos = knob + [HINGE_B[0], HINGE_B[1], KNOB_Z] + rng.normal(0.0, noise, (n, 3))
    yaw = math.pi + phi - math.radians(slip_deg) * s + rng.normal(0.0, yaw_noise, n)
    rot = Rotation.from_euler("z", yaw[:, None]) * Rotation.from_euler("y", math.pi / 2)  # approach axis horizontal
    return t, pos, rot


def write_grasp_log(path, kind="ros1", lead_s=1.0, gap=None, gaps=(), topics=False, meta=None, **track):
    """The track of ``grasp_track(**track)`` as /tf (base_link -> torso static, torso -> tool moving)
    and as a PoseStamped ``/tool_pose`` in torso, after ``lead_s`` s of ``/joint_states`` alone
    (so the log's time origin is ``lead_s`` before the first pose). ``gap`` = (i, j) drops the
    poses i..j-1, ``gaps`` several such pairs. ``topics``: the same poses also as TransformStamped
    ``/tool_tf``, PoseWithCovarianceStamped ``/tool_pose_cov`` and nav_msgs/Odometry
    ``/tool_odom`` (child frame ``tool``), all in torso; ``meta``: a recorded ``/mrrtool/meta``.
    Returns (path, t, position, rotation)."""
    t, pos, rot = grasp_track(**track)
    off, r_off = TOOL_IN_TORSO
    inv = r_off.inv()
    pos_t, rot_t = inv.apply(pos - off), inv * rot  # tool in torso
    t_ns = T0 + np.rint((t + lead_s) * 1e9).astype(np.int64)
    keep = np.ones(len(t), bool)
    for i, j in ([gap] if gap is not None else []) + list(gaps):
        keep[i:j] = False
    tool = Motion("torso", "tool", t_ns[keep], pos_t[keep], rot_t[keep])
    torso = Motion("base_link", "torso", t_ns[:1], [off], Rotation.from_quat([r_off.as_quat()]))
    joints = T0 + np.arange(0, int((t[-1] + lead_s) * 100) + 1) * 10_000_000
    extra = ({"transforms": {"/tool_tf": tool}, "pose_covs": {"/tool_pose_cov": tool}, "odometry": {"/tool_odom": tool}}
             if topics else {})
    write_tf_log(path, kind, tf=[tool], static=[torso], poses={"/tool_pose": tool}, joint_t_ns=joints, meta=meta,
                 **extra)
    return path, t, pos, rot
