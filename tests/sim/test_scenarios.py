"""Scenarios: tracking, fault semantics, truth, sweeps."""

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import InvalidParameter
from mrrtool.friction.model import stribeck
from mrrtool.io import read_log, write_log
from mrrtool.robot import load_robot
from mrrtool.sim.plant import simulate
from mrrtool.sim.scenarios import (
    SWEEP_LOAD_FRACTIONS,
    desired_trajectory,
    fault_experiment,
    friction_sweep,
    passive_test,
)


@pytest.fixture(scope="module")
def nominal_run():
    return fault_experiment()


def test_fault_experiment_layout_and_truth(nominal_run):
    log = nominal_run
    assert log.joint_names == ("j1", "j2")
    assert log.n_samples == 30001 and log.rate_hz == pytest.approx(1000.0)
    for s in ("q", "dq", "tau_cmd", "tau_s", "q_des", "mode"):
        assert getattr(log, s) is not None
    assert log.truth["fault_type"] == "none"
    assert log.truth["friction"]["j1"]["Fs"] == 0.0152
    assert log.meta["scenario"] == "fault-experiment" and log.meta["robot"] == "mrr-2link"
    qd = desired_trajectory(log.t)[0]
    np.testing.assert_allclose(log.q_des[:, 0], qd)
    assert log.q_des[:, 0].max() == pytest.approx(np.deg2rad(10.0), rel=1e-6)
    # hand pulses on link 1 only: +3 N·m in 8-9 s, -3 N·m in 14-15 s
    ext = log.truth["tau_ext_j1"]
    assert ext[(log.t > 8.1) & (log.t < 8.9)] == pytest.approx(3.0)
    assert ext[(log.t > 14.1) & (log.t < 14.9)] == pytest.approx(-3.0)
    assert np.abs(ext[log.t < 7.9]).max() == 0.0
    assert np.abs(log.truth["tau_ext_j2"]).max() == 0.0
    # the torque sensor sees the push (τ_s ≈ -τ_ext while tracking)
    assert np.mean(log.tau_s[(log.t > 8.2) & (log.t < 8.8), 0]) == pytest.approx(-3.0, abs=0.15)


def test_default_gains_track_within_half_degree(nominal_run):
    err = np.rad2deg(np.abs(nominal_run.q - nominal_run.q_des)).max(axis=0)
    assert np.all(err < 0.5)
    # no fault: the actuator delivered what was commanded
    np.testing.assert_array_equal(nominal_run.truth["tau_act_j1"], nominal_run.tau_cmd[:, 0])


@pytest.mark.parametrize("kind", ["free-swinging", "ramp", "saturated"])
@pytest.mark.parametrize("joint", ["j1", "j2"])
def test_fault_semantics(kind, joint):
    log = fault_experiment(fault=kind, fault_joint=joint, fault_time=2.0, duration=2.3, noise="none",
                           ramp_rate=0.1)
    i, o = log.joint_index(joint), 1 - log.joint_index(joint)
    act, cmd = log.truth[f"tau_act_{joint}"], log.tau_cmd[:, i]
    before, after = log.t < 2.0, log.t >= 2.0
    np.testing.assert_array_equal(act[before], cmd[before])
    np.testing.assert_array_equal(log.truth[f"tau_act_{log.joint_names[o]}"], log.tau_cmd[:, o])
    k = int(np.argmax(after))
    if kind == "free-swinging":
        assert np.all(act[after] == 0.0)
    elif kind == "ramp":
        np.testing.assert_allclose(act[after], np.clip(cmd[after] - 0.1 * (log.t[after] - 2.0), -0.3, 0.3))
    else:
        assert np.all(act[after] == 0.3 * np.sign(cmd[k]))
        assert log.truth["torque_max"] == 0.3
    assert log.truth["fault_type"] == kind and log.truth["fault_joint"] == joint
    assert log.truth["fault_time"] == 2.0
    # the fault shows in the motion of the faulty joint only
    err = np.abs(log.q - log.q_des)
    assert err[after, i].max() > 5 * err[after, o].max()


