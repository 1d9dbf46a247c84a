"""Figure of a door estimate: the knob's arc, the fitted circle, hinge and base (base frame {B}),
with an inset that shows the short arc at a scale where its curvature and the fit can be read."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.patches import Rectangle

from . import new_figure

INSET = 0.42  # inset size, fraction of the axes


def plot_door_estimate(est, size=(7.0, 6.0)):
    """Knob samples and fitted circle in {B} (x forward, y left), hinge, base footprint and {O};
    the inset zooms onto the knob samples (same x and y scale) with the fitted arc through them."""
    fig, axes = new_figure(1, 1, size=size)
    ax = axes[0, 0]
    hx, hy = (float(v) for v in est.hinge_in_base)
    a = np.linspace(0, 2 * np.pi, 721)
    circle = np.column_stack([hx + est.radius * np.cos(a), hy + est.radius * np.sin(a)])
    fit = "pose-aided" if est.fit == "pose-aided" else est.method
    ax.plot(circle[:, 0], circle[:, 1], "-", color="0.6", lw=1, label=f"fitted circle r = {est.radius:.3f} m ({fit})")
    p = est.points_base
    if p is not None:
        ax.plot(p[:, 0], p[:, 1], ".", ms=2, color="C0", label=f"knob samples ({len(p)}, arc {est.arc_deg:.1f} deg)")
    ax.plot([hx], [hy], "s", color="C3", label="hinge")
    lo_x, hi_x = est.ci95.get("hinge_in_base_x_m", (hx, hx))
    lo_y, hi_y = est.ci95.get("hinge_in_base_y_m", (hy, hy))
    ax.add_patch(Rectangle((lo_x, lo_y), hi_x - lo_x, hi_y - lo_y, fill=False, ec="C3", lw=0.8, ls="--"))
    if p is not None:  # leaf now: hinge -> knob at the end of the window
        ax.plot([hx, p[-1, 0]], [hy, p[-1, 1]], "-", color="C1", lw=2, label="door leaf (end of window)")
    length, width = (0.90, 0.65)
    ax.add_patch(Rectangle((-length / 2, -width / 2), length, width, fill=False, ec="k", lw=1.2, label="base footprint"))
    mx, my, _ = est.mount
    ax.plot([0], [0], "k+", ms=10)
    ax.plot([mx], [my], "o", color="k", ms=4, label="arm base {O}")
    ax.annotate("", xy=(0.3, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->"})
    ax.set_xlabel("x_B (forward) [m]")
    ax.set_ylabel("y_B (left) [m]")
    ax.set_title(f"door estimate: r = {est.radius:.3f} m, h = {est.knob_height:.3f} m, hinge {est.hinge_side}, "
                 f"theta2d = {math.degrees(est.theta2d):.1f} deg")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=7)
    if p is not None and len(p) > 1:
        edge = np.linspace(-0.5, 0.5, 41)
        footprint = np.vstack([np.column_stack([edge * length, np.full(41, sy * width / 2)]) for sy in (-1, 1)]
                              + [np.column_stack([np.full(41, sx * length / 2), edge * width]) for sx in (-1, 1)])
        _arc_inset(ax, est, p, circle, np.vstack([circle, p, footprint, [[hx, hy], [mx, my]]]))
    return fig


def _arc_inset(ax, est, p: np.ndarray, circle: np.ndarray, drawn: np.ndarray) -> None:
    """The knob samples and the fitted arc, zoomed to the samples, in the corner holding the
    fewest of the ``drawn`` points."""
    lo, hi = p.min(axis=0), p.max(axis=0)
    half = 0.55 * max(float(np.max(hi - lo)), 1e-3)  # a square window: x and y at the same scale
    mid = (lo + hi) / 2
    ins = ax.inset_axes(_free_corner(ax, drawn))
    ins.plot(p[:, 0], p[:, 1], ".", ms=1.5, color="C0")
    ins.plot(circle[:, 0], circle[:, 1], "-", color="C3", lw=1.0)
    ins.set_xlim(mid[0] - half, mid[0] + half)
    ins.set_ylim(mid[1] - half, mid[1] + half)
    ins.set_aspect("equal")
    ins.tick_params(labelsize=6)
    ins.grid(True, lw=0.3)
    ins.text(0.03, 0.03, f"knob arc, zoomed\nrms residual {est.rms * 1000:.2f} mm", transform=ins.transAxes,
             fontsize=7, va="bottom")
    ax.indicate_inset_zoom(ins, edgecolor="0.4")


def _free_corner(ax, pts: np.ndarray) -> list[float]:
    """[x0, y0, w, h] (axes fraction) of the corner holding the fewest of ``pts``."""
    ax.apply_aspect()  # settle the equal-aspect limits
    frac = ax.transAxes.inverted().transform(ax.transData.transform(pts))
    corners = [(x0, y0) for y0 in (1 - INSET - 0.02, 0.02) for x0 in (1 - INSET - 0.02, 0.02)]

    def inside(c):
        x0, y0 = c
        return int(np.sum((frac[:, 0] >= x0) & (frac[:, 0] <= x0 + INSET) & (frac[:, 1] >= y0) & (frac[:, 1] <= y0 + INSET)))

    x0, y0 = min(corners, key=inside)
    return [x0, y0, INSET, INSET]
