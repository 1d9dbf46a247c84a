"""Friction models of the joint module: Stribeck, its linear-in-parameters form, and LuGre.

The static load-dependent Stribeck model Eq. (2.20)–(2.23), its linear-in-parameters form
Eq. (2.24)–(2.28), and LuGre Eq. (2.16).

All torques are motor side (N·m); ``dq`` is the link velocity (rad/s) as in the thesis; the load
``tau_s`` is the link-side torque-sensor reading, reflected to the motor side inside ``g_load``.
Functions broadcast over numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot import Friction


def g_load(tau_s, gear_ratio: float, g1: float, g2: float):
    """Load factor g_l of Eq. (2.23), evaluated on the load reflected to the motor, τ_s/γ.

    Departs from a literal reading of the thesis (which would use link-side τ_s and give
    absurd Coulomb levels with Table 3.2's g1, g2): see docs/design.md (Interpretations of the
    thesis).

    Parameters
    ----------
    tau_s : array_like
        Link-side torque-sensor reading τ_s, N·m.
    gear_ratio : float
        γ.
    g1 : float
        Linear load factor, 1/(N·m).
    g2 : float
        Quadratic load factor, 1/(N·m)².

    Returns
    -------
    numpy.ndarray
        g_l = 1 + g1 |τ_s/γ| + g2 (τ_s/γ)², unitless, shaped like ``tau_s``.

    Examples
    --------
    With Table 3.2's g1 ≈ 5, g2 ≈ 0.7 a link-side load of 20 N·m through γ = 100 raises the
    Coulomb level about twofold:

    >>> round(float(g_load(20.0, 100.0, 4.9, 0.65)), 3)
    2.006
    """
    tau = np.asarray(tau_s) / gear_ratio
    return 1.0 + g1 * np.abs(tau) + g2 * tau * tau


def stribeck(dq, tau_s, fr: Friction, gear_ratio: float):
    """Static load-dependent Stribeck friction, Eq. (2.22) with g_l of Eq. (2.23).

    Fr(q̇, τ_s) = B q̇ + (g_l(τ_s) Fc + Fs e^{−Fτ q̇²}) sign q̇, motor side, N·m.

    Parameters
    ----------
    dq : array_like
        Link velocity q̇, rad/s.
    tau_s : array_like
        Link-side torque-sensor reading τ_s, N·m (0 for no load term).
    fr : Friction
        B, Fc, Fs, Fτ, g1, g2.
    gear_ratio : float
        γ (the load enters g_l as τ_s/γ).

    Returns
    -------
    numpy.ndarray
        Fr, broadcast over ``dq`` and ``tau_s``.

    References
    ----------
    S. Ahmad (2013), Eq. (2.20)–(2.23).

    Examples
    --------
    >>> from mrrtool.robot import Friction
    >>> fr = Friction(B=2.0, Fc=3.0, Fs=5.0, Ftau=100.0, g1=0.0, g2=0.0)
    >>> [round(float(v), 3) for v in stribeck([0.0, 0.1, -0.1, 1.0], 0.0, fr, 1.0)]
    [0.0, 5.039, -5.039, 5.0]
    """
    dq = np.asarray(dq)
    gl = g_load(tau_s, gear_ratio, fr.g1, fr.g2)
    return fr.B * dq + (gl * fr.Fc + fr.Fs * np.exp(-fr.Ftau * dq * dq)) * np.sign(dq)


def stribeck_directional(dq, tau_s, positive: Friction, negative: Friction, gear_ratio: float):
    """Eq. (2.22) with its own B, Fc, Fs, Fτ per direction of motion (g_l of Eq. (2.23) from each).

    ``positive`` applies for q̇ > 0, ``negative`` for q̇ < 0 (its levels are magnitudes: the
    torque there is B⁻ q̇ − (g_l Fc⁻ + Fs⁻ e^{−Fτ⁻ q̇²})). A departure from the symmetric thesis
    model for drives whose friction depends on the direction (docs/design.md,
    Direction-dependent friction).

    Parameters
    ----------
    dq : array_like
        Link velocity q̇, rad/s.
    tau_s : array_like
        Link-side torque-sensor reading τ_s, N·m.
    positive : Friction
        Parameters for q̇ > 0 (also used at q̇ = 0, where the torque is 0).
    negative : Friction
        Parameters for q̇ < 0 (levels as magnitudes).
    gear_ratio : float
        γ.

    Returns
    -------
    numpy.ndarray
        Fr, N·m, motor side, broadcast over ``dq`` and ``tau_s``.

    Examples
    --------
    >>> from mrrtool.robot import Friction
    >>> pos, neg = Friction(0.0, 0.17, 0.0, 1.0), Friction(0.0, 0.5, 0.0, 1.0)
    >>> [round(float(v), 3) for v in stribeck_directional([0.5, 0.0, -0.5], 0.0, pos, neg, 1.0)]
    [0.17, 0.0, -0.5]
    """
    dq = np.asarray(dq)
    return np.where(dq >= 0, stribeck(dq, tau_s, positive, gear_ratio), stribeck(dq, tau_s, negative, gear_ratio))


def regressor(dq, tau_s, nominal: Friction, gear_ratio: float):
    """Y(q̇, τ_s) and Φ(q̇) with Fr = Y θ + Φ sign q̇, θ = [B, Fc, Fs, Fτ], Eq. (2.24)–(2.28).

    The exponential is linearised about the nominal F̂s, F̂τ, so at θ = θ̂ the result equals
    Eq. (2.22) exactly (the thesis's printed Eq. (2.26) is garbled; this is the form that
    satisfies that check, docs/design.md, Interpretations of the thesis).

    Parameters
    ----------
    dq, tau_s : array_like
        Link velocity q̇, rad/s, and link-side torque-sensor reading τ_s, N·m.
    nominal : Friction
        The nominal F̂s, F̂τ (linearisation point) and g1, g2 (g_l).
    gear_ratio : float
        γ.

    Returns
    -------
    Y : (..., 4) ndarray
        Columns [q̇, g_l sign q̇, e^{−F̂τ q̇²} sign q̇, −F̂s q̇² e^{−F̂τ q̇²} sign q̇].
    phi : (...,) ndarray
        F̂s F̂τ q̇² e^{−F̂τ q̇²}, N·m.

    Examples
    --------
    >>> from mrrtool.robot import Friction
    >>> fr = Friction(B=2.0, Fc=3.0, Fs=5.0, Ftau=100.0, g1=0.1, g2=0.01)
    >>> Y, phi = regressor(0.1, 2.0, fr, 1.0)
    >>> theta = np.array([fr.B, fr.Fc, fr.Fs, fr.Ftau])
    >>> bool(np.isclose(Y @ theta + phi, stribeck(0.1, 2.0, fr, 1.0)))
    True
    """
    dq = np.asarray(dq, dtype=float)
    s = np.sign(dq)
    dq2 = dq * dq
    ex = np.exp(-nominal.Ftau * dq2)
    gl = g_load(tau_s, gear_ratio, nominal.g1, nominal.g2)
    Y = np.stack([dq, gl * s, ex * s, -nominal.Fs * dq2 * ex * s], axis=-1)
    phi = nominal.Fs * nominal.Ftau * dq2 * ex
    return Y, phi


@dataclass(frozen=True)
class LuGre:
    """Dynamic LuGre friction, Eq. (2.16): Fr = P0 z + P1 ż + B q̇.

    The bristle state obeys ż = q̇ − P0 |q̇| z / g(q̇), g = Fc + Fs exp(−|q̇/q̇_s|^α_s).

    Built from a static model (same B, Fc, Fs, q̇_s = 1/sqrt(Fτ), α_s = 2) plus bristle
    stiffness P0 (N·m/rad) and damping P1 (N·m·s/rad); the thesis's illustration uses
    [P0, P1] = [2600, 170] for torques in the N·m range.

    Attributes
    ----------
    static : Friction
        The static model: B, Fc, Fs (N·m·s/rad, N·m, N·m, motor side) and Fτ = 1/q̇_s²
        (s²/rad²); g1, g2 are not used.
    P0 : float
        Bristle stiffness, N·m/rad (torque per rad of bristle deflection z).
    P1 : float
        Bristle damping, N·m·s/rad.
    alpha_s : float
        Stribeck exponent α_s of g(q̇).

    Examples
    --------
    In steady sliding (ż = 0) LuGre gives the static curve B q̇ + g(q̇):

    >>> from mrrtool.robot import Friction
    >>> model = LuGre(Friction(B=2.0, Fc=3.0, Fs=5.0, Ftau=100.0, g1=0.0, g2=0.0))
    >>> z = float(model.g(0.5)) / model.P0  # the steady bristle deflection at 0.5 rad/s
    >>> round(float(model.force(z, 0.5)), 3)
    4.0
    """

    static: Friction
    P0: float = 2600.0
    P1: float = 170.0
    alpha_s: float = 2.0

    def g(self, dq):
        """Stribeck curve g(q̇) = Fc + Fs exp(−|q̇/q̇_s|^α_s), N·m.

        Parameters
        ----------
        dq : array_like
            Velocity q̇, rad/s.

        Returns
        -------
        numpy.ndarray
            g, shaped like ``dq``.
        """
        qs = 1.0 / np.sqrt(self.static.Ftau)
        return self.static.Fc + self.static.Fs * np.exp(-np.abs(dq / qs) ** self.alpha_s)

    def zdot(self, z, dq):
        """Bristle state derivative ż, Eq. (2.16).

        Parameters
        ----------
        z : array_like
            Bristle deflection z, rad.
        dq : array_like
            Velocity q̇, rad/s.

        Returns
        -------
        numpy.ndarray
            ż, rad/s.
        """
        return dq - self.P0 * np.abs(dq) * z / self.g(dq)

    def force(self, z, dq):
        """Friction torque for bristle state z at velocity q̇ (parameters as :meth:`zdot`).

        Returns
        -------
        numpy.ndarray
            Fr = P0 z + P1 ż + B q̇, N·m, motor side.
        """
        return self.P0 * z + self.P1 * self.zdot(z, dq) + self.static.B * dq
