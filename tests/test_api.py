"""The Python API: exported lazily, the command line's defaults and results, the README's blocks run."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import mrrtool
from mrrtool.cli import cli

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "mrrtool" / "samples"
API = ("identify_friction", "estimate_door", "plan_path", "detect_faults", "replay_controller", "simulate")


def test_import_mrrtool_stays_light():
    code = ("import sys, mrrtool; heavy = [m for m in ('numpy', 'click', 'scipy', 'pandas') if m in sys.modules]; "
            f"print(heavy, [n for n in {API!r} if n not in dir(mrrtool)])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[] []"


def test_the_api_runs_without_click():
    """The library is the source of the options: the API checks them itself, through the registry."""
    code = ("import sys, mrrtool; d = mrrtool.detect_faults('mrrtool/samples/fault-ramp.csv.gz', threshold='cusum'); "
            "print(d.threshold.method, d.any_alarm, 'click' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout.split() == ["cusum", "True", "False"]


def test_analyse_runs_any_registry_analysis_by_name():
    passive = mrrtool.analyse("replay-controller passive", str(SAMPLES / "passive-test.csv.gz"))
    assert type(passive).__name__ == "PassiveResult"
    assert passive.to_dict() == mrrtool.analyses.get("replay-controller passive").run_on(
        str(SAMPLES / "passive-test.csv.gz")).to_dict()
    with pytest.raises(mrrtool.InvalidParameter, match="unknown analysis 'nope'"):
        mrrtool.analyse("nope", str(SAMPLES / "passive-test.csv.gz"))


def test_python_dash_m_is_the_command_line():
    done = subprocess.run([sys.executable, "-m", "mrrtool", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == f"mrrtool, version {mrrtool.__version__}"


def _cli_json(*args):
    res = CliRunner().invoke(cli, [*map(str, args), "--json"])
    assert res.exit_code in (0, 1), res.output
    return json.loads(res.stdout)


def _same(api: dict, cli_out: dict) -> None:
    """Equal apart from the inputs (the CLI records the file, a JointLog has none)."""
    api, cli_out = dict(api), dict(cli_out)
    api.pop("inputs"), cli_out.pop("inputs")
    assert json.loads(json.dumps(mrrtool.output.to_jsonable(api))) == cli_out


def test_detect_faults_defaults_are_the_command_lines():
    path = SAMPLES / "fault-ramp.csv.gz"
    result = mrrtool.detect_faults(path)
    assert type(result).__name__ == "Detection"
    _same(result.to_dict(), _cli_json("detect-faults", path))
    chosen = mrrtool.detect_faults(mrrtool.read_log(path), threshold="cusum", window=5.0)
    assert chosen.threshold.method == "cusum" and chosen.threshold.window == 5.0
    _same(chosen.to_dict(), _cli_json("detect-faults", path, "--threshold", "cusum", "--window", "5"))


def test_estimate_door_and_plan_path_match_the_commands(tmp_path):
    path = SAMPLES / "door-task.csv.gz"
    door = mrrtool.estimate_door(path)
    as_cli = _cli_json("estimate-door", path)
    _same(door.to_dict(), as_cli)
    (tmp_path / "door.json").write_text(json.dumps(as_cli))
    plan = mrrtool.plan_path(tmp_path / "door.json", mc_runs=5)
    _same(plan.to_dict(), _cli_json("plan-path", tmp_path / "door.json", "--mc-runs", "5"))
    frame = plan.to_dataframe()
    assert frame.index.name == "t" and list(frame.columns)[:3] == ["x", "y", "yaw"]
    np.testing.assert_array_equal(frame["x"].to_numpy(), plan.x)


def test_identify_friction_on_a_simulated_sweep_recovers_the_truth():
    log = mrrtool.simulate("friction-sweep", seed=3)
    assert log.meta["scenario"] == "friction-sweep"
    fit = mrrtool.identify_friction(log, joints=["j1"])
    table = fit.to_dataframe()
    truth = log.truth["friction"]["j1"]
    assert list(table.index) == ["j1"]
    assert table.loc["j1", "B"] == pytest.approx(truth["B"], rel=0.03)
    assert table.loc["j1", "Fc"] == pytest.approx(truth["Fc"], rel=0.05)
    assert table.loc["j1", "ci95.B"][0] < table.loc["j1", "B"] < table.loc["j1", "ci95.B"][1]


def test_replay_controller_table_has_one_row_per_joint():
    replay = mrrtool.replay_controller(SAMPLES / "fault-free.csv.gz")
    table = replay.to_dataframe()
    assert list(table.index) == ["j1", "j2"] and (table["n_compared"] > 1000).all()


def test_joint_log_to_dataframe_is_the_csv_layout(full_log, tmp_path):
    frame = full_log.to_dataframe()
    written = mrrtool.write_log(full_log, tmp_path / "a.csv")
    import pandas as pd

    from_csv = pd.read_csv(written).set_index("time")
    assert list(frame.columns) == list(from_csv.columns)
    np.testing.assert_array_equal(frame.to_numpy(), from_csv.to_numpy())
    assert frame.attrs["t0_ns"] == full_log.t0_ns


@pytest.mark.parametrize("options, parameter, problem", [
    ({"window": -1.0}, "window", "expected a finite number > 0"),
    ({"no_such": 1}, "no_such", "not an option of this analysis"),
    ({"plot": "x.png"}, "plot", "not an option of this analysis"),
    ({"gamma": (1, 2)}, "gamma", "expected 4 comma-separated numbers"),
    ({"threshold": "nope"}, "threshold", "must be one of bound, adaptive"),
])
def test_bad_options_name_the_keyword(options, parameter, problem):
    with pytest.raises(mrrtool.InvalidParameter, match=problem) as err:
        mrrtool.detect_faults(SAMPLES / "fault-free.csv.gz", **options)
    assert err.value.parameter == parameter


def _readme_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python API"):]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_readme_api_blocks_run(tmp_path, monkeypatch):
    blocks = _readme_blocks()
    used = " ".join(blocks)
    assert len(blocks) >= 3 and all(f"mrrtool.{name}(" in used for name in API)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert (tmp_path / "slice.csv").is_file() and (tmp_path / "slice.csv.json").is_file()


def test_the_api_keywords_that_are_not_their_flags_are_documented():
    """docs/cli.md names every option whose Python keyword is not its long option."""
    text = (ROOT / "docs" / "cli.md").read_text()
    for name in mrrtool.analyses.names():
        for opt in mrrtool.analyses.get(name).option_table():
            if opt.cli_flag[2:].replace("-", "_") != opt.name:
                assert f" {opt.cli_flag}` | `{opt.name}`" in text, (name, opt.cli_flag)
