"""Pose-aided arc fit: the grasp's position and its yaw together, and the rigid-grasp check.

With a rigid grasp the gripper turns with the leaf, so its yaw psi_k (about the vertical hinge)
is the door angle plus a constant: the knob sits at c + r u(psi_k + beta), u(a) = (cos a, sin a).
Known angle increments make the radius observable from the chord, where a position-only circle
fit on a short arc is limited by the curvature of a few millimetres of sagitta. This is the
revolute-joint model of Sturm, Stachniss and Burgard, "A probabilistic framework for learning
kinematic models of articulated objects", JAIR 41 (2011): a rotation axis, radius and angle
offset fitted to a 6-D pose track, here restricted to a vertical axis (the thesis's door,
sec. 4.5.2) and to the yaw of the orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import NotConverged

GRASP_Z = 4.0  # |z| above which the yaw increments disagree with the arc (a slipping grasp)


@dataclass(frozen=True)
class PoseAidedFit:
    """The pose-aided arc fit: centre, radius and yaw offset, their covariance and noise levels.

    Centre (cx, cy), radius r and yaw offset beta (knob angle = yaw + beta), their covariance
    ``cov`` (4 x 4, that order), and the noise levels the residuals show: ``sigma_position``
    (radial residual, m) and ``sigma_yaw`` (rad; 0 when below what the residuals resolve).

    Attributes
    ----------
    cx, cy : float
        Centre (the hinge axis) in the frame of the points given, m ({O} in ``estimate_door``).
    r : float
        Radius, m.
    beta : float
        Yaw offset, rad: knob angle about the centre = yaw increment + beta.
    cov : (4, 4) ndarray
        Sandwich covariance of (cx, cy, r, beta), m and rad (all inf when singular).
    sigma_position : float
        Position noise the radial residuals show, m.
    sigma_yaw : float
        Yaw noise the tangential residuals show beyond the position noise, rad.
    rms : float
        RMS of the radial and tangential residuals, m.
    """

    cx: float
    cy: float
    r: float
    beta: float
    cov: np.ndarray
    sigma_position: float
    sigma_yaw: float
    rms: float


@dataclass(frozen=True)
class GraspCheck:
    """The rigid-grasp check: whether the yaw increments agree with the position-only arc.

    ``ratio`` = d(knob angle about the position-only centre) / d(yaw), 1 for a rigid grasp;
    ``sigma`` its 1-sigma (regression and centre uncertainty); ``z`` = (ratio - 1) / sigma;
    ``rigid`` = |z| <= ``GRASP_Z``.

    Attributes
    ----------
    ratio : float
        Slope of the knob's angle about the position-only centre against the grasp's yaw
        (unitless, rad/rad); 1 for a rigid grasp.
    sigma : float
        1-sigma of ``ratio`` (regression scatter and centre uncertainty).
    z : float
        (ratio - 1) / sigma.
    rigid : bool
        |z| <= ``GRASP_Z``: the grasp turns with the door.
    """

    ratio: float
    sigma: float
    z: float
    rigid: bool

    def to_dict(self) -> dict:
        """The check as a JSON-ready dict (``ratio`` under the key ``yaw_ratio``)."""
        return {"yaw_ratio": self.ratio, "sigma": self.sigma, "z": self.z, "rigid": self.rigid}


def _radial_tangential(q: np.ndarray, yaw: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Residual of q (centred points) against c + r u(yaw + beta), split along u and its normal."""
    a = yaw + x[3]
    ca, sa = np.cos(a), np.sin(a)
    dx, dy = q[:, 0] - x[0], q[:, 1] - x[1]
    return dx * ca + dy * sa - x[2], -dx * sa + dy * ca, ca, sa


