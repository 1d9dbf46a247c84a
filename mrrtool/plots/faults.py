"""Fault-detection figures in the layout of the thesis's Figs. 5.3–5.11: per joint, (a) filtered
torque τ_f and its estimate τ̂_f, (b) prediction error e with the threshold over the whole run
(for CUSUM: the statistic and h), (c) a zoom around the first alarm (or the last second)."""

from __future__ import annotations

import numpy as np

from . import new_figure


def plot_detection(det, zoom_s: float = 0.15):
    """Figure with one row per joint and three panels (a, b, c); returns the Figure."""
    nj = len(det.joints)
    fig, axes = new_figure(nj, 3, size=(14.0, 3.2 * nj))
    t = det.t
    cusum = det.threshold.method == "cusum"
    for row, j in zip(axes, det.joints):
        a, b, c = row
        a.plot(t, j.tau_f, label="τ_f (filtered command)")
        a.plot(t, j.tau_hat_f, "--", label="τ̂_f (estimate)")
        a.set_title(f"{j.name}: filtered torque")
        a.set_xlabel("t (s)")
        a.set_ylabel("N·m")
        a.legend(loc="upper right", fontsize="small")
        stat_label = "CUSUM statistic" if cusum else "|e|"
        b.plot(t, j.e, lw=0.8, label="e (prediction error)")
        if not cusum:
            thr = np.where(np.isfinite(j.threshold), j.threshold, np.nan)
            b.plot(t, thr, "r", lw=0.8, label="threshold")
            b.plot(t, -thr, "r", lw=0.8)
        b.set_title(f"{j.name}: prediction error" + (" (CUSUM below)" if cusum else ""))
        b.set_xlabel("t (s)")
        b.set_ylabel("N·m")
        if j.first_alarm_s is not None:
            b.axvline(j.first_alarm_s, color="k", ls=":", label=f"alarm {j.first_alarm_s:.3f} s")
        if j.truth_fault_s is not None:
            b.axvline(j.truth_fault_s, color="g", ls="--", label=f"fault {j.truth_fault_s:.3f} s")
        b.legend(loc="upper left", fontsize="small")
        centre = j.first_alarm_s if j.first_alarm_s is not None else (j.truth_fault_s or t[-1])
        m = (t >= centre - zoom_s) & (t <= centre + zoom_s)
        c.plot(t[m], j.stat[m], label=stat_label)
        c.plot(t[m], j.threshold[m], "r", label="h" if cusum else "threshold")
        if j.first_alarm_s is not None:
            c.axvline(j.first_alarm_s, color="k", ls=":", label="alarm")
        if j.truth_fault_s is not None:
            c.axvline(j.truth_fault_s, color="g", ls="--", label="fault")
        kind = f" — {j.isolation.fault_type} ({j.isolation.confidence:.2f})" if j.isolation else ""
        c.set_title(f"{j.name}: zoom{kind}")
        c.set_xlabel("t (s)")
        c.legend(loc="upper left", fontsize="small")
    return fig
