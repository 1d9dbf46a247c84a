"""Opening motions for a differential-drive base: candidate schedules in (door angle, q1, q4)."""

from __future__ import annotations

import math

import numpy as np

from ..kinematics import wrap_angle
from .check import monte_carlo, offset_validity
from .constraints import pose_checks
from .geometry import DoorGeometry, canonical_geometry, j1_position, pose_for_door


def rigid_q1(geom: DoorGeometry, near: float = 0.0) -> float:
    """q1 (canonical side) that puts the hinge on the base's wheel axle line with q4 = 0.

    Then J1 . u(yaw) = mount_x (J1 relative to the hinge), so the base's instantaneous centre
    of rotation can be the hinge and base, arm and leaf turn together as one rigid body.
    Of the two solutions the one nearest ``near`` is returned.
    """
    g = canonical_geometry(geom)
    mx = g.mount_xy[0]
    j1 = j1_position(pose_for_door(0.0, 0.0, 0.0, g), g)  # J1 does not depend on q1
    d = float(np.hypot(*j1))
    if abs(mx) > d:
        return float(near)
    alpha = math.atan2(j1[1], j1[0])
    fore = -math.pi / 2 + g.grasp_yaw  # forearm = wrist direction at phi = 0, q4 = 0
    sols = []
    for sgn in (1.0, -1.0):
        yaw = alpha + sgn * math.acos(mx / d)  # (hinge - base) . u(yaw) = 0  <=>  J1 . u(yaw) = mx
        sols.append(float(wrap_angle(fore - yaw)))
    return min(sols, key=lambda q: abs(float(wrap_angle(q - near))))


def lateral_coefficients(phi, q1, q4, g: DoorGeometry):
    """n . dp/d(phi, q1, q4): sideways base velocity per unit rate of each, canonical side.

    With p the base centre relative to the hinge and u, n the heading and its left normal:
    the whole configuration turns rigidly with phi, so n . dp/dphi = u . p; turning the base
    about J1 (q1) gives mount_x; bending the wrist (q4) gives L cos(q1) + mount_x.
    """
    P = pose_for_door(phi, q1, q4, g)
    D = np.cos(P[..., 2]) * P[..., 0] + np.sin(P[..., 2]) * P[..., 1]
    mx = g.mount_xy[0]
    M = np.full_like(D, mx)
    K = g.forearm * np.cos(np.asarray(q1, dtype=float)) + mx
    return D, M, K + 0 * D


LATE_START = 0.85  # fraction of a candidate after which a q4 schedule may take its late target
DESIGN_ERROR = 0.10  # base tracking error the choice plans for, m: the thesis's larger one (sec. 4.6.1)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def configuration_candidates(g: DoorGeometry, phi_s: float, q1_s: float, q4_s: float, phi_t: float,
                             n: int = 321) -> dict[str, np.ndarray]:
    """Nonholonomic opening motions as schedules in (door angle, q1, q4), canonical side.

    A differential drive cannot move sideways: n . dp = 0, i.e.
    ``D dphi + M dq1 + K dq4 = 0`` with the lateral coefficients of ``_lateral_coeffs``
    (M = mount_x > 0 for the default mount). Family "q4": q4 follows a smooth schedule from
    its start value to q4_f and q1 integrates (q4_f = 0 keeps the wrist straight: the force-free
    middle of the margin); some q4 schedules change once more, to ``late``, over the last
    15 % (``LATE_START``), where the base comes closest to the leaf: the wrist angle that
    best keeps the footprint off the leaf late is not the one that best centres q4 earlier
    (docs/design.md, Planner robustness). Family "q1": q1 goes smoothly to a target near the
    rigid value (``rigid_q1``) and q4 integrates. The door angle may wait (sigma_A) while the
    base first re-orients. Returns (C, n) arrays phi, q1, q4 and the family parameters.
    """
    sig = np.linspace(0.0, 1.0, n)
    rows = []
    for sa in (0.0, 0.2, 0.4, 0.6):
        for sb in (0.3, 0.6, 1.0):
            for q4f in np.radians(np.arange(-20.0, 20.1, 2.5)):
                rows.append((0, sa, sb, q4f, q4f))
    for sa in (0.4, 0.6):
        for q4f in np.radians(np.arange(0.0, 15.1, 2.5)):
            for dl in np.radians((-7.5, -5.0, -2.5, 2.5)):
                rows.append((0, sa, 0.3, q4f, q4f + dl))
    q1r = {rigid_q1(g, q1_s), rigid_q1(g, q1_s + math.pi)}
    for sa in (0.0, 0.3):
        for sb in (0.3, 0.7, 1.0):
            for base in q1r:
                for dq in np.radians(np.arange(-20.0, 20.1, 5.0)):
                    q1f = q1_s + float(wrap_angle(base + dq - q1_s))
                    rows.append((1, sa, sb, q1f, q1f))
    fam, wait, span, tgt, late = (np.array(c, dtype=float)[:, None] for c in zip(*rows))
    phi = phi_s + (phi_t - phi_s) * _smoothstep((sig[None] - wait) / (1 - wait))
    sched = _smoothstep(sig[None] / span)
    q1 = np.where(fam == 1, q1_s + (tgt - q1_s) * sched, q1_s)
    q4_sched = q4_s + (tgt - q4_s) * sched + (late - tgt) * _smoothstep((sig[None] - LATE_START) / (1 - LATE_START))
    q4 = np.where(fam == 0, q4_sched, q4_s)
    is_q4 = fam[:, 0] == 0
    for k in range(n - 1):  # midpoint rule on the constraint
        dphi = phi[:, k + 1] - phi[:, k]
        for _ in range(2):
            pm = 0.5 * (phi[:, k] + phi[:, k + 1])
            q1m, q4m = 0.5 * (q1[:, k] + q1[:, k + 1]), 0.5 * (q4[:, k] + q4[:, k + 1])
            D, M, K = lateral_coefficients(pm, q1m, q4m, g)
            K = np.where(np.abs(K) < 1e-6, 1e-6, K)
            M = np.where(np.abs(M) < 1e-6, 1e-6, M)
            q1[:, k + 1] = np.where(is_q4, q1[:, k] - (D * dphi + K * (q4[:, k + 1] - q4[:, k])) / M, q1[:, k + 1])
            q4[:, k + 1] = np.where(is_q4, q4[:, k + 1], q4[:, k] - (D * dphi + M * (q1[:, k + 1] - q1[:, k])) / K)
    return {"phi": phi, "q1": q1, "q4": q4, "family": fam[:, 0], "sigma_a": wait[:, 0], "sigma_b": span[:, 0],
            "target": tgt[:, 0], "late_target": late[:, 0]}


