"""One progress display: click's bar on a terminal, a plain line at most every 30 s elsewhere,
nothing with --quiet (which every command takes)."""

from __future__ import annotations

import io

import pytest
from click.testing import CliRunner

import mrrtool
from mrrtool import progress
from mrrtool.cli import cli
from mrrtool.commands import SUMMARIES


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_when_stderr_is_not_a_terminal(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    out = io.StringIO()
    bar = progress.progress_bar("reading run.mcap", out)
    for done in range(0, 101, 10):
        bar(done, 100)
        clock[0] += 7.0  # a call every 7 s: a line once 30 s have passed since the last one
    bar.close()  # the end was shown already: no second line for it
    assert out.getvalue().splitlines() == ["mrrtool: reading run.mcap: 50/100 (50 %), 35 s",
                                           "mrrtool: reading run.mcap: 100/100 (100 %), 70 s"]
    bar = progress.progress_bar("batch", out := io.StringIO())
    bar(1, 4)
    clock[0] += 31.0
    bar.close()  # a long task that ended between two lines: where it ended
    assert out.getvalue() == "mrrtool: batch: 1/4 (25 %), 31 s\n"


def test_a_short_task_prints_nothing_off_a_terminal():
    out = io.StringIO()
    with progress.progress_bar("batch", out) as bar:
        bar(1, 2)
        bar(2, 2)
    assert out.getvalue() == ""


def test_a_bar_on_a_terminal():
    out = Terminal()
    with progress.progress_bar("batch", out) as bar:
        for k in range(1, 4):
            bar(k, 3)
    assert "batch" in out.getvalue() and "3/3" in out.getvalue()


def test_quiet_gives_no_display():
    assert progress.progress_bar("x", Terminal(), quiet=True) is None


@pytest.mark.parametrize("name", sorted(SUMMARIES))
def test_every_command_takes_quiet(name):
    res = CliRunner().invoke(cli, [name, "--help"])
    assert res.exit_code == 0
    group = cli.get_command(None, name)
    commands = [group] if not hasattr(group, "commands") else list(group.commands.values())
    for command in commands:
        assert "--quiet" in {o for p in command.params for o in p.opts}, f"{name} {command.name}"


def test_quiet_leaves_out_the_informational_lines(tmp_path):
    log = str(mrrtool.samples_dir() / "formats" / "fault-free-excerpt.csv")
    loud = CliRunner().invoke(cli, ["detect-faults", log, "--threshold", "cusum"])
    quiet = CliRunner().invoke(cli, ["detect-faults", log, "--threshold", "cusum", "--quiet"])
    assert loud.exit_code == quiet.exit_code == 0
    assert "mrrtool: no --robot given" in loud.stderr and "mrrtool: no --robot given" not in quiet.stderr
    assert quiet.stdout == loud.stdout
