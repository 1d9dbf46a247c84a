"""A named pipe (FIFO) as an input is read once: the format sniff no longer eats its first bytes
and no reopen waits for a second writer. In a batch, a pipe nobody writes to ends as a timed-out
record instead of hanging the batch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mrrtool.errors import BadInput
from mrrtool.io.detect import detect_format, read_once

EXCERPT = Path(__file__).resolve().parents[1] / "mrrtool" / "samples" / "formats" / "fault-free-excerpt.mcap"
MRRTOOL = [sys.executable, "-c", "from mrrtool.cli import main; main()"]


def feed(fifo: Path, data: bytes) -> threading.Thread:
    """Write ``data`` into ``fifo`` once a reader opens it (one writer, as `cat log > fifo`)."""
    def write() -> None:
        with open(fifo, "wb") as fh:
            fh.write(data)

    thread = threading.Thread(target=write, daemon=True)
    thread.start()
    return thread


def test_a_log_through_a_fifo_reads_as_the_file_does(tmp_path):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    writer = feed(fifo, EXCERPT.read_bytes())
    through_pipe = subprocess.run([*MRRTOOL, "convert", str(fifo), "-"], capture_output=True, timeout=120)
    writer.join(5)
    from_file = subprocess.run([*MRRTOOL, "convert", str(EXCERPT), "-"], capture_output=True, timeout=120)
    assert through_pipe.returncode == 0, through_pipe.stderr
    assert through_pipe.stdout == from_file.stdout and through_pipe.stdout.count(b"\n") == 202


def test_read_once_copies_the_pipe_and_names_it_in_errors(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    feed(fifo, b"not,a\x00log\n")
    with pytest.raises(BadInput, match=f"^{fifo}: unknown format") as caught, read_once(str(fifo)) as copy:
        assert Path(copy).read_bytes() == b"not,a\x00log\n" and Path(copy).is_file()
        detect_format(copy)
    assert str(fifo) in str(caught.value)
    assert not Path(copy).exists()  # the copy's folder is gone
    assert read_once("-").__enter__() == "-"


def test_the_format_sniff_refuses_a_pipe_instead_of_eating_it(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(BadInput, match="a named pipe"):
        detect_format(fifo)  # returns at once: the pipe is not opened


def test_a_fifo_without_a_writer_in_a_batch_is_a_timed_out_record(tmp_path):
    os.mkfifo(tmp_path / "stuck.mcap")
    start = time.monotonic()
    done = subprocess.run([*MRRTOOL, "batch", "inspect", str(EXCERPT), str(tmp_path / "stuck.mcap"), "--timeout", "2",
                           "-j", "2"], capture_output=True, text=True, timeout=60)
    assert time.monotonic() - start < 30
    records = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["exit_code"] for r in records] == [0, 74] and done.returncode == 74, done.stderr
    assert records[1]["sha256"] is None and "no result within the timeout of 2 s" in records[1]["error"]
    assert records[0]["result"]["samples"] == 201


def test_a_fifo_in_a_batch_is_read_once_and_named_in_its_record(tmp_path):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    feed(fifo, EXCERPT.read_bytes())
    done = subprocess.run([*MRRTOOL, "batch", "inspect", str(fifo), "-j", "1", "--timeout", "60"], capture_output=True,
                          text=True, timeout=120)
    record = json.loads(done.stdout)
    assert done.returncode == 0, done.stderr
    assert record["exit_code"] == 0 and record["result"]["samples"] == 201
    assert record["result"]["source"] == str(fifo) and "mrrtool-pipe-" not in done.stdout
    import hashlib

    assert record["sha256"] == hashlib.sha256(EXCERPT.read_bytes()).hexdigest()
