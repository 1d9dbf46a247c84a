"""Detection on long logs: fault times at every phase of the trajectory, late in a long log.

The fault experiment's q_d has a 5 s period; at t = 0, 2.5, 5, ... s (mod 5 s) every joint rests
at a reversal, so a fault that begins then is seen only once the joint breaks away. Those are the
fault times that were misnamed (a ramp at 100 s or 1700 s named ``saturated``): what the stuck
samples put into the residual was fitted as if it were the fault's, and a level reached at the
breakaway fits the sliding samples as well as the ramp the controller's command follows.
"""

import pytest

from mrrtool import load_robot
from mrrtool.faults import detect
from mrrtool.sim.scenarios import fault_experiment

ROBOT = load_robot("mrr-2link")


def _detect(kind, joint, tf, duration):
    log = fault_experiment(ROBOT, fault=kind, fault_joint=joint, fault_time=tf, duration=duration)
    return detect(log, ROBOT, workers=1)


def _check(det, kind, joint, tf):
    faulty = det.joint(joint)
    assert faulty.delay_ms is not None and faulty.delay_ms < 400.0
    assert faulty.false_alarms == 0  # nothing before T_f
    assert faulty.isolation.fault_type == kind
    assert abs(faulty.isolation.onset_s - tf) < 0.05  # at rest the change time is seen within the stuck span
    for other in det.joints:
        if other.name != joint:
            assert other.first_alarm_s is None, other.name


@pytest.mark.slow
def test_a_ramp_at_a_reversal_100_s_into_the_log_is_a_ramp():
    det = _detect("ramp", "j1", 100.0, 101.0)  # named saturated (confidence 1.0) before
    _check(det, "ramp", "j1", 100.0)
    assert det.joint("j1").isolation.ramp_rate == pytest.approx(1.0, rel=0.4)  # ϑ = 1 N·m/s


@pytest.mark.parametrize("kind,joint", [("saturated", "j1"), ("ramp", "j2"), ("saturated", "j2")])
def test_faults_that_begin_while_the_joint_rests_at_a_reversal_are_named(kind, joint):
    # 20 s: q_d at its minimum; before, all three were `unknown` (or the ramp `saturated`)
    _check(_detect(kind, joint, 20.0, 21.0), kind, joint, 20.0)


@pytest.mark.slow
@pytest.mark.parametrize("kind,joint,tf", [
    ("saturated", "j2", 152.5),  # the other reversal, q_d at its maximum
    ("free-swinging", "j1", 201.25),  # sliding fast
    ("ramp", "j2", 250.0),  # a reversal
    ("free-swinging", "j2", 253.75),  # slowing down towards the next
    ("ramp", "j1", 298.125),
])
def test_late_faults_at_every_phase_are_named_without_alarming_the_healthy_joint(kind, joint, tf):
    _check(_detect(kind, joint, tf, tf + 2.0), kind, joint, tf)


@pytest.mark.slow
def test_a_ramp_on_j1_does_not_alarm_j2_40_s_later():
    # j1's drive saturates and chatters; j2's controller passes its torque sensor's swings into
    # its command (Eq. 3.11), which the drive holds over each sample: a residual that took the
    # command as linear between samples alarmed j2 at 69.61 s (1.18 × the threshold; now 0.27 at most)
    det = _detect("ramp", "j1", 29.0, 72.0)
    assert det.joint("j1").isolation.fault_type == "ramp"
    assert det.joint("j2").first_alarm_s is None
