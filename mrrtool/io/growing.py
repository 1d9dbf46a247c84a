"""A regular file read as it is written, like ``tail -F`` (``detect-faults --follow``).

``GrowingFile`` reads a file from its start as bytes arrive and notices when the path names a new
recording: another file (device and inode differ: the old one was moved or deleted and a new one
made), a shorter one (truncated), or the same file rewritten from its start — a truncation and
regrowth past the read offset between two looks, or while the reader lags behind, which the size
alone cannot tell: the first bytes (``FINGERPRINT``) then differ from those read before. The check
runs on every read, not only at the end of the file, so a reader that never catches up still
notices.
"""

from __future__ import annotations

import os
import stat

from ..errors import BadInput

FINGERPRINT = 4096  # leading bytes compared to tell a rewritten file from the one being read


class GrowingFile:
    """A regular file at ``path``, read from ``offset`` on (``read``, ``read_at``) as it grows.

    Raises
    ------
    BadInput
        The file cannot be opened.
    """

    def __init__(self, path: str):
        self.path = path
        self.fd = -1
        self._open()

    def _open(self) -> None:
        try:
            self.fd = os.open(self.path, os.O_RDONLY)
        except OSError as err:
            raise BadInput(f"{self.path}: cannot read the log: {err.strerror}") from None
        st = os.fstat(self.fd)
        self.regular = stat.S_ISREG(st.st_mode)
        self.identity = (st.st_dev, st.st_ino)
        self._offset = 0
        self.head = b""  # the first bytes read (up to FINGERPRINT), as read

    @property
    def offset(self) -> int:
        """Where the reader is (bytes from the start); also the descriptor's position, so that tools
        watching the process (``/proc/PID/fdinfo``, ``lsof``) see how far it has read."""
        return self._offset

    @offset.setter
    def offset(self, value: int) -> None:
        self._offset = value
        os.lseek(self.fd, value, os.SEEK_SET)

    def size(self) -> int:
        """The file's current size in bytes."""
        return os.fstat(self.fd).st_size

    def read(self, n: int) -> bytes:
        """Up to ``n`` bytes from ``offset`` on (b"" when nothing new is there); advances ``offset``."""
        if not self.regular:  # a pipe or device: read on, no offsets
            return os.read(self.fd, n)
        data = self.read_at(self.offset, n)
        self.offset += len(data)
        return data

    def read_at(self, offset: int, n: int) -> bytes:
        """Up to ``n`` bytes at ``offset`` (does not move ``offset``); keeps the fingerprint."""
        data = os.pread(self.fd, n, offset)
        if offset < FINGERPRINT and offset <= len(self.head) and len(self.head) < FINGERPRINT:
            self.head = (self.head[:offset] + data)[:FINGERPRINT]
        return data

    def renewed(self) -> str | None:
        """``"replaced"``, ``"truncated"`` or ``"rewritten"`` when the path now names a new
        recording (then reopened: ``offset`` 0), else None."""
        if not self.regular:
            return None
        try:
            now = os.stat(self.path)
        except FileNotFoundError:  # moved away, the new one not made yet: keep reading the old
            return None
        if (now.st_dev, now.st_ino) != self.identity:
            reason = "replaced"
        elif now.st_size < self.offset:
            reason = "truncated"
        elif self.head and os.pread(self.fd, len(self.head), 0) != self.head:
            reason = "rewritten"
        else:
            return None
        self.close()
        self._open()
        return reason

    def close(self) -> None:
        """Close the descriptor (idempotent)."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
