"""Computed series (``JointLog.derived``: a detector's residuals...) are their own group, not ground
truth: ``derived/NAME`` CSV columns, a ``/mrrtool/derived`` topic, kept bit for bit by every format."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog, read_log, write_log
from mrrtool.cli import cli
from mrrtool.errors import BadInput


def _log() -> JointLog:
    rng = np.random.default_rng(7)
    t = np.arange(200) / 100.0
    return JointLog(t=t, joint_names=("j1",), q=rng.normal(size=(200, 1)),
                    truth={"tau_act_j1": rng.normal(size=200), "fault_time": 1.5},
                    derived={"e_j1": rng.normal(size=200) * 1e-3, "alarm_j1": (t > 1.2).astype(float)})


@pytest.mark.parametrize("suffix", [".csv", ".csv.gz", ".mcap", ".bag", ".db3"])
def test_derived_series_round_trip_apart_from_truth(tmp_path, suffix):
    log = _log()
    back = read_log(write_log(log, tmp_path / f"log{suffix}"))
    assert set(back.derived) == {"e_j1", "alarm_j1"} and set(back.truth_series) == {"tau_act_j1"}
    for name, series in log.derived.items():
        assert np.array_equal(back.derived[name], series), name
    assert np.array_equal(back.truth_series["tau_act_j1"], log.truth["tau_act_j1"])


def test_convert_keeps_the_group(tmp_path):
    log = _log()
    src = write_log(log, tmp_path / "log.mcap")
    for name in ("copy.bag", "copy.csv"):  # a topic copy, and a decode into columns
        result = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / name)])
        assert result.exit_code == 0, result.output
        assert np.array_equal(read_log(tmp_path / name).derived["e_j1"], log.derived["e_j1"]), name
    header = (tmp_path / "copy.csv").read_text().splitlines()[0].split(",")
    assert "derived/e_j1" in header and "truth/tau_act_j1" in header and "truth/e_j1" not in header


def test_a_derived_series_of_the_wrong_length_names_itself():
    with pytest.raises(BadInput, match=r"derived/e_j1: expected 200 numbers"):
        JointLog(t=np.arange(200) / 100.0, joint_names=("j1",), derived={"e_j1": np.zeros(199)})
