"""Base path planning: opening-phase geometry, safe margin, the planned path and its checks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from door_logs import synth_log

from mrrtool.door.estimation import estimate_door
from mrrtool.planning import DoorGeometry, door_state, plan_path
from mrrtool.planning.candidates import (
    CHOICE_ERROR,
    CHOICE_RUNS,
    CHOICE_SEED,
    LATE_STARTS,
    configuration_candidates,
    lateral_coefficients,
    rigid_q1,
)
from mrrtool.planning.check import CHOOSE, REPORT, first_violation, monte_carlo, offset_validity, perturbed
from mrrtool.planning.constraints import footprint_clearance, pose_checks
from mrrtool.planning.geometry import canonical_geometry, mirror_pose, pose_for_door
from mrrtool.planning.margin import safe_margin
from mrrtool.planning.trajectory import _accel_pass
from mrrtool.robot import load_robot

ROBOT = load_robot("mobile-mrr")


@pytest.fixture(scope="module")
def estimate():
    return estimate_door(synth_log(q_noise=5e-5, seed=3), ROBOT)


@pytest.fixture(scope="module")
def plan(estimate):
    return plan_path(estimate, ROBOT, mc_runs=60)


def _geom(side=1, grasp_yaw=0.0):
    th = math.asin(0.15 / 0.35)
    return DoorGeometry(radius=0.84, side=side, theta2d=th, forearm=0.35 * math.cos(th) + 0.35, wrist=0.15,
                        mount_xy=(0.30, 0.0), footprint=(0.9, 0.65), door_width=0.9,
                        q1_limits=(-math.pi, math.pi), q4_limits=(-0.5236, 0.5236), grasp_yaw=grasp_yaw)


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("grasp_yaw", [0.0, 0.1])
def test_door_state_inverts_pose_for_door(side, grasp_yaw):
    g = _geom(side, grasp_yaw)
    rng = np.random.default_rng(0)
    phi = rng.uniform(0, 1.6, 200)
    q1 = rng.uniform(-2.5, 2.5, 200)
    q4 = rng.uniform(-0.5, 0.5, 200)
    st = door_state(pose_for_door(phi, q1, q4, g), g)
    assert st["reach"].all()
    np.testing.assert_allclose(st["phi"], phi, atol=1e-9)
    np.testing.assert_allclose(st["q1"], q1, atol=1e-9)
    np.testing.assert_allclose(st["q4"], q4, atol=1e-9)


def test_square_base_in_front_of_a_closed_door():
    """Base squarely in front (yaw -90 deg), wrist straight: knob at (r, 0), q1 = q4 = 0."""
    g = _geom()
    L = g.forearm
    pose = np.array([0.84, 0.15 + L + 0.30, -math.pi / 2])
    st = door_state(pose, g)
    assert st["phi"] == pytest.approx(0.0, abs=1e-12)
    assert st["q1"] == pytest.approx(0.0, abs=1e-12) and st["q4"] == pytest.approx(0.0, abs=1e-12)


def test_mirror_is_an_involution_and_left_door_mirrors_right():
    pose = np.array([[0.3, 1.2, -1.0], [-0.5, 0.9, 2.5]])
    np.testing.assert_allclose(mirror_pose(mirror_pose(pose, -1), -1), pose, atol=1e-12)
    gr, gl = _geom(1), _geom(-1)
    st_r = door_state(pose, gr)
    st_l = door_state(mirror_pose(pose, -1), gl)
    np.testing.assert_allclose(st_l["phi"], st_r["phi"], atol=1e-12)
    np.testing.assert_allclose(st_l["q4"], -st_r["q4"], atol=1e-12)


def test_footprint_clearance_exact_cases():
    pose = np.array([[0, 0, 0.0], [0, 0, math.pi / 2], [2, 0, 0.0]])
    a = np.array([[1, -1], [0.3, -1], [0, 1.0]])
    b = np.array([[1, 1], [0.3, 1], [0, 2.0]])
    got = footprint_clearance(pose, a, b, (0.9, 0.65))
    np.testing.assert_allclose(got, [0.55, 0.0, math.hypot(1.55, 0.675)], atol=1e-12)


def test_lateral_coefficients_match_finite_differences():
    g = _geom(1, 0.05)
    g = replace(g, mount_xy=(0.3, 0.07))
    rng = np.random.default_rng(2)
    phi, q1, q4 = rng.uniform(0, 1.5, 20), rng.uniform(-2, 2, 20), rng.uniform(-0.5, 0.5, 20)
    P = pose_for_door(phi, q1, q4, g)
    n = np.stack([-np.sin(P[:, 2]), np.cos(P[:, 2])], axis=-1)
    got = lateral_coefficients(phi, q1, q4, g)
    h = 1e-6
    for k, d in enumerate(((h, 0, 0), (0, h, 0), (0, 0, h))):
        Q = pose_for_door(phi + d[0], q1 + d[1], q4 + d[2], g)
        fd = np.sum(n * (Q[:, :2] - P[:, :2]), axis=1) / h
        np.testing.assert_allclose(got[k], fd, atol=1e-5)


def test_rigid_q1_puts_the_hinge_on_the_axle_line():
    g = _geom()
    q1 = rigid_q1(g, 0.0)
    D, M, K = lateral_coefficients(np.array([0.4]), np.array([q1]), np.array([0.0]), g)
    assert abs(D[0]) < 1e-5  # turning about the hinge needs no sideways base motion
    pose = pose_for_door(0.4, q1, 0.0, g)
    heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
    assert abs(heading @ (np.zeros(2) - pose[:2])) < 1e-9  # the hinge is straight beside the base centre


def test_safe_margin_cells_pass_every_check():
    g = _geom()
    m = safe_margin(g, 0.0, math.radians(90), 0.0, resolution_deg=15, resolution_m=0.02)
    assert m.valid.shape[0] == 7 and m.valid.any(axis=(1, 2)).all()
    k = 3
    xy = m.cell_centres(k, g)[m.valid[k]]
    assert len(xy) > 100
    # every valid cell is within reach of J4 (|base - J4| <= L + mount) and the grasp triangle closes
    from mrrtool.planning.geometry import j4_position
    d = np.hypot(*(xy - j4_position(m.phi[k], g)).T)
    assert d.max() <= g.forearm + 0.30 + 1e-9
    assert m.depth.max() > 0.05
    nominal = pose_for_door(m.phi, 0.0, 0.0, g)
    assert (m.depth_at(m.phi, nominal[:, :2], g) >= 0).all()
    # depth_at (nearest invalid cell by brute force) is the distance transform at those cells
    rng = np.random.default_rng(1)
    for k in range(len(m.phi)):
        cells = rng.integers(0, [len(m.t), len(m.n)], size=(40, 2))
        xy = m.cell_centres(k, g)[cells[:, 0], cells[:, 1]]
        want = np.where(m.valid[k][cells[:, 0], cells[:, 1]], m.depth[k][cells[:, 0], cells[:, 1]], -1.0)
        np.testing.assert_array_equal(m.depth_at(np.full(40, m.phi[k]), xy, g), want)


def test_plan_opens_the_door_within_every_limit(plan, estimate):
    v = plan.validation
    assert v["all_valid"] and v["within_base_limits"] and v["door_monotonic"]
    assert plan.door_angle[-1] == pytest.approx(math.radians(90), abs=math.radians(0.5))
    assert v["min_q4_margin_deg"] > 5
    assert v["min_clearance_m"] > 0.03
    assert plan.theta2d == estimate.theta2d and plan.theta3d == -estimate.theta2d
    np.testing.assert_allclose([plan.x[0], plan.y[0], plan.yaw[0]], estimate.base_pose, atol=1e-9)
    b = ROBOT.base
    assert np.max(np.abs(plan.v)) <= b.max_speed * 1.001
    assert np.max(np.abs(plan.omega)) <= b.max_yaw_rate * 1.001
    assert np.max(np.abs(plan.v) + np.abs(plan.omega) * b.wheel_track / 2) <= b.max_wheel_speed * 1.001
    assert abs(plan.v[0]) < 1e-12 and abs(plan.v[-1]) < 1e-12
    np.testing.assert_allclose(np.diff(plan.t)[:-1], 0.02, atol=1e-9)  # uniform; the last step ends at the goal
    assert 0 < plan.t[-1] - plan.t[-2] <= 0.02 + 1e-12


def test_plan_is_differential_drive_feasible(plan):
    """Heading along the tangent: no sideways motion, and (v, omega) integrate back to the path."""
    dx, dy = np.diff(plan.x), np.diff(plan.y)
    ym = plan.yaw[:-1] + 0.5 * np.diff(plan.yaw)
    sideways = -np.sin(ym) * dx + np.cos(ym) * dy
    assert np.max(np.abs(sideways)) < 2e-4
    dt = np.diff(plan.t)
    yaw = plan.yaw[0] + np.concatenate([[0], np.cumsum(0.5 * (plan.omega[1:] + plan.omega[:-1]) * dt)])
    assert np.max(np.abs(yaw - plan.yaw)) < math.radians(2)
    along = np.cos(ym) * dx + np.sin(ym) * dy
    np.testing.assert_allclose(along, 0.5 * (plan.v[1:] + plan.v[:-1]) * dt, atol=2e-3)


def test_plan_samples_agree_with_the_door_model(plan):
    g = canonical_geometry(plan.geometry)
    chk = pose_checks(mirror_pose(plan.pose, plan.side), g)
    np.testing.assert_allclose(chk["phi"], plan.door_angle, atol=1e-12)
    assert np.all(np.abs(plan.q4) <= 0.5236)


def test_monte_carlo_reports_both_error_levels(plan):
    mc = {m["tracking_error_m"]: m for m in plan.monte_carlo}
    assert set(mc) == {0.02, 0.10}
    assert mc[0.02]["success_rate"] == 1.0 and mc[0.02]["min_q4_margin_deg"] > 0
    assert mc[0.02]["failed_first"] == {"reach": 0, "q4": 0, "q1": 0, "clearance": 0}
    assert sum(mc[0.10]["failed_first"].values()) == round((1 - mc[0.10]["success_rate"]) * mc[0.10]["runs"])
    assert mc[0.10]["max_abs_q4_deg"] > mc[0.02]["max_abs_q4_deg"]  # bigger errors, bigger excursions


def test_plan_survives_the_thesis_base_errors(plan):
    """Thesis sec. 4.6.1: no constraint violated with up to 10 cm of Cartesian base error."""
    g = canonical_geometry(plan.geometry)
    pose = mirror_pose(plan.pose, plan.side)
    cartesian = monte_carlo(pose, plan.t, g, 0.10, 400, 0, heading=False)
    assert cartesian["success_rate"] == 1.0
    assert monte_carlo(pose, plan.t, g, 0.08, 400, 0)["success_rate"] == 1.0


def test_plan_is_99_percent_valid_at_10_cm_on_runs_it_was_not_chosen_on(plan):
    """With our heading error of atan(e / 1 m) on top, >= 99 % of runs at 10 cm stay valid on
    held-out runs (stream REPORT; the choice drew its own from CHOOSE): 5 sets of 200, 995 of
    1000 here, every set >= 99 % (docs/design.md, Planner robustness). The earlier plan kept 962
    of these 1000; 990 leaves 5 failures of margin."""
    g = canonical_geometry(plan.geometry)
    pose = mirror_pose(plan.pose, plan.side)
    sets = [monte_carlo(pose, plan.t, g, 0.10, 200, seed) for seed in range(5)]
    assert sum(m["success_rate"] * 200 for m in sets) >= 990
    assert all(m["failed_first"]["reach"] == m["failed_first"]["q1"] == 0 for m in sets)


def test_choosing_and_reporting_runs_never_coincide(plan):
    """The choice's errors (stream CHOOSE, its fixed seed) are none of the reported ones (stream
    REPORT) for any seed; before, the report at seed 0 re-drew the choice's own runs."""
    pose, t = plan.pose, plan.t
    chosen = perturbed(pose, t, 0.10, 40, CHOICE_SEED, stream=CHOOSE)
    for seed in range(20):
        reported = perturbed(pose, t, 0.10, 40, seed, stream=REPORT)
        closest = np.abs(chosen[:, None] - reported[None]).max(axis=(2, 3)).min()  # over all pairs of runs
        assert closest > 1e-3
    np.testing.assert_array_equal(perturbed(pose, t, 0.10, 5, 3), perturbed(pose, t, 0.10, 5, 3, stream=REPORT))


