"""``mrrtool identify-friction`` end to end (CliRunner on the real command group)."""

import json

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.friction.excitation import sweep_plan, synthetic_sweep
from mrrtool.io import write_log
from mrrtool.robot import load_robot

MOTOR = "plotjuggler-datasamples/motor_data.csv"


@pytest.fixture(scope="module")
def sweep_csv(tmp_path_factory):
    robot = load_robot("mrr-2link")
    log = synthetic_sweep(robot, plan=sweep_plan(robot.joints[0], run_time=0.5), seed=21)
    path = tmp_path_factory.mktemp("fr") / "sweep.csv"
    write_log(log, path)
    return path, log.truth["friction"]


def run(*args):
    result = CliRunner().invoke(cli, [str(a) for a in args])
    return result


def test_json_output_recovers_truth(sweep_csv):
    path, truth = sweep_csv
    result = run("identify-friction", path, "--robot", "mrr-2link", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["schema"] == "mrrtool.friction/2"
    assert doc["inputs"][0]["path"] == str(path) and len(doc["inputs"][0]["sha256"]) == 64
    assert [j["name"] for j in doc["joints"]] == ["j1", "j2"]
    for j in doc["joints"]:
        for k in ("B", "Fc", "Fs"):
            assert j[k] == pytest.approx(truth[j["name"]][k], rel=0.05)
        for k in ("Ftau", "g1", "g2"):
            assert j[k] == pytest.approx(truth[j["name"]][k], rel=0.15)
            lo, hi = j["ci95"][k]
            assert lo < j[k] < hi
        assert j["rms"] > 0 and len(j["F_m"]) == 2 and j["warnings"] == []


def test_filtered_method_joint_selection_and_table(sweep_csv):
    path, truth = sweep_csv
    result = run("identify-friction", path, "--robot", "mrr-2link", "--method", "filtered", "--joint", "j2")
    assert result.exit_code == 0, result.stderr
    assert "joint j2" in result.stdout and "joint j1" not in result.stdout
    line = next(ln for ln in result.stdout.splitlines() if ln.strip().startswith("Fc"))
    assert float(line.split()[1]) == pytest.approx(truth["j2"]["Fc"], rel=0.05)
    assert "external torque to move" in result.stdout


def test_write_robot_and_plot(sweep_csv, tmp_path):
    path, truth = sweep_csv
    out, png = tmp_path / "mine.toml", tmp_path / "fr.png"
    result = run("identify-friction", path, "--robot", "mrr-2link", "--json",
                 "--write-robot", out, "--plot", png)
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    robot = load_robot(out)  # the written file parses back
    for j in doc["joints"]:
        fr = robot.joint(j["name"]).friction
        assert fr.Fc == pytest.approx(j["Fc"], rel=1e-12) and fr.g2 == pytest.approx(j["g2"], rel=1e-12)
        assert robot.joint(j["name"]).compensation == pytest.approx(tuple(j["F_m"]), rel=1e-12)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_strict_with_missing_load_signal(tmp_path):
    robot = load_robot("mrr-2link")
    log = synthetic_sweep(robot, plan=sweep_plan(robot.joints[0], run_time=0.4), seed=3).replace(tau_s=None)
    path = tmp_path / "no_tau_s.csv"
    write_log(log, path)
    refused = run("identify-friction", path, "--robot", "mrr-2link", "--json")  # the loads are not modelled
    assert refused.exit_code == 4 and not refused.stdout
    assert "explains only" in refused.stderr and "has no tau_s" in refused.stderr and "--force gives" in refused.stderr
    loose = run("identify-friction", path, "--robot", "mrr-2link", "--json", "--force")
    assert loose.exit_code == 0
    doc = json.loads(loose.stdout)
    assert doc["joints"][0]["fixed"] == ["g1", "g2"] and doc["forced"] is True
    assert "no tau_s" in loose.stderr
    strict = run("identify-friction", path, "--robot", "mrr-2link", "--strict", "--force")
    assert strict.exit_code == 4
    assert "--strict" in strict.stderr and "g1, g2" in strict.stderr


def test_motor_log_plain_call_says_what_is_missing(external):
    result = run("identify-friction", external / MOTOR)
    assert result.exit_code == 3
    err = result.stderr
    assert "velocity" in err and "torque" in err  # the columns found
    assert "tau_cmd" in err and "--topic" in err  # what is needed and how to map it
    assert len(err.strip().splitlines()) == 1


def test_motor_log_mapped_call_fits_what_the_signals_allow(external):
    result = run("identify-friction", external / MOTOR, "--topic", "dq=velocity", "--topic", "tau_cmd=torque",
                 "--fit-inertia", "--json")
    assert result.exit_code == 0, result.stderr
    (j,) = json.loads(result.stdout)["joints"]
    assert set(j["fixed"]) >= {"g1", "g2", "Fs", "Ftau"}
    text = " ".join(j["warnings"])
    assert "no tau_s" in text  # no torque sensor: load term unidentifiable
    assert "no negative-direction motion" in text  # the log only accelerates forwards
    assert "quantised to 0.1 N m" in text  # the torque column has 0.1 N m steps
    # the acceleration phase fixes the inertia: torque 0.7 N m at ~54 units/s^2
    assert j["M_fitted"] and j["M"] == pytest.approx(0.7 / 54.0, rel=0.1)
    strict = run("identify-friction", external / MOTOR, "--topic", "dq=velocity", "--topic", "tau_cmd=torque",
                 "--strict")
    assert strict.exit_code == 4


def test_bad_method_is_usage_error(sweep_csv):
    path, _ = sweep_csv
    assert run("identify-friction", path, "--method", "magic").exit_code == 2


def test_simulate_then_identify_round_trip(tmp_path):
    """`mrrtool simulate friction-sweep -o X.csv && mrrtool identify-friction X.csv` (the help's example)."""
    pytest.importorskip("mrrtool.commands.simulate.friction_sweep")
    log = tmp_path / "sweep.csv"
    sim = run("simulate", "friction-sweep", "--duration", "30", "--loads", "0,6,12,16", "--seed", "5", "-o", log)
    assert sim.exit_code == 0, sim.output
    result = run("identify-friction", log, "--method", "filtered", "--json")  # robot from the log's meta
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["robot"] == "mrr-2link"
    from mrrtool.io import read_log

    truth = read_log(log).truth["friction"]
    for j in doc["joints"]:
        for k in ("B", "Fc", "Fs"):
            assert j[k] == pytest.approx(truth[j["name"]][k], rel=0.05)


def test_write_robot_to_stdout_and_option_conflicts(sweep_csv):
    path, truth = sweep_csv
    result = run("identify-friction", path, "--robot", "mrr-2link", "--joint", "2", "--write-robot", "-")
    assert result.exit_code == 0, result.stderr
    from mrrtool.robot import parse_robot

    robot = parse_robot(result.stdout)  # stdout is the TOML only
    assert robot.joint("j2").friction.Fc == pytest.approx(truth["j2"]["Fc"], rel=0.05)
    assert robot.joint("j1").friction.Fc == 0.015  # not fitted: the robot file's value is kept
    clash = run("identify-friction", path, "--write-robot", "-", "--json")
    assert clash.exit_code == 2 and "stdout" in clash.stderr


def test_write_robot_never_over_the_input_robot_file(sweep_csv, tmp_path):
    path, _ = sweep_csv
    mine = tmp_path / "mine.toml"
    assert run("identify-friction", path, "--joint", "2", "--write-robot", mine).exit_code == 0
    before = mine.read_bytes()
    result = run("identify-friction", path, "--joint", "2", "--robot", mine, "--write-robot", mine)
    assert result.exit_code == 2 and "input" in result.stderr
    assert mine.read_bytes() == before
