"""Friction identification from joint logs: Eq. (2.22) per joint, two estimators.

The thesis says only that its friction parameters were "determined off-line". This module fits
θ = [B, Fc, Fs, Fτ] and the load factors g1, g2 of Eq. (2.22)–(2.23) from ``tau_cmd``, ``tau_s``
and ``q``/``dq`` with two estimators:

``lsq``
    Nonlinear least squares on the joint equation Eq. (3.1) *without* the motor coupling δ_i
    (a single-joint model: δ_i is neglected, which is exact for joint 1 and small for joints whose
    neighbours are still — as in constant-speed sweeps)::

        τ − τ_s/γ − M q̈ = Fr(q̇, τ_s; θ, g1, g2)

    q̈ (and a smoothed q̇) come from a Savitzky–Golay differentiator.
``filtered``
    The acceleration-free form of the thesis's filtered torques, Eq. (5.6)–(5.13): both sides
    pass through f(t) = α e^{−βt}; by parts
    f*(M q̈) = α M q̇ − β f*(M q̇) − α e^{−β(t−t0)} M q̇(t0), so no q̈ is formed. The nonlinear model
    is filtered inside the residual (f*Fr(q̇, τ_s; θ)). Filtering is the exact discretisation of
    α/(s+β) for a piecewise-linear input (first-order hold), with ``scipy.signal.lfilter``.
    α defaults to β (unit DC gain: the filtered residual is in N·m). Filtered rows are used every
    0.05/(βh) samples (5 at β = 10 s⁻¹, 1 kHz): they are smooth over 1/β, so nothing is lost;
    at most every 10 ms, since the filter restarts with every run (a small β would otherwise
    leave a handful of rows and an exactly-determined, silently wrong fit).

Both fit M = I_m γ from the robot file unless ``fit_inertia`` (then M is one more linear
parameter: for drives the robot file does not describe, e.g. a plain motor log).

This module holds the entry point, its settings and results, and the per-joint phases;
:mod:`mrrtool.friction.data` selects the samples and checks the excitation,
:mod:`mrrtool.friction.fit` holds the numerics (filter, design, solver, intervals).

Choices where the thesis is silent (documented here, visible in the result; listed in
docs/design.md, Departures from the thesis):

- Samples with |q̇| below a dead band (4 × the velocity noise, at least ``v_min``) are not used:
  in stiction the friction is not a function of q̇. The filtered estimator restarts its filter at
  the start of every run above the dead band (t0 above), so stuck phases do not leak into it.
- g_l is evaluated on the raw τ_s reading. Known limitation (errors in variables): sensor noise
  biases |τ_s| upwards near zero load, so on long logs Fc comes out ~0.1 % low and g1 ~0.2 %
  high, beyond their (then tiny) intervals. Smoothing τ_s removes that on ideal data but made
  g2 worse on the simulator's logs, whose true τ_s has fast content (elastic joint) that the
  convex g_l responds to; raw is the better default.
- Initial values: with Fτ fixed the model is linear in [B, Fc, Fc·g1, Fc·g2, Fs]; a grid over
  Fτ ∈ [1, 10⁴] s²/rad² with linear least squares gives a global start, refined by a small
  bounded Levenberg–Marquardt on the 6×6 normal equations with the analytic Jacobian (scipy's
  ``least_squares`` gave the same answers but its per-step SVD of the N×6 Jacobian made a
  10-minute 3-joint log miss the 5 s budget).
- 95 % intervals: sandwich covariance (JᵀJ)⁻¹ Ω (JᵀJ)⁻¹ with Ω the batch-means long-run
  covariance of the score J_k r_k over blocks longer than the residuals' correlation time (the
  residuals are coloured by the drive's velocity filter, the differentiator and the f(t) filter,
  so the textbook s²(JᵀJ)⁻¹ would be far too narrow); the larger of the two is used.
- Excitation: parameters the data cannot determine are held at the robot file's nominal value,
  listed in ``fixed`` and warned about, with the range of data that would be needed (no
  ``tau_s`` or no load variation → g1, g2; no samples below the Stribeck velocity → Fs, Fτ).
  Free parameters whose interval is wider than ±50 % of the estimate are warned about too.
- Direction asymmetry: Eq. (2.22) is symmetric; after the fit an extra friction magnitude per
  direction (``asymmetry`` [pos, neg], N·m; their mean is ~0 since Fc absorbs it) is estimated
  from the residual (filtered the same way for ``filtered``) and used for F_m and the breakaway.
- Passive compensation F_m per direction (Eq. (3.6)–(3.7)), rule: F_m = ``fm_fraction``
  (default 0.9) × the lowest friction the joint shows while sliding in that direction at zero load,
  min_{q̇} Fr(q̇, 0) + offset. It is the "constant part" below the breakaway that the compensation
  can cancel without ever driving the joint by itself (the Stribeck dip makes Fr non-monotone;
  a margin of 10 % covers parameter error). Predicted link-side external torque to move the joint
  in passive mode: γ·(Fc + Fs + offset) without, γ·(Fc + Fs + offset − F_m) with compensation.
- Models (``model``): ``thesis`` is Eq. (2.22); ``asymmetric`` gives each direction of motion its
  own B, Fc, Fs, Fτ (``B_pos``, ``B_neg``, ...; g1, g2 shared, no offset: a constant offset is
  not separable from the two Coulomb levels); ``auto`` fits both and keeps the one with the lower
  BIC on the effective sample size (docs/design.md, Direction-dependent friction). F_m and the
  breakaway then come from each direction's own parameters.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..display import Displayed
from ..errors import BadInput, InvalidParameter, MissingSignal, ModelMismatch, NotConverged
from ..log import JointLog
from ..results import envelope, table
from ..robot import FRICTION_KEYS, Friction, Joint, RobotModel, named_joint
from ..validate import BETA_MIN, GAIN_MAX, check_finite
from .data import Excitation, JointData, PreparedLog, check_excitation, prepare_log, select_samples, torque_resolution
from .fit import (
    DIRECTIONAL,
    DIRECTIONS,
    Design,
    DirectionalDesign,
    SegmentFilter,
    base_name,
    covariance,
    dot,
    effective_samples,
    exp_filter_coefficients,
    for_direction,
    friction_terms,
    half_widths,
    information_criterion,
    solve,
)
from .options import METHODS, MODELS, SCHEMA
from .options import OPTIONS as OPTIONS  # declared apart from the fits: no numpy at --help

PARAMS = FRICTION_KEYS  # ("B", "Fc", "Fs", "Ftau", "g1", "g2")
# the asymmetric model: B, Fc, Fs, Ftau per direction, g1, g2 shared
ASYMMETRIC_PARAMS = (*(k + sfx for k in DIRECTIONAL for sfx, _ in DIRECTIONS), "g1", "g2")
UNITS = {"B": "N m s/rad", "Fc": "N m", "Fs": "N m", "Ftau": "s^2/rad^2", "g1": "1/(N m)", "g2": "1/(N m)^2"}
UNITS_M = "kg m^2 (I_m gamma, motor-side torque per link acceleration)"
# --------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class BinnedFriction:
    """Observed friction binned by velocity (Fig. 2.4 style), load-normalised to τ_s = 0.

    ``velocity`` is the mean q̇ in each bin (rad/s), ``mean``/``std`` the friction torque
    (N·m, motor side) there, ``count`` the samples; ``model_velocity``/``model`` the fitted
    curve at zero load and ``band95`` the half-width of its 95 % confidence band (delta method
    on the parameter covariance). ``sample_velocity``/``sample_torque``: up to 4000 of the
    fitted samples themselves, for the plot (not serialised).

    Attributes
    ----------
    velocity : (K,) ndarray
        Mean link velocity q̇ of each bin, rad/s (bins of at least 5 samples; none straddles 0).
    mean : (K,) ndarray
        Mean friction torque in each bin, N·m, motor side, load-normalised to τ_s = 0.
    std : (K,) ndarray
        Standard deviation of the friction torque in each bin, N·m.
    count : (K,) ndarray
        Samples per bin.
    model_velocity : ndarray
        Velocities of the model curve, rad/s (401 points over the fitted speed range).
    model : ndarray
        The fitted friction at zero load there, N·m, motor side.
    band95 : ndarray
        Half-width of the model curve's 95 % confidence band, N·m.
    sample_velocity : ndarray
        Up to 4000 fitted samples' velocities, rad/s (for the plot; not serialised).
    sample_torque : ndarray
        Their load-normalised friction torques, N·m, motor side (not serialised).
    """

    velocity: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    count: np.ndarray
    model_velocity: np.ndarray
    model: np.ndarray
    band95: np.ndarray
    sample_velocity: np.ndarray
    sample_torque: np.ndarray

    def to_dict(self) -> dict:
        """The binned friction as JSON-ready lists (without the samples)."""
        return {k: getattr(self, k).tolist() for k in
                ("velocity", "mean", "std", "count", "model_velocity", "model", "band95")}


@dataclass(frozen=True)
class JointFrictionFit:
    """Identified friction of one joint (all torques motor side unless named link side).

    ``model`` is ``thesis`` (Eq. (2.22): ``friction``) or ``asymmetric`` (``directions`` =
    (positive, negative) Eq. (2.22) parameter sets, g1, g2 shared; ``friction`` is then the
    positive one, as a robot file's ``[joints.friction]`` next to ``[joints.friction_negative]``).
    ``criterion``: BIC, effective samples and number of fitted parameters; ``selection``: both
    models' figures when ``auto`` chose.

    Attributes
    ----------
    name : str
        Joint name.
    gear_ratio : float
        γ of the joint (robot file).
    friction : Friction
        The identified Eq. (2.22) parameters (the positive direction's for ``asymmetric``):
        B N·m·s/rad, Fc and Fs N·m, Fτ s²/rad², g1 1/(N·m), g2 1/(N·m)², motor side.
    nominal : Friction
        The robot file's friction: the start of the fit and the value of held parameters.
    ci95 : dict of str to (float, float) or None
        95 % interval per parameter name (``params``, and ``M`` when fitted); None for a held
        parameter.
    fixed : tuple of str
        Parameters held at nominal: asked for (``fix``) or not determined by the data.
    rms : float
        RMS residual of the fitted rows, N·m, motor side (filtered by f(t) for ``filtered``).
    rms_equation : float
        RMS residual of the unfiltered joint equation Eq. (3.1) over the fitted samples, N·m.
    n_samples : int
        Samples fitted (moving faster than the dead band).
    asymmetry : tuple of 2 float
        Extra friction magnitude (positive, negative direction) estimated from the residual,
        N·m, motor side; (0, 0) for the asymmetric model.
    breakaway : tuple of 2 float
        Breakaway friction Fc + Fs + asymmetry at zero load per direction, N·m, motor side.
    F_m : tuple of 2 float
        Passive compensation F_m (Eq. (3.7)) per direction, N·m, motor side.
    passive_torque_without : tuple of 2 float
        Predicted external torque to move the passive joint without compensation,
        γ · breakaway, per direction, N·m, link side.
    passive_torque_with : tuple of 2 float
        The same with F_m, γ · (breakaway − F_m), N·m, link side.
    warnings : tuple of str
        Excitation and fit-quality warnings (held parameters, wide intervals, what data would help).
    excitation : dict
        What the data excite: dead band, velocity noise, runs, speed range, samples per
        direction and below the Stribeck velocity, link-side load range, variance explained...
    binned : BinnedFriction
        The observed friction binned by velocity with the fitted curve (Fig. 2.4 style).
    converged : bool
        Whether the solver converged.
    nfev : int
        Residual evaluations of the solver.
    M : float
        Reflected inertia M = I_m γ of Eq. (3.1) used (fitted with ``fit_inertia``), kg·m².
    M_fitted : bool
        Whether M was fitted.
    notes : tuple of str
        Remarks on the data and the model choice.
    model : str
        The model fitted: ``thesis`` or ``asymmetric``.
    directions : tuple of 2 Friction or None
        (positive, negative) parameter sets of the asymmetric model; None for ``thesis``.
    criterion : dict
        ``bic``, ``n_eff`` (effective samples), ``n_params`` (fitted parameters), ``n`` (rows).
    selection : dict or None
        With ``model="auto"``: the chosen model and both models' criteria and RMS; else None.
    nominal_negative : Friction or None
        The robot file's friction for q̇ < 0 (asymmetric fits); else None.
    params : tuple of str
        The parameter names of this fit: ``PARAMS`` or ``ASYMMETRIC_PARAMS`` (property).
    reduction : tuple of 2 float
        Predicted fraction of the external torque the compensation removes, per direction
        (property).
    """

    name: str
    gear_ratio: float
    friction: Friction
    nominal: Friction
    ci95: dict[str, tuple[float, float] | None]
    fixed: tuple[str, ...]
    rms: float
    rms_equation: float
    n_samples: int
    asymmetry: tuple[float, float]
    breakaway: tuple[float, float]
    F_m: tuple[float, float]
    passive_torque_without: tuple[float, float]
    passive_torque_with: tuple[float, float]
    warnings: tuple[str, ...]
    excitation: dict[str, Any]
    binned: BinnedFriction
    converged: bool
    nfev: int
    M: float = 0.0
    M_fitted: bool = False
    notes: tuple[str, ...] = ()
    model: str = "thesis"
    directions: tuple[Friction, Friction] | None = None
    criterion: dict[str, float] = field(default_factory=dict)
    selection: dict[str, Any] | None = None
    nominal_negative: Friction | None = None  # the robot file's friction for q̇ < 0 (asymmetric fits)

    @property
    def params(self) -> tuple[str, ...]:
        """The names of this fit's parameters (``PARAMS`` or ``ASYMMETRIC_PARAMS``)."""
        return ASYMMETRIC_PARAMS if self.directions is not None else PARAMS

    def value(self, k: str) -> float:
        """Estimate of parameter ``k`` (``Fc`` or, for an asymmetric fit, ``Fc_neg``).

        Parameters
        ----------
        k : str
            A name of ``params``.

        Returns
        -------
        float
            The estimate, in the unit of ``UNITS`` (motor side).
        """
        if self.directions is None:
            return float(getattr(self.friction, k))
        return float(getattr(self.directions[1 if k.endswith("_neg") else 0], base_name(k)))

    def nominal_value(self, k: str) -> float:
        """The robot file's value of parameter ``k`` (the start and the value a held parameter keeps).

        ``k`` as in :meth:`value`.

        Returns
        -------
        float
            The nominal value (``nominal_negative``'s for a ``_neg`` name when the robot file
            gives one, else ``nominal``'s).
        """
        negative = k.endswith("_neg") and self.nominal_negative is not None
        return float(getattr(self.nominal_negative if negative else self.nominal, base_name(k)))

    @property
    def reduction(self) -> tuple[float, float]:
        """Predicted fraction of external torque removed by the compensation, per direction."""
        return _pair(
            (1.0 - w / wo) if wo > 0 else 0.0
            for w, wo in zip(self.passive_torque_with, self.passive_torque_without)
        )

    def to_dict(self) -> dict:
        """The joint's entry of ``FrictionFit.to_dict()["joints"]`` (units named in it)."""
        return {
            "name": self.name,
            "model": self.model,
            **{k: self.value(k) for k in self.params},
            "ci95": {k: (list(v) if v is not None else None) for k, v in self.ci95.items()},
            "fixed": list(self.fixed),
            "M": self.M,
            "M_fitted": self.M_fitted,
            "nominal": {k: self.nominal_value(k) for k in self.params},
            "units": {**{k: UNITS[base_name(k)] for k in self.params}, "M": UNITS_M},
            "information_criterion": self.criterion,
            "selection": self.selection,
            "rms": self.rms,
            "rms_equation": self.rms_equation,
            "n_samples": self.n_samples,
            "converged": self.converged,
            "nfev": self.nfev,
            "asymmetry": list(self.asymmetry),
            "breakaway": list(self.breakaway),
            "F_m": list(self.F_m),
            "passive": {
                "external_torque_without": list(self.passive_torque_without),
                "external_torque_with": list(self.passive_torque_with),
                "ratio": [w / wo if wo > 0 else None
                          for w, wo in zip(self.passive_torque_with, self.passive_torque_without)],
                "reduction": list(self.reduction),
                "directions": ["positive", "negative"],
                "units": "N m, link side",
            },
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "excitation": self.excitation,
            "binned": self.binned.to_dict(),
        }


@dataclass(frozen=True, repr=False)
class FrictionFit(Displayed):
    """Result of :func:`identify_friction`: one :class:`JointFrictionFit` per joint.

    Attributes
    ----------
    method : str
        The estimator: ``lsq`` or ``filtered``.
    joints : tuple of JointFrictionFit
        The fitted joints, in the order asked for.
    settings : dict
        The settings of the run (``FitOptions.settings``: filter, Savitzky–Golay window, dead
        band, F_m fraction, sample rate, model).
    notes : tuple of str
        Remarks on the log (e.g. a velocity derived from q).
    inputs : tuple of str
        Input paths recorded in the result.
    robot : str
        Name of the robot the nominal values came from.
    skipped : tuple of str
        Why each joint that could not be fitted was skipped.
    model : str
        The model asked for: ``thesis``, ``asymmetric`` or ``auto`` (each joint's
        ``JointFrictionFit.model`` says which it got).
    forced : bool
        A joint's model explains too little of its torque and the fit was asked for anyway.
    warnings : tuple of str
        Every joint's warnings, then ``skipped`` (property).
    """

    method: str
    joints: tuple[JointFrictionFit, ...]
    settings: dict[str, Any]
    notes: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    robot: str = ""
    skipped: tuple[str, ...] = ()
    model: str = "thesis"
    forced: bool = False

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every joint's excitation warnings, then the joints that could not be fitted."""
        return tuple(w for j in self.joints for w in j.warnings) + self.skipped

    def joint(self, name: str) -> JointFrictionFit:
        """The fit of the joint called ``name``.

        Parameters
        ----------
        name : str
            A fitted joint's name.

        Returns
        -------
        JointFrictionFit
            That joint's fit.

        Raises
        ------
        BadInput
            No such joint in the fit.
        """
        return named_joint(self.joints, name, f"friction fit has no joint {name!r}")

    def friction_map(self) -> dict[str, Friction]:
        """The identified friction per joint name (``RobotModel.with_friction``'s argument)."""
        return {j.name: j.friction for j in self.joints}

    def negative_map(self) -> dict[str, Friction]:
        """The negative-direction friction of the joints fitted with the asymmetric model."""
        return {j.name: j.directions[1] for j in self.joints if j.directions is not None}

    def compensation_map(self) -> dict[str, tuple[float, float]]:
        """F_m (positive, negative) per joint name, N·m, motor side."""
        return {j.name: j.F_m for j in self.joints}

    def to_dataframe(self):
        """One row per joint (index: name) of the fitted parameters, intervals (``ci95.B``...), fit figures."""
        return table(self.to_dict()["joints"])

    def to_dict(self) -> dict:
        """The fit as a JSON-ready document (schema ``mrrtool.friction/2``)."""
        out = envelope(SCHEMA, list(self.inputs))
        out.update({
            "method": self.method,
            "model": self.model,
            "robot": self.robot,
            "settings": self.settings,
            "joints": [j.to_dict() for j in self.joints],
            "warnings": list(self.warnings),
            "skipped": list(self.skipped),
            "notes": list(self.notes),
            "forced": self.forced,
        })
        return out


# --------------------------------------------------------------------------------------
# settings and the entry point


@dataclass(frozen=True)
class FitOptions:
    """The settings of one identification run (the keyword options of :func:`identify_friction`).

    Attributes
    ----------
    method : str
        ``lsq`` (Eq. (3.1) without δ, q̈ by Savitzky–Golay) or ``filtered`` (through f(t)).
    model : str
        ``thesis`` (Eq. (2.22)), ``asymmetric`` (B, Fc, Fs, Fτ per direction) or ``auto``.
    alpha : float
        α of the filter f(t) = α e^{−βt}, 1/s (``filtered``; :func:`identify_friction` sets it
        to β for unit DC gain).
    beta : float
        β of the filter, 1/s (``filtered``).
    sg_window : float
        Savitzky–Golay window, s (polynomial order 3).
    v_min : float
        Lower limit of the stiction dead band, rad/s (link side).
    fm_fraction : float
        Passive compensation F_m as a fraction of the lowest sliding friction per direction,
        in (0, 1].
    fit_inertia : bool
        Fit the reflected inertia M of Eq. (3.1) instead of taking I_m γ from the robot file.
    fix : tuple of str
        Parameters (of ``PARAMS``) held at the robot file's nominal values.

    Raises
    ------
    InvalidParameter
        An unknown ``method``, ``model`` or ``fix`` name, or a number not finite or out of its
        range.
    """

    method: str = "lsq"
    model: str = "thesis"
    alpha: float = 10.0
    beta: float = 10.0
    sg_window: float = 0.021
    v_min: float = 1e-3
    fm_fraction: float = 0.9
    fit_inertia: bool = False
    fix: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InvalidParameter("method", f"expected one of {', '.join(METHODS)}, got {self.method!r}")
        if self.model not in MODELS:
            raise InvalidParameter("model", f"expected one of {', '.join(MODELS)}, got {self.model!r}")
        bad = [k for k in self.fix if k not in PARAMS]
        if bad:
            raise InvalidParameter("fix", f"cannot fix {bad}: parameters are {', '.join(PARAMS)}")
        check_finite("fm_fraction", self.fm_fraction, min=0, max=1, min_open=True)
        check_finite("beta", self.beta, min=BETA_MIN, max=GAIN_MAX)
        check_finite("alpha", self.alpha, min=0, max=GAIN_MAX, min_open=True)
        check_finite("sg_window", self.sg_window, min=0, max=GAIN_MAX, min_open=True)
        check_finite("v_min", self.v_min, min=0, max=GAIN_MAX)

    def settings(self, sample_rate_hz: float) -> dict[str, Any]:
        """The ``settings`` block of the result.

        Parameters
        ----------
        sample_rate_hz : float
            The log's sample rate, Hz, recorded with the settings.

        Returns
        -------
        dict
            JSON-ready settings, with a description of the model.
        """
        return {"alpha": self.alpha, "beta": self.beta, "sg_window": self.sg_window, "sg_polyorder": 3,
                "v_min": self.v_min, "fm_fraction": self.fm_fraction, "fixed_by_user": list(self.fix),
                "sample_rate_hz": sample_rate_hz, "model_choice": self.model,
                "model": "Eq. (2.22), g_l on tau_s/gamma (docs/design.md, Interpretations of the thesis); "
                         "Eq. (3.1) without delta"
                         + ("" if self.model == "thesis" else
                            "; asymmetric: B, Fc, Fs, Ftau per direction (docs/design.md, "
                            "Direction-dependent friction)")}


def identify_friction(
    log: JointLog,
    robot: RobotModel,
    *,
    method: str = "lsq",
    model: str = "thesis",
    joints: Sequence[str | int] | None = None,
    alpha: float | None = None,
    beta: float = 10.0,
    sg_window: float = 0.021,
    v_min: float = 1e-3,
    fm_fraction: float = 0.9,
    fit_inertia: bool = False,
    fix: Sequence[str] = (),
    force: bool = False,
    inputs: Sequence[str] = (),
) -> FrictionFit:
    """Identify the load-dependent friction of Eq. (2.22)–(2.23) per joint from a log.

    Parameters
    ----------
    log : JointLog
        Needs ``tau_cmd`` and ``dq`` or ``q``; ``tau_s`` enables the load term g_l.
    robot : RobotModel
        Gives γ, M = I_m γ (Eq. (3.1)) and the nominal friction used for parameters the data
        cannot determine.
    method : {"lsq", "filtered"}
        ``"lsq"``: Eq. (3.1) without δ, q̈ by Savitzky–Golay; ``"filtered"``: the
        acceleration-free form through f(t) = α e^{−βt} (the filter of Eq. (5.6)–(5.13)).
    model : {"thesis", "asymmetric", "auto"}
        ``"thesis"``: Eq. (2.22); ``"asymmetric"``: B, Fc, Fs, Fτ per direction of motion, g1, g2
        shared; ``"auto"``: both, keeping the one with the lower BIC per joint.
    joints : sequence of str or int, optional
        Names or 1-based numbers; default all joints of the log.
    alpha, beta : float
        Filter f(t) = α e^{−βt}, 1/s; α defaults to β (unit DC gain, so the filtered residual is
        in N·m).
    sg_window : float
        Savitzky–Golay window, s (polynomial order 3).
    v_min : float
        Lower limit of the stiction dead band, rad/s.
    fm_fraction : float
        Passive compensation F_m (Eq. (3.7)) as a fraction of the lowest sliding friction per
        direction, in (0, 1].
    fit_inertia : bool
        Also fit the reflected inertia M of Eq. (3.1) instead of taking M = I_m γ from the robot
        file (for drives the robot file does not describe).
    fix : sequence of str
        Parameters to hold at the robot's nominal values.
    force : bool
        Give the fit even when the model explains less than ``MIN_EXPLAINED`` of a joint's torque
        variance (its warning names what the rest follows), marked ``forced``; else such a fit is refused.
    inputs : sequence of str
        File paths recorded in the result's envelope.

    Returns
    -------
    FrictionFit
        One :class:`JointFrictionFit` per fitted joint (estimates, 95 % intervals, F_m,
        predicted passive torques, excitation warnings).

    Raises
    ------
    InvalidParameter
        For an unknown ``method``, ``model`` or ``fix`` name, ``fm_fraction`` outside (0, 1], α or β ≤ 0.
    MissingSignal
        When ``tau_cmd`` or both ``q`` and ``dq`` are absent (``signals`` names them).
    BadInput
        For fewer than 50 samples, a joint the log or the robot does not have, or drive values
        the robot file leaves as placeholders.
    NotConverged
        When no joint has enough moving samples or the fit fails.

    References
    ----------
    S. Ahmad (2013), Eq. (2.22)–(2.23) (friction model), Eq. (3.1) (joint equation),
    Eq. (3.7) (passive compensation), Eq. (5.6)–(5.13) (the filter f(t)).

    Examples
    --------
    A short constant-speed sweep of one joint, written from the friction model with known
    parameters (plus sensor noise), gives them back:

    >>> from mrrtool.friction.excitation import sweep_plan, synthetic_sweep
    >>> from mrrtool.robot import load_robot
    >>> robot = load_robot("mrr-2link").for_joints(("j1",))
    >>> plan = sweep_plan(robot.joint("j1"), n_speeds=5, run_time=0.5)
    >>> fit = identify_friction(synthetic_sweep(robot, plan, seed=1), robot)
    >>> true, found = robot.joint("j1").friction, fit.joint("j1").friction
    >>> true.B, true.Fc
    (0.12, 0.015)
    >>> round(found.B, 3), round(found.Fc, 4)
    (0.12, 0.015)
    """
    opts = FitOptions(method=method, model=model, alpha=beta if alpha is None else alpha, beta=beta,
                      sg_window=sg_window, v_min=v_min, fm_fraction=fm_fraction,
                      fit_inertia=fit_inertia, fix=tuple(fix))
    src = log.meta.get("source", "log")
    _require_signals(log, src)
    if log.n_samples < 50:
        raise BadInput(f"{src}: {log.n_samples} samples; friction identification needs at least 50")
    names = (list(dict.fromkeys(log.joint_names[log.joint_index(j)] for j in joints)) if joints  # each once
             else list(log.joint_names))
    for n in names:
        if n not in robot.joint_names:
            raise BadInput(f"{src}: joint {n!r} is not in robot {robot.name} (joints "
                           f"{list(robot.joint_names)}); give a robot whose joints match the log")
    robot.for_joints(tuple(names)).require_values("friction identification")
    prep, notes = prepare_log(log, opts.sg_window, src)
    fits, skipped = [], []
    for name in names:
        try:
            fits.append(_fit_joint(prep, log.joint_index(name), name, robot.joint(name), opts, src))
        except NotConverged as err:
            if joints:  # asked for by name: the user wants to know
                raise
            skipped.append(f"{err} (joint skipped)")
    if not fits:
        raise NotConverged(skipped[0] if len(skipped) == 1 else
                           f"{src}: no joint could be fitted; first: {skipped[0]}")
    poor = [f for f in fits if f.excitation["variance_explained"] < MIN_EXPLAINED]
    if poor and not force:
        first = next(w for w in poor[0].warnings if "explains only" in w)
        others = f"; joints {', '.join(f.name for f in poor[1:])} likewise" if len(poor) > 1 else ""
        raise ModelMismatch(first + others)
    return FrictionFit(method=opts.method, model=opts.model, joints=tuple(fits), settings=opts.settings(1.0 / prep.h),
                       notes=tuple(notes), inputs=tuple(str(p) for p in inputs), robot=robot.name,
                       skipped=tuple(skipped), forced=bool(poor))


def _require_signals(log: JointLog, src: str) -> None:
    """MissingSignal naming ``tau_cmd`` and/or ``dq`` when the log lacks them."""
    missing, signals = [], []
    if log.tau_cmd is None:
        missing.append("tau_cmd (motor torque command, or a measured friction or joint torque)")
        signals.append("tau_cmd")
    if log.dq is None and log.q is None:
        missing.append("dq or q (joint velocity or angle)")
        signals.append("dq")
    if missing:
        have = ", ".join(log.signals) or "none"
        topics = log.meta.get("topics_present")
        hint = f"; topics/columns present: {', '.join(topics)}" if topics else ""
        raise MissingSignal(
            f"{src}: identify-friction needs {' and '.join(missing)} but the log has only [{have}]{hint}",
            signals=tuple(signals),
        )





# --------------------------------------------------------------------------------------
# one joint: the phases of the fit


@dataclass(frozen=True)
class _Estimate:
    """The fitted parameters, residual, covariance and intervals."""

    p: dict[str, float]
    r: np.ndarray  # residual of the fitted rows
    cov: np.ndarray  # covariance of the free parameters
    half95: dict[str, float]
    free: list[str]
    converged: bool
    nfev: int


def _fit_joint(prep: PreparedLog, j: int, name: str, joint: Joint, opts: FitOptions,
               src: str) -> JointFrictionFit:
    """The fit of one joint in the model asked for; ``auto`` fits both and keeps the lower BIC."""
    data, notes, late_warnings = select_samples(prep, j, joint, method=opts.method, v_min=opts.v_min,
                                                sg_window=opts.sg_window, where=f"{src}: joint {name}")
    if opts.model != "auto":
        return _fit_model(data, prep.h, name, joint, opts, opts.model, notes, late_warnings)
    fits, failed = [], []
    for model in ("thesis", "asymmetric"):
        try:
            fits.append(_fit_model(data, prep.h, name, joint, opts, model, notes, late_warnings))
        except NotConverged as err:
            failed.append(f"{model} model not fitted: {err}")
    if not fits:
        raise NotConverged(f"{data.where}: neither model could be fitted; {'; '.join(failed)}")
    # both on the effective sample size of the richer model's residual (the closer to white)
    n_eff = fits[-1].criterion["n_eff"]
    fits = [replace(f, criterion={**f.criterion, "n_eff": n_eff,
                                  "bic": information_criterion(f.rms, int(f.criterion["n_params"]), n_eff)})
            for f in fits]
    best = min(fits, key=lambda f: f.criterion["bic"])
    selection: dict[str, Any] = {"chosen": best.model, "criterion": "BIC on the effective sample size"}
    for f in fits:
        selection[f.model] = {**f.criterion, "rms": f.rms}
    note = (f"{data.where}: model selection: "
            + "; ".join(f"{f.model} BIC {f.criterion['bic']:.1f}, rms {f.rms:.3g} N m" for f in fits)
            + f" -> {best.model}" + "".join(f"; {m}" for m in failed))
    return replace(best, selection=selection, notes=(*best.notes, note))


def _fit_model(data: JointData, h: float, name: str, joint: Joint, opts: FitOptions, model: str,
               notes: list[str], late_warnings: list[str]) -> JointFrictionFit:
    """The fit of one joint in one model, phase by phase (excitation, regression, solve, checks, F_m)."""
    asymmetric = model == "asymmetric"
    params = ASYMMETRIC_PARAMS if asymmetric else PARAMS
    exc = check_excitation(data, joint.friction, opts.fix, asymmetric=asymmetric)
    design, yk = _regression(data, h, opts, joint.M, asymmetric)
    nominal = {k: getattr(joint.directions[1 if k.endswith("_neg") else 0], base_name(k)) for k in params}
    p0 = {**nominal, "M": joint.M}
    est = _estimate(design, yk, p0, exc, data, opts.fit_inertia, params)
    directions = _directions(est.p, asymmetric)
    ci95, qs = _check_estimate(est, design, directions, yk, data, exc, opts.fit_inertia, params)
    M = float(est.p["M"])
    rms_eq, binned = _equation_residual(est, data, M, exc.v_abs, asymmetric)
    asym = _asymmetry(est.r, design, data, exc.n_need) if isinstance(design, Design) else (0.0, 0.0)
    brk, fm, without, with_ = _compensation(est.p, directions, asym, qs, exc.v_abs, data.gamma, opts.fm_fraction)
    rms = float(np.sqrt(np.mean(est.r * est.r)))
    n_eff = effective_samples(est.r, len(est.free))
    return JointFrictionFit(
        name=name, gear_ratio=data.gamma, friction=directions[0], nominal=joint.friction, ci95=ci95,
        fixed=tuple(k for k in params if k in exc.fixed or base_name(k) in exc.fixed),
        rms=rms, rms_equation=rms_eq, n_samples=data.n_fit, asymmetry=asym, breakaway=brk, F_m=fm,
        passive_torque_without=without, passive_torque_with=with_,
        warnings=tuple(exc.warnings + late_warnings), excitation=exc.report, binned=binned,
        converged=est.converged, nfev=est.nfev, M=M, M_fitted=bool(opts.fit_inertia), notes=tuple(notes),
        model=model, directions=directions if asymmetric else None,
        nominal_negative=joint.directions[1] if asymmetric else None,
        criterion={"bic": information_criterion(rms, len(est.free), n_eff), "n_eff": n_eff,
                   "n_params": len(est.free), "n": int(est.r.size)},
    )


def _directions(p: dict[str, float], asymmetric: bool) -> tuple[Friction, Friction]:
    """The (positive, negative) Eq. (2.22) parameter sets of a fit (the same set twice for the thesis model)."""
    if not asymmetric:
        fr = Friction(**{k: float(p[k]) for k in PARAMS})
        return fr, fr
    pos, neg = (Friction(**{k: float(v) for k, v in for_direction(p, sfx).items() if k in PARAMS})
                for sfx, _ in DIRECTIONS)
    return pos, neg


def _regression(data: JointData, h: float, opts: FitOptions, M: float,
                asymmetric: bool = False) -> tuple[Design | DirectionalDesign, np.ndarray]:
    """Design and target of the regression of Eq. (3.1) without δ on Eq. (2.22).

    ``lsq``: y = τ − τ_s/γ − M q̈. ``filtered``: both sides through f(t); by parts
    f*(M q̈) = α M q̇ − β f*(M q̇) − α e^{−β(t−t0)} M q̇(t0) per run (Eq. (5.6)–(5.13)), so no q̈
    is formed. With ``fit_inertia`` the inertia term is a column of the design instead.
    """
    keep, start, tau, tau_s, gamma = data.keep, data.start, data.tau, data.tau_s, data.gamma
    s = np.sign(data.dq_s)  # the run direction (smoothed velocity), also for the filtered model
    tl = data.tl
    atl, tl2 = np.abs(tl), tl * tl
    idx = np.flatnonzero(keep)
    filt: SegmentFilter | None
    if opts.method == "filtered":
        # filtered signals are smooth over 1/β: every D-th row carries (nearly) all the information
        idx = idx[:: max(1, min(int(0.05 / (opts.beta * h)), int(round(0.01 / h))))]
        filt = SegmentFilter(start, exp_filter_coefficients(opts.alpha, opts.beta, h))
        dq_raw = data.dq_raw
        K = opts.alpha * dq_raw - opts.beta * filt(dq_raw) - opts.alpha * filt.decay * dq_raw[start]
        y = filt(tau - tau_s / gamma)
    else:
        filt = None
        y = tau - tau_s / gamma
        K = data.ddq
    # K is q̈ (lsq) or f*q̈ by parts (filtered): the inertia term is M K
    if not opts.fit_inertia:
        y = y - M * K
    kind = DirectionalDesign if asymmetric else Design
    design = kind(data.dq_model, s, atl, tl2, idx, filt, K[idx] if opts.fit_inertia else None)
    return design, y[idx]


def _estimate(design: Design | DirectionalDesign, yk: np.ndarray, p0: dict[str, float], exc: Excitation,
              data: JointData, fit_inertia: bool, params: tuple[str, ...]) -> _Estimate:
    """Solve for the free parameters.

    A load factor the data cannot even sign (its 95 % interval contains 0) is held at nominal
    and the fit redone. Adds to ``exc.fixed`` and ``exc.warnings``.
    """
    fixed = exc.fixed
    while True:
        free = [k for k in params if k not in fixed and base_name(k) not in fixed] + (["M"] if fit_inertia else [])
        sol, unpack = solve(design, yk, p0, fixed, free, data.where)
        cov = covariance(sol.jac.T, sol.fun)
        half95 = half_widths(cov, free)
        p = unpack(sol.x)
        weak = [k for k in ("g2", "g1") if k in free
                and not half95[k] < abs(p[k])]  # 95 % interval contains zero: sign unknown
        if not weak:
            break
        k = weak[0]
        exc.warnings.append(
            f"{data.where}: {k} is not determined by these data ({p[k]:.4g} ± {half95[k]:.3g}, the 95 % "
            f"interval contains 0): held at nominal {p0[k]:g} and refitted; "
            f"{_hint(k, data.gamma, exc.qs_nom, exc.load_max * data.gamma, half95[k] / max(abs(p[k]), 1e-12))}")
        fixed.add(k)
    return _Estimate(p=p, r=sol.fun, cov=cov, half95=half95, free=free, converged=bool(sol.success),
                     nfev=int(sol.nfev))


#: a joint model that explains less of the torque variance than this is refused (unless forced)
MIN_EXPLAINED = 0.5
#: a cause is named when it explains at least this share of the residual's variance
CAUSE_R2 = 0.5
#: what the residual of a poor fit may follow: (what it follows, how to proceed)
CAUSES = {
    "gravity": ("sin q and cos q of the joint angle, as the weight of the links does",
                "the link-side torque tau_s holds gravity, which the joint model of Eq. (3.1) does not; subtract "
                "a dynamics model of the arm (gravity and inertia from its URDF) first, or identify a joint whose "
                "axis is vertical"),
    "load": ("the link-side torque tau_s",
             "the torque is dominated by the load on the link (gravity or the arm's dynamics), not by the joint "
             "module; subtract a dynamics model of the arm first, or identify an unloaded joint"),
    "inertia": ("the joint's acceleration",
                "inertia beyond M = I_m gamma moves this joint: fit the inertia (fit_inertia) or subtract the arm's "
                "dynamics"),
}


def unexplained_cause(design: Design | DirectionalDesign, data: JointData, r: np.ndarray) -> tuple[str, float] | None:
    """What a poor fit's residual ``r`` follows, as (key of ``CAUSES``, R²), or None.

    Each candidate is regressed on the fitted rows (``design.rows``: filtered like the target):
    gravity (1, sin q, cos q) when the angle moves, the link-side load (1, τ_s) when there is a torque
    sensor, inertia (1, q̈). The one that explains most of the residual, if at least ``CAUSE_R2``.
    """
    candidates = {"inertia": [design.rows(data.ddq)]}
    if data.has_load:
        candidates["load"] = [design.rows(data.tau_s)]
    if data.q is not None and np.ptp(data.q[data.keep]) > 1e-3:
        candidates["gravity"] = [design.rows(np.sin(data.q)), design.rows(np.cos(data.q))]
    rc = r - r.mean()
    total = float(rc @ rc)
    if not total > 0:
        return None
    scores = {}
    for cause, columns in candidates.items():
        x = np.column_stack([np.ones(len(r)), *columns])
        coef, *_ = np.linalg.lstsq(x, r, rcond=None)
        left = r - x @ coef
        scores[cause] = 1.0 - float(left @ left) / total
    best = max(scores, key=lambda k: scores[k])
    return (best, scores[best]) if scores[best] >= CAUSE_R2 else None


def _check_estimate(est: _Estimate, design: Design | DirectionalDesign, directions: tuple[Friction, Friction],
                    yk: np.ndarray, data: JointData,
                    exc: Excitation, fit_inertia: bool, params: tuple[str, ...],
                    ) -> tuple[dict[str, tuple[float, float] | None], tuple[float, float]]:
    """95 % intervals and the a posteriori checks.

    The checks: wide intervals, variance explained, torque resolution, identified Stribeck
    velocity. Returns the intervals and the Stribeck velocity per direction.
    """
    p, r, half95, where, gamma = est.p, est.r, est.half95, data.where, data.gamma
    warnings, report = exc.warnings, exc.report
    rms = float(np.sqrt(np.mean(r * r)))
    ci95: dict[str, tuple[float, float] | None] = {
        k: ((float(p[k] - half95[k]), float(p[k] + half95[k])) if k in half95 else None)
        for k in (*params, "M")}
    if not fit_inertia:
        del ci95["M"]
    for k in est.free:
        half = half95[k]
        lo, hi = p[k] - half, p[k] + half
        if not np.isfinite(half) or half > 0.5 * max(abs(p[k]), 1e-12):
            warnings.append(
                f"{where}: {k} = {p[k]:.4g} is poorly determined by these data (95 % interval "
                f"[{lo:.4g}, {hi:.4g}]); "
                f"{_hint(base_name(k), gamma, exc.qs_nom, exc.load_max * gamma, half / max(abs(p[k]), 1e-12))}")
    yc = yk - yk.mean()
    explained = 1.0 - dot(r, r) / max(dot(yc, yc), 1e-300)
    report["variance_explained"] = explained
    if explained < MIN_EXPLAINED:
        found = unexplained_cause(design, data, r)
        report["unexplained"] = None if found is None else {"cause": found[0], "r2": found[1]}
        head = (f"{where}: the joint model explains only {100 * max(explained, 0):.0f} % of the torque variance "
                f"(rms {rms:.3g} N m)")
        if found is None and not data.has_load:
            warnings.append(f"{head}: the log has no tau_s, so a load on the link is not modelled; map the joint "
                            "torque sensor (tau_s), or identify on runs without external load")
        elif found is None:
            warnings.append(f"{head}: check gamma = {gamma:g} and M = I_m gamma = {p['M']:.4g} of the robot "
                            "file (or fit the inertia), and that tau_cmd is motor-side N m and dq link-side rad/s")
        else:
            cause, r2 = found
            warnings.append(f"{head}; the rest follows {CAUSES[cause][0]} (R^2 {r2:.2f}): {CAUSES[cause][1]}")
    res = torque_resolution(data.tau)
    report["tau_cmd_resolution"] = res
    level = min(fr.Fc + fr.Fs for fr in directions)
    if res > 0.25 * level:
        need = (f"resolution below {0.05 * level:.2g} N m" if level > res else
                f"finer steps: friction below about {res:.2g} N m does not show in this signal")
        warnings.append(
            f"{where}: tau_cmd is quantised to {res:.3g} N m, comparable to the friction level "
            f"Fc + Fs = {level:.3g} N m: need a torque (or current) signal with {need}")
    qs = _pair(1.0 / math.sqrt(fr.Ftau) if fr.Ftau > 0 else exc.qs_nom for fr in directions)
    per_direction = "Ftau_pos" in params
    report["stribeck_velocity_identified"] = list(qs) if per_direction else qs[0]
    checks = zip(("Ftau_pos", "Ftau_neg"), qs, (1.0, -1.0)) if per_direction else [("Ftau", qs[0], 0.0)]
    for ftau, q_d, d in checks:
        v_d = exc.v_abs if d == 0 else np.abs(data.dq_s[data.keep & (np.sign(data.dq_s) == d)])
        if ftau in est.free and v_d.size and int(np.sum(v_d < q_d)) < exc.n_need:
            warnings.append(f"{where}: identified Stribeck velocity {q_d:.3g} rad/s ({ftau}) lies below almost "
                            f"all samples (slowest run {v_d.min():.3g} rad/s): Fs, Ftau rest on extrapolation")
    return ci95, qs


def _equation_residual(est: _Estimate, data: JointData, M: float, v_abs: np.ndarray,
                       asymmetric: bool) -> tuple[float, BinnedFriction]:
    """RMS of the unfiltered Eq. (3.1) residual and the binned load-normalised friction (Fig. 2.4)."""
    p, keep, dq_s, tl = est.p, data.keep, data.dq_s, data.tl
    s = np.sign(dq_s)
    y_eq = data.tau - data.tau_s / data.gamma - M * data.ddq
    fr_eq = friction_terms(p, dq_s, s, tl, np.abs(tl), tl * tl)[0]
    fr_zero_load = friction_terms(p, dq_s, s, 0.0, 0.0, 0.0)[0]
    r_eq = (y_eq - fr_eq)[keep]
    rms_eq = float(np.sqrt(np.mean(r_eq * r_eq)))
    binned = _binned(dq_s[keep], (y_eq - (fr_eq - fr_zero_load))[keep], est, v_abs.max(), asymmetric)
    return rms_eq, binned


def _asymmetry(r: np.ndarray, design: Design, data: JointData, n_need: int) -> tuple[float, float]:
    """Extra friction magnitude per direction [pos, neg], N·m, from the residual.

    Eq. (2.22) is symmetric: y − Fr ≈ c sign q̇ in direction d, filtered like the design.
    """
    s, keep = np.sign(data.dq_s), data.keep
    asym = []
    for d in (1.0, -1.0):
        ind = ((s == d) & keep).astype(float)
        g = design.rows(d * ind)
        den = dot(g, g)
        asym.append(float(-dot(r, g) / den) if den > 0 and np.sum(ind) >= n_need else 0.0)
    return asym[0], asym[1]


def _compensation(p: dict[str, float], directions: tuple[Friction, Friction], asym: tuple[float, float],
                  qs: tuple[float, float], v_abs: np.ndarray, gamma: float,
                  fm_fraction: float) -> tuple[tuple[float, float], ...]:
    """Breakaway, passive compensation F_m (Eq. (3.7)) and the predicted passive torques.

    The predicted torques are the link-side external torque to move the joint without and with
    F_m, per direction [pos, neg].

    F_m = ``fm_fraction`` × (min over q̇ of that direction's Fr(q̇, 0) + offset): the constant part
    below the breakaway the compensation can cancel without driving the joint by itself.
    """
    vgrid = np.geomspace(1e-9, max(5.0 * max(qs), 2.0 * float(v_abs.max()), 1e-3), 6001)
    fr_min = [float(np.min(friction_terms(p if "B_pos" not in p else for_direction(p, sfx),
                                          vgrid, 1.0, 0.0, 0.0, 0.0)[0])) for sfx, _ in DIRECTIONS]
    brk = _pair(max(0.0, fr.Fc + fr.Fs + c) for fr, c in zip(directions, asym))
    fm = _pair(max(0.0, fm_fraction * (f + c)) for f, c in zip(fr_min, asym))
    without = _pair(gamma * b for b in brk)
    with_ = _pair(gamma * max(0.0, b - f) for b, f in zip(brk, fm))
    return brk, fm, without, with_


def _pair(values: Iterable[float]) -> tuple[float, float]:
    """The (positive, negative) pair of a two-item iterable."""
    pos, neg = values
    return pos, neg

def _hint(k: str, gamma: float, qs: float, load_max: float = 0.0, rel_half: float = np.inf) -> str:
    """What data would pin parameter k down (its interval to about ±25 %)."""
    if k in ("g1", "g2"):
        # the g1 (g2) column grows like the load (its square): interval ∝ 1/L (1/L²)
        power = 1.0 if k == "g1" else 2.0
        if load_max > 0 and np.isfinite(rel_half):
            need = load_max * (rel_half / 0.25) ** (1.0 / power)
            return (f"need loads up to ~{need:.3g} N m link side (now {load_max:.3g}), or about "
                    f"{(rel_half / 0.25) ** 2:.2g}x as much data at the present loads")
        return f"vary the load more widely (link-side tau_s over tens of N m with gamma = {gamma:g})"
    if k in ("Fs", "Ftau"):
        return f"add slow runs around the Stribeck velocity (~{0.2 * qs:.3g}-{2 * qs:.3g} rad/s)"
    if k == "M":
        return "add accelerations (speed changes) of both signs"
    return (f"add constant-speed runs in both directions up to ~{10 * qs:.3g} rad/s "
            f"(10x the Stribeck velocity)")



def _binned(v: np.ndarray, f: np.ndarray, est: _Estimate, vmax: float, asymmetric: bool,
            nbins: int = 60) -> BinnedFriction:
    """Mean and spread of the friction f per velocity bin, the zero-load model curve and its band.

    No bin straddles 0; the 95 % band is 1.96 sqrt(jᵀ Σ j), j the model's gradient in the free
    parameters.
    """
    edges = np.linspace(-vmax * 1.0001, vmax * 1.0001, nbins + 1)
    k = np.clip(np.digitize(v, edges) - 1, 0, nbins - 1)
    cnt = np.bincount(k, minlength=nbins)
    sv = np.bincount(k, v, nbins)
    sf = np.bincount(k, f, nbins)
    sff = np.bincount(k, f * f, nbins)
    ok = cnt >= 5
    c = cnt[ok].astype(float)
    mean = sf[ok] / c
    std = np.sqrt(np.maximum(sff[ok] / c - mean * mean, 0.0))
    mv = np.linspace(-vmax, vmax, 401)
    model = friction_terms(est.p, mv, np.sign(mv), 0.0, 0.0, 0.0)[0]
    zeros = np.zeros_like(mv)
    grid = (DirectionalDesign if asymmetric else Design)(
        mv, np.sign(mv), zeros, zeros, np.arange(mv.size), None, zeros if "M" in est.free else None)
    jac = grid.jacobian(est.p, est.free)
    band = 1.96 * np.sqrt(np.maximum(np.einsum("in,ij,jn->n", jac, est.cov, jac), 0.0))
    pick = np.linspace(0, v.size - 1, min(v.size, 4000)).astype(int)
    return BinnedFriction(velocity=sv[ok] / c, mean=mean, std=std, count=cnt[ok],
                          model_velocity=mv, model=model, band95=band,
                          sample_velocity=v[pick], sample_torque=f[pick])