def test_literal_ramp_counts_from_the_start_of_the_run():
    """Eq. (5.4) as printed, τ_act = τ_cmd − ϑ t: at T_f = 2 s a 0.2 N·m step (ϑ = 0.1), then the ramp."""
    log = fault_experiment(fault="ramp", fault_time=2.0, duration=2.3, noise="none", ramp_rate=0.1,
                           ramp_origin="start")
    act, cmd, after = log.truth["tau_act_j1"], log.tau_cmd[:, 0], log.t >= 2.0
    np.testing.assert_array_equal(act[~after], cmd[~after])
    np.testing.assert_allclose(act[after], np.clip(cmd[after] - 0.1 * log.t[after], -0.3, 0.3))
    k = int(np.argmax(after))
    assert cmd[k] - act[k] == pytest.approx(0.2, abs=1e-12)  # |τ_cmd| < 0.1: no clipping yet
    assert log.truth["ramp_origin"] == "start"
    assert "ramp_origin" not in fault_experiment(fault="ramp", fault_time=0.5, duration=0.6).truth
    with pytest.raises(InvalidParameter, match="ramp_origin.*'zero'.*fault, start"):
        fault_experiment(fault=None, duration=0.1, ramp_origin="zero")


def test_cli_ramp_origin(tmp_path):
    out = tmp_path / "lit.csv"
    args = ["simulate", "fault-experiment", "--fault", "ramp", "--fault-time", "0.1", "--duration", "0.2", "-o", str(out)]
    assert CliRunner().invoke(cli, args + ["--ramp-origin", "start"]).exit_code == 0
    log = read_log(out)
    assert log.truth["ramp_origin"] == "start"
    after = log.t >= 0.1
    np.testing.assert_allclose(log.truth["tau_act_j1"][after],
                               np.clip(log.tau_cmd[after, 0] - log.t[after], -0.3, 0.3), atol=1e-9)
    bad = CliRunner().invoke(cli, args + ["--ramp-origin", "zero"])
    assert bad.exit_code == 2 and "--ramp-origin" in bad.output


def test_csv_round_trip_keeps_truth(tmp_path):
    log = fault_experiment(fault="ramp", duration=1.0, fault_time=0.5)
    path = write_log(log, tmp_path / "fe.csv")
    back = read_log(path)
    np.testing.assert_array_equal(back.tau_cmd, log.tau_cmd)
    np.testing.assert_array_equal(back.truth["tau_act_j1"], log.truth["tau_act_j1"])
    assert back.truth["fault_type"] == "ramp" and back.truth["ramp_rate"] == 1.0
    assert back.meta["controller"]["gains"]["lam"] == 30.0


def test_seeds_reproduce_and_differ():
    a = fault_experiment(duration=0.5, seed=3)
    b = fault_experiment(duration=0.5, seed=3)
    c = fault_experiment(duration=0.5, seed=4)
    np.testing.assert_array_equal(a.tau_s, b.tau_s)
    assert not np.array_equal(a.tau_s, c.tau_s)


def test_realistic_sensors():
    robot = load_robot("mrr-2link")
    t = np.arange(2001) / 1000.0
    qd = np.repeat(desired_trajectory(t)[0][:, None], 2, axis=1)
    run = simulate(robot, t, qd, np.ones((t.size, 2)), seed=1)
    d = run.tau_s - run.tau_s_true
    assert d.std() == pytest.approx(0.02, rel=0.1)  # sensors.torque_noise
    assert d.mean() == pytest.approx(0.005, abs=0.002)  # sensors.torque_bias
    res = 2 * np.pi / (4 * 4096 * 101)
    counts = run.q / res
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # quantised encoder
    assert np.abs(run.q - run.q_motor).max() <= res / 2 + 1e-12
    exact = simulate(robot, t, qd, np.ones((t.size, 2)), noise="none")
    np.testing.assert_array_equal(exact.q, exact.q_motor)
    np.testing.assert_array_equal(exact.tau_s, exact.tau_s_true)


