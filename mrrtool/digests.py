"""The sha256 of an input file, taken once: while a reader reads it, else when asked for.

A result names each input with its sha256 (``results.envelope``). A reader that reads a file from
its first byte to its last in order reads it through a ``HashingFile``: the bytes are hashed as
they go by, and at the end of the file the digest is remembered for that file (its device, inode,
size and modification time). ``sha256_of`` returns a remembered digest while the file is unchanged
(same identity) and otherwise reads the file, so the value is always the sha256 of the bytes.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections import OrderedDict
from pathlib import Path

KEPT = 64  # digests remembered (the most recent files read)
_KNOWN: OrderedDict[tuple[int, int, int, int], str] = OrderedDict()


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


def remember(identity: tuple[int, int, int, int], digest: str) -> None:
    """Keep ``digest`` as the sha256 of the file of ``identity`` (device, inode, size, mtime ns)."""
    _KNOWN[identity] = digest
    _KNOWN.move_to_end(identity)
    while len(_KNOWN) > KEPT:
        _KNOWN.popitem(last=False)


def sha256_of(path: str | Path) -> str | None:
    """sha256 of a file (remembered from its read when unchanged since), or of a folder's files
    in name order (ROS2 bags); None if absent or unreadable."""
    p = Path(path)
    if p.is_file():
        try:
            known = _KNOWN.get(_identity(p.stat()))
        except OSError:
            return None
        if known is not None:
            return known
    files = sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else [p]
    digest = hashlib.sha256()
    try:
        for f in files:
            with open(f, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()