def test_the_choice_is_measured_on_the_driven_path(plan):
    """``choice_success_rate`` is the CHOOSE-stream Monte-Carlo of the returned path itself."""
    g = canonical_geometry(plan.geometry)
    pose = mirror_pose(plan.pose, plan.side)
    again = monte_carlo(pose[::2], plan.t[::2], g, CHOICE_ERROR, CHOICE_RUNS, CHOICE_SEED, stream=CHOOSE)
    assert plan.validation["choice"]["choice_success_rate"] == again["success_rate"] > 0.8


def test_acceleration_pass_is_the_sequential_limit():
    """The vectorised pass equals v[i + 1] = min(v_lim[i + 1], sqrt(v[i]^2 + 2 a ds[i]))."""
    rng = np.random.default_rng(4)
    vlim = rng.uniform(0.0, 0.5, 300)
    vlim[0] = 0.0
    ds = rng.uniform(0.0, 0.01, 299)
    want = vlim.copy()
    for i in range(299):
        want[i + 1] = min(want[i + 1], math.sqrt(want[i] ** 2 + 2 * 0.3 * ds[i]))
    np.testing.assert_allclose(np.sqrt(_accel_pass(vlim**2, ds, 0.3)), want, rtol=1e-12, atol=1e-12)


def test_footprint_clearance_matches_dense_sampling():
    """Random rectangles and segments: the distance is that of densely sampled points (to 1 mm),
    and 0 exactly where a sampled point of the segment lies inside the rectangle."""
    rng = np.random.default_rng(5)
    n = 400
    pose = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-4, 4, n)])
    a = rng.uniform(-1.2, 1.2, (n, 2))
    b = a + rng.normal(scale=0.7, size=(n, 2))
    got = footprint_clearance(pose, a, b, (0.9, 0.65))
    u = np.linspace(0, 1, 4001)
    seg = a[:, None] + u[None, :, None] * (b - a)[:, None]  # (n, 4001, 2)
    c, s = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    dx, dy = seg[..., 0] - pose[:, :1], seg[..., 1] - pose[:, 1:2]
    bx, by = c * dx + s * dy, -s * dx + c * dy
    ex, ey = np.maximum(np.abs(bx) - 0.45, 0), np.maximum(np.abs(by) - 0.325, 0)
    sampled = np.hypot(ex, ey).min(axis=1)  # segment points to the rectangle
    inside = sampled == 0
    assert 20 < inside.sum() < n - 20
    assert np.all(got[inside] == 0)
    np.testing.assert_allclose(got[~inside], sampled[~inside], atol=1e-3)


