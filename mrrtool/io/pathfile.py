"""Base paths (``planning.BasePath``) to files: CSV, JSON, TUM, and nav_msgs/Path in MCAP or a ROS1 bag.

- CSV: the header ``time,x,y,yaw,v,omega,door_angle,q1,q4`` first, then one row per sample (SI,
  rad, door frame {G}); the sidecar ``NAME.csv.json`` names the frame, the hinge side and
  theta2d/3d (``path_sidecar``). Older files with a ``# mrrtool.path/1 ...`` first line still read.
- JSON: the summary (``BasePath.to_dict()``) plus ``samples`` {column: [values]}.
- TUM (``.tum``, ``io/tum.py``): ``timestamp x y z qx qy qz qw`` per sample, for evo.
- ``.mcap`` (ROS2, CDR) / ``.bag`` (ROS1): one ``nav_msgs/Path`` on ``/mrrtool/base_path``
  (frame_id ``door``; each pose stamped ``t0_ns + t``, yaw as a z-axis quaternion), and the
  JSON summary as ``std_msgs/String`` on ``/mrrtool/path_summary``. Written with rosbags'
  writers, atomically.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput, InvalidParameter, UsageError
from ..output import atomic_path, dumps

#: the path CSV's columns: ``time`` as in the logs' CSV (older files named it ``t``), then the
#: other series of ``BasePath.samples()``
COLUMNS = ("time", "x", "y", "yaw", "v", "omega", "door_angle", "q1", "q4")
PATH_TOPIC = "/mrrtool/base_path"
SUMMARY_TOPIC = "/mrrtool/path_summary"
PATH_FORMATS = {".csv": "csv", ".json": "json", ".tum": "tum", ".mcap": "mcap", ".bag": "bag"}


def path_format(path: str | Path, fmt: str | None = None) -> str:
    if fmt:
        if fmt not in PATH_FORMATS.values():
            raise InvalidParameter("fmt", f"{fmt!r}: choose one of {', '.join(PATH_FORMATS.values())}")
        return fmt
    if str(path) == "-":
        return "csv"
    suffix = Path(path).suffix.lower()
    if suffix not in PATH_FORMATS:
        raise UsageError(f"{path}: cannot tell the path format from '{suffix or 'no extension'}'; "
                         "use .csv, .json, .tum, .mcap or .bag")
    return PATH_FORMATS[suffix]


def path_csv_text(bp) -> str:
    """The CSV text of a BasePath's samples, header first (17 significant digits)."""
    cols = {"time": bp.t, **bp.samples()}
    arr = np.column_stack([cols[c] for c in COLUMNS])
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, arr, delimiter=",", fmt="%.17g")
    return buf.getvalue()


def path_sidecar(bp) -> dict:
    """What a path CSV's columns do not say: frame, hinge side, the held theta2d/3d."""
    return {"format": "mrrtool.path/1", "columns": list(COLUMNS), "frame": "door",
            "side": "right" if bp.side > 0 else "left", "theta2d_rad": bp.theta2d, "theta3d_rad": bp.theta3d}


def path_tum_text(bp, t0_ns: int = 0) -> str:
    """The TUM lines of a BasePath (z = 0, yaw about z)."""
    from .tum import tum_text

    return tum_text(t0_ns, bp.t, bp.x, bp.y, bp.yaw)


def path_json_text(bp) -> str:
    d = bp.to_dict()
    d["samples"] = {c: v for c, v in bp.samples().items()}
    return dumps(d) + "\n"


def write_path(bp, path: str | Path, fmt: str | None = None, inputs: tuple = (), t0_ns: int = 0,
               compression: str | None = None) -> Path:
    """Write the path samples in the format of ``path``'s extension (or ``fmt``), atomically;
    ``compression``: the chunk compression of an MCAP file (None: zstd, ``io.writers``)."""
    kind = path_format(path, fmt)
    if kind == "csv":
        import hashlib

        from .csvlog import csv_stamp, sidecar_path

        data = path_csv_text(bp).encode()
        # the sidecar is renamed first, then the CSV, and records the CSV's size and sha256: a
        # reader never pairs one run's CSV with another's sidecar unnoticed (csvlog.write_csv)
        with atomic_path(path, inputs) as tmp, atomic_path(sidecar_path(path), inputs) as side:
            tmp.write_bytes(data)
            side.write_text(dumps({**path_sidecar(bp), **csv_stamp(len(data), hashlib.sha256(data).hexdigest())}) + "\n")
        return Path(path)
    with atomic_path(path, inputs) as tmp:
        if kind == "tum":
            tmp.write_text(path_tum_text(bp, t0_ns))
        elif kind == "json":
            tmp.write_text(path_json_text(bp))
        elif kind == "mcap":
            _write_mcap(bp, tmp, t0_ns, compression)
        else:
            _write_bag(bp, tmp, t0_ns)
    return Path(path)


