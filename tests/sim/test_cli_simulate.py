"""`mrrtool simulate fault-experiment | friction-sweep | passive-test` through the CLI."""

import numpy as np
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.io import read_log


def test_fault_experiment_cli(tmp_path):
    out = tmp_path / "f.csv"
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--fault", "saturated", "--fault-joint", "2",
                                 "--fault-time", "0.5", "--torque-max", "0.2", "--duration", "0.8",
                                 "--noise", "none", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.truth["fault_type"] == "saturated" and log.truth["fault_joint"] == "j2"
    assert log.truth["torque_max"] == 0.2 and log.meta["noise"] == "none"
    act = log.truth["tau_act_j2"][log.t >= 0.5]
    assert np.all(np.abs(act) == 0.2)


def test_fault_experiment_cli_errors(tmp_path):
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--fault-joint", "j9", "-o", str(tmp_path / "x.csv")])
    assert r.exit_code == 2 and "j1, j2" in r.output
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--fault", "stuck", "-o", str(tmp_path / "x.csv")])
    assert r.exit_code == 2
    # a fault after the end of the run would leave a fault-free log whose truth says "faulty"
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--fault", "ramp", "--fault-time", "5",
                                 "--duration", "1", "-o", str(tmp_path / "x.csv")])
    assert r.exit_code == 2 and "after the end of the run" in r.output


def test_friction_sweep_cli_lugre_mcap(tmp_path):
    out = tmp_path / "s.mcap"
    r = CliRunner().invoke(cli, ["simulate", "friction-sweep", "--joint", "j2", "--speeds", "0.05,0.5",
                                 "--loads", "0,5", "--friction", "lugre", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.meta["friction_model"] == "lugre" and log.meta["swept_joints"] == ["j2"]
    assert len(log.meta["segments"]) == 2 * 2 * 2
    seg = log.meta["segments"][-1]
    assert seg["load"] == {"j2": 5.0} and seg["speed"] == {"j2": 0.5} and seg["direction"] == -1
    m = (log.t > seg["t_start"] + 0.3) & (log.t < seg["t_end"])
    assert abs(np.mean(log.dq[m, 1]) + 0.5) < 0.01
    assert np.abs(log.dq[:, 0]).max() < 0.05  # j1 holds


def test_passive_test_cli(tmp_path):
    out = tmp_path / "p.csv"
    r = CliRunner().invoke(cli, ["simulate", "passive-test", "--robot", "mrr-2link", "--joint", "j1",
                                 "--duration", "6", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.meta["passive_joint"] == "j1" and len(log.meta["phases"]) == 4
    assert abs(log.duration - 6.0) < 0.01
    assert np.all(log.mode[:, 0] == 0) and np.all(log.mode[:, 1] == 1)