def candidate_poses(cand: dict[str, np.ndarray], g: DoorGeometry) -> np.ndarray:
    """Base poses (C, n, 3) of the candidates, the heading unwrapped along each."""
    pose = pose_for_door(cand["phi"], cand["q1"], cand["q4"], g)
    pose[..., 2] = pose[..., 2][:, :1] + np.cumsum(
        np.concatenate([np.zeros_like(pose[:, :1, 2]), wrap_angle(np.diff(pose[..., 2], axis=1))], axis=1), axis=1)
    return pose


def score_candidates(pose: np.ndarray, g: DoorGeometry) -> dict[str, np.ndarray]:
    """Robustness score of every candidate (-inf where a sample violates a constraint), and
    its smallest q4 margin.

    The score is the fraction of checks the candidate passes with its base displaced by the
    design error (``offset_validity`` at ``DESIGN_ERROR``), plus 0.01 per metre of the base
    error its smallest margin tolerates (``tolerance``, less a little per cusp and per metre
    of path) to break ties. Measured rather than modelled, because the two margins that fail
    first trade against each other: a larger q4 keeps the footprint off the leaf late in the
    opening and costs wrist range (docs/design.md, Planner robustness).
    """
    chk = pose_checks(pose, g)
    ok = chk["valid"].all(axis=1)
    d = np.diff(pose[..., :2], axis=1)
    w = d[..., 0] * np.cos(pose[:, :-1, 2]) + d[..., 1] * np.sin(pose[:, :-1, 2])
    cusps = np.sum(np.abs(np.diff(np.sign(np.where(np.abs(w) < 1e-5, 0, w)), axis=1)) > 1, axis=1)
    length = np.sum(np.hypot(d[..., 0], d[..., 1]), axis=1)
    q4m = np.nanmin(chk["q4_margin"], axis=1)
    tol = tolerance(q4m, np.nanmin(chk["q1_margin"], axis=1), np.min(chk["clearance"], axis=1), g)
    robust = np.zeros(pose.shape[0])
    robust[ok] = offset_validity(pose[ok], g, DESIGN_ERROR)
    return {"score": np.where(ok, robust + 0.01 * (tol - 0.02 * cusps - 0.01 * length), -np.inf),
            "q4_margin": q4m}


def tolerance(q4_margin, q1_margin, clearance, g: DoorGeometry):
    """Base position error (m) the smallest margins tolerate, modelled.

    A sideways J1 error d turns the forearm by about d / L, and a heading error moves J1 by
    mount_x * dyaw, so a q4 margin of x rad tolerates roughly x * L / 2 of base error (an
    empirical factor); a heading error of atan(e / 1 m) moves a footprint corner by about
    e * (half diagonal), so a clearance c tolerates c / (1 + half diagonal).
    """
    corner = math.hypot(*g.footprint) / 2
    return np.minimum.reduce([clearance / (1 + corner), q4_margin * g.forearm / 2, 0.3 * q1_margin])


CHOICE_SEED = 0  # seed of the re-ranking: fixed, so the plan never depends on the validation's settings


def choose_candidate(pose: np.ndarray, score: np.ndarray, g: DoorGeometry) -> int:
    """Index of the chosen candidate: the best 16 by score, re-ranked by their Monte-Carlo success
    rate at the design error ``DESIGN_ERROR`` (40 runs, seed ``CHOICE_SEED``)."""
    top = np.argsort(-score)[: min(16, int(np.isfinite(score).sum()))]
    tt = np.linspace(0.0, 1.0, pose.shape[1])
    rate = [monte_carlo(pose[i], tt, g, DESIGN_ERROR, 40, CHOICE_SEED)["success_rate"] for i in top]
    order = sorted(range(len(top)), key=lambda k: (-rate[k], -score[top[k]]))
    return int(top[order[0]])
