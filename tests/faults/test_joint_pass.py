"""The fused per-joint pass: its summary and windows agree with the per-stage primitives."""

import numpy as np
import pytest

from mrrtool.faults.detector import detect, detect_multi, perturbed_theta
from mrrtool.faults.estimator import EstimatorSettings, adaptive_law, estimate, front_end, joint_regression, m0_for
from mrrtool.faults.joint_pass import run_pass
from mrrtool.faults.thresholds import evaluate, parse_threshold, residual_test

DT = 1e-3


def _inputs(log, robot, method, i=1):
    s = EstimatorSettings()
    jt = robot.joints[i]
    th0 = perturbed_theta(jt.friction, 30)
    fe = front_end(s, jt, jt.friction, DT)
    law = adaptive_law(s, jt.friction.theta, m0_for(jt.friction, s), DT)
    test = residual_test(parse_threshold(method), DT, s.alpha, s.beta, jt.friction.theta, None)
    signals = (log.dq, log.tau_cmd, log.tau_s, np.empty((0, log.n_joints)), i)
    return s, jt, th0, (fe, law, test, th0, *signals, log.t - log.t[0])


@pytest.mark.parametrize("method", ["glr", "sliding", "bound"])
def test_pass_equals_the_stages_run_one_after_another(robot, simlog, method):
    log = simlog("ramp", "j2", noise="realistic", seed=2)
    s, jt, th0, args = _inputs(log, robot, method)
    n = log.n_samples
    alarm = np.empty(n, dtype=bool)
    summary, hist = run_pass(*args, alarm, keep=(0, n))
    reg = joint_regression(log.dq[:, 1], log.tau_cmd[:, 1], log.tau_s[:, 1], jt, jt.friction, s, DT, log.t)
    est = estimate(reg, th0, s, DT, m0_for(jt.friction, s), jt.friction.theta)
    stat, level = evaluate(parse_threshold(method), log.t, est.e, DT, reg.Yf, est.theta, jt.friction.theta,
                           stuck=reg.stuck, stick_f=reg.stick_f, brk=reg.brk)
    for got, want in [(hist.r, reg.r), (hist.Yf, reg.Yf), (hist.e, est.e), (hist.theta, est.theta),
                      (hist.stat, stat), (hist.level, level), (alarm, stat > level)]:
        np.testing.assert_array_equal(got, want)  # bit for bit: the same steps in the same order
    k = int(np.argmax(alarm))
    assert alarm.any() and summary.first_alarm == k and summary.level_at_alarm == level[k]
    assert summary.peak_residual == np.abs(est.e).max() and summary.peak_stat == stat.max()
    assert summary.last_quiet == np.flatnonzero(stat[:k] <= 0.2 * level[:k])[-1]
    ratio = np.where((level > 0) & np.isfinite(level), stat / level, 0.0)
    assert summary.closest == int(np.argmax(ratio)) and summary.level_at_closest == level[summary.closest]
    np.testing.assert_array_equal(summary.theta_final, est.theta_final)


def test_a_window_rerun_reproduces_the_full_history(robot, simlog):
    log = simlog("saturated", "j2", noise="realistic", seed=1)
    *_, args = _inputs(log, robot, "glr")
    n = log.n_samples
    alarm = np.empty(n, dtype=bool)
    _, full = run_pass(*args, alarm, keep=(0, n))
    lo, hi = n - 3000, n - 1000
    again = np.empty(n, dtype=bool)
    summary, part = run_pass(*args, again, n=hi, keep=(lo, hi))
    assert part.lo == lo and part.e.size == hi - lo
    for name in ("r", "Yf", "stuck", "brk", "stick_f", "e", "theta", "stat", "level"):
        np.testing.assert_array_equal(getattr(part, name), getattr(full, name)[lo:hi])
    np.testing.assert_array_equal(again[:hi], alarm[:hi])


def test_without_history_only_the_summary_is_kept_and_it_is_the_same(robot, simlog):
    log = simlog("free-swinging", "j1", noise="realistic", seed=3)
    specs = [parse_threshold(m) for m in ("glr", "sliding")]
    light = detect_multi(log, robot, specs, theta0_pct=30)
    full = detect_multi(log, robot, specs, theta0_pct=30, history=True)
    for a, b in zip(light, full):
        assert a.to_dict() == b.to_dict()
        j = a.joint("j1")
        assert j.history is None and j.isolation.fault_type == "free-swinging"
        with pytest.raises(Exception, match="history=True"):
            _ = j.e
        np.testing.assert_array_equal(j.alarm, b.joint("j1").alarm)


def test_threads_give_the_same_detection(robot, simlog):
    log = simlog("ramp", "j1", noise="realistic", seed=4)
    one = detect(log, robot, theta0_pct=30, workers=1).to_dict()
    two = detect(log, robot, theta0_pct=30, workers=2).to_dict()
    assert one == two and one["joints"][0]["fault_type"] == "ramp"
