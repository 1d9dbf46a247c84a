"""No input is ever overwritten: every output path of a command is compared with every input path
(robot files, calibration, logs, door JSON) before it runs — through symlinks, hard links, ``./``
and absolute paths — and refused with exit 2 naming both options; the file stays byte-identical."""

from __future__ import annotations

import os

import click
import pytest
from cli_walk import commands
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.commands import _types as T
from mrrtool.errors import UsageError
from mrrtool.output import write_text


@pytest.fixture()
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    assert runner.invoke(cli, ["simulate", "fault-experiment", "--duration", "0.2", "-o", "in.csv"]).exit_code == 0
    for name, robot in (("robot.toml", "mrr-2link"), ("mm.toml", "mobile-mrr")):
        res = runner.invoke(cli, ["robot", "show", robot])
        (tmp_path / name).write_text(res.stdout)
    (tmp_path / "door.json").write_text('{"schema": "mrrtool.door/1"}\n')
    (tmp_path / "cal.csv").write_text('{"schema": "mrrtool.fault-calibration/1"}\n')
    return tmp_path


CASES = [
    (["detect-faults", "calibrate", "in.csv", "--robot", "robot.toml", "-o", "robot.toml"], "robot.toml", "--robot"),
    (["simulate", "fault-experiment", "--robot", "robot.toml", "-o", "robot.toml", "--format", "csv"], "robot.toml",
     "--robot"),
    (["estimate-door", "in.csv", "--robot", "mm.toml", "-o", "mm.toml"], "mm.toml", "--robot"),
    (["plan-path", "door.json", "--robot", "mm.toml", "-o", "mm.toml"], "mm.toml", "--robot"),
    (["detect-faults", "in.csv", "--threshold", "adaptive", "--calibration", "cal.csv", "--residuals", "cal.csv"],
     "cal.csv", "--calibration"),
    (["detect-faults", "in.csv", "--residuals", "./in.csv"], "in.csv", "LOG"),
    (["identify-friction", "in.csv", "--robot", "robot.toml", "--write-robot", "robot.toml"], "robot.toml", "--robot"),
    (["plan-path", "door.json", "-o", "door.json"], "door.json", "DOOR_JSON"),
    (["convert", "in.csv", "./in.csv"], "in.csv", "IN"),
    (["report", "--faults", "in.csv", "-o", "in.csv"], "in.csv", "--faults"),
]


@pytest.mark.parametrize("args, victim, source", CASES)
def test_output_over_an_input_is_refused(files, args, victim, source):
    before = (files / victim).read_bytes()
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2, result.output
    assert "is the input file" in result.output and source in result.output, result.output
    assert (files / victim).read_bytes() == before


@pytest.mark.parametrize("alias", ["symlink", "hardlink", "absolute"])
def test_the_same_file_under_another_name_is_refused(files, alias):
    before = (files / "robot.toml").read_bytes()
    if alias == "symlink":
        os.symlink("robot.toml", files / "other.toml")
        out = "other.toml"
    elif alias == "hardlink":
        os.link(files / "robot.toml", files / "other.toml")
        out = "other.toml"
    else:
        out = str(files / "sub" / ".." / "robot.toml")
        (files / "sub").mkdir()
    result = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--duration", "0.2", "--robot", "robot.toml",
                                      "-o", out, "--format", "csv"])
    assert result.exit_code == 2 and "is the input file --robot robot.toml" in result.output, result.output
    assert (files / "robot.toml").read_bytes() == before


def test_a_built_in_robot_name_is_not_an_input_file(files):
    result = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--duration", "0.2", "--robot", "mrr-2link",
                                      "-o", "mrr-2link", "--format", "csv"])
    assert result.exit_code == 0, result.output
    assert (files / "mrr-2link").read_text().startswith("time,") or (files / "mrr-2link").stat().st_size > 0


def test_library_callers_keep_the_inputs_guard(tmp_path):
    src = tmp_path / "a.csv"
    src.write_text("keep")
    with pytest.raises(UsageError, match="is the input file"):
        write_text(tmp_path / "." / "a.csv", "new", inputs=(str(src),))
    assert src.read_text() == "keep"


def test_every_path_option_has_its_role():
    """Outputs are OutputFile, robots RobotSpec, logs and other read paths InputFile: the guard sees them all."""
    outputs = {"--out", "--plot", "--residuals", "--write-robot"}
    wrong = []
    for path, cmd in commands():
        for p in cmd.params:
            name = p.opts[-1]
            if name in outputs and not isinstance(p.type, T.OutputFile):
                wrong.append((path, name, "output"))
            if name == "--robot" and not isinstance(p.type, T.RobotSpec):
                wrong.append((path, name, "robot"))
            if isinstance(p, click.Argument) and p.metavar in ("LOG", "FAULT_FREE_LOG", "DOOR_JSON", "IN") and \
                    not isinstance(p.type, T.InputFile):
                wrong.append((path, name, "input"))
    assert wrong == []
