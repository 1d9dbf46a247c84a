"""``simulate_scenario(SCENARIO, **options)`` is ``mrrtool simulate SCENARIO``: the log the command
writes, read back, is the one the library returns; keywords are checked against the scenario's
library table."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.commands._types import RobotSpec
from mrrtool.errors import InvalidParameter
from mrrtool.experiments import detector_study
from mrrtool.experiments.scenarios import SCENARIOS, scenario_options, simulate_scenario
from mrrtool.io import persisted_meta, read_log
from mrrtool.log import JointLog
from mrrtool.robot import load_robot
from mrrtool.urdf import urdf_to_robot_toml

# per scenario: short runs through the options that need conversion (a joint by number, lists,
# a repeatable option, a flag)
CASES = {
    "active-experiment": {"duration": 0.3, "friction": "lugre", "seed": 4},
    "door-task": {"open_angle_deg": 40.0, "noise": "none", "rate_hz": 200.0},
    "fault-experiment": {"duration": 0.5, "fault": "ramp", "fault_time": 0.2, "fault_joint": "2", "ramp_rate": 0.5,
                         "no_pulses": True},
    "friction-sweep": {"duration": 2.0, "joints": ("2",), "speeds": (0.1, 0.5), "loads": (0.0, 1.0)},
    "passive-test": {"duration": 2.0, "robot": "mrr-2link", "hand_speed": 0.05},
    "excitation": {"duration": 0.5, "robot": "{panda}", "rate": 200.0, "seed": 2, "harmonics": 3},
}
PANDA_URDF = Path(__file__).parent / "data" / "urdf" / "panda.urdf"


@pytest.fixture(scope="module")
def panda(tmp_path_factory) -> str:
    """A robot file made from the real Panda URDF (the excitation scenario needs a kinematic chain)."""
    path = tmp_path_factory.mktemp("robots") / "panda.toml"
    path.write_text(urdf_to_robot_toml(PANDA_URDF))
    return str(path)


def case(scenario: str, panda: str) -> dict:
    """``CASES[scenario]`` with ``{panda}`` replaced by the Panda robot file."""
    return {k: panda if v == "{panda}" else v for k, v in CASES[scenario].items()}


def command_line(scenario: str, options: dict) -> list[str]:
    """``mrrtool simulate SCENARIO`` words for the library keywords ``options``."""
    by_name = {o.name: o for o in scenario_options(scenario)}
    words = ["simulate", scenario]
    for key, value in options.items():
        opt = by_name[key]
        if opt.kind == "flag":
            words += [opt.cli_flag] if value else []
        elif opt.kind == "floats":
            words += [opt.cli_flag, ",".join(f"{v!r}" for v in value)]
        else:
            words += [w for v in (value if opt.multiple else (value,)) for w in (opt.cli_flag, str(v))]
    return words


def assert_same_log(read: JointLog, log: JointLog) -> None:
    for f in dataclasses.fields(JointLog):
        a, b = getattr(read, f.name), getattr(log, f.name)
        if f.name == "meta":
            assert persisted_meta(read) == b  # the reader adds its source, format, topics, ...
        elif f.name == "truth":
            assert a.keys() == b.keys()
            for key in a:
                if isinstance(a[key], np.ndarray):
                    np.testing.assert_array_equal(a[key], b[key], err_msg=key)
                    assert a[key].dtype == b[key].dtype, key
                else:
                    assert a[key] == b[key], key
        elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            assert a is not None and b is not None, f.name
            np.testing.assert_array_equal(a, b, err_msg=f.name)
            assert a.dtype == b.dtype, f.name
        else:
            assert a == b, f.name


def test_every_scenario_has_a_case():
    assert set(CASES) == set(SCENARIOS)


def _library_params(path: list[str], table) -> list:
    ctx = click.Context(cli)
    command = cli.get_command(ctx, path[0])
    for name in path[1:]:
        command = command.get_command(ctx, name)
    names = {o.name for o in table}
    return [p for p in command.params if p.name in names]


@pytest.mark.parametrize("path, table", [
    *((["simulate", name], scenario_options(name)) for name in SCENARIOS),
    (["evaluate-detector"], detector_study.OPTIONS),
])
def test_the_commands_options_are_the_library_tables(path, table):
    params = _library_params(path, table)
    assert [p.name for p in params] == [o.name for o in table]
    for param, opt in zip(params, table):
        assert param.opts == [opt.cli_flag] and param.multiple == opt.multiple, opt.name
        assert param.is_flag if opt.kind == "flag" else param.default == opt.default, opt.name
    robot = [p for p in params if p.name == "robot"]
    assert all(isinstance(p.type, RobotSpec) for p in robot)  # the output guard compares a robot file with -o


@pytest.mark.parametrize("scenario", sorted(CASES))
def test_simulate_scenario_is_the_command_s_log(scenario, tmp_path, panda):
    out = tmp_path / "x.csv"
    options = case(scenario, panda)
    result = CliRunner().invoke(cli, [*command_line(scenario, options), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert_same_log(read_log(out), simulate_scenario(scenario, **options))


def test_a_robot_model_is_the_robot_it_names():
    robot = load_robot("mrr-2link")
    assert_same_log(simulate_scenario("fault-experiment", robot=robot, duration=0.2),
                    simulate_scenario("fault-experiment", robot="mrr-2link", duration=0.2))


@pytest.mark.parametrize("scenario, options, keyword", [
    ("fault-experiment", {"durations": 1.0}, "durations"),
    ("door-task", {"fault": "ramp"}, "fault"),
    ("fault-experiment", {"duration": 0.0}, "duration"),
    ("passive-test", {"hand_speed": 11.0}, "hand_speed"),
    ("friction-sweep", {"speeds": (0.1, -1.0)}, "speeds"),
    ("door-task", {"radius": float("nan")}, "radius"),
    ("door-task", {"duration": 3.0}, "duration"),
    ("fault-experiment", {"seed": -1}, "seed"),
    ("fault-experiment", {"fault_joint": "j9", "duration": 0.2}, "fault_joint"),
    ("friction-sweep", {"joints": ("j1", "4"), "duration": 1.0}, "joints"),
    ("active-experiment", {"robot": "no-such-robot"}, "robot"),
])
def test_a_bad_option_is_an_invalid_parameter_naming_it(scenario, options, keyword):
    with pytest.raises(InvalidParameter) as err:
        simulate_scenario(scenario, **options)
    assert err.value.parameter == keyword


def test_an_unknown_scenario_lists_them():
    with pytest.raises(InvalidParameter) as err:
        simulate_scenario("door-opening")
    assert err.value.parameter == "scenario" and all(name in err.value.problem for name in SCENARIOS)


@pytest.mark.parametrize("args, option", [
    (["door-task", "--duration", "3"], "--duration"),
    (["fault-experiment", "--fault-joint", "j9"], "--fault-joint"),
    (["passive-test", "--robot", "no-such-robot"], "--robot"),
])
def test_the_command_reports_the_library_s_refusal_against_its_option(args, option, tmp_path):
    result = CliRunner().invoke(cli, ["simulate", *args, "-o", str(tmp_path / "x.csv")])
    assert result.exit_code == 2 and f"Invalid value for '{option}'" in result.output, result.output


def test_simulate_scenario_imports_no_click():
    code = ("import sys; from mrrtool.experiments.scenarios import simulate_scenario; "
            "simulate_scenario('fault-experiment', duration=1.0); print('click' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