def read_path_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a path CSV written by ``write_path`` (for round trips and downstream tools),
    by name; an older file's ``t`` column is returned as ``time``."""
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline()
            skip = 1
            if header.startswith("#"):  # the older layout had a comment line first
                header, skip = fh.readline(), 2
        arr = np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2)
    except (OSError, ValueError) as err:
        raise BadInput(f"{path}: not a mrrtool path CSV: {err}") from None
    names = ["time" if c == "t" else c for c in header.strip().split(",")]
    if tuple(names) != COLUMNS or arr.shape[1] != len(COLUMNS):
        raise BadInput(f"{path}: expected the columns {','.join(COLUMNS)}, found {header.strip()!r}")
    return {c: arr[:, k] for k, c in enumerate(COLUMNS)}


def _stamp(t0_ns: int, t: float):
    ns = int(t0_ns) + int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def _path_msg(bp, store, t0_ns: int, ros1: bool = False):
    """The plan as nav_msgs/Path in {G} (frame "door"); ROS1 headers also carry ``seq``."""
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Pose, PoseStamped = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseStamped"]
    Point, Quat = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]

    def header(k: int, t: float):
        sec, nsec = _stamp(t0_ns, t)
        seq = {"seq": k} if ros1 else {}
        return Header(**seq, stamp=Time(sec=sec, nanosec=nsec), frame_id="door")

    poses = []
    for k, (t, x, y, yaw) in enumerate(zip(bp.t.tolist(), bp.x.tolist(), bp.y.tolist(), bp.yaw.tolist())):
        poses.append(PoseStamped(
            header=header(k, t),
            pose=Pose(position=Point(x=x, y=y, z=0.0),
                      orientation=Quat(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))),
        ))
    return T["nav_msgs/msg/Path"](header=header(0, 0.0), poses=poses)


def _summary_msg(bp, store):
    return store.types["std_msgs/msg/String"](data=dumps(bp.to_dict()))


def _write_mcap(bp, path: Path, t0_ns: int, compression: str | None = None) -> None:
    from rosbags.typesys import Stores, get_typestore

    from .writers import ros2_file

    store = get_typestore(Stores.ROS2_HUMBLE)

    def fill(writer: Any) -> None:
        c1 = writer.add_connection(PATH_TOPIC, "nav_msgs/msg/Path", typestore=store)
        c2 = writer.add_connection(SUMMARY_TOPIC, "std_msgs/msg/String", typestore=store)
        writer.write(c1, int(t0_ns), bytes(store.serialize_cdr(_path_msg(bp, store, t0_ns), "nav_msgs/msg/Path")))
        writer.write(c2, int(t0_ns), bytes(store.serialize_cdr(_summary_msg(bp, store), "std_msgs/msg/String")))

    ros2_file(path, "ros2-mcap", compression, fill)


def _write_bag(bp, path: Path, t0_ns: int) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    msg = _path_msg(bp, store, t0_ns, ros1=True)
    with Writer(path) as writer:
        c1 = writer.add_connection(PATH_TOPIC, "nav_msgs/msg/Path", typestore=store)
        c2 = writer.add_connection(SUMMARY_TOPIC, "std_msgs/msg/String", typestore=store)
        writer.write(c1, max(int(t0_ns), 1), bytes(store.serialize_ros1(msg, "nav_msgs/msg/Path")))
        writer.write(c2, max(int(t0_ns), 1), bytes(store.serialize_ros1(_summary_msg(bp, store), "std_msgs/msg/String")))


def read_path_bag(path: str | Path) -> dict[str, np.ndarray]:
    """t, x, y, yaw of the nav_msgs/Path in a file written by ``write_path`` (.mcap or .bag)."""
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    if p.suffix.lower() == ".bag":
        from rosbags.rosbag1 import Reader

        store = get_typestore(Stores.ROS1_NOETIC)
        with Reader(p) as reader:
            raws = [(c.topic, raw) for c, _, raw in reader.messages()]
        msgs: list[Any] = [store.deserialize_ros1(raw, "nav_msgs/msg/Path") for topic, raw in raws if topic == PATH_TOPIC]
    else:
        from mcap.reader import make_reader

        store = get_typestore(Stores.ROS2_HUMBLE)
        with open(p, "rb") as fh:
            msgs = [store.deserialize_cdr(m.data, "nav_msgs/msg/Path")
                    for _, ch, m in make_reader(fh).iter_messages(topics=[PATH_TOPIC])]
    if len(msgs) != 1:
        raise BadInput(f"{path}: expected one nav_msgs/Path on {PATH_TOPIC}, found {len(msgs)}")
    poses = msgs[0].poses
    t0 = msgs[0].header.stamp.sec * 1_000_000_000 + msgs[0].header.stamp.nanosec
    t = np.array([(ps.header.stamp.sec * 1_000_000_000 + ps.header.stamp.nanosec - t0) * 1e-9 for ps in poses])
    x = np.array([ps.pose.position.x for ps in poses])
    y = np.array([ps.pose.position.y for ps in poses])
    yaw = np.array([2 * math.atan2(ps.pose.orientation.z, ps.pose.orientation.w) for ps in poses])
    return {"t": t, "x": x, "y": y, "yaw": yaw}
