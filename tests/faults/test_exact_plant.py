"""On an independent exact plant (tests/faults/synth.py: Eq. 3.1 with δ = 0, RK4), not the project
simulator: the nominal residual is tiny and a fault is found within a few samples."""

import numpy as np

from mrrtool.faults.detector import detect
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.thresholds import ThresholdSpec

from .synth import plant_log


def test_exact_plant_residual_and_detection(robot):
    log = plant_log(duration=1.8, fault="free-swinging", fault_joint="j1", fault_time=1.5)
    det = detect(log, robot, estimator=EstimatorSettings(estimator="nominal"),
                 threshold=ThresholdSpec(method="sliding", window=0.5, guard=0.1), history=True)
    t = det.t
    for j in det.joints:
        quiet = (t > 0.05) & (t < 1.5)
        assert np.abs(j.e[quiet]).max() < 2e-5  # vs |τ_f| up to several mN·m
    j1 = det.joint("j1")
    assert j1.delay_ms is not None and j1.delay_ms <= 3.0
    assert j1.false_alarms == 0 and det.joint("j2").false_alarms == 0
    # with nominal θ, e after the fault time equals ζ_f = f * (τ_cmd − τ_act) (Eq. 5.16 with θ̃ = 0)
    from mrrtool.faults.filters import lowpass

    zeta = log.tau_cmd[:, 0] - log.truth["tau_act_j1"]
    zf = lowpass(zeta, 1.0, 10.0, 1e-3, "zoh")
    moving = np.abs(log.dq[:, 0]) > 5e-3  # until the joint comes to rest (then the stick model holds it)
    k0 = int(np.searchsorted(t, 1.5))
    k1 = k0 + int(np.argmax(~moving[k0:]))
    after = (np.arange(t.size) >= k0) & (np.arange(t.size) < k1)
    assert after.sum() >= 5
    np.testing.assert_allclose(j1.e[after], zf[after], atol=3e-5 + 0.02 * np.abs(zf[after]).max())
