"""Friction curve figure (thesis Fig. 2.4 style): friction torque vs velocity per direction of
motion — the samples, their mean per velocity bin (the Stribeck curve), the identified model and
its 95 % confidence band."""

from __future__ import annotations

from matplotlib.figure import Figure

from . import new_figure

_COLOURS = {"positive": "tab:blue", "negative": "tab:orange"}


def plot_friction(fit, joints=None) -> Figure:
    """One panel per joint of a :class:`mrrtool.friction.identification.FrictionFit`.

    Data: the observed friction τ − τ_s/γ − M q̈ (q̈ by Savitzky–Golay, also for the filtered
    method, for display only), normalised to zero load with the identified g1, g2: a subsample of
    the samples (dots) and the bin means ± one standard deviation. Model: Eq. (2.22) (or each
    direction's own parameters, asymmetric model) at τ_s = 0, with its 95 % band. Dotted: the
    passive compensation levels ±F_m.
    """
    chosen = [j for j in fit.joints if joints is None or j.name in joints]
    fig, axes = new_figure(len(chosen), 1, size=(8.0, 3.8 * len(chosen)))
    for ax, j in zip(axes[:, 0], chosen):
        b = j.binned
        directions = j.directions or (j.friction, j.friction)
        for name, sign, fr in zip(("positive", "negative"), (1.0, -1.0), directions):
            colour = _COLOURS[name]
            s = b.sample_velocity * sign > 0
            ax.plot(b.sample_velocity[s], b.sample_torque[s], ".", ms=1, alpha=0.25, color=colour,
                    label=f"{name}: data (samples, zero-load)")
            k = b.velocity * sign > 0
            ax.errorbar(b.velocity[k], b.mean[k], yerr=b.std[k], fmt="o", ms=3, capsize=2, color=colour,
                        mec="k", mew=0.4, label=f"{name}: data binned, mean ± std")
            m = b.model_velocity * sign > 0
            v, f, band = b.model_velocity[m], b.model[m], b.band95[m]
            ax.plot(v, f, color=colour, lw=1.5,
                    label=f"Eq. (2.22) {name}: B={fr.B:.3g}, Fc={fr.Fc:.3g}, Fs={fr.Fs:.3g}, Fτ={fr.Ftau:.3g}")
            ax.fill_between(v, f - band, f + band, color=colour, alpha=0.25, lw=0, label=f"{name}: 95 % band")
        ax.axhline(j.F_m[0], color="tab:green", ls=":", label="passive F_m")
        ax.axhline(-j.F_m[1], color="tab:green", ls=":")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.axvline(0.0, color="0.6", lw=0.5)
        ax.set_xlabel("joint velocity dq (rad/s)")
        ax.set_ylabel("friction torque (N·m, motor side)")
        ax.set_title(f"joint {j.name} — {fit.method} fit, {j.model} model, rms {j.rms:.2g} N·m")
        ax.legend(loc="best", fontsize="x-small", ncol=2)
    return fig
