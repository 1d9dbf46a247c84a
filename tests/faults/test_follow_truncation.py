"""``--follow`` notices a new recording at the path by identity, size and the first bytes.

A file truncated and rewritten past the old read offset between two looks, or while the reader
lags behind (it never reaches the end), has the same inode and is not shorter: only its first
bytes tell. The reader must start the new file from its start, not carry on mid-file.
"""

from __future__ import annotations

import os

from mrrtool.io.follow import Reopened, follow_lines

from .conftest import until_idle


def recording(tag: str, rows: int) -> list[str]:
    return ["time,j1/dq,j1/tau_cmd,j1/tau_s"] + [f"{k * 0.001:.3f},{tag},{k},{k}" for k in range(rows)]


def write(path, lines):
    with open(path, "w") as f:  # truncates in place: same inode
        f.write("\n".join(lines) + "\n")


def test_rewritten_past_the_read_offset_between_polls(tmp_path):
    path = tmp_path / "live.csv"
    old, new = recording("1", 200), recording("2", 2000)
    write(path, old)
    it = follow_lines(str(path), poll_s=0.01)
    assert [text for _, text in until_idle(it)] == old
    inode = os.stat(path).st_ino
    write(path, new)  # longer than what was read: the size alone says nothing
    assert os.stat(path).st_ino == inode
    after = until_idle(it)
    assert after[0] == Reopened("rewritten")
    assert [text for _, text in after[1:]] == new
    assert after[1][0] == 1


def test_rewritten_while_the_reader_lags(tmp_path):
    """The reader has taken one 64 KB read of a long file and is still working through it when the
    file is rewritten: what it already read is the old file's; then the new one from its start."""
    path = tmp_path / "live.csv"
    old, new = recording("1", 20000), recording("2", 40000)
    write(path, old)
    it = follow_lines(str(path), poll_s=0.01)
    first = [next(it) for _ in range(10)]
    assert [text for _, text in first] == old[:10]
    write(path, new)
    rest = until_idle(it)
    k = next(i for i, item in enumerate(rest) if isinstance(item, Reopened))
    assert rest[k] == Reopened("rewritten")
    before = [text for _, text in rest[:k]]
    assert before == old[10 : 10 + len(before)]  # only the old file's lines, in order
    assert [text for _, text in rest[k + 1 :]] == new
