"""θ̂ converges to the plant's friction on a persistently exciting log (the rls law), and the rls
law runs the same in the batch and the streaming detector."""

import functools
import itertools

import numpy as np
import pytest

from mrrtool.faults.detector import detect
from mrrtool.faults.estimator import EstimatorSettings, adaptation_time_constant, estimate, joint_regression, m0_for
from mrrtool.faults.stream import StreamingDetector
from mrrtool.faults.thresholds import parse_threshold

PATTERNS = tuple(itertools.product((1, -1), repeat=4))


@functools.cache
def sweep():
    """A short friction sweep: 4 speeds across the Stribeck and viscous regions, 2 loads, noise, 12 s."""
    from mrrtool import load_robot
    from mrrtool.sim.scenarios import friction_sweep

    return friction_sweep(load_robot("mrr-2link"), speeds=[0.03, 0.1, 0.3, 1.0], loads=[0.0, 12.0],
                          noise="realistic", seed=1, duration=12.0)


def final_ratios(robot, settings):
    """{joint: (16, 4) θ̂_final / θ} from θ̂(0) = θ (1 ± 30 %), every sign pattern."""
    log = sweep()
    dt = float(log.t[1] - log.t[0])
    out = {}
    for i, jt in enumerate(robot.joints):
        th = jt.friction.theta
        reg = joint_regression(log.dq[:, i], log.tau_cmd[:, i], log.tau_s[:, i], jt, jt.friction, settings, dt)
        out[jt.name] = np.array([estimate(reg, th * (1 + 0.3 * np.array(p)), settings, dt, m0_for(jt.friction, settings),
                                          th).theta_final / th for p in PATTERNS])
    return out


def test_rls_recovers_friction_from_30_percent_off(robot):
    for name, ratios in final_ratios(robot, EstimatorSettings(adaptation="rls")).items():
        worst = np.max(np.abs(ratios[:, :3] - 1))  # B, Fc, Fs: 10 % is the requirement, it reaches 0.15 %
        assert worst < 0.02, (name, ratios)


def test_thesis_gradient_law_does_not_converge_on_the_same_log(robot):
    """The thesis's Γ: the slowest B/Fc/Fs time constant is hours, so θ̂ stays about 30 % off."""
    log = sweep()
    dt = float(log.t[1] - log.t[0])
    for name, ratios in final_ratios(robot, EstimatorSettings()).items():
        assert np.max(np.abs(ratios[:, :3] - 1)) > 0.25, name
    jt = robot.joints[0]
    reg = joint_regression(log.dq[:, 0], log.tau_cmd[:, 0], log.tau_s[:, 0], jt, jt.friction, EstimatorSettings(), dt)
    assert adaptation_time_constant(reg.Yf)[2] > 1000.0  # s


def test_rls_law_is_fresh_per_run(robot):
    """The covariance lives in the law and is updated in place: two runs from the same θ̂(0) agree."""
    log = sweep()
    dt = float(log.t[1] - log.t[0])
    jt = robot.joints[1]
    st = EstimatorSettings(adaptation="rls")
    reg = joint_regression(log.dq[:, 1], log.tau_cmd[:, 1], log.tau_s[:, 1], jt, jt.friction, st, dt)
    th0 = jt.friction.theta * 1.3
    runs = [estimate(reg, th0, st, dt, m0_for(jt.friction, st), jt.friction.theta).theta for _ in range(2)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0][-1], th0)


def test_rls_isolation_rerun_matches_history_run(robot, simlog):
    """Isolation without history re-runs the pass: it must start from a fresh covariance."""
    log = simlog("ramp", "j1", noise="realistic", seed=2, duration=6.0, fault_time=5.0)
    st = EstimatorSettings(adaptation="rls")
    spec = parse_threshold("sliding", window=1.0)
    a = detect(log, robot, estimator=st, threshold=spec, theta0_pct=30, history=True)
    b = detect(log, robot, estimator=st, threshold=spec, theta0_pct=30, history=False)
    for ja, jb in zip(a.joints, b.joints):
        np.testing.assert_array_equal(ja.theta_final, jb.theta_final)
        assert ja.first_alarm_s == jb.first_alarm_s
        assert (ja.isolation is None) == (jb.isolation is None)
        if ja.isolation is not None:
            assert ja.isolation.fault_type == jb.isolation.fault_type
            assert ja.isolation.confidence == pytest.approx(jb.isolation.confidence, rel=1e-12)
    assert a.joint("j1").first_alarm_s is not None


@pytest.mark.parametrize("method", ["sliding", "glr"])
def test_rls_stream_and_batch_are_bit_identical(robot, simlog, method):
    """The streaming detector runs the same compiled rls step as the batch path."""
    log = simlog("ramp", "j2", noise="realistic", seed=3, duration=2.2, fault_time=1.8)
    log = log.replace(t=np.arange(log.n_samples) * 2.0**-10)
    est = EstimatorSettings(adaptation="rls", rls_memory=5.0)
    spec = parse_threshold(method, window=0.5, warmup=0.5)
    det = detect(log, robot, estimator=est, threshold=spec, theta0_pct=30, history=True)
    sd = StreamingDetector(robot, log.joint_names, estimator=est, threshold=spec, theta0_pct=30)
    events = []
    for k in range(log.n_samples):
        events += sd.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])
    n = log.n_samples
    for i, j in enumerate(det.joints):
        np.testing.assert_array_equal(sd.hist["e"][:n, i], j.e)
        np.testing.assert_array_equal(sd.hist["theta"][:n, i], j.history.theta)
        np.testing.assert_array_equal(sd.theta[i], j.theta_final)
        assert not np.allclose(j.theta_final, j.theta0)  # the law adapted
        alarms = [e.t for e in events if e.joint == j.name and e.event == "alarm"]
        assert alarms == list(det.t[np.flatnonzero(np.diff(j.alarm.astype(int), prepend=0) == 1)])


def test_cli_rls_adapts_towards_the_plant(tmp_path):
    """`detect-faults --adaptation rls` on a fault-free log from θ̂(0) = θ ± 30 %: the JSON names the
    law and its memory, and θ̂ ends nearer the plant than it started; a bad memory is a usage error."""
    import json

    from click.testing import CliRunner

    from mrrtool import write_log
    from mrrtool.cli import cli

    from .conftest import sim

    path = tmp_path / "ff.csv"
    log = sim(None, noise="realistic", seed=5, duration=12.0)
    write_log(log, path)
    r = CliRunner().invoke(cli, ["detect-faults", str(path), "--json", "--window", "3", "--theta0-pct", "30",
                                 "--adaptation", "rls", "--rls-memory", "20"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["estimator"]["adaptation"] == "rls" and doc["estimator"]["rls_memory"] == 20.0
    for j in doc["joints"]:
        truth = log.truth["friction"][j["name"]]
        start = max(abs(j["theta_hat_initial"][k] / truth[k] - 1) for k in ("B", "Fc", "Fs"))
        end = max(abs(j["theta_hat_final"][k] / truth[k] - 1) for k in ("B", "Fc", "Fs"))
        assert start == pytest.approx(0.3) and end < 0.15, (j["name"], end)
    bad = CliRunner().invoke(cli, ["detect-faults", str(path), "--adaptation", "rls", "--rls-memory", "0"])
    assert bad.exit_code == 2 and "--rls-memory" in bad.output