def test_first_violation_names_the_constraint_of_the_first_bad_sample():
    ok = np.ones((3, 4), dtype=bool)
    chk = {"reach": ok.copy(), "q4_margin": np.full((3, 4), 0.1), "q1_margin": np.full((3, 4), 0.1),
           "clearance": np.full((3, 4), 0.05)}
    chk["clearance"][0, 2] = -0.01
    chk["q4_margin"][0, 3] = -0.01
    chk["q1_margin"][1, 1] = -0.2
    chk["q4_margin"][1, 1] = -0.1  # two at once: q4 is named before q1
    chk["valid"] = (chk["clearance"] > 0) & (chk["q4_margin"] >= 0) & (chk["q1_margin"] >= 0)
    first, names = first_violation(chk)
    assert first.tolist() == [2, 1, -1] and names == ["clearance", "q4", None]


def test_offset_validity_is_the_share_of_displaced_checks_passed():
    g = _geom()
    pose = pose_for_door(np.linspace(0.1, 1.4, 9), -1.0, np.linspace(-0.3, 0.45, 9), g)
    h = math.atan(0.15)
    want = np.mean([pose_checks(pose + [0.15 * math.cos(a), 0.15 * math.sin(a), dy], g)["valid"].mean()
                    for a in np.linspace(0, 2 * math.pi, 8, endpoint=False) for dy in (-h, 0.0, h)])
    assert 0 < want < 1
    assert offset_validity(pose, g, 0.15, every=1) == pytest.approx(want, abs=1e-12)
    assert offset_validity(pose[None], g, 0.0, every=1)[0] == pytest.approx(pose_checks(pose, g)["valid"].mean())


