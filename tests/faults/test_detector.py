"""The thesis's fault experiment (sec. 5.4, Table 5.2) on the project simulator, under three conditions
named for what they are: θ̂(0) = θ without noise (the thesis's first experiment, Fig. 5.3, used the
nominal values), θ̂(0) = θ ± 30 % without noise, and θ̂(0) = θ ± 30 % with realistic noise (the
thesis's Table 5.2 runs started from θ ± 30 % on real sensors). docs/design.md, "Table 5.2 conditions"."""

import numpy as np
import pytest

from mrrtool.faults.detector import detect, detect_multi
from mrrtool.faults.estimator import THESIS_GAMMA, EstimatorSettings
from mrrtool.faults.thresholds import parse_threshold

FAULTS = ("free-swinging", "saturated", "ramp")
JOINTS = ("j1", "j2")


# -- θ̂(0) = θ, no noise (not the thesis's Table 5.2 condition: it started from θ ± 30 %) ---------

def test_exact_start_no_noise_fault_free_with_pulses_has_no_alarm(robot, simlog):
    log = simlog(None, noise="none")
    assert log.meta["pulses"]  # the hand torques of sec. 5.4 are in the run
    for det in detect_multi(log, robot, (parse_threshold("sliding"), parse_threshold("cusum"), parse_threshold("bound"))):
        for j in det.joints:
            assert not j.alarm_any, (det.threshold.label, j.name, j.first_alarm_s)
            assert j.false_alarms == 0


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("joint", JOINTS)
def test_exact_start_no_noise_delays(robot, simlog, fault, joint):
    log = simlog(fault, joint, noise="none")
    det = detect(log, robot)
    j = det.joint(joint)
    limit = 20.0 if fault == "ramp" else 5.0
    assert j.delay_ms is not None and 0 <= j.delay_ms <= limit, (fault, joint, j.delay_ms)
    assert j.false_alarms == 0
    assert j.truth_fault_s == pytest.approx(29.0)
    assert j.isolation.fault_type == fault
    other = det.joint("j2" if joint == "j1" else "j1")
    assert other.first_alarm_s is None or other.first_alarm_s >= 29.0  # nothing before the fault


# -- realistic noise, θ̂(0) = θ ± 30 % ------------------------------------------------------

REFERENCE_MS = {"free-swinging": 30.0, "saturated": 3.0, "ramp": 35.0}  # "do at least as well"


def test_realistic_fault_free_no_false_alarm(robot, simlog):
    log = simlog(None, noise="realistic")
    specs = (parse_threshold("sliding"), parse_threshold("cusum"), parse_threshold("bound"))
    for adaptation in ("gradient", "normalized"):
        for det in detect_multi(log, robot, specs, estimator=EstimatorSettings(adaptation=adaptation), theta0_pct=30):
            for j in det.joints:
                assert j.false_alarms == 0, (adaptation, det.threshold.label, j.name, j.first_alarm_s)


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("joint", JOINTS)
def test_realistic_delays_within_reference(robot, simlog, fault, joint):
    log = simlog(fault, joint, noise="realistic")
    sliding, cusum = detect_multi(log, robot, (parse_threshold("sliding"), parse_threshold("cusum")), theta0_pct=30)
    for det in (sliding, cusum):
        j = det.joint(joint)
        assert j.false_alarms == 0
        assert j.delay_ms is not None and j.delay_ms <= REFERENCE_MS[fault], (det.threshold.label, j.delay_ms)
    # the statistical stage is at least as fast as the dead zone
    assert cusum.joint(joint).delay_ms <= sliding.joint(joint).delay_ms + 1.0


# Delays (ms, j1 / j2) from θ̂(0) = θ ± 30 % with the thesis's gains, as the README and docs/design.md
# ("Table 5.2 conditions", bench/bench_table52.py) report them: {noise: {fault: {evaluation: (j1, j2)}}};
# measured with the command held by the drive in the front end and glr_h = 55
REPORTED_MS = {
    "realistic": {"free-swinging": {"sliding": (24, 21), "glr": (2, 2)},
                  "saturated": {"sliding": (2, 2), "glr": (2, 2)},
                  "ramp": {"sliding": (21, 21), "glr": (15, 15)}},
    "none": {"free-swinging": {"sliding": (23, 21)}, "saturated": {"sliding": (1, 1)}, "ramp": {"sliding": (20, 20)}},
}


@pytest.mark.parametrize("noise", ("realistic", "none"))
@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("joint", JOINTS)
def test_start_30_pct_gives_the_reported_delays(robot, simlog, noise, fault, joint):
    """Within 1 ms or 10 %: a detector that adapted faster or slower, or a plant that faulted
    differently, moves these by more."""
    log = simlog(fault, joint, noise=noise)
    reported = REPORTED_MS[noise][fault]
    dets = detect_multi(log, robot, tuple(parse_threshold(e) for e in reported), theta0_pct=30)
    for (evaluation, delays), det in zip(reported.items(), dets):
        j = det.joint(joint)
        expected = delays[JOINTS.index(joint)]
        assert j.false_alarms == 0, (evaluation, j.first_alarm_s)
        assert j.delay_ms is not None and abs(j.delay_ms - expected) <= max(1.0, 0.1 * expected), (evaluation, j.delay_ms)
        assert j.isolation.fault_type == fault


