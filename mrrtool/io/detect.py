"""Sniff a log's format from its content (not its name); read a pipe once."""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import BadInput, EnvironmentFailure, InvalidParameter, MrrError, UsageError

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
    check_readable(p)
    if is_pipe(p):
        raise BadInput(f"{p}: a named pipe (FIFO) cannot be read here (it gives its bytes once); copy it to a file")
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


def check_readable(path: Path) -> None:
    """Refuse a ``path`` that cannot be opened, in one line: missing (BadInput), a symlink loop
    or no permission on the way (EnvironmentFailure), a name too long (UsageError)."""
    try:
        os.stat(path)
    except OSError as err:
        if err.errno in (errno.ENOENT, errno.ENOTDIR):
            raise BadInput(f"{path}: no such file or directory") from None
        if err.errno == errno.ELOOP:
            raise EnvironmentFailure(f"cannot read {path}: a symlink loop ({err.strerror})") from None
        if err.errno == errno.ENAMETOOLONG:
            raise UsageError(f"{path}: {err.strerror}") from None
        raise EnvironmentFailure(f"cannot read {path}: {err.strerror}") from None


def is_pipe(path: str | Path) -> bool:
    """Whether ``path`` is a named pipe (FIFO): its bytes can be read once, and never sought."""
    try:
        return stat.S_ISFIFO(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


@contextlib.contextmanager
def read_once(path: str) -> Iterator[str]:
    """``path`` itself, or for a named pipe a regular temporary copy of all it delivers.

    The readers sniff the format, then reopen and seek; a pipe gives its bytes once, so it is
    copied first (until its writer closes it; with no writer yet, opening it waits for one,
    as ``cat`` does). The copy has the pipe's name in a temporary folder, removed afterwards;
    an error naming the copy is reworded to name ``path``.
    """
    if path == "-" or not is_pipe(path):
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="mrrtool-pipe-") as folder:
        copy = os.path.join(folder, os.path.basename(path) or "pipe")
        try:
            with open(path, "rb") as src, open(copy, "wb") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)
        except OSError as err:
            raise EnvironmentFailure(f"cannot read {path} into {folder}: {err.strerror}") from None
        try:
            yield copy
        except MrrError as err:
            err.args = tuple(a.replace(copy, path) if isinstance(a, str) else a for a in err.args)
            for key, value in vars(err).items():
                if isinstance(value, str):
                    setattr(err, key, value.replace(copy, path))
            raise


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
    """UTF-8 text (perhaps cut inside a character), or text in a one-byte encoding (Latin-1): few
    control characters. The CSV reader then names a row it cannot decode."""
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as err:
        if err.start > len(head) - 4:  # cut inside a multi-byte character
            return True
        controls = sum(1 for b in head if b < 32 and b not in b"\t\n\r")
        return controls <= len(head) // 100
    return True
