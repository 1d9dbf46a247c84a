"""Figure of a planned base path (thesis Figs. 4.5-4.7 layout): door, margin band, path,
base footprints, and the joint angles the plan expects along it."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.patches import Polygon

from . import new_figure


def _footprint(pose, footprint):
    x, y, yaw = pose
    hx, hy = footprint[0] / 2, footprint[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return np.column_stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]])


def margin_band(bp, cell: float = 0.02):
    """(X edges, Y edges, counts) of the safe-margin union in {G}, on a ``cell`` grid."""
    from ..planning.geometry import canonical_geometry

    m, g = bp.margin, canonical_geometry(bp.geometry)
    cells = [m.cell_centres(k, g)[m.valid[k]] for k in range(0, len(m.phi), max(1, len(m.phi) // 45))]
    pts = np.concatenate(cells) if cells else np.zeros((0, 2))
    if bp.side < 0:
        pts = pts * [-1.0, 1.0]
    if len(pts) == 0:
        return None
    xe = np.arange(pts[:, 0].min() - cell, pts[:, 0].max() + 2 * cell, cell)
    ye = np.arange(pts[:, 1].min() - cell, pts[:, 1].max() + 2 * cell, cell)
    h, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=[xe, ye])
    return xe, ye, h


def plot_base_path(bp, n_footprints: int = 6, size=(12.0, 5.5)):
    """Left: door leaf at several angles, margin band, path, knots, footprints ({G}).
    Right: door angle, q1 and q4 the plan expects, against time, with the q4 limits."""
    fig, axes = new_figure(1, 2, size=size, gridspec_kw={"width_ratios": [1.3, 1]})
    ax, ax2 = axes[0]
    geom = bp.geometry
    band = margin_band(bp) if bp.margin is not None else None
    if band is not None:
        xe, ye, h = band
        ax.pcolormesh(xe, ye, np.where(h.T > 0, 1.0, np.nan), cmap="Greens", vmin=0, vmax=2, alpha=0.5,
                      shading="flat")
        ax.plot([], [], "s", color="#a1d99b", label="safe margin (union over door angles)")
    s = bp.side
    width = geom.door_width if geom is not None else 0.9
    for ang in sorted({float(bp.door_angle[0]), *np.radians([30.0, 60.0]).tolist(), float(bp.door_angle[-1])}):
        ax.plot([0, s * width * math.cos(ang)], [0, width * math.sin(ang)], "-", color="C1",
                lw=2.5 if ang in (float(bp.door_angle[0]), float(bp.door_angle[-1])) else 1,
                alpha=0.9)
    ax.plot([], [], "-", color="C1", label="door leaf")
    ax.plot([0], [0], "ks", label="hinge")
    ax.plot(bp.x, bp.y, "-", color="C0", lw=2, label="base path")
    ax.plot(bp.knots[:, 0], bp.knots[:, 1], "o", color="C0", ms=4, mfc="white", label="Hermite knots")
    fp = geom.footprint if geom is not None else (0.9, 0.65)
    for k in np.linspace(0, len(bp.t) - 1, n_footprints).astype(int):
        ax.add_patch(Polygon(_footprint((bp.x[k], bp.y[k], bp.yaw[k]), fp), closed=True, fill=False,
                             ec="0.3", lw=0.8))
        ax.annotate("", xy=(bp.x[k] + 0.25 * math.cos(bp.yaw[k]), bp.y[k] + 0.25 * math.sin(bp.yaw[k])),
                    xytext=(bp.x[k], bp.y[k]), arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 0.8})
    ax.plot([], [], "-", color="0.3", lw=0.8, label="base footprint and heading")
    ax.set_xlabel("x_G [m]")
    ax.set_ylabel("y_G [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"base path, door {math.degrees(bp.door_angle[0]):.0f} -> {math.degrees(bp.door_angle[-1]):.0f} deg")
    ax2.plot(bp.t, np.degrees(bp.door_angle), label="door angle")
    ax2.plot(bp.t, np.degrees(bp.q1), label="q1 (passive)")
    ax2.plot(bp.t, np.degrees(bp.q4), label="q4 (passive)")
    if geom is not None:
        for k, lim in enumerate(geom.q4_limits):
            ax2.axhline(math.degrees(lim), color="C2", ls="--", lw=0.8, label="q4 limits" if k == 0 else None)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("angle [deg]")
    ax2.grid(True, lw=0.3)
    ax2.legend(loc="best", fontsize=7)
    ax2.set_title("expected door and passive-joint angles")
    return fig
