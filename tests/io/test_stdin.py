"""A log on stdin: CSV from memory, a ROS1 bag, MCAP or sqlite3 file spooled and read like the file."""

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import read_log
from mrrtool.cli import cli

FORMATS = Path(__file__).resolve().parents[2] / "mrrtool" / "samples" / "formats"


@pytest.mark.parametrize("ext, fmt", [("mcap", "ros2-mcap"), ("bag", "ros1"), ("db3", "ros2-db3"), ("csv", "csv")])
def test_every_format_reads_from_stdin(ext, fmt, monkeypatch):
    import io
    import sys

    path = FORMATS / f"fault-free-excerpt.{ext}"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(path.read_bytes())))
    log = read_log("-")
    assert log.meta["format"] == fmt and log.meta["source"] in ("-", "stdin")
    np.testing.assert_array_equal(log.q, read_log(path).q)


def test_inspect_of_an_mcap_on_stdin():
    res = CliRunner().invoke(cli, ["inspect", "-"], input=(FORMATS / "fault-free-excerpt.mcap").read_bytes())
    assert res.exit_code == 0, res.output
    assert "ros2-mcap" in res.stdout and "/joint_states" in res.stdout


def test_a_truncated_mcap_on_stdin_is_bad_input_not_a_decode_error():
    data = (FORMATS / "fault-free-excerpt.mcap").read_bytes()[:100]
    res = CliRunner().invoke(cli, ["inspect", "-"], input=data)
    assert res.exit_code == 3
    assert "stdin" in res.stderr and "truncated or corrupt" in res.stderr and "UTF-8" not in res.stderr
