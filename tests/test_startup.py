"""Start-up stays light: the CLI and ``--help`` import no heavy library and no command module."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import pytest

from mrrtool import commands
from mrrtool.cli import CommandGroup

HEAVY = ("scipy", "numba", "matplotlib", "pandas", "rosbags", "mcap")

LOADED_AFTER = """\
import sys
{body}
print(" ".join(sorted(m for m in sys.modules if m.split(".")[0] in {heavy!r} or m.startswith("mrrtool.commands."))))
"""


def _loaded(body: str) -> list[str]:
    script = LOADED_AFTER.format(body=body, heavy=HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_importing_the_cli_loads_no_heavy_library():
    assert _loaded("import mrrtool.cli") == []


def test_help_lists_every_command_without_importing_it():
    body = """\
import contextlib, io
from mrrtool.cli import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    cli.main(["--help"], standalone_mode=False)
print(out.getvalue(), file=sys.stderr)"""
    assert _loaded(body) == []


HELP = """\
import contextlib, io, json, sys
import click
from mrrtool.cli import cli
args = {args!r}
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = cli.main([*args, "--help"], standalone_mode=False)
loaded = sorted({{m.split(".")[0] for m in sys.modules}} & set({heavy!r}))
ctx = click.Context(cli)
command = cli
for name in args:
    command = command.get_command(ctx, name)
subcommands = command.list_commands(ctx) if isinstance(command, click.Group) else []
print(json.dumps({{"code": code, "help": out.getvalue(), "heavy": loaded, "subcommands": subcommands,
                  "module": command.callback.__module__}}))
"""
#: every library whose import --help must not pay for: the CLI builds each command's options from
#: settings and option tables alone, and imports the kernels (numba, scipy) and readers where they run
HELP_HEAVY = ("numpy", *HEAVY)
#: what the --help of these commands still loads (their option tables live in modules that import
#: numpy; the scenarios' tables sit beside the plant, whose module imports the compiled kernels)
STILL_LOADS = {
    "estimate-door": {"numpy"},
    "evaluate-detector": {"numpy"},
    "identify-dynamics": {"numpy"},
    "identify-friction": {"numpy"},
    "plan-path": {"numpy"},
    "replay-controller": {"numpy"},
    "report": {"numpy"},
    "simulate": {"numpy", "numba", "scipy"},
}


def _help(args: list[str]) -> dict:
    script = HELP.format(args=args, heavy=HELP_HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if "numba" in STILL_LOADS.get(n, ()) else n
                                  for n in CommandGroup().list_commands(None)])
def test_every_command_help_imports_no_heavy_library(name):
    """``mrrtool NAME --help`` and the --help of each of its sub-verbs (found from the click group,
    so a new command or sub-verb is covered) load none of numpy, numba, scipy, pandas, matplotlib
    and the ROS readers, but for the listed exceptions."""
    allowed = STILL_LOADS.get(name, set())
    pending = [[name]]
    while pending:
        args = pending.pop()
        shown = _help(args)
        assert shown["code"] == 0 and "Usage:" in shown["help"], shown
        assert shown["module"].startswith(f"mrrtool.commands.{name.replace('-', '_')}")
        assert set(shown["heavy"]) <= allowed, f"mrrtool {' '.join(args)} --help imports {shown['heavy']}"
        pending += [[*args, sub] for sub in shown["subcommands"]]


def test_fault_settings_and_options_import_no_kernel():
    body = """\
import mrrtool.faults.options
from mrrtool.faults import EstimatorSettings, ThresholdSpec, parse_threshold
assert parse_threshold("fixed:0.5").value == 0.5 and EstimatorSettings().beta == 10.0
print(" ".join(m for m in sys.modules if m.startswith("mrrtool.faults.")), file=sys.stderr)"""
    script = LOADED_AFTER.format(body=body, heavy=HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == []
    assert sorted(result.stderr.split()) == ["mrrtool.faults.options", "mrrtool.faults.settings"]


def test_the_faults_exports_are_the_same_objects_when_imported_late():
    body = """\
import mrrtool.faults.calibrate, mrrtool.faults.detector, mrrtool.faults.estimator, mrrtool.faults.thresholds
from mrrtool import faults
from mrrtool.faults import calibrate, detect, EstimatorSettings, JointCalibration, ThresholdSpec
assert callable(calibrate) and calibrate is faults.calibrate is sys.modules["mrrtool.faults.calibrate"].calibrate
assert detect is mrrtool.faults.detector.detect
assert EstimatorSettings is mrrtool.faults.estimator.EstimatorSettings
assert ThresholdSpec is mrrtool.faults.thresholds.ThresholdSpec
assert JointCalibration is mrrtool.faults.thresholds.JointCalibration
assert set(faults.__all__) <= set(dir(faults))"""
    assert "numba" in _loaded(body)


def test_every_command_module_has_a_summary():
    modules = {m.name.replace("_", "-") for m in pkgutil.iter_modules(commands.__path__)
               if not m.name.startswith("_")}
    assert set(commands.SUMMARIES) == modules
    assert all(0 < len(text) <= 59 and text.endswith(".") for text in commands.SUMMARIES.values())


def test_help_shows_the_summaries():
    from click.testing import CliRunner

    from mrrtool.cli import cli

    result = CliRunner().invoke(cli, ["--help"])
    assert result.exit_code == 0
    for name, text in commands.SUMMARIES.items():
        assert f"{name}  " in result.output and text in result.output


def test_plan_path_imports_no_scipy_pandas_or_plotting(tmp_path):
    from click.testing import CliRunner
    from door_logs import synth_log

    from mrrtool.cli import cli
    from mrrtool.io import write_log

    write_log(synth_log(q_noise=5e-5, seed=3), tmp_path / "door.csv")
    res = CliRunner().invoke(cli, ["estimate-door", str(tmp_path / "door.csv"), "--json"])
    assert res.exit_code == 0, res.output
    (tmp_path / "door.json").write_text(res.stdout)
    body = f"""\
import contextlib, io
from mrrtool.cli import cli
with contextlib.redirect_stdout(io.StringIO()):
    cli.main(["plan-path", {str(tmp_path / "door.json")!r}, "-o", {str(tmp_path / "path.csv")!r}], standalone_mode=False)"""
    assert [m for m in _loaded(body) if not m.startswith("mrrtool.commands.")] == []
    assert (tmp_path / "path.csv").stat().st_size > 0
