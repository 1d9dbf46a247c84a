"""Synthetic ROS logs with transforms (``/tf``, ``/tf_static``, pose topics), written message by
message with rosbags' writers: ROS1 bags and ROS2 MCAP files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

TF = "tf2_msgs/msg/TFMessage"
TS = "geometry_msgs/msg/TransformStamped"
PS = "geometry_msgs/msg/PoseStamped"
PWCS = "geometry_msgs/msg/PoseWithCovarianceStamped"
ODOM = "nav_msgs/msg/Odometry"
JS = "sensor_msgs/msg/JointState"


class Motion:
    """One edge parent -> child: stamps (ns), positions (N, 3) and a scipy Rotation of N."""

    def __init__(self, parent, child, t_ns, pos, rot):
        self.parent, self.child = parent, child
        self.t_ns = np.asarray(t_ns, dtype=np.int64)
        self.pos = np.atleast_2d(np.asarray(pos, dtype=float))
        self.rot = rot if len(rot.as_quat().shape) == 2 else Rotation.from_quat([rot.as_quat()])


def _header(T, ns, frame, ros1):
    stamp = T["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))
    return T["std_msgs/msg/Header"](**({"seq": 0} if ros1 else {}), stamp=stamp, frame_id=frame)


def _transform(T, ns, m, k, ros1):
    q = m.rot[k].as_quat()
    tr = T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=m.pos[k, 0], y=m.pos[k, 1], z=m.pos[k, 2]),
        rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    return T[TS](header=_header(T, ns, m.parent, ros1), child_frame_id=m.child, transform=tr)


def _pose(T, ns, m, k, ros1):
    q = m.rot[k].as_quat()
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=m.pos[k, 0], y=m.pos[k, 1], z=m.pos[k, 2]),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    return T[PS](header=_header(T, ns, m.parent, ros1), pose=pose)


def _with_covariance(T, ns, m, k, ros1):
    cov = np.diag([1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6]).ravel()
    return T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(T, ns, m, k, ros1).pose, covariance=cov)


def _pose_cov(T, ns, m, k, ros1):
    return T[PWCS](header=_header(T, ns, m.parent, ros1), pose=_with_covariance(T, ns, m, k, ros1))


def _odometry(T, ns, m, k, ros1):
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
                                                       covariance=np.zeros(36))
    return T[ODOM](header=_header(T, ns, m.parent, ros1), child_frame_id=m.child,
                   pose=_with_covariance(T, ns, m, k, ros1), twist=twist)


def write_tf_log(path, kind="ros1", tf=(), static=(), poses=None, transforms=None, joint_t_ns=None,
                 pose_covs=None, odometry=None, meta=None):
    """Write a log at ``path`` (``kind`` "ros1" or "mcap") holding ``/tf`` (the ``tf`` motions,
    one message per stamp of each), ``/tf_static`` (``static`` motions, one sample each),
    ``poses`` {topic: Motion} as PoseStamped, ``transforms`` {topic: Motion} as TransformStamped,
    ``pose_covs`` as PoseWithCovarianceStamped, ``odometry`` as nav_msgs/Odometry (child frame:
    the motion's child), with ``joint_t_ns`` a one-joint ``/joint_states`` and with ``meta`` (a
    dict) the ``/mrrtool/meta`` document ``{"meta": meta}`` at the first stamp. Returns ``path``."""
    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)  # a fresh store
    if ros1:  # Noetic's stock store has no tf2_msgs
        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
    T = store.types
    msgs = []  # (ns, topic, msgtype, msg)
    for m in tf:
        for k, ns in enumerate(m.t_ns):
            msgs.append((int(ns), "/tf", TF, T[TF](transforms=[_transform(T, ns, m, k, ros1)])))
    if static:
        ns0 = min(int(m.t_ns[0]) for m in static)
        msgs.append((ns0, "/tf_static", TF, T[TF](transforms=[_transform(T, ns0, m, 0, ros1) for m in static])))
    for topic, m in (poses or {}).items():
        msgs += [(int(ns), topic, PS, _pose(T, ns, m, k, ros1)) for k, ns in enumerate(m.t_ns)]
    for topic, m in (transforms or {}).items():
        msgs += [(int(ns), topic, TS, _transform(T, ns, m, k, ros1)) for k, ns in enumerate(m.t_ns)]
    for topic, m in (pose_covs or {}).items():
        msgs += [(int(ns), topic, PWCS, _pose_cov(T, ns, m, k, ros1)) for k, ns in enumerate(m.t_ns)]
    for topic, m in (odometry or {}).items():
        msgs += [(int(ns), topic, ODOM, _odometry(T, ns, m, k, ros1)) for k, ns in enumerate(m.t_ns)]
    for k, ns in enumerate(joint_t_ns if joint_t_ns is not None else []):
        msgs.append((int(ns), "/joint_states", JS, T[JS](header=_header(T, ns, "", ros1), name=["j1"],
                    position=np.array([0.01 * k]), velocity=np.zeros(1), effort=np.zeros(1))))
    if meta is not None:
        first = min(m[0] for m in msgs)
        msgs.append((first, "/mrrtool/meta", "std_msgs/msg/String", T["std_msgs/msg/String"](data=json.dumps({"meta": meta}))))
    msgs.sort(key=lambda x: x[0])
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    path = Path(path)
    if ros1:
        with Ros1Writer(path) as w:
            conns = {}
            for ns, topic, mt, msg in msgs:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, mt, typestore=store)
                w.write(conns[topic], ns, bytes(ser(msg, mt)))
        return path
    folder = path.with_suffix(".d")
    with Ros2Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for ns, topic, mt, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, mt, typestore=store)
            w.write(conns[topic], ns, bytes(ser(msg, mt)))
    (storage,) = [p for p in folder.iterdir() if p.suffix == ".mcap"]
    storage.replace(path)
    shutil.rmtree(folder)
    return path
