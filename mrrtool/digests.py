"""The sha256 of an input file, taken once: while a reader reads it, else when asked for.

A result names each input with its sha256 (``results.envelope``). A reader that reads a file from
its first byte to its last in order reads it through a ``HashingFile``: the bytes are hashed as
they go by, and at the end of the file the digest is remembered for that file (its device, inode,
size and modification time). A reader that seeks (MCAP, ROS1 bag, ``.db3``, a rosbag2 folder) has
the file hashed beside the read instead, in a thread (``hash_beside``; hashlib and file reads
release the GIL, so the hash takes the other core while the read goes on). ``sha256_of`` returns a
remembered digest while the file is unchanged (same identity; a folder: the same files with the
same identities), waits for one being taken, and otherwise reads the file, so the value is always
the sha256 of the bytes.
"""

from __future__ import annotations

import hashlib
import io
import os
import threading
from collections import OrderedDict
from collections.abc import Hashable
from pathlib import Path

KEPT = 64  # digests remembered (the most recent files read)
BLOCK = 1 << 20  # bytes hashed per read
_KNOWN: OrderedDict[Hashable, str] = OrderedDict()
_PENDING: dict[Hashable, threading.Thread] = {}
_LOCK = threading.Lock()


def _after_fork() -> None:
    """In a forked child: no hashing thread runs there, and the lock may have been held at the fork."""
    global _LOCK
    _LOCK = threading.Lock()
    _PENDING.clear()


os.register_at_fork(after_in_child=_after_fork)


def _identity(st: os.stat_result) -> tuple[int, int, int, int]:
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


class HashingFile(io.RawIOBase):
    """A file opened for sequential reading whose bytes are hashed as they are read.

    Read to its end in order (``readinto``/``read``, no seek), a regular file's digest is
    remembered for ``sha256_of``. Wrap it in ``io.BufferedReader`` or a decompressor as any raw
    file; it is not seekable, so a reader that seeks cannot use it by mistake.

    Parameters
    ----------
    path : str or Path
        The file; ``OSError`` (``FileNotFoundError``, ...) as ``open`` raises it.
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__()
        self._fh = open(path, "rb", buffering=0)
        st = os.fstat(self._fh.fileno())
        self._identity = _identity(st) if Path(path).is_file() else None
        self._hash = hashlib.sha256()
        self._read = 0
        self._ended = False

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        n = self._fh.readinto(b) or 0
        self._seen(memoryview(b)[:n])
        return n

    def read(self, size: int = -1) -> bytes:
        """Up to ``size`` bytes (all that are left for -1), hashed; one copy, not readinto's two."""
        data = self._fh.read(size) or b""
        self._seen(data)
        return data

    def readall(self) -> bytes:
        return self.read()

    def _seen(self, data) -> None:
        """Hash ``data``, the next bytes read; none: the end of the file (the digest remembered)."""
        if len(data):
            self._hash.update(data)
            self._read += len(data)
        elif not self._ended:
            self._ended = True
            if self._identity is not None and self._read == self._identity[2]:
                remember(self._identity, self._hash.hexdigest())

    def digest(self) -> tuple[int, str] | None:
        """``(bytes, sha256)`` of what was read, once read to the end; else None."""
        return (self._read, self._hash.hexdigest()) if self._ended else None

    def close(self) -> None:
        self._fh.close()
        super().close()


class HashingWriter(io.RawIOBase):
    """A binary file being written (``raw``) whose bytes are hashed as they are written:
    ``size`` and ``hexdigest()`` are those of the file when it is complete."""

    def __init__(self, raw) -> None:
        super().__init__()
        self._raw, self._hash, self.size = raw, hashlib.sha256(), 0

    def writable(self) -> bool:
        return True

    def write(self, b) -> int:
        view = memoryview(b).cast("B")
        n = self._raw.write(view)
        self._hash.update(view[:n])
        self.size += n
        return n

    def hexdigest(self) -> str:
        return self._hash.hexdigest()


def remember(identity: Hashable, digest: str) -> None:
    """Keep ``digest`` as the sha256 of the file of ``identity`` (device, inode, size, mtime ns;
    of a folder, its files' names and identities: ``_key``)."""
    with _LOCK:
        _KNOWN[identity] = digest
        _KNOWN.move_to_end(identity)
        while len(_KNOWN) > KEPT:
            _KNOWN.popitem(last=False)


def _files(p: Path) -> list[Path]:
    """The files whose bytes make a path's digest: the file, or a folder's files in name order."""
    return sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else [p]


def _key(p: Path) -> Hashable | None:
    """What a digest of ``p`` is remembered by: a file's identity, a folder's files' names and
    identities; None when ``p`` is neither or cannot be read."""
    try:
        if p.is_file():
            return _identity(p.stat())
        if p.is_dir():
            return tuple((str(f.relative_to(p)), *_identity(f.stat())) for f in _files(p))
    except OSError:
        pass
    return None


def _hash(p: Path) -> str | None:
    """The sha256 of the bytes of ``p`` (a folder: its files' bytes in name order); None if unreadable."""
    digest = hashlib.sha256()
    block = bytearray(BLOCK)
    view = memoryview(block)
    try:
        for f in _files(p):
            with open(f, "rb", buffering=0) as fh:
                while n := fh.readinto(block):
                    digest.update(view[:n])
    except OSError:
        return None
    return digest.hexdigest()


def hash_beside(path: str | Path) -> None:
    """Start taking the sha256 of ``path`` (a file, or a folder's files) in a thread, for
    ``sha256_of``; nothing when it is remembered or being taken already."""
    p = Path(path)
    key = _key(p)
    if key is None:
        return
    with _LOCK:
        if key in _KNOWN or key in _PENDING:
            return
        thread = _PENDING[key] = threading.Thread(target=_take, args=(p, key), name="mrrtool-sha256", daemon=True)
    thread.start()


def _take(p: Path, key: Hashable) -> None:
    """Hash ``p`` and remember the digest if ``p`` still has the identity ``key`` it had before
    (on any failure nothing is remembered, and ``sha256_of`` hashes the file itself)."""
    try:
        digest = _hash(p)
        if digest is not None and _key(p) == key:
            remember(key, digest)
    except Exception:  # a thread's error would print a traceback; sha256_of hashes the file itself
        pass
    finally:
        with _LOCK:
            _PENDING.pop(key, None)


def sha256_of(path: str | Path) -> str | None:
    """sha256 of a file (remembered from its read when unchanged since), or of a folder's files
    in name order (ROS2 bags); None if absent or unreadable."""
    p = Path(path)
    key = _key(p)
    if key is None:  # absent, or neither a file nor a folder
        return _hash(p)
    with _LOCK:
        known, pending = _KNOWN.get(key), _PENDING.get(key)
    if known is None and pending is not None:
        pending.join()
        with _LOCK:
            known = _KNOWN.get(key)
    if known is not None:
        return known
    digest = _hash(p)
    if digest is not None and _key(p) == key:
        remember(key, digest)
    return digest
