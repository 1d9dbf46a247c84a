"""Writing outputs safely: atomic files (temp + rename), never over an input, JSON helpers."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import math
import os
import re
import secrets
import shutil
import sqlite3
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .errors import EnvironmentFailure, UsageError

#: errno values meaning the system refused a file operation (full, no permission, read-only,
#: device failure): exit 74 with the path, never an internal error
ENVIRONMENT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EACCES, errno.EPERM,
                                errno.EROFS, errno.EIO, errno.ENXIO, errno.ENODEV, errno.EMFILE, errno.ENFILE})
#: the same for sqlite (``.db3`` output)
SQLITE_ENVIRONMENT_CODES = frozenset({sqlite3.SQLITE_FULL, sqlite3.SQLITE_IOERR, sqlite3.SQLITE_READONLY,
                                      sqlite3.SQLITE_CANTOPEN, sqlite3.SQLITE_PERM})
#: bytes a part name adds to its target's name: ``.`` NAME ``.PID-XXXXXXXX.part`` (a PID of up to 9
#: digits) and the rosbag2 writer's ``.`` before and ``.YYYYYYYY`` after it (``io/writers.py``)
PART_AFFIXES = len(".") + len(".123456789-12345678.part") + len(".") + len(".12345678")
#: the longest file name when the file system does not say (Linux, macOS, Windows: 255)
NAME_MAX = 255


@contextlib.contextmanager
def atomic_path(path: str | Path, inputs: tuple = ()) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it over ``path``.

    On an exception (also SIGTERM/SIGHUP, which the CLI turns into one) the temporary file (or
    folder) is removed and ``path`` is untouched. Refuses a ``path`` that is one of ``inputs``,
    an existing folder (never deleted) or a read-only file. A device or pipe (``/dev/null``) is
    written into, not replaced. The system refusing (disk full, permission denied) is an
    :class:`EnvironmentFailure` naming ``path``.

    A symlink loop (at ``path`` or in its folders) is an :class:`EnvironmentFailure`, a name
    longer than the file system allows a :class:`UsageError`, both before anything is written.

    The temporary name is ``.NAME.PID-XXXXXXXX.part`` (PID of this process; NAME shortened
    by :func:`part_stem` when the affixes would make it too long). Before writing,
    part files and folders of that naming for the same ``NAME`` whose process no longer runs
    (killed with SIGKILL, a power cut) are removed; those of a running process are never
    touched, so concurrent runs writing the same target keep theirs, and runs writing other
    targets are not even looked at. (Runs in other PID namespaces sharing a folder are not told
    apart.)
    """
    target = Path(path)
    _check_target_name(target)
    refuse_overwrite_input(target, inputs)
    if target.is_dir():
        raise UsageError(f"output {target} is an existing folder; give a file name")
    if target.exists() and not target.is_file():
        with _into_device(target) as tmp:
            yield tmp
        return
    if target.exists() and not (target.stat().st_mode & 0o222 and os.access(target, os.W_OK)):
        raise EnvironmentFailure(f"output {target} is read-only; make it writable or choose another path")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_parts(target)
    except OSError as err:
        raise EnvironmentFailure(f"cannot write in {target.parent}: {err.strerror}") from None
    # named, not created: the writer creates it (file or folder), so a signal at any moment
    # finds it either absent or in the clean-up below
    tmp = target.parent / f".{part_stem(target)}.{os.getpid()}-{secrets.token_hex(4)}.part"
    try:
        with environment_failures(target):
            yield tmp
            os.replace(tmp, target)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()


def _check_target_name(target: Path) -> None:
    """Refuse a ``target`` that cannot be created: a name too long, a symlink loop on its way."""
    size, limit = len(os.fsencode(target.name)), _name_max(target.parent)
    if size > limit:
        raise UsageError(f"output {target}: the file name is {size} bytes long; the file system allows {limit}; "
                         "choose a shorter name")
    try:
        os.stat(target)
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise EnvironmentFailure(f"cannot write {target}: a symlink loop ({err.strerror})") from None
        if err.errno == errno.ENAMETOOLONG:
            raise UsageError(f"output {target}: {err.strerror}; choose a shorter path") from None


def _name_max(folder: Path) -> int:
    """The longest file name the file system of ``folder`` (or its nearest existing parent) takes."""
    for place in (folder, *folder.parents):
        try:
            return os.pathconf(place, "PC_NAME_MAX")
        except (OSError, ValueError):
            continue
    return NAME_MAX


def part_stem(target: Path) -> str:
    """The NAME of ``target``'s part files: its name, or when the part affixes would make that
    longer than the file system allows, its first characters, ``~`` and 16 hex digits of its hash
    (still one name per target, so the stale-part clean-up finds them)."""
    name = os.fsencode(target.name)
    room = _name_max(target.parent) - PART_AFFIXES
    if len(name) <= room:
        return target.name
    digest = hashlib.sha256(name).hexdigest()[:16]
    return name[:room - len(digest) - 1].decode(errors="ignore") + "~" + digest


@contextlib.contextmanager
def _into_device(target: Path) -> Iterator[Path]:
    """A temporary file elsewhere, copied into the device or pipe ``target`` on success."""
    with tempfile.TemporaryDirectory() as folder, environment_failures(target):
        tmp = Path(folder) / target.name
        yield tmp
        with open(tmp, "rb") as src, open(target, "wb") as dst:
            shutil.copyfileobj(src, dst)


