"""Fault-detection figures in the layout of the thesis's Figs. 5.3–5.11: per joint, (a) filtered
torque τ_f and its estimate τ̂_f, (b) prediction error e with the threshold over the whole run
(for CUSUM and GLR: the statistic and its threshold), (c) a zoom around the first alarm — on a
joint without one, around the fault time if the log's truth puts one there, else around the
closest approach of the statistic to its threshold."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter
from . import new_figure


def plot_detection(det, zoom_s: float = 0.15):
    """Figure with one row per joint and three panels (a, b, c); returns the Figure."""
    if any(j.history is None for j in det.joints):  # before any figure is made
        raise InvalidParameter("det", "this detection kept no per-sample series to plot; detect with "
                               "mrrtool.detect_faults(log, history=True)")
    nj = len(det.joints)
    fig, axes = new_figure(nj, 3, size=(14.0, 3.2 * nj))
    t = det.t
    statistic = det.threshold.unit == ""  # cusum, glr: a unitless statistic, plotted below e
    stat_label = {"cusum": "CUSUM statistic", "glr": "max(g/h, G/h_G)"}.get(det.threshold.method, "|e|")
    for row, j in zip(axes, det.joints):
        a, b, c = row
        a.plot(t, j.tau_f, label="τ_f (filtered command)")
        a.plot(t, j.tau_hat_f, "--", label="τ̂_f (estimate)")
        a.set_title(f"{j.name}: filtered torque")
        a.set_xlabel("t (s)")
        a.set_ylabel("N·m")
        a.legend(loc="upper right", fontsize="small")
        b.plot(t, j.e, lw=0.8, label="e (prediction error)")
        if not statistic:
            thr = np.where(np.isfinite(j.threshold), j.threshold, np.nan)
            b.plot(t, thr, "r", lw=0.8, label="threshold")
            b.plot(t, -thr, "r", lw=0.8)
        b.set_title(f"{j.name}: prediction error" + (f" ({stat_label} at the right)" if statistic else ""))
        b.set_xlabel("t (s)")
        b.set_ylabel("N·m")
        if j.first_alarm_s is not None:
            b.axvline(j.first_alarm_s, color="k", ls=":", label=f"alarm {j.first_alarm_s:.3f} s")
        if j.truth_fault_s is not None:
            b.axvline(j.truth_fault_s, color="g", ls="--", label=f"fault {j.truth_fault_s:.3f} s")
        b.legend(loc="upper left", fontsize="small")
        centre, what = _zoom_centre(j, t)
        m = (t >= centre - zoom_s) & (t <= centre + zoom_s)
        c.plot(t[m], j.stat[m], label=stat_label)
        c.plot(t[m], j.threshold[m], "r", label="threshold")
        if j.first_alarm_s is not None:
            c.axvline(j.first_alarm_s, color="k", ls=":", label="alarm")
        if j.truth_fault_s is not None:
            c.axvline(j.truth_fault_s, color="g", ls="--", label="fault")
        kind = f" — {j.isolation.fault_type} ({j.isolation.confidence:.2f})" if j.isolation else ""
        c.set_title(f"{j.name}: zoom at the {what}{kind}")
        c.set_xlabel("t (s)")
        c.legend(loc="upper left", fontsize="small")
    return fig


def _zoom_centre(j, t) -> tuple[float, str]:
    """(time, what it is) of the zoom panel: the first alarm, else the true fault time, else the
    sample where the statistic came closest to its threshold."""
    if j.first_alarm_s is not None:
        return j.first_alarm_s, "first alarm"
    if j.truth_fault_s is not None:
        return j.truth_fault_s, "fault time"
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(j.threshold > 0, j.stat / j.threshold, 0.0)
    ratio = np.nan_to_num(ratio, nan=0.0, posinf=0.0)
    return float(t[int(np.argmax(ratio))]), "closest approach"
