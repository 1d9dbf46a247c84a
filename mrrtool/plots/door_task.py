"""Figures of a door-task log (``mrrtool simulate door-task``): thesis Figs. 4.10-4.12 layout."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ..log import JointLog
from . import new_figure


def plot_door_task(log: JointLog, threshold: float | None = None) -> Figure:
    """Four panels: door angle, wrist torques (with the passive threshold), wrist forces, and the
    base path in the door frame (believed and true) with the leaf at start and end.

    Parameters
    ----------
    log : a door-task log (needs ``wrench``, ``base``, truth ``door_angle``).
    threshold : DAUJ passive threshold, N m (default: the log's truth ``passive_threshold_j4``).
    """
    log.require("wrench", "base", what="the door-task plot")
    fig, ax = new_figure(2, 2, size=(11.0, 7.5))
    t = log.t
    phases = log.meta.get("phases", {})
    truth = log.truth
    a_door, a_tq, a_f, a_xy = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
    if "door_angle" in truth:
        a_door.plot(t, np.degrees(truth["door_angle"]), label="door angle (truth)")
    q = log.q
    for k, name in ((0, "q1"), (3, "q4")):
        if q is not None:
            a_door.plot(t, np.degrees(q[:, k]), label=f"{name} ({log.joint_names[k]})")
    a_door.set_xlabel("time (s)")
    a_door.set_ylabel("angle (deg)")
    a_door.set_title("door and passive joints")
    w, b = log.wrench, log.base
    assert w is not None and b is not None  # log.require above
    a_tq.plot(t, w[:, 3], label="tx (yaw, J4)")
    a_tq.plot(t, w[:, 4], label="ty (pitch, J5)")
    thr = threshold if threshold is not None else truth.get("passive_threshold_j4")
    if thr is not None:
        for sgn in (1, -1):
            a_tq.axhline(sgn * float(thr), color="k", ls="--", lw=0.8,
                         label="passive threshold" if sgn > 0 else None)
    a_tq.set_xlabel("time (s)")
    a_tq.set_ylabel("wrist torque (N m)")
    a_tq.set_title("wrist torques")
    a_f.plot(t, w[:, 2], label="fz (pull)")
    a_f.plot(t, w[:, 1], label="fy (lateral)")
    a_f.plot(t, w[:, 0], label="fx (vertical)")
    a_f.set_xlabel("time (s)")
    a_f.set_ylabel("wrist force (N)")
    a_f.set_title("wrist forces")
    for a in (a_door, a_tq, a_f):
        for span in phases.values():
            a.axvline(span[0], color="0.6", lw=0.6)
        a.legend(loc="best", fontsize=7)
    a_xy.plot(b[:, 0], b[:, 1], label="base (odometry)")
    if "base_true_x" in truth:
        a_xy.plot(truth["base_true_x"], truth["base_true_y"], label="base (truth)")
    r = float(truth.get("radius", 0.84))
    side = 1 if truth.get("hinge_side", "right") == "right" else -1
    if "door_angle" in truth:
        for phi, lab in ((truth["door_angle"][0], "leaf at start"), (truth["door_angle"][-1], "leaf at end")):
            a_xy.plot([0, side * (r + 0.06) * math.cos(phi)], [0, (r + 0.06) * math.sin(phi)], lw=3, label=lab)
    a_xy.plot([0], [0], "ko", label="hinge")
    a_xy.set_aspect("equal", adjustable="datalim")
    a_xy.set_xlabel("x_G (m)")
    a_xy.set_ylabel("y_G (m)")
    a_xy.set_title("base path in the door frame")
    a_xy.legend(loc="best", fontsize=7)
    mode = log.meta.get("mode", "")
    fig.suptitle(f"door task ({mode})" if mode else "door task")
    return fig
