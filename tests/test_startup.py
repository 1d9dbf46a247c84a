"""Start-up stays light: the CLI and ``--help`` import no heavy library and no command module."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import pytest

from mrrtool import commands
from mrrtool.cli import CommandGroup
from mrrtool.errors import InvalidParameter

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


def _help(args: list[str]) -> dict:
    script = HELP.format(args=args, heavy=HELP_HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.parametrize("name", CommandGroup().list_commands(None))
def test_every_command_help_imports_no_heavy_library(name):
    """``mrrtool NAME --help`` and the --help of each of its sub-verbs (found from the click group,
    so a new command or sub-verb is covered) load none of numpy, numba, scipy, pandas, matplotlib
    and the ROS readers."""
    pending = [[name]]
    while pending:
        args = pending.pop()
        shown = _help(args)
        assert shown["code"] == 0 and "Usage:" in shown["help"], shown
        assert shown["module"].startswith(f"mrrtool.commands.{name.replace('-', '_')}")
        assert shown["heavy"] == [], f"mrrtool {' '.join(args)} --help imports {shown['heavy']}"
        pending += [[*args, sub] for sub in shown["subcommands"]]


#: the modules the option tables live in, apart from the numerics that use them
LIGHT_OPTION_MODULES = ("mrrtool.door.options", "mrrtool.planning.settings", "mrrtool.friction.options",
                        "mrrtool.dynamics.options", "mrrtool.replay_options", "mrrtool.sim.options",
                        "mrrtool.experiments.detector_study_options", "mrrtool.experiments.door_task_options",
                        "mrrtool.faults.options", "mrrtool.robot_keys")


def test_the_option_tables_import_no_numpy():
    """Each light module, through its package's ``__init__`` (which exports the rest lazily), loads
    no numpy and no mrrtool module that does (the readers, the robot model, the fits, the plant)."""
    body = f"""\
import importlib
for name in {LIGHT_OPTION_MODULES!r}:
    importlib.import_module(name)
print(" ".join(sorted(m for m in sys.modules if m.split(".")[0] == "numpy")[:3]), file=sys.stderr)
print(" ".join(sorted(m for m in sys.modules if m.startswith("mrrtool."))), file=sys.stderr)"""
    script = LOADED_AFTER.format(body=body, heavy=HEAVY)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    numpy_line, modules = result.stderr.splitlines()
    assert result.stdout.split() == [] and numpy_line == ""
    assert not {"mrrtool.log", "mrrtool.robot", "mrrtool.door.estimation", "mrrtool.planning.planner",
                "mrrtool.friction.identification", "mrrtool.sim.plant", "mrrtool.io"} & set(modules.split())


def test_each_option_is_declared_once():
    """The numeric modules, their packages and the registry use the light modules' objects
    themselves, and a settings dataclass reads its fields' defaults from them."""
    import dataclasses

    from mrrtool import analyses, door, door_source, dynamics, friction, planning, replay, replay_options
    from mrrtool.door import estimation
    from mrrtool.door import options as door_options
    from mrrtool.dynamics import excitation
    from mrrtool.dynamics import identification as dynamics_identification
    from mrrtool.dynamics import options as dynamics_options
    from mrrtool.experiments import detector_study, detector_study_options, door_task, door_task_options, scenarios
    from mrrtool.friction import identification as friction_identification
    from mrrtool.friction import options as friction_options
    from mrrtool.options import field_options
    from mrrtool.planning import planner, settings
    from mrrtool.robot import FRICTION_KEYS
    from mrrtool.robot_keys import FRICTION_KEYS as KEYS
    from mrrtool.sim import options as sim_options
    from mrrtool.sim import scenarios as sim_scenarios

    assert door_source.OPTIONS is door_options.OPTIONS and estimation.METHODS is door_options.METHODS
    assert friction_identification.OPTIONS is friction_options.OPTIONS and FRICTION_KEYS is KEYS
    assert dynamics_identification.OPTIONS is dynamics_options.OPTIONS
    assert excitation.EXCITATION_OPTIONS is dynamics_options.EXCITATION_OPTIONS
    assert replay.REPLAY_OPTIONS is replay_options.REPLAY_OPTIONS and replay.PASSIVE_OPTIONS is replay_options.PASSIVE_OPTIONS
    assert planner.PlannerSettings is settings.PlannerSettings and planning.OPTIONS is settings.OPTIONS
    assert detector_study.OPTIONS is detector_study_options.OPTIONS and door_task.OPTIONS is door_task_options.OPTIONS
    assert sim_scenarios.T_EX == sim_options.T_EX == 30.0
    light = {"estimate-door": door_options.OPTIONS, "identify-dynamics": dynamics_options.OPTIONS,
             "identify-friction": friction_options.OPTIONS, "plan-path": settings.OPTIONS,
             "replay-controller": replay_options.REPLAY_OPTIONS, "active-experiment": replay_options.REPLAY_OPTIONS,
             "replay-controller passive": replay_options.PASSIVE_OPTIONS}
    assert all(analyses.get(name).option_table() is table for name, table in light.items())
    assert scenarios.scenario_options("door-task") is door_task_options.OPTIONS
    # the lazy exports are the numeric modules' objects
    assert door.estimate_door is estimation.estimate_door and planning.plan_path is planner.plan_path
    assert friction.identify_friction is friction_identification.identify_friction
    assert dynamics.identify_dynamics is dynamics_identification.identify_dynamics
    # DoorTaskConfig's option fields: defaults and declarations from the light table, checked on construction
    declared = {o.name: o for o in (*door_task_options.DOOR_OPTIONS, *door_task_options.CASE_OPTIONS,
                                    *door_task_options.ROBOT_OPTIONS)}
    assert {o.name: o for o in field_options(door_task.DoorTaskConfig, tuple(declared))} == declared
    config = door_task.DoorTaskConfig()
    assert {name: getattr(config, name) for name in declared} == {n: o.default for n, o in declared.items()}
    assert dataclasses.replace(config, radius=1.1).radius == 1.1
    with pytest.raises(InvalidParameter, match="radius"):
        door_task.DoorTaskConfig(radius=-1.0)
    with pytest.raises(InvalidParameter, match="rate_hz"):
        door_task.DoorTaskConfig(rate_hz=door_task_options.MIN_RATE_HZ - 1)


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
