"""Reader errors name Python parameters; the command line adds the flag that fixes them
(that no library text names a flag is checked for the whole package in tests/test_layering.py)."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog, MissingSignal, read_log, write_log
from mrrtool.cli import cli
from mrrtool.errors import InvalidParameter
from mrrtool.io.errors import TopicNotFound, UnsortedTimestamps


def test_unsorted_timestamps_name_the_parameter_and_the_cli_the_flag(tmp_path):
    src = tmp_path / "uns.csv"
    src.write_text("time,j1/q\n0,1\n0.2,2\n0.1,3\n")
    with pytest.raises(UnsortedTimestamps, match=r"decreasing timestamps .*sort=True"):
        read_log(src)
    res = CliRunner().invoke(cli, ["convert", str(src), str(tmp_path / "o.csv")])
    assert res.exit_code == 3 and "use --sort to sort and drop duplicates" in res.stderr


def test_topic_overrides_name_the_parameter_and_the_cli_the_flag(tmp_path):
    t = np.arange(10) * 0.01
    log = write_log(JointLog(t=t, joint_names=("a",), q=t[:, None]), tmp_path / "a.mcap")
    with pytest.raises(TopicNotFound, match=r"topics q=/nope: no such topic; topics present: /joint_states") as err:
        read_log(log, topics={"q": "/nope"})
    assert isinstance(err.value, MissingSignal) and err.value.signals == ("q",)
    with pytest.raises(InvalidParameter, match=r"^topics: zz=\.\.\.: unknown signal") as bad:
        read_log(log, topics={"zz": "/x"})
    assert bad.value.parameter == "topics"
    out = str(tmp_path / "o.csv")
    res = CliRunner().invoke(cli, ["convert", str(log), out, "--topic", "q=/nope"])
    assert res.exit_code == 3 and f"{log}: --topic q=/nope: no such topic" in res.stderr
    res = CliRunner().invoke(cli, ["convert", str(log), out, "--topic", "q=/joint_states:speed"])
    assert res.exit_code == 3 and "--topic q=/joint_states:speed: JointState has no field 'speed'" in res.stderr
    res = CliRunner().invoke(cli, ["convert", str(log), out, "--topic", "zz=/x"])
    assert res.exit_code == 2 and "--topic zz=...: unknown signal" in res.stderr