def test_friction_sweep_steady_segments_follow_eq_2_22():
    """Constant-speed holds: τ_cmd − τ_s/γ = Fr(q̇, τ_s) (M q̈ = 0), both directions, all loads."""
    robot = load_robot("mrr-2link")
    log = friction_sweep(noise="none", duration=40.0)  # 0.4 s per constant-speed segment
    segs = log.meta["segments"]
    assert len(segs) == len(SWEEP_LOAD_FRACTIONS) * 12 * 2
    speeds = [s["speed"]["j1"] for s in segs]
    # from the Stribeck region to well past it (3 Stribeck velocities: e^(-Ftau dq^2) < 1e-4)
    assert min(speeds) == pytest.approx(0.01) and max(speeds) > 3 / np.sqrt(robot.joint("j1").friction.Ftau)
    for s in segs[::5]:
        m = (log.t > s["t_start"] + 0.3 * (s["t_end"] - s["t_start"])) & (log.t < s["t_end"])
        for i, j in enumerate(log.joint_names):
            dq = log.dq[m, i].mean()
            assert dq == pytest.approx(s["direction"] * s["speed"][j], rel=0.02)
            ts = log.tau_s[m, i].mean()
            assert ts == pytest.approx(-s["load"][j], abs=0.05)
            fr = stribeck(dq, ts, robot.joint(j).friction, 101.0)
            measured = (log.tau_cmd[m, i] - log.tau_s[m, i] / 101.0).mean()
            assert measured == pytest.approx(fr, rel=0.03, abs=3e-4)


def test_friction_sweep_repeated_joint_runs_once():
    """--joint j2 --joint 2 sweeps j2 once (the profile used to be added twice: double speed)."""
    log = friction_sweep(joints=["j2", "2"], speeds=[0.5], loads=[0.0], noise="none")
    assert log.meta["swept_joints"] == ["j2"]
    seg = log.meta["segments"][0]
    m = (log.t > seg["t_start"] + 0.3) & (log.t < seg["t_end"])
    assert np.mean(log.dq[m, 1]) == pytest.approx(0.5, rel=0.01)


def test_passive_test_phases_and_truth():
    log = passive_test(robot="mrr-2link", noise="none")
    names = [p["name"] for p in log.meta["phases"]]
    assert names == ["without-positive", "without-negative", "with-positive", "with-negative"]
    pred = log.truth["breakaway_predicted"]
    assert pred["positive"]["without"] == pytest.approx(3.293, abs=0.01)
    assert pred["positive"]["with"] < 0.3 * pred["positive"]["without"]
    assert log.truth["compensation"]["j1"] == list(load_robot("mrr-2link").joint("j1").compensation)


def test_parameter_drift_truth_and_robust_tracking():
    """The plant uses the passed robot's friction (drift); the controller keeps the nominal one
    and its adaptive/robust terms still hold the error below 0.5°."""
    from mrrtool.robot import Friction

    nominal = load_robot("mrr-2link")
    drift = {j.name: Friction(**{**j.friction.__dict__, "B": 1.3 * j.friction.B, "Fc": 1.3 * j.friction.Fc,
                                 "Fs": 0.7 * j.friction.Fs}) for j in nominal.joints}
    log = fault_experiment(robot=nominal.with_friction(drift), nominal=nominal, duration=6.0)
    assert log.truth["friction"]["j1"]["B"] == pytest.approx(1.3 * 0.12)
    assert log.meta["controller"]["nominal_friction"]["j1"]["B"] == 0.12
    err = np.rad2deg(np.abs(log.q - log.q_des)).max(axis=0)
    assert np.all(err < 0.5), err


def test_breakaway_torque_closed_form():
    from mrrtool.sim.scenarios import breakaway_torque

    j = load_robot("mrr-2link").joint("j1")
    T = breakaway_torque(j)
    x = T / 101
    # T/γ = g_l(T/γ) Fc + Fs
    assert x == pytest.approx((1 + 4.9 * x + 0.6 * x * x) * 0.015 + 0.0152, rel=1e-12)
    assert T == pytest.approx(3.2932, abs=1e-3)
    mob = load_robot("mobile-mrr").joint("j1")  # built-in: no load term, Table 3.1 exactly
    assert breakaway_torque(mob) == pytest.approx(101 * 0.36)  # 36.3 N·m
    assert breakaway_torque(mob, 0.285) == pytest.approx(101 * (0.36 - 0.285))  # 7.6 N·m
    loaded = dataclasses.replace(mob, friction=dataclasses.replace(mob.friction, g1=5.1, g2=0.65))
    assert breakaway_torque(loaded) is None  # g1·Fc = 0.765: friction outgrows any push
