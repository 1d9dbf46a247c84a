"""Canonical CSVs large enough (8 MB of text and more) to be parsed by several threads
(``csv_blocks.parse_rows``), plain and gzip: exact values, the input's sha256 taken in the same
pass, and every damage deep in the file still refused naming its line, in every thread; each
test on both block parsers (``parser``: pandas' C reader, or the compiled one, ``csv_kernel``)."""

import gzip
import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from mrrtool import BadInput, read_log
from mrrtool.digests import sha256_of
from mrrtool.io import csvlog
from mrrtool.io.csvlog import parse_float_csv, read_csv
from mrrtool.io.topics import DEFAULT_TOPICS

ROWS = 40_000  # 13 columns of repr text: about 11 MB, above the threaded size


@pytest.fixture(autouse=True, params=["pandas", "compiled"])
def parser(request, monkeypatch):
    """The block parser read_log takes: the compiled one from any size, or never (the choice
    ``csvlog`` makes from the text's size and whether numba runs in the process)."""
    compiled = request.param == "compiled"
    monkeypatch.setattr(csvlog, "KERNEL_BYTES", 0 if compiled else 1 << 62)
    monkeypatch.setattr(csvlog, "compiled_code_runs", lambda: False)
    return request.param


def _text(rows: int = ROWS, seed: int = 5) -> tuple[bytes, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    cols = {"time": np.arange(rows) / 1000.0}
    for j in ("j1", "j2", "j3", "j4"):
        for s, scale in (("q", 1.0), ("dq", 10.0), ("tau_s", 100.0)):
            cols[f"{j}/{s}"] = rng.normal(size=rows) * scale * 10.0 ** rng.integers(-12, 3, size=rows)
    cols["j2/q"][::997] = -0.0  # a negative zero now and then, written as repr's -0.0
    block = np.column_stack(list(cols.values())).tolist()
    body = "".join(",".join(map(repr, row)) + "\n" for row in block)
    return (",".join(cols) + "\n" + body).encode(), cols


@pytest.fixture(scope="module")
def csv_text():
    return _text()


def _check(log, cols) -> None:
    assert log.n_samples == ROWS
    np.testing.assert_array_equal(log.t.view(np.uint64), cols["time"].view(np.uint64))
    for s in ("q", "dq", "tau_s"):
        want = np.column_stack([cols[f"{j}/{s}"] for j in log.joint_names])
        np.testing.assert_array_equal(getattr(log, s).view(np.uint64), want.view(np.uint64))  # -0.0 too


@pytest.mark.parametrize("gz", [False, True])
def test_a_large_canonical_csv_reads_exactly_in_threads_with_its_sha256(tmp_path, csv_text, gz):
    text, cols = csv_text
    assert len(text) > 8 << 20  # the threaded path (on 2 cores or more)
    path = tmp_path / ("big.csv.gz" if gz else "big.csv")
    path.write_bytes(gzip.compress(text, compresslevel=1, mtime=0) if gz else text)
    _check(read_log(path), cols)
    assert sha256_of(path) == hashlib.sha256(path.read_bytes()).hexdigest()  # taken during the read
    names = list(cols)
    start = text.index(b"\n") + 1
    for threads in (2, 3):  # whatever the machine's cores
        blocks = parse_float_csv(text, start, names, [[0], list(range(1, len(names)))], threads=threads, min_split=0)
        got = np.column_stack(blocks)
        np.testing.assert_array_equal(got.view(np.uint64), np.column_stack(list(cols.values())).view(np.uint64))


def test_integer_cells_with_a_zero_in_a_large_file_keep_the_sign_of_minus_zero(tmp_path, csv_text):
    """%.17g writes -0.0 as ``-0`` and integers without a point: a column read as integers is
    read again as floats, in threads too."""
    text, cols = csv_text
    lines = text.decode().split("\n")
    for k in range(1, 30_000):
        cells = lines[k].split(",")
        cells[4] = ("-0", "0", "3")[k % 3]  # j2/q
        lines[k] = ",".join(cells)
    path = tmp_path / "ints.csv"
    path.write_text("\n".join(lines))
    log = read_csv(path, DEFAULT_TOPICS)
    q2 = log.streams["q"].values[:, 1]
    assert np.array_equal(np.signbit(q2[:29_999]), np.arange(1, 30_000) % 3 == 0)
    assert np.array_equal(q2[:29_999], np.array([-0.0, 0.0, 3.0])[np.arange(1, 30_000) % 3])
    np.testing.assert_array_equal(q2[29_999:].view(np.uint64), cols["j2/q"][29_999:].view(np.uint64))


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize("damage, words", [
    (lambda line: line.replace(",", ",x", 1), ["column j1/q, row 35001: expected a number, found 'x"]),
    (lambda line: line + ",1.5", ["row 35001", "fields"]),
    (lambda line: line.replace(",", "\r", 1), ["line 35001, byte", "carriage return"]),
    (lambda line: line[:5] + "\xe9" + line[5:], ["line 35001, byte 6: byte 0xe9 is not UTF-8"]),
])
def test_damage_deep_in_a_large_file_is_refused_naming_its_line(tmp_path, csv_text, gz, damage, words):
    """Found by one of the threads (or the dealing one), the file goes to the general path, which
    names the line; nothing else is reported (one line, exit 3)."""
    text, _ = csv_text
    lines = text.split(b"\n")
    lines[35_000] = damage(lines[35_000].decode()).encode("latin-1")
    raw = b"\n".join(lines)
    path = tmp_path / ("bad.csv.gz" if gz else "bad.csv")
    path.write_bytes(gzip.compress(raw, compresslevel=1, mtime=0) if gz else raw)
    with pytest.raises(BadInput) as err:
        read_log(path)
    assert all(w in str(err.value) for w in words), str(err.value)
    if gz and "fields" in words:  # the command: one line, exit 3
        out = subprocess.run([sys.executable, "-m", "mrrtool", "inspect", str(path)], capture_output=True, timeout=120)
        assert out.returncode == 3 and len(out.stderr.decode().splitlines()) == 1, out.stderr


def test_a_gzip_file_damaged_deep_inside_is_bad_input_naming_it(tmp_path, csv_text):
    text, _ = csv_text
    packed = bytearray(gzip.compress(text, compresslevel=1, mtime=0))
    packed[len(packed) * 3 // 4] ^= 0x55
    path = tmp_path / "damaged.csv.gz"
    path.write_bytes(bytes(packed))
    with pytest.raises(BadInput, match="damaged.csv.gz"):
        read_log(path)


def test_blank_lines_and_a_last_line_without_its_end_in_threads(tmp_path, csv_text):
    text, cols = csv_text
    lines = text.split(b"\n")
    for k in (39_000, 20_000, 20_000, 3, 1):
        lines.insert(k, b"")
    path = tmp_path / "gaps.csv"
    path.write_bytes(b"\r\n".join(lines).rstrip(b"\r\n"))
    _check(read_log(path), cols)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork")
def test_the_blocks_are_the_process_own_memory_after_a_fork(csv_text):
    """The signal blocks live in private maps of their own (``csv_blocks._empty``): a forked
    child (a ``batch --jobs`` worker) writing into them leaves the parent's values as they were."""
    text, cols = csv_text
    start = text.index(b"\n") + 1
    blocks = parse_float_csv(text, start, list(cols), [[0], list(range(1, len(cols)))], threads=2, min_split=0)
    before = blocks[1].copy()
    pid = os.fork()
    if pid == 0:  # the child: overwrite, then leave at once
        blocks[1][:] = 7.0
        os._exit(0 if np.all(blocks[1] == 7.0) else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    np.testing.assert_array_equal(blocks[1].view(np.uint64), before.view(np.uint64))


def test_blocks_beyond_the_memory_at_hand_are_a_memory_error_as_numpy_gives():
    """A map the system refuses is a MemoryError (the commands' "out of memory", exit 74), as
    ``np.empty`` gives, not an OSError: here 4 GB of blocks under a 2 GB address-space limit."""
    script = ("import resource; resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
              "from mrrtool.io.csv_blocks import _empty\n"
              "try:\n    _empty(1 << 28, 2)\nexcept MemoryError as err:\n    print('MemoryError', err)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.stdout.startswith("MemoryError Unable to allocate 4.00 GiB for the blocks"), done.stdout + done.stderr
