"""Friction curve figure (thesis Fig. 2.4 style): friction torque vs velocity, the data binned by
velocity with their spread, the identified Eq. (2.22) model overlaid."""

from __future__ import annotations

from matplotlib.figure import Figure

from . import new_figure


def plot_friction(fit, joints=None) -> Figure:
    """One panel per joint of a :class:`mrrtool.friction_id.FrictionFit`.

    Data: the observed friction τ − τ_s/γ − M q̈ (q̈ by Savitzky–Golay, also for the filtered
    method, for display only), normalised to zero load with the identified g1, g2, binned by q̇:
    bin mean ± one standard deviation. Model: Eq. (2.22) at τ_s = 0. Dotted: the passive
    compensation levels ±F_m.
    """
    chosen = [j for j in fit.joints if joints is None or j.name in joints]
    fig, axes = new_figure(len(chosen), 1, size=(8.0, 3.6 * len(chosen)))
    for ax, j in zip(axes[:, 0], chosen):
        b = j.binned
        ax.errorbar(b.velocity, b.mean, yerr=b.std, fmt="o", ms=3, capsize=2, color="tab:blue",
                    label="data (binned, mean ± std, zero-load)")
        fr = j.friction
        ax.plot(b.model_velocity, b.model, color="tab:red",
                label=f"Eq. (2.22): B={fr.B:.3g}, Fc={fr.Fc:.3g}, Fs={fr.Fs:.3g}, Fτ={fr.Ftau:.3g}")
        ax.axhline(j.F_m[0], color="tab:green", ls=":", label="passive F_m")
        ax.axhline(-j.F_m[1], color="tab:green", ls=":")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.axvline(0.0, color="0.6", lw=0.5)
        ax.set_xlabel("joint velocity dq (rad/s)")
        ax.set_ylabel("friction torque (N·m, motor side)")
        ax.set_title(f"joint {j.name} — {fit.method} fit, rms {j.rms:.2g} N·m")
        ax.legend(loc="upper left", fontsize="small")
    return fig