def fit_arc_with_yaw(p: np.ndarray, yaw: np.ndarray, seed: tuple[float, float, float]) -> PoseAidedFit:
    """Fit (cx, cy, r, beta) to knob points ``p`` (N, 2) and grasp yaws ``yaw`` (N,), rad.

    Least squares (``scipy.optimize.least_squares``, Levenberg-Marquardt) on the residual split
    into a radial part (position noise sigma_p only) and a tangential part (position noise plus
    r times the yaw noise: sigma_t^2 = sigma_p^2 + r^2 sigma_yaw^2, the noises independent). A
    first pass with equal weights gives both levels from the residuals; the second weights each
    part by its level, with sigma_t a function of the fitted r. That r-dependence matters: the
    yaw is a noisy regressor, and with sigma_t held fixed the fit would shrink the arc by the
    errors-in-variables attenuation 1 - sigma_yaw^2 / var(yaw) (0.2 mm, half a sigma, on a 10 deg
    arc with 1 mrad); minimising with sigma_t(r) is Deming's regression, which does not. ``seed``
    is a position-only circle (cx, cy, r). Raises ``NotConverged``.

    Parameters
    ----------
    p : (N, 2) array_like
        Planar knob points, m.
    yaw : (N,) array_like
        The grasp's yaw per point, rad (only its increments matter; unwrapped here).
    seed : (cx, cy, r)
        A position-only circle to start from, m.

    Returns
    -------
    PoseAidedFit
        Centre, radius, yaw offset, covariance and noise levels.

    Raises
    ------
    NotConverged
        A least-squares pass did not converge.

    Examples
    --------
    A 10 deg arc of r = 0.84 m about (1, 2), the gripper's yaw 0.5 rad off the knob's angle:

    >>> import numpy as np
    >>> a = np.linspace(0.0, np.radians(10.0), 200)
    >>> p = np.column_stack([1 + 0.84 * np.cos(a), 2 + 0.84 * np.sin(a)])
    >>> fit = fit_arc_with_yaw(p, a - 0.5, seed=(0.9, 2.1, 0.8))
    >>> round(fit.cx, 9), round(fit.cy, 9), round(fit.r, 9)
    (1.0, 2.0, 0.84)
    """
    from scipy import optimize

    p = np.asarray(p, dtype=float)
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    yaw = yaw - yaw[0]
    shift = p.mean(axis=0)
    q = p - shift
    cx, cy, r = seed
    c = np.array([cx, cy]) - shift
    a0 = np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]) - yaw
    beta = math.atan2(float(np.mean(np.sin(a0))), float(np.mean(np.cos(a0))))
    x = np.array([c[0], c[1], r, beta])

    def residuals(x: np.ndarray, sp: float, sy: float) -> tuple[np.ndarray, np.ndarray]:
        """Weighted residuals (2N,) and their Jacobian (2N, 4)."""
        rad, tan, ca, sa = _radial_tangential(q, yaw, x)
        st = math.sqrt(sp * sp + (x[2] * sy) ** 2)
        j_rad = np.column_stack([-ca, -sa, -np.ones_like(ca), tan]) / sp
        j_tan = np.column_stack([sa, -ca, -tan * x[2] * sy * sy / (st * st), -(rad + x[2])]) / st
        return np.concatenate([rad / sp, tan / st]), np.vstack([j_rad, j_tan])

    def solve(x0: np.ndarray, sp: float, sy: float) -> np.ndarray:
        sol = optimize.least_squares(lambda x: residuals(x, sp, sy)[0], x0, jac=lambda x: residuals(x, sp, sy)[1],
                                     method="lm", xtol=1e-12, ftol=1e-12)
        if not sol.success or not np.all(np.isfinite(sol.x)):
            raise NotConverged(f"pose-aided arc fit did not converge: {sol.message}")
        return sol.x

    n = len(q)
    x = solve(x, 1.0, 0.0)
    rad, tan, _, _ = _radial_tangential(q, yaw, x)
    s_rad = math.sqrt(float(rad @ rad) / max(n - 2, 1))
    s_tan = math.sqrt(float(tan @ tan) / max(n - 2, 1))
    sigma_yaw = math.sqrt(max(s_tan**2 - s_rad**2, 0.0)) / abs(x[2])
    if s_rad > 0:  # else noise-free: the first pass is exact
        x = solve(x, s_rad, sigma_yaw)
    res, J = residuals(x, max(s_rad, 1e-12), sigma_yaw)
    cov = _sandwich(res.reshape(2, n), J[:n], J[n:])
    rad, tan, _, _ = _radial_tangential(q, yaw, x)
    rms = float(math.sqrt((rad @ rad + tan @ tan) / n))
    return PoseAidedFit(float(x[0] + shift[0]), float(x[1] + shift[1]), abs(float(x[2])), float(x[3]), cov,
                        s_rad, sigma_yaw, rms)


