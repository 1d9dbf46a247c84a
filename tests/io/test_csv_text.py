"""CSV text as other tools and hands leave it: carriage returns, byte-order marks, Latin-1 bytes,
a sidecar naming a robot where mrrtool does not read one; each read or refused with one line."""

import gzip
import json
import subprocess
import sys

import numpy as np
import pytest

from mrrtool import BadInput, read_log, write_log
from mrrtool.io.csvlog import read_csv, sidecar_path
from mrrtool.io.topics import DEFAULT_TOPICS
from mrrtool.robot import BUILTIN

BOM = b"\xef\xbb\xbf"


def _mrrtool(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mrrtool", *args], input=stdin, capture_output=True, timeout=120)


def test_a_bare_carriage_return_in_the_header_is_exit_3_naming_the_line(tmp_path):
    """It was an internal error (exit 70) from the csv module; random bytes on stdin hit it."""
    path = tmp_path / "cr.csv"
    path.write_bytes(b"time,j1/q\r,j1/dq\n0.0,1.0,2.0\n0.1,1.5,2.5\n")
    out = _mrrtool("inspect", str(path))
    assert out.returncode == 3, out.stderr
    lines = out.stderr.decode().splitlines()
    assert len(lines) == 1 and "cr.csv: line 1: a carriage return" in lines[0] and "header" in lines[0]
    out = _mrrtool("inspect", "-", stdin=b"time,a\rb\n1,2\n")
    assert out.returncode == 3 and b"line 1: a carriage return" in out.stderr


@pytest.mark.parametrize("row", [b"0.1,1\r5", b"0.1,1\r\r\n"])
def test_a_bare_carriage_return_in_a_row_is_refused_naming_it(tmp_path, row):
    """pandas ends a line at a bare CR: ``0.1,1\\r5`` would become the rows (0.1, 1) and (5, empty)."""
    for header in (b"time,j1/q\n", b"time,a\n"):  # canonical (block parse, then the general path) and plain
        path = tmp_path / "cr.csv"
        path.write_bytes(header + b"0.0,1.0\n" + row + b"\n0.2,3\n")
        with pytest.raises(BadInput, match=r"cr\.csv: line 3, byte 6: a carriage return \(\\r\) that ends no line"):
            read_log(path)


def test_crlf_files_read_exactly(tmp_path, full_log):
    path = write_log(full_log, tmp_path / "log.csv")
    sidecar_path(path).unlink()
    path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    back = read_log(path)
    np.testing.assert_array_equal(back.q, full_log.q)
    np.testing.assert_array_equal(back.wrench, full_log.wrench)


@pytest.mark.parametrize("how", ["file", "gz", "stdin", "stdin-gz"])
def test_a_byte_order_mark_is_skipped_everywhere(tmp_path, full_log, how):
    path = write_log(full_log, tmp_path / "log.csv")
    text = BOM + path.read_bytes()
    data = gzip.compress(text, mtime=0) if how.endswith("gz") else text
    sidecar_path(path).unlink()
    if how.startswith("stdin"):
        raw = read_csv("-", dict(DEFAULT_TOPICS), data=data)
        np.testing.assert_array_equal(raw.streams["q"].values, full_log.q)
        out = _mrrtool("inspect", "-", stdin=data)
        assert out.returncode == 0 and b"j1, j2, j3" in out.stdout, out.stderr
        return
    target = tmp_path / ("bom.csv.gz" if how == "gz" else "bom.csv")
    target.write_bytes(data)
    np.testing.assert_array_equal(read_log(target).tau_s, full_log.tau_s)


@pytest.mark.parametrize("line", [1501, 2])
def test_a_latin1_byte_names_its_line_and_byte(tmp_path, line):
    """It was pandas' "'utf-8' codec can't decode byte 0xe9 in position 3", which names no row."""
    rows = ["time,a"] + [f"{k * 0.1!r},{k}" for k in range(2000)]
    stamp = rows[line - 1].split(",")[0]
    rows[line - 1] = f"{stamp},caf\xe9"
    path = tmp_path / "latin.csv"
    path.write_bytes("\n".join(rows).encode("latin-1") + b"\n")
    with pytest.raises(BadInput, match=rf"latin\.csv: line {line}, byte {len(stamp) + 5}: byte 0xe9 is not UTF-8"):
        # the CSV reader itself: format detection refuses non-UTF-8 text within its first 4 KB
        read_csv(path, dict(DEFAULT_TOPICS))
    if line > 100:
        with pytest.raises(BadInput, match=rf"line {line}, byte {len(stamp) + 5}: byte 0xe9"):
            read_log(path)


def test_a_latin1_byte_in_the_header_names_the_line(tmp_path):
    with pytest.raises(BadInput, match=r"^-: line 1, byte 9: byte 0xe9 is not UTF-8 text"):
        read_csv("-", dict(DEFAULT_TOPICS), data=b"time,caf\xe9\n0,1\n")


def test_a_sidecar_naming_a_robot_at_its_top_level_is_exit_3_naming_it(tmp_path, full_log):
    """It was silently ignored, and the analysis ran with the default robot."""
    path = write_log(full_log, tmp_path / "log.csv")
    side = json.loads(sidecar_path(path).read_text())
    side["robot"] = "ur5"
    sidecar_path(path).write_text(json.dumps(side))
    out = _mrrtool("detect-faults", str(path))
    assert out.returncode == 3, out.stderr
    message = out.stderr.decode().strip()
    assert "\n" not in message and "log.csv.json" in message and "'ur5'" in message
    assert all(name in message for name in BUILTIN) and "meta.robot" in message


def test_a_recorded_robot_that_is_not_built_in_is_refused_by_the_analysis_naming_it(tmp_path, full_log):
    """meta.robot (what ``simulate --robot FILE`` records) reads; an analysis given no robot refuses it."""
    full_log.meta["robot"] = "my-arm"
    path = write_log(full_log, tmp_path / "log.csv")
    assert read_log(path).meta["robot"] == "my-arm"
    out = _mrrtool("detect-faults", str(path))
    assert out.returncode == 3 and b"'my-arm'" in out.stderr and b"mrr-2link" in out.stderr
