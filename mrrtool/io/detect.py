"""Sniff a log's format from its content (not its name)."""

from __future__ import annotations

from pathlib import Path

from ..errors import BadInput, InvalidParameter

ROS1_MAGIC = b"#ROSBAG V2.0"
MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
GZIP_MAGIC = b"\x1f\x8b"

READ_FORMATS = ("csv", "ros1", "ros2-dir", "ros2-db3", "ros2-mcap", "mcap")
WRITE_FORMATS = {".csv": "csv", ".csv.gz": "csv", ".bag": "ros1", ".mcap": "ros2-mcap", ".db3": "ros2-db3"}
WRITABLE = tuple(dict.fromkeys(WRITE_FORMATS.values()))


def detect_format(path: str | Path) -> str:
    """One of READ_FORMATS; BadInput for a missing, empty or unrecognised file."""
    if str(path) == "-":
        return "csv"
    p = Path(path)
    if not p.exists():
        raise BadInput(f"{p}: no such file or directory")
    if p.is_dir():
        if (p / "metadata.yaml").exists() or any(p.glob("*.db3")) or any(p.glob("*.mcap")):
            return "ros2-dir"
        raise BadInput(f"{p}: a directory without metadata.yaml, .db3 or .mcap files (not a ROS2 bag)")
    try:
        with open(p, "rb") as fh:
            head = fh.read(4096)
    except OSError as err:
        raise BadInput(f"{p}: cannot read: {err.strerror}") from None
    if not head:
        raise BadInput(f"{p}: empty file")
    if head.startswith(ROS1_MAGIC):
        return "ros1"
    if head.startswith(SQLITE_MAGIC):
        return "ros2-db3"
    if head.startswith(GZIP_MAGIC):
        return "csv"  # gzip-compressed CSV; csvlog checks the content
    if head.startswith(MCAP_MAGIC):
        return "ros2-mcap" if _mcap_profile(p) == "ros2" else "mcap"
    if b"\x00" not in head and _is_text(head):
        return "csv"
    raise BadInput(
        f"{p}: unknown format; expected CSV, ROS1 .bag, ROS2 bag (folder, .db3, .mcap) or MCAP "
        f"(first bytes {head[:8]!r})"
    )


def write_format(path: str | Path, fmt: str | None = None) -> str:
    """The format to write ``path`` in: ``fmt`` if given, else from the file extension."""
    if fmt:
        if fmt not in WRITE_FORMATS.values():
            raise InvalidParameter("fmt", f"{fmt!r} cannot be written; writable: {', '.join(WRITABLE)}")
        return fmt
    name = Path(path).name.lower()
    suffix = ".csv.gz" if name.endswith(".csv.gz") else Path(path).suffix.lower()
    if str(path) == "-":
        return "csv"
    if suffix not in WRITE_FORMATS:
        raise InvalidParameter(
            "fmt", f"{path}: cannot tell the output format from '{suffix or 'no extension'}'; "
            f"use one of {', '.join(WRITE_FORMATS)} or give the format ({', '.join(WRITABLE)})"
        )
    return WRITE_FORMATS[suffix]


def _mcap_profile(path: Path) -> str:
    from mcap.reader import make_reader

    from .thirdparty import MCAP_ERRORS

    try:
        with open(path, "rb") as fh:
            return make_reader(fh).get_header().profile
    except MCAP_ERRORS:  # a truncated/odd file: let the reader report it
        return ""


def _is_text(head: bytes) -> bool:
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as err:
        return err.start > len(head) - 4  # cut inside a multi-byte character
    return True
