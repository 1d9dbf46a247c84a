"""The 3-DOF active-mode experiment (thesis sec. 3.4.2, Figs. 3.4-3.7): tracking, replay, CLI, report."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.control import Gains
from mrrtool.io import read_log, write_log
from mrrtool.plots.control import plot_active_experiment
from mrrtool.replay import replay_open_loop
from mrrtool.robot import load_robot
from mrrtool.sim.scenarios import ACTIVE_REFERENCES, ACTIVE_T_EX, active_experiment, desired_trajectory

#: the thesis's tracking requirement for the active mode (sec. 3.4.2), per joint
TRACKING_BOUND_DEG = 0.5


@pytest.fixture(scope="module")
def run():
    return active_experiment()


def test_layout_and_references(run):
    log = run
    assert log.joint_names == ("j1", "j2", "j3") and log.meta["robot"] == "mrr-3dof"
    assert log.n_samples == 20001 and log.rate_hz == pytest.approx(1000.0)
    assert np.all(log.mode == 1)  # every joint active, Eq. (3.11)
    for i, (amp, n) in enumerate(ACTIVE_REFERENCES):
        np.testing.assert_allclose(log.q_des[:, i], desired_trajectory(log.t, amp, ACTIVE_T_EX, n)[0])
        assert np.rad2deg(log.q_des[:, i].max()) == pytest.approx(amp, rel=1e-6)
    assert log.meta["trajectory"]["joints"]["j3"] == {"amp_deg": 15.0, "n": 8}
    assert log.meta["controller"]["gains"] == Gains().to_dict()
    # the pitch joints carry the arm's weight (Fig. 3.6): j2 about 9 N·m, j3 about 1.8 N·m
    assert 8.0 < -np.mean(log.tau_s[:, 1]) < 10.0 and 1.5 < -np.mean(log.tau_s[:, 2]) < 2.1


def test_tracking_within_half_a_degree_per_joint(run):
    """Measured with realistic sensor noise: the true link angle and the encoder angle both stay
    within 0.5° of the reference on every joint (j2, the most loaded, reaches about 0.05°)."""
    log = run
    for i, name in enumerate(log.joint_names):
        link = np.rad2deg(np.abs(log.truth[f"q_link_{name}"] - log.q_des[:, i])).max()
        encoder = np.rad2deg(np.abs(log.q[:, i] - log.q_des[:, i])).max()
        assert link < TRACKING_BOUND_DEG and encoder < TRACKING_BOUND_DEG, (name, link, encoder)
    # the bound is not met trivially: the references move by tens of degrees and the command works
    assert np.all(np.abs(log.tau_cmd).max(axis=0) > 0.05)


def test_tracking_fails_without_the_controllers_robust_and_adaptive_terms():
    """The same references with the friction and coupling compensators switched off (λ kept):
    the error grows past the thesis's bound, so the test above can fail."""
    weak = Gains(k1=0.0, k2=0.0, k3=0.0, rho_fq=0.0, rho_fv=0.0, rho_jd=0.0, rho_v=0.0, lam=2.0)
    log = active_experiment(gains=weak, duration=5.0, noise="none")
    err = np.rad2deg(np.abs(log.q - log.q_des)).max(axis=0)
    assert err.max() > TRACKING_BOUND_DEG


def test_replay_reproduces_the_logged_command_open_loop(run, tmp_path):
    """Through an MCAP file: the replay runs the same kernel (``control.controller_step``) on the
    same float64 samples with the gains and nominal friction the log records, so the recomputed
    command equals the logged one to rounding (1e-12 N·m; the commands are ~0.1 N·m)."""
    path = write_log(run, tmp_path / "active.mcap")
    log = read_log(path)
    res = replay_open_loop(log, load_robot("mrr-3dof"))
    assert [j.n_compared for j in res.joints] == [20001] * 3
    assert all(j.tau_max_diff < 1e-12 for j in res.joints)
    np.testing.assert_allclose(res.tau_replayed, run.tau_cmd, rtol=0, atol=1e-12)
    # other gains give another command: the comparison is not vacuous
    other = replay_open_loop(log, load_robot("mrr-3dof"), overrides={"lambda": 60})
    assert all(j.tau_max_diff > 1e-4 for j in other.joints)


def test_plot_draws_the_four_figures_per_joint(run):
    res = replay_open_loop(run, load_robot("mrr-3dof"))
    fig = plot_active_experiment(res)
    axes = fig.axes
    assert len(axes) == 12
    titles = [ax.get_title() for ax in axes]
    for number in ("3.4", "3.5", "3.6", "3.7"):
        assert sum(f"Fig. {number}" in t for t in titles) == 3
    # row-major: axes[0..2] Fig. 3.4 of j1..j3, axes[3..5] Fig. 3.5...; the drawn data are the log's
    measured = axes[2].get_lines()[0].get_ydata()
    np.testing.assert_allclose(measured, np.rad2deg(run.q[:, 2]))
    error = axes[4].get_lines()[0].get_ydata()
    np.testing.assert_allclose(error, np.rad2deg(run.q[:, 1] - run.q_des[:, 1]))
    sensor = axes[6].get_lines()[0].get_ydata()
    np.testing.assert_allclose(sensor, run.tau_s[:, 0])


def test_cli_writes_the_log_replays_and_reports(tmp_path):
    out = tmp_path / "a.mcap"
    r = CliRunner().invoke(cli, ["simulate", "active-experiment", "--duration", "2", "--noise", "none",
                                 "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.meta["scenario"] == "active-experiment" and log.joint_names == ("j1", "j2", "j3")
    assert log.n_samples == 2001 and log.meta["noise"] == "none"
    r = CliRunner().invoke(cli, ["replay-controller", str(out), "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["robot"] == "mrr-3dof"
    assert all(j["tau_max_diff"] < 1e-12 and j["tracking_max_deg"] < TRACKING_BOUND_DEG for j in data["joints"])
    r = CliRunner().invoke(cli, ["report", "--active", str(out), "-o", str(tmp_path / "rep"), "--json"])
    assert r.exit_code == 0, r.output
    (section,) = json.loads(r.stdout)["sections"]
    assert section["status"] == "ok" and section["robot"] == "mrr-3dof"
    assert len(section["figures"]) == 1 and "3.4" in section["figures"][0]["title"]


def test_cli_refuses_a_robot_without_references(tmp_path):
    out = tmp_path / "a.mcap"
    r = CliRunner().invoke(cli, ["simulate", "active-experiment", "--robot", "mobile-mrr", "-o", str(out)])
    assert r.exit_code == 2 and "--robot" in r.output and "5 joints" in r.output
    assert not out.exists()
