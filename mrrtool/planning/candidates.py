"""Opening motions for a differential-drive base: candidate schedules in (door angle, q1, q4)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..kinematics import wrap_angle
from .check import CHOOSE, offset_validity, success_rate
from .constraints import pose_checks, pose_valid
from .geometry import DoorGeometry, canonical_geometry, j1_position, j4_closed, pose_for_door
from .trajectory import TimedPath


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
    about J1 (q1) gives mount_x; bending the wrist (q4) gives L cos(q1) + mount_x. In closed form
    (J4 turns with the leaf, J4(phi) = R(phi) J4(0) = a u(phi + alpha); heading = phi - pi/2 +
    grasp_yaw - q4 - q1): u . p = -a sin(alpha - grasp_yaw + q1 + q4) - L cos(q1) - mount_x,
    the same at every door angle.
    """
    c = _lateral_constants(g)
    D, lc = _lateral_d(c, np.asarray(q1, dtype=float), np.asarray(q4, dtype=float), 0 * np.asarray(phi, dtype=float))
    return D, np.full_like(D, c[3]), lc + c[3] + 0 * D


def _lateral_constants(g: DoorGeometry) -> tuple[float, float, float, float]:
    """a = |J4(0)|, its angle less grasp_yaw, L and mount_x of ``lateral_coefficients`` (canonical side)."""
    g = canonical_geometry(g)
    x, y = j4_closed(g)
    return math.hypot(x, y), math.atan2(y, x) - g.grasp_yaw, g.forearm, g.mount_xy[0]


def _lateral_d(c: tuple[float, float, float, float], q1: np.ndarray, q4: np.ndarray, zero):
    """``lateral_coefficients``' D (``zero``: 0 times the door angle, for its shape) and L cos(q1)."""
    a, angle, forearm, mx = c
    lc = forearm * np.cos(q1)
    return -a * np.sin(angle + q1 + q4) - lc - mx + zero, lc


