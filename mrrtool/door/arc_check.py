"""Is the grasp point's path a circular arc? The test estimate-door makes before it answers.

The door estimate of Eq. (4.6)-(4.9) assumes the knob moves on a circle about a fixed vertical
hinge while the base stands still. A path that is not such an arc — a straight line, an L-shape
(the base moved), a random walk (no door) — still gives a circle fit, and an interval that looks
precise. Two figures decide (docs/design.md, "Departures from the thesis"):

- **fit residual against the noise**: the rms distance of the points from the fitted circle,
  against the noise level read from the path itself (second differences of consecutive points,
  robust scale: a smooth path contributes almost nothing to them). A real arc leaves the noise,
  plus what the grasp's compliance adds; the residual may be at most ``NOISE_FACTOR`` × the noise
  or ``RELATIVE_FLOOR`` × the radius (a few mm of systematic deviation do not change the plan),
  whichever is larger;
- **curvature is significant** (the position-only fit, whose radius comes from the path's
  curvature alone): the circle must fit clearly better than a straight line (an F test of the one
  extra parameter, ``MIN_CURVATURE_F``); else the path is a line, or an arc too short for its
  noise, and no hinge is determined. The pose-aided fit takes the door's rotation from the grasp's
  yaw instead, which the rigid-grasp check (``pose_fit.check_rigid_grasp``) holds to the path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the circle's residual may be this many times the path's own noise
NOISE_FACTOR = 3.0
#: ... or this fraction of the radius (systematic deviations of a compliant grasp)
RELATIVE_FLOOR = 0.01
#: F statistic (circle vs line, one extra parameter) below which the curvature is not significant
MIN_CURVATURE_F = 10.0


@dataclass(frozen=True)
class ArcCheck:
    """The figures of the arc test.

    Attributes
    ----------
    rms : float
        Rms distance of the points from the fitted circle, m.
    noise : float
        Noise of the points read from their second differences (robust), m.
    allowed : float
        The largest rms a circular arc may leave: max(NOISE_FACTOR · noise, RELATIVE_FLOOR · r), m.
    line_rms : float
        Rms distance of the points from their best straight line, m.
    curvature_f : float
        F statistic of the circle against the line (inf when the circle fits exactly).
    problem : str
        Empty when the path is a circular arc, else one sentence saying what it is instead.
    """

    rms: float
    noise: float
    allowed: float
    line_rms: float
    curvature_f: float
    problem: str

    @property
    def ok(self) -> bool:
        """Whether the path is a circular arc."""
        return not self.problem

    def to_dict(self) -> dict:
        """The figures as JSON-ready values."""
        return {"arc": self.ok, "rms_m": self.rms, "noise_m": self.noise, "allowed_rms_m": self.allowed,
                "line_rms_m": self.line_rms, "curvature_f": self.curvature_f, "problem": self.problem or None}


def path_noise(points: np.ndarray) -> float:
    """The noise of a sampled path (N, 2), m: robust scale of its second differences / sqrt(6).

    Parameters
    ----------
    points : (N, 2) array
        Consecutive points of the path.

    Returns
    -------
    float
        The per-coordinate noise standard deviation (0 for fewer than 3 points or a noise-free path).
    """
    if len(points) < 3:
        return 0.0
    d2 = points[2:] - 2 * points[1:-1] + points[:-2]
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return float(np.sqrt(np.mean((1.4826 * mad) ** 2)) / math.sqrt(6.0))


def check_arc(points: np.ndarray, cx: float, cy: float, r: float, *, curvature: bool = True) -> ArcCheck:
    """Whether ``points`` (N, 2) lie on the circle (cx, cy, r) as a noisy circular arc would.

    Parameters
    ----------
    points : (N, 2) array
        The grasp point's path in the horizontal plane, in time order, m.
    cx, cy, r : float
        The fitted circle, m.
    curvature : bool
        Also require the curvature to be significant (a position-only fit).

    Returns
    -------
    ArcCheck
        The figures; ``problem`` says what the path is when it is not an arc.
    """
    n = len(points)
    rms = float(np.sqrt(np.mean((np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r) ** 2)))
    centred = points - points.mean(axis=0)
    smallest = np.linalg.svd(centred, compute_uv=False)[-1]  # distance to the best line, summed
    line_rms = float(smallest / math.sqrt(n))
    noise = path_noise(points)
    allowed = max(NOISE_FACTOR * noise, RELATIVE_FLOOR * r)
    rss_circle, rss_line = n * rms ** 2, n * line_rms ** 2
    f = (rss_line - rss_circle) / (rss_circle / max(n - 3, 1)) if rss_circle > 0 else math.inf
    problem = ""
    if rms > allowed:
        problem = (f"the path is not a circular arc: the fitted circle leaves {rms * 1000:.3g} mm rms against "
                   f"{noise * 1000:.3g} mm of noise in the path (at most {allowed * 1000:.3g} mm for an arc); "
                   "a base that moved, an L-shaped or wandering path, or a grasp that slipped")
    elif curvature and f < MIN_CURVATURE_F:
        problem = (f"a circle fits the path no better than a straight line (F = {f:.3g}; line rms "
                   f"{line_rms * 1000:.3g} mm, circle {rms * 1000:.3g} mm): the path is straight, or the arc too "
                   "short for its noise (open the door further), so no hinge is determined")
    return ArcCheck(rms, noise, allowed, line_rms, float(f), problem)
