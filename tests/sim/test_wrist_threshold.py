"""Chapter 4 numbers, noise off: the multi-mode wrist torque is the DAUJ's passive threshold plus
a small margin, moves with that threshold, and a 2° heading offset does not change it: a yaw of
the base about the vertical moves no joint axis (docs/design.md, "Chapter 4 numbers"; the full
study: bench/bench_wrist_threshold.py)."""

import dataclasses

import pytest

from mrrtool.experiments.door_task import run_door_task
from mrrtool.robot import load_robot


def with_j4_threshold(threshold: float):
    """mobile-mrr with J4's F_m (Eq. (3.7)) chosen so that J4 needs ``threshold`` N·m to move."""
    robot = load_robot("mobile-mrr")
    joints = tuple(j.with_passive_threshold(threshold) if j.name == "j4" else j for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


@pytest.fixture(scope="module")
def peaks():
    """Peak wrist torque (N·m) per (J4 threshold, heading offset), noise off."""
    cases = ((2.02, 0.0), (2.02, 2.0), (2.5, 0.0))
    return {c: run_door_task(with_j4_threshold(c[0]), noise="none", heading_offset_deg=c[1]).summary
            for c in cases}


def test_peak_is_the_threshold_plus_a_small_margin(peaks):
    """The margin is J4's sliding friction at the speed it breaks away at (0.020 rad/s) plus the
    wrist's and rotor's inertia and the grasp's damping, 3.3 s into the opening; the pitch and
    roll parts of J4 turning about its axis tilted by q2 + q3 add little (0.22 / 0.31 N·m):
    measured 0.40 N·m above 2.02 N·m, 0.32 N·m above 2.5 N·m."""
    for thr in (2.02, 2.5):
        s = peaks[(thr, 0.0)]
        assert s["passive_threshold_nm"] == pytest.approx(thr)
        assert 0.1 < s["peak_wrist_torque_nm"] - thr < 0.5


def test_peak_moves_with_the_threshold(peaks):
    """+0.48 N·m of threshold, +0.40 N·m of peak (2.42 -> 2.82 N·m measured): the inertial part
    shrinks a little as J4 breaks away more slowly against the higher threshold."""
    moved = peaks[(2.5, 0.0)]["peak_wrist_torque_nm"] - peaks[(2.02, 0.0)]["peak_wrist_torque_nm"]
    assert moved == pytest.approx(0.40, abs=0.06)


def test_heading_offset_changes_the_door_angle_not_the_wrist_torque(peaks):
    """The passive chain (J1, J4, J5, the door) absorbs a base turned about the vertical without
    internal force: 2.41 N·m at 2° against 2.42 N·m aligned (measured), the door 2° further,
    nothing like the thesis's rise to about 3 N·m."""
    straight, turned = peaks[(2.02, 0.0)], peaks[(2.02, 2.0)]
    assert turned["peak_wrist_torque_nm"] == pytest.approx(straight["peak_wrist_torque_nm"], abs=0.1)
    assert turned["final_door_angle_deg"] - straight["final_door_angle_deg"] == pytest.approx(2.0, abs=0.3)


def test_with_passive_threshold_round_trip():
    j4 = load_robot("mobile-mrr").joint("j4")
    moved = j4.with_passive_threshold(2.5)
    assert moved.passive_threshold == pytest.approx((2.5, 2.5), abs=1e-12)
    assert moved.friction == j4.friction
    # F_m = Fc + Fs - 2.5/101 = 0.06 - 0.024752...
    assert moved.compensation[0] == pytest.approx(0.06 - 2.5 / 101, abs=1e-15)