def test_start_30_pct_sliding_needs_a_larger_gain_for_the_thesis_delay(robot, simlog):
    """From θ ± 30 %, the sliding window finds a free-swinging j1 after 24 ms with the thesis's Γ; with
    Γ × 1000 (or the normalized law) the estimate settles before T_f and the delay drops to the
    thesis's few ms, with no false alarm."""
    log = simlog("free-swinging", "j1", noise="realistic")
    sliding = parse_threshold("sliding")
    faster = (EstimatorSettings(gamma=tuple(1000 * g for g in THESIS_GAMMA)),
              EstimatorSettings(adaptation="normalized", normalized_rate=10.0))
    thesis = detect(log, robot, threshold=sliding, theta0_pct=30).joint("j1")
    assert thesis.delay_ms >= 20
    for settings in faster:
        j = detect(log, robot, threshold=sliding, estimator=settings, theta0_pct=30).joint("j1")
        assert j.false_alarms == 0 and j.delay_ms is not None and j.delay_ms <= 5, (settings.adaptation, j.delay_ms)


@pytest.mark.parametrize("joint", JOINTS)
def test_literal_ramp_reading_gives_the_thesis_delay(robot, simlog, joint):
    """Eq. (5.4) as printed, τ_cmd − ϑ t: a ϑ T_f = 29 N·m step at T_f, clipped at the motor's 0.3 N·m.
    From θ ± 30 % with realistic noise it is found within the thesis's 3 ms and named saturated
    (which it is); the ramp ϑ (t − T_f) grows from zero and takes 14 ms or more."""
    specs = (parse_threshold("sliding"), parse_threshold("glr"))
    literal = detect_multi(simlog("ramp", joint, noise="realistic", ramp_origin="start"), robot, specs, theta0_pct=30)
    ramp = detect_multi(simlog("ramp", joint, noise="realistic"), robot, specs, theta0_pct=30)
    for step, drift in zip(literal, ramp):
        j = step.joint(joint)
        assert j.false_alarms == 0 and j.delay_ms is not None and j.delay_ms <= 3, (step.threshold.label, j.delay_ms)
        assert j.isolation.fault_type == "saturated"
        assert drift.joint(joint).delay_ms >= 13


def test_centralized_and_json_fields(robot, simlog):
    log = simlog("saturated", "j2", noise="none")
    det = detect(log, robot, estimator=EstimatorSettings(estimator="centralized"))
    assert det.joint("j2").delay_ms <= 5.0
    d = det.to_dict()
    assert d["schema"] == "mrrtool.detection/1"
    j2 = next(j for j in d["joints"] if j["name"] == "j2")
    for key in ("name", "alarm", "first_alarm_s", "fault_type", "peak_residual", "threshold", "theta_hat_final",
                "truth_fault_s", "delay_ms", "false_alarms"):
        assert key in j2
    assert j2["fault_type"] == "saturated" and j2["alarm"] is True
    assert set(j2["theta_hat_final"]) == {"B", "Fc", "Fs", "Ftau"}


def test_distributed_uses_only_the_joints_own_signals(robot, simlog):
    log = simlog(None, noise="realistic")
    rng = np.random.default_rng(0)
    changed = {}
    for name in ("q", "dq", "tau_cmd", "tau_s"):
        x = getattr(log, name).copy()
        x[:, 0] = rng.normal(size=log.n_samples)  # scramble joint 1 entirely
        changed[name] = x
    other = log.replace(**changed)
    a = detect(log, robot, theta0_pct=30, history=True).joint("j2")
    b = detect(other, robot, theta0_pct=30, history=True).joint("j2")
    np.testing.assert_array_equal(a.e, b.e)
    np.testing.assert_array_equal(a.alarm, b.alarm)
    # the centralized estimator does read joint 1 (δ_f of Eq. 5.15)
    c = detect(other, robot, estimator=EstimatorSettings(estimator="centralized"), theta0_pct=30, history=True).joint("j2")
    assert not np.array_equal(a.e, c.e)


def test_sliding_window_longer_than_the_log_is_said_and_cusum_detects(robot, simlog):
    """A 10.5 s log with the fault at 9.5 s: the 10 s sliding window never fills before the fault,
    so that method cannot alarm — the detector must say so; CUSUM needs no settled window."""
    log = simlog("saturated", "j1", noise="realistic", duration=10.5, fault_time=9.5)
    sliding = detect(log, robot, threshold=parse_threshold("sliding"))
    assert any("no alarm is possible before" in n and "t = 10.2 s" in n for n in sliding.notes)
    assert not detect(log, robot, threshold=parse_threshold("sliding", window=1.0)).notes
    cusum = detect(log, robot, threshold=parse_threshold("cusum"))
    j1 = cusum.joints[0]
    assert not cusum.notes and j1.first_alarm_s is not None and 0 <= j1.delay_ms <= 20


def test_truth_without_a_usable_fault_time(robot, simlog):
    from mrrtool.errors import BadInput

    log = simlog("saturated", "j2", noise="none")
    values = {k: v for k, v in log.truth.items() if k != "fault_time"}
    det = detect(log.replace(truth=values), robot)  # a fault but no time: nothing to compare against
    assert det.joint("j2").delay_ms is None and det.joint("j2").first_alarm_s is not None
    with pytest.raises(BadInput, match="fault_time"):
        detect(log.replace(truth={**values, "fault_time": "soon"}), robot)
