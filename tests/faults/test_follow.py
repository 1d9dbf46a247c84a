"""Streaming detection gives the batch pipeline's answers, sample for sample."""

import numpy as np
import pytest

from mrrtool.faults.detector import detect
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.stream import StreamingDetector
from mrrtool.faults.thresholds import JointCalibration, parse_threshold


@pytest.mark.parametrize("method", ["sliding", "cusum", "glr", "bound", "fixed:3e-4", "adaptive"])
@pytest.mark.parametrize("adaptation", ["gradient", "normalized"])
def test_stream_equals_batch(robot, simlog, method, adaptation):
    log = simlog("saturated", "j2", noise="realistic", seed=2, duration=12.0, fault_time=11.5)
    est = EstimatorSettings(adaptation=adaptation)
    spec = parse_threshold(method, window=2.0)
    cal = {n: JointCalibration(rho_c=4e-4, t_c=1.0, scale=None) for n in log.joint_names}
    det = detect(log, robot, estimator=est, threshold=spec, calibration=cal, theta0_pct=30, history=True)
    sd = StreamingDetector(robot, log.joint_names, estimator=est, threshold=spec, calibration=cal, theta0_pct=30)
    events = []
    for k in range(log.n_samples):
        events += sd.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])
    for j in det.joints:
        alarms = [e.t for e in events if e.joint == j.name and e.event == "alarm"]
        batch_starts = det.t[np.flatnonzero(np.diff(j.alarm.astype(int), prepend=0) == 1)]
        np.testing.assert_allclose(alarms, batch_starts)
        isos = [e.data["fault_type"] for e in events if e.joint == j.name and e.event == "isolation"]
        if j.isolation is not None:
            assert isos == [j.isolation.fault_type]
    np.testing.assert_allclose(sd.theta, [j.theta_final for j in det.joints], rtol=1e-9)
    assert det.joint("j2").first_alarm_s is not None


@pytest.mark.parametrize("method", ["sliding", "cusum", "glr", "bound"])
@pytest.mark.parametrize("estimator,adaptation", [("distributed", "gradient"), ("distributed", "normalized"),
                                                  ("momentum", "gradient"), ("nominal", "gradient")])
def test_stream_and_batch_are_bit_identical(robot, simlog, method, estimator, adaptation):
    """Both paths run the same compiled steps (faults.steps): with the same step dt (here exact,
    2⁻¹⁰ s, so the batch's median step equals the stream's first step) every sample agrees."""
    from mrrtool.faults.estimator import estimate, m0_for

    log = simlog("ramp", "j2", noise="realistic", seed=3, duration=2.2, fault_time=1.8)
    log = log.replace(t=np.arange(log.n_samples) * 2.0**-10)
    est = EstimatorSettings(estimator=estimator, adaptation=adaptation)
    spec = parse_threshold(method, window=0.5, warmup=0.5)
    det = detect(log, robot, estimator=est, threshold=spec, theta0_pct=30, history=True)
    sd = StreamingDetector(robot, log.joint_names, estimator=est, threshold=spec, theta0_pct=30)
    events = []
    for k in range(log.n_samples):
        events += sd.step(log.t[k], log.dq[k], log.tau_cmd[k], log.tau_s[k])
    assert log.n_samples <= sd.nh  # the history ring holds the whole run
    n = log.n_samples
    for i, j in enumerate(det.joints):
        jt = robot.joints[i]
        batch = estimate(j.regression, j.theta0, est, sd.dt, m0_for(jt.friction, est), jt.friction.theta)
        np.testing.assert_array_equal(sd.hist["r"][:n, i], j.regression.r)
        np.testing.assert_array_equal(sd.hist["e"][:n, i], j.e)
        np.testing.assert_array_equal(sd.hist["theta"][:n, i], batch.theta)
        np.testing.assert_array_equal(sd.theta[i], j.theta_final)
        alarms = [e.t for e in events if e.joint == j.name and e.event == "alarm"]
        assert alarms == list(det.t[np.flatnonzero(np.diff(j.alarm.astype(int), prepend=0) == 1)])
    assert det.joint("j2").first_alarm_s is not None
