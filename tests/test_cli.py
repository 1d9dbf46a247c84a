"""The CLI conventions: exit codes, one-line errors, JSON on stdout, help with examples."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import __version__, read_log, write_log
from mrrtool.cli import cli

SAMPLES = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"


def run(*args, input=None):
    return CliRunner().invoke(cli, [str(a) for a in args], input=input)


def test_version():
    result = run("--version")
    assert result.exit_code == 0 and __version__ in result.stdout


def test_every_command_help_has_an_example():
    names = cli.list_commands(None)
    assert {"inspect", "convert", "robot", "simulate"} <= set(names)
    for name in names:
        result = run(name, "--help")
        assert result.exit_code == 0, (name, result.output)
        assert "Example" in result.stdout, name


def test_robot_show_prints_a_file_that_loads(tmp_path):
    result = run("robot", "show", "mobile-mrr")
    path = tmp_path / "r.toml"
    path.write_text(result.stdout)
    again = run("robot", "show", path)
    assert again.exit_code == 0 and again.stdout == result.stdout


def test_inspect_json(tmp_path, full_log):
    path = write_log(full_log, tmp_path / "run.csv")
    result = run("inspect", path, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["schema"] == "mrrtool.inspect/2" and data["format"] == "csv"
    assert data["joint_names"] == ["j1", "j2", "j3"] and data["samples"] == 400
    assert data["signals"]["tau_s"] == ["j1", "j2", "j3"] and data["signals"]["wrench"][0] == "fx"
    assert data["duration_s"] == pytest.approx(0.399)
    assert data["start"].startswith("2023-11-14T22:13:20.123")
    assert data["inputs"][0]["sha256"] and "fault_type" in data["truth"]


def test_inspect_reports_gaps_and_nonfinite_instead_of_failing(tmp_path):
    t = np.r_[np.arange(10) / 100, 1.0 + np.arange(10) / 100]
    rows = "\n".join(f"{x},{'nan' if k == 3 else k}" for k, x in enumerate(t))
    path = tmp_path / "g.csv"
    path.write_text("time,j1/q\n" + rows + "\n")
    data = json.loads(run("inspect", path, "--json").stdout)
    assert data["gaps"]["q"]["count"] == 1 and data["gaps"]["q"]["longest_s"] == pytest.approx(0.91)
    assert data["nonfinite"]["q"] == {"count": 1, "first_t_s": 0.03, "first_column": "j1", "per_column": {"j1": 1}}
    assert any("non-finite" in p for p in data["problems"])


def test_convert_round_trip_and_refuses_output_equal_input(tmp_path, full_log):
    src = write_log(full_log, tmp_path / "a.csv")
    before = src.read_bytes()
    result = run("convert", src, tmp_path / "b.csv.gz")
    assert result.exit_code == 0, result.output
    np.testing.assert_array_equal(read_log(tmp_path / "b.csv.gz").tau_s, full_log.tau_s)
    same = run("convert", src, src)
    assert same.exit_code == 2 and "is the input file" in same.stderr
    assert src.read_bytes() == before


@pytest.mark.parametrize(
    "setup, code, message",
    [
        (lambda p: None, 3, "no such file"),
        (lambda p: p.write_bytes(b""), 3, "empty file"),
        (lambda p: p.write_bytes(b"\x00\x99junk\x00"), 3, "unknown format"),
        (lambda p: p.write_text("time,j1/q\n0,1\n0,2\n"), 3, "duplicate timestamps"),
        (lambda p: p.write_text('# mrrtool [1, 2]\ntime,j1/q\n0,1\n'), 3, "header must be a JSON object"),
        (lambda p: p.write_text('# mrrtool {"t0_ns": "abc"}\ntime,j1/q\n0,1\n'), 3, "t0_ns must be an integer"),
    ],
)
def test_bad_input_gets_one_line_and_exit_code(tmp_path, setup, code, message):
    path = tmp_path / "in.dat"
    setup(path)
    result = run("inspect", path) if message != "duplicate timestamps" else run("convert", path, tmp_path / "o.csv")
    assert result.exit_code == code, result.output
    assert message in result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "o.csv").exists()  # no half-written output


def test_failed_conversion_leaves_no_partial_output(tmp_path):
    src = tmp_path / "bad.csv"
    src.write_text("time,j1/q\n0,1\n0.1,nan\n")
    out = tmp_path / "out.csv"
    result = run("convert", src, out)
    assert result.exit_code == 3 and not out.exists()
    assert not list(tmp_path.glob(".out.csv*"))


def test_unknown_output_extension_is_a_usage_error(tmp_path, full_log):
    src = write_log(full_log, tmp_path / "a.csv")
    result = run("convert", src, tmp_path / "a.xyz")
    assert result.exit_code == 2 and "cannot tell the output format" in result.stderr


def test_plot_with_an_unknown_extension_is_a_usage_error(tmp_path):
    src = tmp_path / "passive.csv.gz"
    src.write_bytes((SAMPLES / "passive-test.csv.gz").read_bytes())
    result = run("replay-controller", "passive", src, "--plot", tmp_path / "fig.nonsense")
    assert result.exit_code == 2 and "fig.nonsense" in result.stderr and "Traceback" not in result.stderr
    assert not list(tmp_path.glob("*fig*"))


def test_output_onto_an_existing_folder_is_refused_and_the_folder_kept(tmp_path, full_log):
    src = write_log(full_log, tmp_path / "a.csv")
    folder = tmp_path / "out.csv"
    folder.mkdir()
    (folder / "keep.txt").write_text("precious")
    result = run("convert", src, folder)
    assert result.exit_code == 2 and "is an existing folder" in result.stderr
    assert (folder / "keep.txt").read_text() == "precious"


@pytest.mark.parametrize("command", [["estimate-door", "x.csv"], ["identify-friction", "x.csv"],
                                     ["detect-faults", "x.csv"], ["replay-controller", "x.csv"],
                                     ["plan-path", "door.json"], ["simulate", "door-task", "-o", "o.csv"]])
def test_unknown_plot_format_is_refused_before_any_work(tmp_path, command):
    result = run(*command, "--plot", tmp_path / "fig.xyz")
    assert result.exit_code == 2 and "use one of .png, .svg, .pdf" in result.output
    assert not list(tmp_path.iterdir())


def test_an_unknown_robot_is_reported_against_the_option_that_named_it(tmp_path, full_log):
    src = write_log(full_log, tmp_path / "a.csv")
    result = run("inspect", src, "--robot", "no-such-robot")
    assert result.exit_code == 2
    assert "Invalid value for '--robot': no-such-robot: neither a built-in robot" in result.stderr
    result = run("robot", "show", "no-such-robot")
    assert result.exit_code == 2 and "Invalid value for 'NAME|FILE': no-such-robot: neither" in result.stderr
