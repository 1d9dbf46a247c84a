"""Door kinematics (Eq. 4.3-4.5) and estimation (Eq. 4.6-4.9 + the robust default fit)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from door_logs import LL, ROBOT, knob_in_o, noisy_arc, synth_log  # noqa: F401

from mrrtool.door.estimation import (
    door_estimate_from_dict,
    estimate_door,
    fit_circle_geometric,
    fit_circle_hyper,
    fit_circle_kasa,
    fit_circle_taubin,
)
from mrrtool.errors import InvalidParameter, NotConverged
from mrrtool.kinematics import base_to_o, forward_kinematics, o_to_base, theta2d_for_height, wrap_angle

# ---------------------------------------------------------------------------------------
# kinematics


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz3(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_forward_kinematics_matches_an_independent_chain():
    """Eq. (4.3)-(4.5) equal the chain J1 about z, J2/J3 pitch (about -x), J4 local z, J5 local pitch."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.2, 1.2, (50, 5))
    got = forward_kinematics(q, LL)
    for k in range(len(q)):
        R = _rz3(q[k, 0])
        p = np.array([0, 0, LL[0]])
        R = R @ _rx(-q[k, 1])
        p = p + R @ [0, -LL[1], 0]
        R = R @ _rx(-q[k, 2])
        p = p + R @ [0, -LL[2], 0]
        R = R @ _rz3(q[k, 3]) @ _rx(-q[k, 4])
        p = p + R @ [0, -LL[3], 0]
        np.testing.assert_allclose(got[k], p, atol=1e-12)


def test_zero_pose_points_along_minus_y_at_height_l1():
    tip = forward_kinematics(np.zeros((1, 5)), LL)[0]
    np.testing.assert_allclose(tip, [0.0, -(LL[1] + LL[2] + LL[3]), LL[0]], atol=1e-15)


def test_theta2d_locks_the_knob_height():
    h = 0.40
    th = theta2d_for_height(h, ROBOT)
    assert th == pytest.approx(math.asin((h - LL[0]) / LL[1]))
    z = forward_kinematics(np.array([[0.3, th, -th, 0.2, 0.0]]), LL)[0, 2]
    assert z == pytest.approx(h, abs=1e-12)


def test_frame_conversions_round_trip():
    p = np.array([[0.1, -0.7], [-0.84, -0.816]])
    np.testing.assert_allclose(base_to_o(o_to_base(p, ROBOT), ROBOT), p, atol=1e-15)
    # arm pointing straight ahead (-y_O) is the base's +x
    np.testing.assert_allclose(o_to_base(np.array([0.0, -1.0]), ROBOT), [1.30, 0.0])


def test_wrap_angle_for_floats_and_arrays():
    assert float(wrap_angle(3 * math.pi / 2)) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1, -math.pi])), [0.0, 0.1, -math.pi])


def test_bad_arguments_name_their_parameter():
    with pytest.raises(InvalidParameter) as err:
        estimate_door(synth_log(), ROBOT, method="circle")
    assert err.value.parameter == "method" and "--" not in str(err.value)
    with pytest.raises(InvalidParameter) as err:
        forward_kinematics(np.zeros((3, 4)), LL)
    assert err.value.parameter == "q"


# ---------------------------------------------------------------------------------------
# circle fits


@pytest.mark.parametrize("fit", [fit_circle_kasa, fit_circle_taubin, fit_circle_hyper, fit_circle_geometric])
def test_fits_are_exact_on_clean_arcs(fit):
    rng = np.random.default_rng(0)
    p = noisy_arc(0.84, 15.0, 200, 0.0, rng, centre=(-0.3, 1.2))
    cx, cy, r = fit(p)
    assert (cx, cy, r) == pytest.approx((-0.3, 1.2, 0.84), abs=1e-8)


@pytest.mark.parametrize("arc, target_geo, kasa_at_least", [(10.0, 0.015, 0.2), (20.0, 0.004, 0.02)])
def test_geometric_fit_meets_its_accuracy_targets_where_kasa_fails(arc, target_geo, kasa_at_least):
    """2000-point arcs, 1 mm noise, r = 0.84 m: median |dr| geometric <= 15 mm at 10 deg, <= 4 mm at 20 deg."""
    rng = np.random.default_rng(42)
    err_geo, err_kasa = [], []
    for _ in range(60):
        p = noisy_arc(0.84, arc, 2000, 0.001, rng)
        err_geo.append(abs(fit_circle_geometric(p)[2] - 0.84))
        err_kasa.append(abs(fit_circle_kasa(p)[2] - 0.84))
    assert np.median(err_geo) <= target_geo
    assert np.median(err_kasa) >= kasa_at_least  # ~440 mm at 10 deg, ~50 mm at 20 deg


# ---------------------------------------------------------------------------------------
# estimation from joint logs


