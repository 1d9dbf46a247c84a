"""Figure of a door estimate: the knob's arc, the fitted circle, hinge and base (base frame {B})."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.patches import Rectangle

from . import new_figure


def plot_door_estimate(est, size=(7.0, 6.0)):
    """Knob samples and fitted circle in {B} (x forward, y left), hinge, base footprint and {O}."""
    fig, axes = new_figure(1, 1, size=size)
    ax = axes[0, 0]
    hx, hy = (float(v) for v in est.hinge_in_base)
    a = np.linspace(0, 2 * np.pi, 361)
    ax.plot(hx + est.radius * np.cos(a), hy + est.radius * np.sin(a), "-", color="0.6", lw=1,
            label=f"fitted circle r = {est.radius:.3f} m ({est.method})")
    if est.points_base is not None:
        p = est.points_base
        ax.plot(p[:, 0], p[:, 1], ".", ms=2, color="C0", label=f"knob samples ({len(p)}, arc {est.arc_deg:.1f} deg)")
    ax.plot([hx], [hy], "s", color="C3", label="hinge")
    lo_x, hi_x = est.ci95.get("hinge_in_base_x_m", (hx, hx))
    lo_y, hi_y = est.ci95.get("hinge_in_base_y_m", (hy, hy))
    ax.add_patch(Rectangle((lo_x, lo_y), hi_x - lo_x, hi_y - lo_y, fill=False, ec="C3", lw=0.8, ls="--"))
    # leaf now: hinge -> knob at the end of the window
    if est.points_base is not None:
        k = est.points_base[-1]
        ax.plot([hx, k[0]], [hy, k[1]], "-", color="C1", lw=2, label="door leaf (end of window)")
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
    ax.legend(loc="best", fontsize=7)
    return fig
