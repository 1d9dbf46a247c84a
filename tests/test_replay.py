"""Controller replay: open loop to numerical precision, closed loop, passive analysis, CLI, plots."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.io import read_log, write_log
from mrrtool.log import JointLog
from mrrtool.plots.control import plot_passive, plot_replay
from mrrtool.replay import passive_analysis, replay_closed_loop, replay_open_loop
from mrrtool.robot import load_robot
from mrrtool.sim.scenarios import fault_experiment, passive_test


@pytest.fixture(scope="module")
def fe_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "fe.csv"
    log = fault_experiment(duration=3.0, seed=5)  # realistic noise, pulses not reached
    write_log(log, path)
    return path, log


@pytest.fixture(scope="module")
def passive_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "passive.csv"
    log = passive_test(robot="mrr-2link", noise="realistic", seed=2)
    write_log(log, path)
    return path, log


def test_open_loop_replays_simulator_log_exactly(fe_csv):
    path, original = fe_csv
    log = read_log(path)
    res = replay_open_loop(log, load_robot("mrr-2link"))
    for j in res.joints:
        assert j.n_compared == log.n_samples
        assert j.tau_max_diff < 1e-12
    np.testing.assert_allclose(res.tau_replayed, original.tau_cmd, rtol=0, atol=1e-12)


def test_open_loop_with_other_gains_differs(fe_csv):
    log = read_log(fe_csv[0])
    res = replay_open_loop(log, load_robot("mrr-2link"), overrides={"lambda": 60})
    assert all(j.tau_max_diff > 1e-4 for j in res.joints)
    assert res.gains.lam == 60


def test_open_loop_without_recorded_settings_uses_defaults(fe_csv):
    log = read_log(fe_csv[0])
    bare = log.replace(meta={k: v for k, v in log.meta.items() if k != "controller"})
    res = replay_open_loop(bare, load_robot("mrr-2link"))
    assert any("no controller settings" in n for n in res.notes)
    assert all(j.tau_max_diff < 1e-12 for j in res.joints)  # the simulator used the defaults


def test_open_loop_needs_signals():
    log = JointLog(t=np.arange(5) / 1000.0, joint_names=("j1",), q=np.zeros((5, 1)))
    with pytest.raises(Exception, match="needs dq, tau_s, q_des"):
        replay_open_loop(log, load_robot("mrr-2link"))


def test_resimulate_tracks_and_gains_matter(fe_csv):
    log = read_log(fe_csv[0])
    robot = load_robot("mrr-2link")
    same = replay_closed_loop(log, robot, noise="realistic")  # seed 5 from the log's meta
    # same plant, gains, seed and inputs: the resimulation is the recorded run
    np.testing.assert_allclose(same.q, log.q, atol=1e-12)
    slow = replay_closed_loop(log, robot, overrides={"lambda": 3, "rho_fq": 0.0, "rho_fv": 0.0, "k1": 0.0},
                              noise="none")
    for a, b in zip(same.joints, slow.joints):
        assert b.tracking_max_deg > 3 * a.tracking_max_deg
        assert a.tracking_max_deg == pytest.approx(a.logged_tracking_max_deg, rel=1e-9)


def test_passive_analysis_reproduces_table_3_1_layout(passive_csv):
    log = read_log(passive_csv[0])
    res = passive_analysis(log)
    pred = log.truth["breakaway_predicted"]
    # The measured torque is the static breakaway plus what the push adds while the joint turns
    # the 5e-5 rad the analysis needs to call it moving: the push rises at about 8 N·m/s
    # (200 N·m/rad x 0.04 rad/s), about 0.1 N·m in all (0.096-0.098 N·m noise-free, 0.095-0.147
    # N·m over ten seeds of realistic noise), with and without compensation alike.
    for d in ("positive", "negative"):
        row = res.table[d]
        for key in ("without", "with"):
            assert 0.07 < row[key] - pred[d][key] < 0.17, (d, key)
        assert row["ratio"] == pytest.approx(row["with"] / row["without"])
        assert 0.6 < row["reduction"] < 0.9
    # each measured torque agrees with the true external torque at onset
    for p in res.pushes:
        assert p.moved and p.torque == pytest.approx(p.truth_torque, abs=0.1)


def test_passive_analysis_detects_pushes_without_meta(passive_csv):
    log = read_log(passive_csv[0])
    bare = log.replace(meta={"source": "x"})
    res = passive_analysis(bare, joint="j1")
    assert len(res.pushes) == 4
    assert [p.compensation for p in res.pushes] == [False, False, True, True]
    assert [p.direction for p in res.pushes] == [1, -1, 1, -1]
    ref = passive_analysis(log)
    for d in ("positive", "negative"):
        assert res.table[d]["without"] == pytest.approx(ref.table[d]["without"], rel=0.05)


def test_cli_open_loop_json(fe_csv):
    r = CliRunner().invoke(cli, ["replay-controller", str(fe_csv[0]), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["schema"] == "mrrtool.replay/1" and d["kind"] == "open-loop"
    assert [j["name"] for j in d["joints"]] == ["j1", "j2"]
    assert all(j["tau_max_diff"] < 1e-12 for j in d["joints"])
    assert d["inputs"][0]["sha256"]


def test_cli_resimulate_set_and_plot(fe_csv, tmp_path):
    out = tmp_path / "r.png"
    r = CliRunner().invoke(cli, ["replay-controller", str(fe_csv[0]), "--resimulate", "--set", "lambda=10",
                                 "--noise", "none", "--json", "--plot", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["kind"] == "resimulate" and d["gains"]["lam"] == 10
    assert all(j["tracking_max_deg"] < 0.5 for j in d["joints"])
    assert out.stat().st_size > 1000
    bad = CliRunner().invoke(cli, ["replay-controller", str(fe_csv[0]), "--set", "lambda"])
    assert bad.exit_code == 2


def test_cli_names_the_option_of_a_bad_gain_or_a_missing_joint(fe_csv, tmp_path):
    bad = CliRunner().invoke(cli, ["replay-controller", str(fe_csv[0]), "--set", "kp=1"])
    assert bad.exit_code == 2 and "Invalid value for '--set': kp: unknown gain" in bad.stderr
    bad = CliRunner().invoke(cli, ["replay-controller", str(fe_csv[0]), "--set", "eps_u=0"])
    assert bad.exit_code == 2 and "Invalid value for '--set': eps_u=0.0: expected a finite number > 0 and <= 1e+12" in bad.stderr
    n = 50
    path = write_log(JointLog(t=np.arange(n) / 100, joint_names=("a", "b"), q=np.zeros((n, 2)),
                              tau_s=np.zeros((n, 2))), tmp_path / "no-passive-joint.csv")
    bad = CliRunner().invoke(cli, ["replay-controller", "passive", str(path)])
    assert bad.exit_code == 2 and "Invalid value for '--joint': cannot tell which joint was passive" in bad.stderr


def test_cli_passive(passive_csv):
    r = CliRunner().invoke(cli, ["replay-controller", "passive", str(passive_csv[0])])
    assert r.exit_code == 0, r.output
    assert "without (a)" in r.stdout and "positive" in r.stdout and "%" in r.stdout
    r = CliRunner().invoke(cli, ["replay-controller", "passive", str(passive_csv[0]), "--json"])
    d = json.loads(r.stdout)
    assert d["kind"] == "passive" and d["joint"] == "j1" and len(d["pushes"]) == 4


def test_plots(fe_csv, passive_csv):
    res = replay_open_loop(read_log(fe_csv[0]), load_robot("mrr-2link"))
    fig = plot_replay(res)
    axes = fig.axes
    assert len(axes) == 4
    assert [a.get_ylabel() for a in axes] == ["joint angle (deg)", "tracking error (deg)",
                                               "torque sensor τ_s (N·m)", "command τ (N·m)"]
    assert len(axes[0].lines) == 4 and len(axes[3].lines) == 4
    pres = passive_analysis(read_log(passive_csv[0]))
    fig = plot_passive(pres)
    assert len(fig.axes) == 2 and fig.axes[0].get_ylabel().startswith("torque sensor j1")
    assert len([ln for ln in fig.axes[0].lines if ln.get_linestyle() == ":"]) == 4


def test_open_loop_replays_passive_modes_exactly(passive_csv):
    """Passive-mode samples (Eq. 3.7 with compensation switched per phase) replay exactly too."""
    log = read_log(passive_csv[0])
    res = replay_open_loop(log, load_robot("mrr-2link"))
    assert all(j.tau_max_diff < 1e-12 for j in res.joints)
    assert np.abs(log.tau_cmd[:, 0]).max() > 0.02  # the compensation was really applied