def test_estimate_recovers_the_door_and_frames():
    base = (0.82, 1.10, math.radians(-92.0))
    log = synth_log(base_pose=base, q_noise=2e-5, seed=1)
    est = estimate_door(log, ROBOT)
    assert est.radius == pytest.approx(0.84, abs=2e-3)
    assert est.knob_height == pytest.approx(0.40, abs=1e-4)
    assert est.side == 1 and est.hinge_side == "right" and est.opening_sense == "ccw"
    assert est.theta2d == pytest.approx(theta2d_for_height(0.40, ROBOT), abs=1e-3)
    assert est.theta3d == -est.theta2d
    np.testing.assert_allclose(est.base_pose[:2], base[:2], atol=5e-3)
    assert est.base_pose[2] == pytest.approx(base[2], abs=math.radians(0.5))
    # hinge in the base frame = inverse of the base pose in {G}
    c, s = math.cos(base[2]), math.sin(base[2])
    hinge_b = np.array([[c, s], [-s, c]]) @ (-np.array(base[:2]))
    np.testing.assert_allclose(est.hinge_in_base, hinge_b, atol=5e-3)
    # the thesis's (x1, y1): {O}'s origin in {G}
    o = np.array(base[:2]) + np.array([c, s]) * ROBOT.arm.mount[0]
    np.testing.assert_allclose(est.base_in_door_frame, o, atol=5e-3)
    assert est.arc_deg == pytest.approx(12.0, abs=0.2)
    assert est.door_angle_end == pytest.approx(math.radians(12.0), abs=math.radians(0.2))
    lo, hi = est.ci95["radius_m"]
    assert lo < 0.84 < hi


def test_left_hinged_door_is_recognised():
    base = (-0.84, 1.11, -math.pi / 2)
    est = estimate_door(synth_log(side=-1, base_pose=base), ROBOT)
    assert est.side == -1 and est.hinge_side == "left" and est.opening_sense == "cw"
    np.testing.assert_allclose(est.base_pose, base, atol=1e-4)
    assert est.radius == pytest.approx(0.84, abs=1e-6)


def test_kasa_method_is_the_thesis_lls_and_exact_without_noise():
    est = estimate_door(synth_log(), ROBOT, method="kasa")
    assert est.method == "kasa" and est.radius == pytest.approx(0.84, abs=1e-6)
    np.testing.assert_allclose(est.base_in_door_frame, [0.84, 0.81], atol=1e-5)


def test_window_defaults_to_the_estimation_phase():
    # the first second is junk (door not moving yet, knob elsewhere would bias nothing) -- use a phase
    log = synth_log(duration=4.0, pre=1.0, phases={"estimation": [1.0, 4.0]}, n=800)
    est = estimate_door(log, ROBOT)
    assert est.window[0] >= 1.0 and est.n_samples < 800
    explicit = estimate_door(log, ROBOT, window=(None, None))
    assert explicit.n_samples == 800


@pytest.mark.parametrize(("fit", "arc", "limit"), [("position", 3.0, 0.002), ("auto", 1.0, 0.0005)])
def test_short_arc_warns_with_degrees_needed(fit, arc, limit):
    log = synth_log(arc_deg=arc, q_noise=3e-4, seed=2)
    est = estimate_door(log, ROBOT, fit=fit, max_radius_sigma=limit)
    assert est.fit == ("position-only" if fit == "position" else "pose-aided")
    assert est.arc_too_short and est.extra_degrees_needed > 0
    assert "more" in est.warnings[-1] and f"{est.extra_degrees_needed:.1f}" in est.warnings[-1]
    relaxed = estimate_door(log, ROBOT, fit=fit, max_radius_sigma=10.0)
    assert not relaxed.arc_too_short


def test_still_door_is_not_converged():
    log = synth_log(arc_deg=0.0)
    with pytest.raises(NotConverged, match="did not move"):
        estimate_door(log, ROBOT)


def test_dict_round_trip():
    est = estimate_door(synth_log(q_noise=1e-5), ROBOT)
    d = est.to_dict()
    assert d["schema"] == "mrrtool.door/1"
    for key in ("radius_m", "knob_height_m", "hinge_in_base_m", "base_in_door_frame_m", "theta2d_rad",
                "theta3d_rad", "arc_deg", "method", "ci95", "rms_m"):
        assert key in d
    back = door_estimate_from_dict(d)
    assert back.radius == est.radius and back.side == est.side
    np.testing.assert_allclose(back.base_pose, est.base_pose)


# ---------------------------------------------------------------------------------------
# interval coverage (95 +- 3 % over many seeded arcs)


@pytest.mark.parametrize("arc", [10.0, 20.0])
def test_interval_coverage_on_noisy_arcs(arc):
    from scipy import stats

    from mrrtool.door.estimation import circle_covariance

    rng = np.random.default_rng(11)
    n, hits = 400, np.zeros(3)
    tq = stats.t.ppf(0.975, 2000 - 3)
    for _ in range(n):
        p = noisy_arc(0.84, arc, 2000, 0.001, rng)
        cx, cy, r = fit_circle_geometric(p)
        cov, _ = circle_covariance(p, cx, cy, r)
        sd = np.sqrt(np.diag(cov))
        hits += np.abs([cx + 0.84, cy + 0.82, r - 0.84]) <= tq * sd
    assert np.all(np.abs(hits / n - 0.95) <= 0.03), hits / n


def test_interval_coverage_of_estimate_door_from_noisy_joint_logs():
    """r, h and the hinge in {B}: the estimate's own ci95 covers the truth 95 +- 3 % of the time."""
    rng = np.random.default_rng(7)
    clean = synth_log(q_noise=0.0)
    c, s = 0.0, -1.0  # base yaw -90 deg
    hinge_b = np.array([[c, s], [-s, c]]) @ (-np.array([0.84, 1.11]))
    truth = {"radius_m": 0.84, "knob_height_m": 0.40,
             "hinge_in_base_x_m": hinge_b[0], "hinge_in_base_y_m": hinge_b[1]}
    n, hits = 500, np.zeros(4)
    for _ in range(n):
        est = estimate_door(clean.replace(q=clean.q + rng.normal(0, 3e-4, clean.q.shape)), ROBOT)
        hits += [est.ci95[k][0] <= v <= est.ci95[k][1] for k, v in truth.items()]
    assert np.all(np.abs(hits / n - 0.95) <= 0.03), hits / n
