"""docs/real-data.md runs as written: every ``$ mrrtool ...`` line of its console blocks is run
through the CLI on the bundled file, and its output must be the one the page shows."""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "real-data.md"


def console_examples(text: str) -> list[tuple[str, str]]:
    """(command, shown output) of every ``$ `` line in the ```console blocks of ``text``; a command
    line ending in a backslash continues on the next line."""
    examples: list[tuple[str, str]] = []
    for block in re.findall(r"^```console\n(.*?)^```$", text, flags=re.S | re.M):
        lines = block.splitlines()
        i = 0
        while i < len(lines):
            assert lines[i].startswith("$ "), f"console block line {lines[i]!r} is neither a command nor its output"
            command = lines[i][2:]
            while command.endswith("\\"):
                i += 1
                command = command[:-1] + lines[i].strip()
            i += 1
            start = i
            while i < len(lines) and not lines[i].startswith("$ "):
                i += 1
            examples.append((command, "\n".join(lines[start:i])))
    return examples


def expected_exit(shown: str) -> tuple[str, int]:
    """The output a console example shows and its exit code: 0, or N after a last line ``(exit N)``."""
    *lines, last = shown.split("\n")
    found = re.fullmatch(r"\(exit (\d+)\)", last)
    return ("\n".join(lines), int(found.group(1))) if found else (shown, 0)


def test_console_examples_are_parsed_with_their_output():
    text = "```console\n$ mrrtool a \\\n    --b c\nout 1\nout 2\n$ mrrtool d\n```\n"
    assert console_examples(text) == [("mrrtool a --b c", "out 1\nout 2"), ("mrrtool d", "")]


EXAMPLES = console_examples(DOC.read_text(encoding="utf-8"))


def test_the_page_walks_a_recording_of_another_robot_through_its_refusals():
    """The non-MRR section: the PR2 read stops (exit 3, naming robot from-urdf), the Jackal's driving
    path is no door (exit 4, --force named)."""
    codes = {c: expected_exit(out) for c, out in EXAMPLES if "ros-robot_state_publisher" in c or "localization" in c}
    assert sorted(code for _, code in codes.values()) == [3, 3, 4]
    assert all("robot from-urdf" in out for c, (out, code) in codes.items() if code == 3)
    assert all("not a circular arc" in out and "--force" in out for c, (out, code) in codes.items() if code == 4)


def test_the_page_shows_inspect_and_a_plotted_analysis():
    commands = [shlex.split(c)[:2] for c, _ in EXAMPLES]
    assert ["mrrtool", "inspect"] in commands and ["mrrtool", "identify-friction"] in commands
    assert any("--plot" in c for c, _ in EXAMPLES)


def test_the_page_points_only_inside_the_repository():
    text = DOC.read_text(encoding="utf-8")
    assert "../" not in text and "/work/" not in text and "http" not in text
    for command, _ in EXAMPLES:
        for arg in shlex.split(command):
            if arg.startswith(("tests/", "docs/")):
                assert (ROOT / arg).is_file(), f"{arg} is not a file of the repository"
    for target in re.findall(r"\]\(([^)]+)\)", text):
        assert (DOC.parent / target).is_file(), f"link {target} is not a file of the repository"


@pytest.mark.parametrize("command,shown", EXAMPLES, ids=[shlex.split(c)[1] for c, _ in EXAMPLES])
def test_command_prints_what_the_page_shows(command, shown, tmp_path, monkeypatch):
    # the page's paths are relative to the repository root; outputs (the plot) go to a scratch folder
    for top in ("tests", "docs"):
        (tmp_path / top).symlink_to(ROOT / top, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    args = shlex.split(command)
    assert args[0] == "mrrtool"
    result = CliRunner().invoke(cli, args[1:])
    shown, code = expected_exit(shown)
    assert result.exit_code == code, result.output
    assert result.output.rstrip("\n") == shown
    if "--plot" in args:
        plot = tmp_path / args[args.index("--plot") + 1]
        assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_inertia_on_the_page_is_the_saturated_torque_over_the_acceleration():
    """The hand check the page gives: M = 0.7 / (slope of velocity while the torque is at 0.7)."""
    data = np.genfromtxt(ROOT / "tests/data/external/plotjuggler-datasamples/motor_data.csv", delimiter=",",
                         names=True)
    on_limit = data["torque"] == 0.7
    slope = np.polyfit(data["t"][on_limit], data["velocity"][on_limit], 1)[0]
    shown = dict(EXAMPLES)
    (fit,) = [out for c, out in shown.items() if "--fit-inertia" in c]
    m = float(re.search(r"^  M +(\S+)", fit, flags=re.M).group(1))
    assert m == pytest.approx(0.7 / slope, rel=0.01)
    assert round(0.7 / slope, 4) == 0.0130


def test_columns_in_the_robot_file_map_like_the_command_line(tmp_path, monkeypatch):
    """The page's alternative to --topic: a [columns.motor] table gives the same fit, printed alike."""
    (command, shown), = [(c, out) for c, out in EXAMPLES if "--fit-inertia" in c]
    robot = tmp_path / "motor.toml"
    robot.write_text((ROOT / "docs/examples/motor.toml").read_text(encoding="utf-8")
                     + '\n[columns.motor]\ndq = "velocity"\ntau_cmd = "torque"\n', encoding="utf-8")
    monkeypatch.chdir(ROOT)
    args = shlex.split(command)[1:]
    for flag in ("--topic", "--topic", "--plot"):
        del args[args.index(flag):args.index(flag) + 2]
    args[args.index("--robot") + 1] = str(robot)
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert result.output.rstrip("\n") == shown.replace("mrrtool: wrote friction.png\n", "")