def test_late_q4_target_is_reached_at_the_end_of_its_schedule():
    g = _geom()
    cand = configuration_candidates(g, 0.0, 0.0, 0.0, math.radians(90))
    late = np.flatnonzero(cand["late_target"] != cand["target"])
    assert late.size > 0 and set(cand["late_start"][late]) == set(LATE_STARTS)
    np.testing.assert_allclose(cand["q4"][late, -1], cand["late_target"][late], atol=1e-12)
    for i in late:  # before the late change it holds the target
        k = int(round(cand["late_start"][i] * (cand["q4"].shape[1] - 1))) - 1
        np.testing.assert_allclose(cand["q4"][i, k], cand["target"][i], atol=1e-12)


def test_left_hinged_plan_is_the_mirror_image(estimate, plan):
    est_l = replace(estimate, side=-1, base_pose=mirror_pose(estimate.base_pose, -1),
                    grasp_yaw=-estimate.grasp_yaw)
    left = plan_path(est_l, ROBOT, mc_runs=60)
    np.testing.assert_allclose(left.x, -plan.x, atol=1e-9)
    np.testing.assert_allclose(left.y, plan.y, atol=1e-9)
    np.testing.assert_allclose(left.door_angle, plan.door_angle, atol=1e-9)
    np.testing.assert_allclose(left.q4, -plan.q4, atol=1e-9)
    np.testing.assert_allclose(left.omega, -plan.omega, atol=1e-9)


def test_summary_dict(plan):
    d = plan.to_dict()
    assert d["schema"] == "mrrtool.path/1"
    assert d["final_door_angle_deg"] == pytest.approx(90, abs=0.5)
    assert d["validation"]["all_valid"] is True
    assert len(d["spline_pieces"]) == d["validation"]["cusps"] + 1
    for piece in d["spline_pieces"]:
        assert len(piece["a"]) == len(piece["knots"]) - 1


def test_unreachable_open_angle_is_a_usage_error(estimate):
    from mrrtool.errors import UsageError

    with pytest.raises(UsageError, match="already"):
        plan_path(estimate, ROBOT, open_angle_deg=0.5, mc_runs=0)


def test_start_pose_too_far_is_bad_input(estimate):
    from mrrtool.errors import BadInput

    with pytest.raises(BadInput, match="cannot hold the knob"):
        plan_path(estimate, ROBOT, start_pose=(0.84, 3.0, -math.pi / 2), mc_runs=0)
