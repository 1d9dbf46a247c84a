"""ROS2 logs through rosbags: rosbag2 folders and bare ``.db3`` / ``.mcap`` storage files.

A folder whose metadata makes rosbags yield nothing (QoS mismatch in v4 metadata), that has no
``metadata.yaml`` (a split bag) or whose metadata cannot be used is read from its bare storage
files; ``meta["reader_notes"]`` says so. Split storage files are read in recording order (the
metadata's, else by the number in their names). A truncated sqlite3 file is refused from its
header before sqlite reads it, and rows whose ``topic_id`` names no topic are refused too. A
bare plain ``.db3`` is opened without rosbags (``db3_store.open_db3``), else with rosbags.
Types come from the embedded definitions, else the stock ROS2 Humble store (``typestore.py``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import zstandard
from rosbags.rosbag2 import Reader

from ..errors import BadInput
from .container import MAX_RATIO, MIN_LIMIT
from .db3_store import Db3File, open_db3, opened_files
from .errors import one_line
from .rosbags_container import ROSBAGS_ERRORS, RosbagsContainer, orphan_rows, total_rows
from .rosbags_internals import open_db3_with, storages, yields_nothing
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
    files = sorted([*path.glob("*.mcap"), *path.glob("*.db3")], key=_recording_order)
    if not (path / "metadata.yaml").exists():
        cont = _open_bare(files, path)
        cont.notes.append(f"no metadata.yaml: read {len(files)} storage file(s) directly")
        return cont
    _check_compressed_files(path)
    reader = Reader(path)
    open_db3_with(reader, open_db3)
    try:
        reader.open()
    except OPEN_ERRORS as err:
        if not files:
            raise BadInput(f"{path}: cannot read rosbag2 folder: {one_line(err)}") from None
        cont = _open_bare(files, path)
        cont.notes.append(f"metadata.yaml unusable ({one_line(err)}): read {len(files)} storage file(s) directly")
        return cont
    expected = reader.message_count
    if expected and files and yields_nothing(reader):
        reader.close()
        cont = _open_bare(files, path)
        cont.notes.append(
            f"metadata.yaml lists {expected} messages but rosbags yields none through it (its "
            f"connections/QoS do not match the storage file): read {len(files)} storage file(s) directly")
        return cont
    try:
        _check_orphans(reader, path)
    except BaseException:
        reader.close()
        raise
    return RosbagsContainer(path, [reader], "cdr", [p for p, _ in storages(reader)], DEFAULT_STORE,
                            zstd_messages=reader.compression_mode == "message", rows=_rows([reader]))


def _check_compressed_files(path: Path) -> None:
    """``BadInput`` if a zstd-compressed storage file of the folder (rosbag2 file compression, which
    rosbags inflates to a temporary copy when it opens the folder) inflates past ``MAX_RATIO``
    times its size: counted here first, 1 MB at a time, so a small hostile file cannot fill the disk."""
    for f in sorted(path.glob("*.zstd")):
        limit = max(MAX_RATIO * f.stat().st_size, MIN_LIMIT)
        got = 0
        with open(f, "rb") as fh, zstandard.ZstdDecompressor().stream_reader(fh, read_across_frames=True) as zin:
            while part := zin.read(1 << 20):
                got += len(part)
                if got > limit:
                    raise BadInput(f"{path}: {f.name}: zstd data inflates past {limit} bytes ({MAX_RATIO}x its "
                                   "size): damaged, or a decompression bomb")


def _recording_order(f: Path) -> tuple:
    """Sort key of split storage files: ``bag_2`` before ``bag_10`` (the number, not its text)."""
    return tuple(int(part) if part.isdigit() else part for part in re.split(r"(\d+)", f.name))


def _open_bare(files: list[Path], source: Path) -> RosbagsContainer:
    readers = []
    try:
        for f in files:
            if f.suffix == ".db3":
                _check_sqlite_size(f, source)
            reader: Any = open_db3(f) if f.suffix == ".db3" else None
            if reader is None:
                reader = Reader(f)
                try:
                    reader.open()
                except OPEN_ERRORS as err:
                    raise BadInput(f"{source}: cannot read {f.name} (truncated or corrupt?): {one_line(err)}") from None
            readers.append(reader)
            _check_orphans(reader, source)
    except BaseException:
        for r in readers:
            r.close()
        raise
    return RosbagsContainer(source, readers, "cdr", files, rows=_rows(readers))


def _rows(readers: list[Any]) -> dict[Path, Any]:
    """The scanned rows of the ``.db3`` files behind ``readers`` opened from their pages."""
    return {f: opened.rows for f, opened in opened_files(readers).items()}


def _check_orphans(reader: Any, source: Path) -> None:
    """``BadInput`` when rows of a ``.db3`` behind ``reader`` name a ``topic_id`` its ``topics`` table
    does not hold: their messages have no topic or type, and leaving them out would change the
    answer without a word. Cheap when there are none: the page scan (``db3_store``), else rosbags,
    has counted each topic's rows."""
    opened = opened_files([reader])
    found = [(f, o.orphans) for f, o in opened.items()]
    if not isinstance(reader, Db3File):
        found += [(f, _orphans(f, st)) for f, st in storages(reader) if f.suffix == ".db3" and f not in opened]
    for f, orphans in found:
        if orphans:
            listed = ", ".join(f"topic_id {i} ({n} rows)" for i, n in orphans)
            raise BadInput(f"{source}: {f.name}: {sum(n for _, n in orphans)} messages name a topic_id its topics "
                           f"table does not hold: {listed}; the file is damaged")


def _orphans(f: Path, st: Any) -> list[tuple[int, int]]:
    """``rosbags_container.orphan_rows`` of a ``.db3`` opened by rosbags (storage reader ``st``),
    asked only when its rows outnumber its topics' counts."""
    counted = sum(int(c.msgcount) for c in getattr(st, "connections", []))
    return [] if total_rows(f) == counted else orphan_rows(f)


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
