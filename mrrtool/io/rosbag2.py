"""ROS2 logs through rosbags: rosbag2 folders and bare ``.db3`` / ``.mcap`` storage files.

A folder whose metadata makes rosbags yield nothing (QoS mismatch in v4 metadata), that has no
``metadata.yaml`` (a split bag) or whose metadata cannot be used is read from its bare storage
files; ``meta["reader_notes"]`` says so. A truncated sqlite3 file is refused from its header
before sqlite reads it. Types come from the embedded definitions, else the stock ROS2 Humble
store (``typestore.py``).
"""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader

from ..errors import BadInput
from .errors import one_line
from .rosbags_container import ROSBAGS_ERRORS, RosbagsContainer
from .rosbags_internals import mcap_storage_paths
from .typestore import DEFINITION_ERRORS

DEFAULT_STORE = "ROS2_HUMBLE"
# DEFINITION_ERRORS: an embedded JointState definition that names a type it does not define
OPEN_ERRORS: tuple[type[BaseException], ...] = ROSBAGS_ERRORS + DEFINITION_ERRORS + (OSError, ValueError)


def open_ros2(path: Path, fmt: str) -> RosbagsContainer:
    """An open ROS2 log (``fmt`` ``ros2-dir``, ``ros2-db3`` or ``ros2-mcap``); ``BadInput`` if
    rosbags cannot read it."""
    try:
        return _open(path, fmt)
    except OPEN_ERRORS as err:
        raise BadInput(f"{path}: cannot read {fmt} log: {one_line(err)}") from None


def _open(path: Path, fmt: str) -> RosbagsContainer:
    if fmt != "ros2-dir":
        return _open_bare([path], path)
    files = sorted([*path.glob("*.mcap"), *path.glob("*.db3")])
    if not (path / "metadata.yaml").exists():
        cont = _open_bare(files, path)
        cont.notes.append(f"no metadata.yaml: read {len(files)} storage file(s) directly")
        return cont
    reader = Reader(path)
    try:
        reader.open()
    except OPEN_ERRORS as err:
        if not files:
            raise BadInput(f"{path}: cannot read rosbag2 folder: {one_line(err)}") from None
        cont = _open_bare(files, path)
        cont.notes.append(f"metadata.yaml unusable ({one_line(err)}): read {len(files)} storage file(s) directly")
        return cont
    expected = reader.message_count
    if expected:
        gen = reader.messages()
        try:
            got = next(gen, None)
        except OPEN_ERRORS as err:
            reader.close()
            raise BadInput(f"{path}: cannot read rosbag2 folder: {one_line(err)}") from None
        finally:
            gen.close()
        if got is None and files:
            reader.close()
            cont = _open_bare(files, path)
            cont.notes.append(
                f"metadata.yaml lists {expected} messages but rosbags yields none through it (its "
                f"connections/QoS do not match the storage file): read {len(files)} storage file(s) directly")
            return cont
    mcap = [] if reader.compression_mode is not None else mcap_storage_paths(reader)
    return RosbagsContainer(path, [reader], "cdr", mcap, DEFAULT_STORE)


def _open_bare(files: list[Path], source: Path) -> RosbagsContainer:
    readers = []
    try:
        for f in files:
            if f.suffix == ".db3":
                _check_sqlite_size(f, source)
            reader = Reader(f)
            try:
                reader.open()
            except OPEN_ERRORS as err:
                raise BadInput(f"{source}: cannot read {f.name} (truncated or corrupt?): {one_line(err)}") from None
            readers.append(reader)
    except BaseException:
        for r in readers:
            r.close()
        raise
    return RosbagsContainer(source, readers, "cdr", [f for f in files if f.suffix == ".mcap"])


def _check_sqlite_size(f: Path, source: Path) -> None:
    """Refuse a truncated sqlite3 file: its header records the page size and page count."""
    try:
        with open(f, "rb") as fh:
            head = fh.read(100)
        size = f.stat().st_size
    except OSError as err:
        raise BadInput(f"{source}: cannot read {f.name}: {err.strerror}") from None
    if len(head) < 100 or not head.startswith(b"SQLite format 3\x00"):
        raise BadInput(f"{source}: {f.name} is not an sqlite3 database (truncated or corrupt?)")
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    valid = head[24:28] == head[92:96]  # "in-header database size" is valid
    wal = f.with_name(f.name + "-wal").exists()
    if valid and not wal and pages and size < page * pages:
        raise BadInput(f"{source}: {f.name} is truncated: its header records {pages} pages of {page} bytes "
                       f"({page * pages} bytes) but the file has {size}")