def _sandwich(w: np.ndarray, j_rad: np.ndarray, j_tan: np.ndarray) -> np.ndarray:
    """Covariance A^-1 B A^-1 of the fit from its weighted residuals and their Jacobians.

    ``w`` is (2, N): radial, tangential. B uses the residuals' own 2 x 2 covariance, so a
    correlation between position and yaw noise (both from the same joint angles) or a misjudged
    level widens the interval instead of being ignored; for independent noise at the fitted
    levels B = A.
    """
    S = w @ w.T / max(w.shape[1] - 2, 1)
    A = j_rad.T @ j_rad + j_tan.T @ j_tan
    B = S[0, 0] * j_rad.T @ j_rad + S[1, 1] * j_tan.T @ j_tan + S[0, 1] * (j_rad.T @ j_tan + j_tan.T @ j_rad)
    try:
        Ai = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return np.full((4, 4), np.inf)
    return Ai @ B @ Ai


def check_rigid_grasp(p: np.ndarray, yaw: np.ndarray, centre: tuple[float, float], cov_centre: np.ndarray
                      ) -> GraspCheck:
    """Compare the yaw increments with the knob's angle about the position-only centre.

    The slope of knob angle against yaw is 1 for a rigid grasp. Its variance adds the regression
    scatter and the centre's covariance ``cov_centre`` (2 x 2) propagated through the slope
    (numerical gradient); |slope - 1| > ``GRASP_Z`` sigma means a slipping or compliant grasp.

    Parameters
    ----------
    p : (N, 2) array_like
        Planar knob points, m.
    yaw : (N,) array_like
        The grasp's yaw per point, rad.
    centre : (cx, cy)
        The position-only circle's centre, m.
    cov_centre : (2, 2) array_like
        Covariance of that centre, m².

    Returns
    -------
    GraspCheck
        The slope, its 1-sigma, z and the verdict.
    """
    p = np.asarray(p, dtype=float)
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    yc = yaw - yaw.mean()
    syy = float(yc @ yc)
    if not syy > 0:  # the grasp never turns: it cannot be rigid on a door that opens
        return GraspCheck(math.inf, math.inf, math.inf, False)

    def slope(c: np.ndarray) -> tuple[float, np.ndarray]:
        a = np.unwrap(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))
        b = float(yc @ (a - a.mean())) / syy
        return b, a - a.mean() - b * yc

    c = np.array(centre, dtype=float)
    b, res = slope(c)
    var_reg = float(res @ res) / max(len(p) - 2, 1) / syy
    step = 1e-6 * max(1.0, float(np.hypot(*np.ptp(p, axis=0))))
    grad = np.array([(slope(c + step * e)[0] - slope(c - step * e)[0]) / (2 * step) for e in np.eye(2)])
    sigma = math.sqrt(max(var_reg + float(grad @ np.asarray(cov_centre) @ grad), 0.0))
    z = (b - 1.0) / sigma if sigma > 0 else (0.0 if b == 1.0 else math.copysign(math.inf, b - 1.0))
    return GraspCheck(b, sigma, float(z), bool(abs(z) <= GRASP_Z))