@contextlib.contextmanager
def environment_failures(target: Path) -> Iterator[None]:
    """Turn the system refusing to write (disk full, ...) into an EnvironmentFailure naming ``target``."""
    try:
        yield
    except (OSError, sqlite3.OperationalError) as err:
        failure = environment_failure(err, f"cannot write {target}")
        if failure is None:
            raise
        raise failure from None


def environment_failure(err: BaseException, what: str) -> EnvironmentFailure | None:
    """``EnvironmentFailure("what: reason")`` if the system caused ``err`` (disk full, permission
    denied, read-only, I/O error); ``None`` for any other error (a bug, shown as one)."""
    if isinstance(err, OSError) and err.errno in ENVIRONMENT_ERRNOS:
        return EnvironmentFailure(f"{what}: {err.strerror}")
    if isinstance(err, sqlite3.OperationalError) and err.sqlite_errorcode & 0xFF in SQLITE_ENVIRONMENT_CODES:
        return EnvironmentFailure(f"{what}: {err}")
    return None


def remove_stale_parts(target: Path) -> None:
    """Remove the part files/folders of ``target`` left by processes that no longer run.

    Ours are ``.NAME.PID-XXXXXXXX.part`` (:func:`atomic_path`, NAME from :func:`part_stem`) and
    a rosbag2 writer's folder beside one, ``..NAME.PID-XXXXXXXX.part.YYYYYYYY``
    (``io/writers.py``); ``XXXXXXXX`` has no dot, so the part files of another target never match.
    """
    own = re.compile(r"\.?\." + re.escape(part_stem(target)) + r"\.([1-9][0-9]{0,8})-[a-z0-9_]+\.part(\.[a-z0-9_]+)?")
    with os.scandir(target.parent) as entries:
        stale = [Path(e.path) for e in entries if (m := own.fullmatch(e.name)) and not _running(int(m[1]))]
    for part in stale:
        if part.is_dir() and not part.is_symlink():
            shutil.rmtree(part, ignore_errors=True)
        else:
            part.unlink(missing_ok=True)


def _running(pid: int) -> bool:
    """Whether process ``pid`` exists (this one included, another user's too)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def refuse_overwrite_input(target: Path, inputs: tuple) -> None:
    for src in inputs:
        if str(src) == "-":
            continue
        try:
            same = Path(src).exists() and target.exists() and os.path.samefile(src, target)
            same = same or Path(src).resolve() == target.resolve()
        except (OSError, RuntimeError):  # RuntimeError: a symlink loop (refused when written)
            same = False
        if same:
            raise UsageError(f"output {target} is the input file; choose another output path")


def write_text(path: str | Path, text: str, inputs: tuple = ()) -> None:
    """Write text atomically; ``-`` means stdout is handled by the caller."""
    with atomic_path(path, inputs) as tmp:
        tmp.write_text(text)


class _WholeWrites(io.RawIOBase):
    """File descriptor ``fd`` for writing, where a write returns only when every byte is out.

    The operating system may take part of a write (a disk filling up); the buffered writer
    above then keeps the rest, and CPython loses it when the process ends (output truncated,
    exit 0). Here a short write is continued and the failure that stopped it raised (ENOSPC
    and the like: exit 74; ``BrokenPipeError``: the reader left, a quiet exit 0).
    """

    def __init__(self, fd: int):
        super().__init__()
        self._fd: int | None = fd

    def drop(self) -> None:
        """From now on, take writes without writing them."""
        self._fd = None

    def writable(self) -> bool:
        return True

    def fileno(self) -> int:
        if self._fd is None:
            raise ValueError("standard output was given back")
        return self._fd

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        if self._fd is None:
            return len(view)
        done = 0
        while done < len(view):
            wrote = os.write(self._fd, view[done:])
            if wrote == 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += wrote
        return done


@contextlib.contextmanager
def checked_stdout() -> Iterator[None]:
    """While inside, ``sys.stdout`` writes every byte or raises: the one way a command's
    output reaches the file descriptor, whatever writes it (``click.echo``, ``sys.stdout.write``).

    Flushed on the way out (a failure there raises too). Without a file descriptor (a test
    runner's capture, a closed stdout) ``sys.stdout`` is left as it is.
    """
    stream = sys.stdout
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None
    if fd is None or isinstance(getattr(stream, "buffer", None), _CheckedBuffer):
        yield
        return
    stream.flush()
    raw = _WholeWrites(fd)
    checked = io.TextIOWrapper(_CheckedBuffer(raw), encoding=stream.encoding, errors=stream.errors,
                               line_buffering=bool(stream.line_buffering))
    sys.stdout = checked
    try:
        yield
        checked.flush()
    except BaseException:
        with contextlib.suppress(OSError, ValueError):  # what came before the error still goes out
            checked.flush()
        raise
    finally:
        sys.stdout = stream
        raw.drop()  # whatever a failed write left is not tried again when the process ends


class _CheckedBuffer(io.BufferedWriter):
    """The buffer of :func:`checked_stdout` (told apart so that it is installed once)."""


def to_jsonable(value: Any) -> Any:
    """numpy scalars/arrays → Python; non-finite floats → None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_default(value: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays (exact values, NaN kept)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store a {type(value).__name__} as JSON")


def dumps(value: Any) -> str:
    return json.dumps(to_jsonable(value), indent=2)