LATE_STARTS = (0.7, 0.8)  # fractions of a candidate after which a q4 schedule may take its late target
DESIGN_ERROR = 0.10  # base tracking error the choice plans for, m: the thesis's larger one (sec. 4.6.1)
ROWS = 16  # candidates whose schedules and poses are computed at a time (the temporaries stay in the CPU cache)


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
    middle of the margin); some q4 schedules change once more, to ``late`` (up to 25 deg
    lower), over the last 30 % or 20 % (``LATE_STARTS``), where the base comes closest to the
    leaf: the wrist angle that best keeps the footprint off the leaf late is not the one that
    best centres q4 earlier (docs/design.md, Planner robustness). Family "q1": q1 goes smoothly
    to a target near the rigid value (``rigid_q1``) and q4 integrates. The door angle may wait
    (sigma_A) while the base first re-orients. Returns (C, n) arrays phi, q1, q4 and the family
    parameters (``late_start`` 1 where there is no late change).
    """
    sig = np.linspace(0.0, 1.0, n)
    rows = []
    for sa in (0.0, 0.2, 0.4, 0.6):  # q4 at its target after 30 % (slower schedules never scored among the best)
        for q4f in np.radians(np.arange(-20.0, 20.1, 2.5)):
            rows.append((0, sa, 0.3, q4f, q4f, 1.0))
    for sa in (0.3, 0.4, 0.6):
        for q4f in np.radians(np.arange(0.0, 15.1, 2.5)):
            for dl in np.radians((-25.0, -20.0, -15.0, -10.0, -5.0, 2.5)):
                for late_from in LATE_STARTS:
                    rows.append((0, sa, 0.3, q4f, q4f + dl, late_from))
    q1r = {rigid_q1(g, q1_s), rigid_q1(g, q1_s + math.pi)}
    for sa in (0.0, 0.3):
        for sb in (0.3, 0.7, 1.0):
            for base in q1r:
                for dq in np.radians(np.arange(-20.0, 20.1, 5.0)):
                    q1f = q1_s + float(wrap_angle(base + dq - q1_s))
                    rows.append((1, sa, sb, q1f, q1f, 1.0))
    fam, wait, span, tgt, late, ls = (np.array(c, dtype=float)[:, None] for c in zip(*rows))
    phi, q1, q4 = (np.empty((len(rows), n)) for _ in range(3))
    for i in range(0, len(rows), ROWS):  # a few schedules at a time: small temporaries
        r = slice(i, i + ROWS)
        phi[r] = phi_s + (phi_t - phi_s) * _smoothstep((sig[None] - wait[r]) / (1 - wait[r]))
        sched = _smoothstep(sig[None] / span[r])
        q1[r] = np.where(fam[r] == 1, q1_s + (tgt[r] - q1_s) * sched, q1_s)
        late_change = (late[r] - tgt[r]) * _smoothstep((sig[None] - ls[r]) / np.maximum(1 - ls[r], 1e-9))
        q4[r] = np.where(fam[r] == 0, q4_s + (tgt[r] - q4_s) * sched + late_change, q4_s)
    _integrate(phi, q1, q4, fam[:, 0] == 0, g)
    return {"phi": phi, "q1": q1, "q4": q4, "family": fam[:, 0], "sigma_a": wait[:, 0], "sigma_b": span[:, 0],
            "target": tgt[:, 0], "late_target": late[:, 0], "late_start": ls[:, 0]}


def _integrate(phi: np.ndarray, q1: np.ndarray, q4: np.ndarray, is_q4: np.ndarray, g: DoorGeometry) -> None:
    """Integrate the no-sideways constraint in place along (C, n) schedules, midpoint rule: q1 where
    ``is_q4`` (q4 scheduled), else q4.

    The ``lateral_coefficients`` of each step, their constants taken once and the samples along
    the first axis (contiguous columns); M is the constant mount_x, and the scheduled angle's
    steps are taken once (``dq4`` where q4 is scheduled, ``m dq1`` where q1 is).
    """
    c = _lateral_constants(g)
    mx = c[3]
    m = mx if abs(mx) >= 1e-6 else 1e-6
    dphi = np.diff(phi, axis=1).T.copy()
    q1t, q4t = q1.T.copy(), q4.T.copy()
    dq4, m_dq1 = np.diff(q4t, axis=0), m * np.diff(q1t, axis=0)
    is_q1 = ~is_q4
    for k in range(q1t.shape[0] - 1):
        q1a, q1b, q4a, q4b, dp = q1t[k], q1t[k + 1], q4t[k], q4t[k + 1], dphi[k]
        for _ in range(2):
            D, lc = _lateral_d(c, 0.5 * (q1a + q1b), 0.5 * (q4a + q4b), 0.0)
            K = lc + mx  # lateral_coefficients adds 0 D: no change, or NaN where D is, and both updates are NaN there
            K = np.where(np.abs(K) < 1e-6, 1e-6, K)
            ddp = D * dp
            np.copyto(q1b, q1a - (ddp + K * dq4[k]) / m, where=is_q4)
            np.copyto(q4b, q4a - (ddp + m_dq1[k]) / K, where=is_q1)
    q1[:] = q1t.T
    q4[:] = q4t.T


def candidate_poses(cand: dict[str, np.ndarray], g: DoorGeometry) -> np.ndarray:
    """Base poses (C, n, 3) of the candidates, the heading unwrapped along each.

    A few candidates at a time (``ROWS``): the temporaries stay small (in the CPU cache, no fresh
    memory for each).
    """
    phi, q1, q4 = cand["phi"], cand["q1"], cand["q4"]
    pose = np.empty(phi.shape + (3,))
    for i in range(0, len(phi), ROWS):
        rows = slice(i, i + ROWS)
        part = pose_for_door(phi[rows], q1[rows], q4[rows], g)
        part[..., 2] = part[..., 2][:, :1] + np.cumsum(
            np.concatenate([np.zeros_like(part[:, :1, 2]), wrap_angle(np.diff(part[..., 2], axis=1))], axis=1), axis=1)
        pose[rows] = part
    return pose


def score_candidates(pose: np.ndarray, g: DoorGeometry) -> dict[str, np.ndarray]:
    """Robustness score of every candidate (-inf where a sample violates a constraint), and
    its smallest q4 margin.

    The score is the fraction of checks the candidate passes with its base displaced by the
    design error (``offset_validity`` at ``DESIGN_ERROR``), plus 0.01 per metre of the base
    error its smallest margin tolerates (``tolerance``, less a little per cusp and per metre
    of path) to break ties. Measured rather than modelled, because the two margins that fail
    first trade against each other: a larger q4 keeps the footprint off the leaf late in the
    opening and costs wrist range (docs/design.md, Planner robustness). A screen: every other
    sample is checked, every 24th displaced (the driven paths ``choose_candidate`` puts through
    its Monte-Carlo are checked at every one).
    """
    chk = pose_checks(pose[:, ::2], g)
    ok = chk["valid"].all(axis=1)
    d = np.diff(pose[..., :2], axis=1)
    w = d[..., 0] * np.cos(pose[:, :-1, 2]) + d[..., 1] * np.sin(pose[:, :-1, 2])
    cusps = np.sum(np.abs(np.diff(np.sign(np.where(np.abs(w) < 1e-5, 0, w)), axis=1)) > 1, axis=1)
    length = np.sum(np.hypot(d[..., 0], d[..., 1]), axis=1)
    q4m = np.nanmin(chk["q4_margin"], axis=1)
    tol = tolerance(q4m, np.nanmin(chk["q1_margin"], axis=1), np.min(chk["clearance"], axis=1), g)
    robust = np.zeros(pose.shape[0])
    robust[ok] = offset_validity(pose[ok], g, DESIGN_ERROR, every=24)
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


CHOICE_SEED = 0  # seed of the choice's Monte-Carlo (stream CHOOSE): fixed, so the plan never depends on the report
CHOICE_TOP = 6  # candidates, best by score, whose driven paths the choice puts through the Monte-Carlo
CHOICE_RUNS = 100  # Monte-Carlo runs per such candidate
CHOICE_ERROR = 0.12  # their tracking error, m: the thesis's 10 cm with a margin


def choose_candidate(pose: np.ndarray, score: np.ndarray, g: DoorGeometry,
                     drive: Callable[[np.ndarray], TimedPath]) -> tuple[int, TimedPath, float]:
    """The chosen candidate: its index, its driven path and that path's success rate.

    The best ``CHOICE_TOP`` candidates by score are turned into the path the base drives
    (``drive``: candidate poses -> the timed Hermite path), and each such path valid at every
    sample is put through ``CHOICE_RUNS`` Monte-Carlo runs at ``CHOICE_ERROR`` (every other
    sample checked) drawn from the ``CHOOSE`` stream (never the reported runs, ``check.REPORT``):
    12 cm, a margin over the thesis's 10 cm, where the best paths all pass about 99.5 % and 100
    runs cannot tell them apart. The highest success rate wins, the score breaks ties. Measured
    on the driven path rather than on the candidate: the
    spline, which drives along its own tangent, keeps 1-3 cm less leaf clearance than the
    candidate it was fitted to (docs/design.md, Planner robustness).
    """
    tried = []
    for i in np.argsort(-score)[: min(CHOICE_TOP, int(np.isfinite(score).sum()))]:
        path = drive(pose[i])
        rate = (success_rate(path.pose[::2], path.t[::2], g, CHOICE_ERROR, CHOICE_RUNS, CHOICE_SEED, stream=CHOOSE)
                if pose_valid(path.pose, g).all() else -1.0)
        tried.append((rate, float(score[i]), int(i), path))
    rate, _, best, path = max(tried, key=lambda r: r[:2])
    return best, path, rate
