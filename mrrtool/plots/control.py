"""Controller figures: replay panels (thesis Figs. 3.4–3.7 layout), the active-mode experiment's
four figures per joint, and the passive test (Table 3.1)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import new_figure


def plot_replay(result, size=(9.0, 10.0)) -> Figure:
    """Four panels sharing time: position tracking (Fig. 3.4), tracking error (Fig. 3.5), torque
    sensor (Fig. 3.6) and commanded torque (Fig. 3.7), one line per joint; the command panel
    overlays the logged τ_cmd (solid) and the replayed/resimulated one (dashed)."""
    fig, axes = new_figure(4, 1, size=size, sharex=True)
    ax_q, ax_e, ax_s, ax_c = axes[:, 0]
    t = result.t
    for i, name in enumerate(result.joint_names):
        line, = ax_q.plot(t, np.rad2deg(result.q[:, i]), label=f"{name} q")
        ax_q.plot(t, np.rad2deg(result.q_des[:, i]), "--", color=line.get_color(), label=f"{name} q_des")
        ax_e.plot(t, np.rad2deg(result.error[:, i]), color=line.get_color(), label=name)
        ax_s.plot(t, result.tau_s[:, i], color=line.get_color(), label=name)
        if result.tau_logged is not None:
            ax_c.plot(t, result.tau_logged[:, i], color=line.get_color(), label=f"{name} logged")
        ax_c.plot(t, result.tau_replayed[:, i], "--", color=line.get_color(),
                  label=f"{name} {'replayed' if result.kind == 'open-loop' else 'resimulated'}")
    ax_q.set_ylabel("joint angle (deg)")
    ax_q.set_title(f"position tracking ({result.kind}, robot {result.robot})")
    ax_e.set_ylabel("tracking error (deg)")
    ax_s.set_ylabel("torque sensor τ_s (N·m)")
    ax_c.set_ylabel("command τ (N·m)")
    ax_c.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small", ncol=2)
    return fig


def plot_active_experiment(result, size=(11.0, 10.0)) -> Figure:
    """The thesis's four figures of the active-mode experiment (sec. 3.4.2) as four rows, one
    column per joint (each joint on its own scale, as the joints' torques differ tenfold): Fig. 3.4
    reference and measured angle, Fig. 3.5 tracking error q − q_des, Fig. 3.6 torque sensor τ_s
    (link side), Fig. 3.7 torque command τ (motor side; the logged command solid, the replayed
    one dashed)."""
    n = len(result.joint_names)
    fig, axes = new_figure(4, n, size=size, sharex=True)
    rows = (("Fig. 3.4 position tracking", "angle (deg)"), ("Fig. 3.5 tracking error", "error (deg)"),
            ("Fig. 3.6 torque sensor", "τ_s (N·m)"), ("Fig. 3.7 torque command", "τ (N·m)"))
    t = result.t
    for i, name in enumerate(result.joint_names):
        ax_q, ax_e, ax_s, ax_c = axes[:, i]
        ax_q.plot(t, np.rad2deg(result.q[:, i]), color="C0", label="measured")
        ax_q.plot(t, np.rad2deg(result.q_des[:, i]), "--", color="C1", label="reference")
        ax_e.plot(t, np.rad2deg(result.error[:, i]), color="C0")
        ax_s.plot(t, result.tau_s[:, i], color="C0")
        if result.tau_logged is not None:
            ax_c.plot(t, result.tau_logged[:, i], color="C0", label="logged")
        ax_c.plot(t, result.tau_replayed[:, i], "--", color="C3",
                  label="replayed" if result.kind == "open-loop" else "resimulated")
        for ax, (title, unit) in zip(axes[:, i], rows):
            ax.set_title(f"{title}: {name}", fontsize="medium")
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_ylabel(unit)
        ax_c.set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper right", fontsize="small")
    axes[3, 0].legend(loc="upper right", fontsize="small")
    return fig


def plot_passive(result, size=(9.0, 6.0)) -> Figure:
    """Torque sensor and encoder angle of the passive joint over time, each push shaded, the
    motion onsets marked (Table 3.1 experiment)."""
    fig, axes = new_figure(2, 1, size=size, sharex=True)
    ax_t, ax_q = axes[:, 0]
    ax_t.plot(result.t, result.tau_s, color="C0", label="τ_s")
    ax_q.plot(result.t, np.rad2deg(result.q), color="C1", label="q")
    for p in result.pushes:
        color = "C2" if p.compensation else "C3"
        for ax in (ax_t, ax_q):
            ax.axvspan(p.t_start, p.t_end, color=color, alpha=0.12)
        if p.moved:
            ax_t.axvline(p.t_move, color=color, ls=":")
            ax_t.annotate(f"{p.torque:.3g} N·m", (p.t_move, -p.direction * p.torque), fontsize="small")
    ax_t.set_ylabel(f"torque sensor {result.joint} (N·m)")
    ax_t.set_title(f"passive joint {result.joint}: without (red) / with (green) compensation")
    ax_q.set_ylabel("angle (deg)")
    ax_q.set_xlabel("time (s)")
    for ax in (ax_t, ax_q):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    return fig
