"""CSV that other tools open with default settings: header first, metadata in a JSON sidecar."""

import csv
import gzip
import json

import numpy as np
import pandas as pd
import pytest

from mrrtool import BadInput, read_log, write_log
from mrrtool.io.csvlog import sidecar_path


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz"])
def test_pandas_with_no_arguments_gives_the_columns(tmp_path, full_log, name):
    path = write_log(full_log, tmp_path / name)
    frame = pd.read_csv(path)
    assert frame.columns[0] == "time" and "j1/q" in frame.columns and len(frame) == full_log.n_samples
    np.testing.assert_array_equal(frame["time"].to_numpy(), full_log.t)
    np.testing.assert_array_equal(frame["j2/tau_s"].to_numpy(), full_log.tau_s[:, 1])


def test_plotjuggler_style_parse_gives_every_row(tmp_path, full_log):
    """PlotJuggler's CSV loader: line 1 is the header, fields split at commas, every other line a row."""
    path = write_log(full_log, tmp_path / "log.csv")
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    assert len(rows) == full_log.n_samples
    assert all(len(r) == len(header) for r in rows)
    assert [float(r[header.index("j1/q")]) for r in rows] == full_log.q[:, 0].tolist()


def test_sidecar_holds_the_metadata_and_lists_the_columns(tmp_path, full_log):
    path = write_log(full_log, tmp_path / "log.csv.gz")
    side = json.loads(sidecar_path(path).read_text())
    assert sidecar_path(path).name == "log.csv.gz.json"
    assert side["t0_ns"] == full_log.t0_ns and side["truth"] == full_log.truth_values
    assert side["meta"]["scenario"] == "unit-test"
    assert side["columns"] == next(csv.reader([gzip.open(path, "rt").readline()]))


def test_old_files_with_the_comment_line_still_read(tmp_path):
    path = tmp_path / "old.csv"
    path.write_text('# mrrtool {"format": "mrrtool-csv/1", "t0_ns": 1700000000000000000, '
                    '"truth": {"mass": 2.5}, "meta": {"scenario": "old"}}\n'
                    "time,j1/q,truth/angle\n0.0,0.5,1.0\n0.1,0.25,2.0\n")
    log = read_log(path)
    assert log.t0_ns == 1_700_000_000_000_000_000 and log.truth["mass"] == 2.5
    assert log.meta["scenario"] == "old"
    assert log.q[:, 0].tolist() == [0.5, 0.25] and log.truth["angle"].tolist() == [1.0, 2.0]


def test_a_csv_without_sidecar_reads_with_start_zero(tmp_path, full_log):
    path = write_log(full_log, tmp_path / "log.csv")
    sidecar_path(path).unlink()
    back = read_log(path)
    assert back.t0_ns == 0 and back.truth_values == {}
    np.testing.assert_array_equal(back.q, full_log.q)


@pytest.mark.parametrize("text, message", [
    ("[1]", "must be a JSON object"),
    ('{"t0_ns": -1}', "t0_ns must be an integer"),
    ('{"columns": "time"}', "columns must be a list of column names"),
    ('{"csv_sha256": "abc"}', "csv_sha256 a sha256"),
    ('{"csv_bytes": -1, "csv_sha256": "' + "0" * 64 + '"}', "csv_bytes must be a byte count"),
    ("{", "bad mrrtool header JSON"),
])
def test_a_damaged_sidecar_is_bad_input_naming_it(tmp_path, text, message):
    path = tmp_path / "a.csv"
    path.write_text("time,j1/q\n0,1\n0.1,2\n")
    sidecar_path(path).write_text(text)
    with pytest.raises(BadInput, match=r"a\.csv\.json: (mrrtool header )?.*" + message):
        read_log(path)


def test_a_failed_write_leaves_neither_file(tmp_path, full_log, monkeypatch):
    import mrrtool.io.csvlog as csvlog

    def broken(*args, **kwargs):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(csvlog, "_open_text_out", broken)
    with pytest.raises(Exception, match="Input/output error"):
        write_log(full_log, tmp_path / "log.csv")
    assert list(tmp_path.iterdir()) == []
