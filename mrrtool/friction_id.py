"""Friction identification from joint logs: Eq. (2.22) per joint, two estimators (SPEC §6).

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
    The acceleration-free form of SPEC §3.2: both sides pass through f(t) = α e^{−βt}; by parts
    f*(M q̈) = α M q̇ − β f*(M q̇) − α e^{−β(t−t0)} M q̇(t0), so no q̈ is formed. The nonlinear model
    is filtered inside the residual (f*Fr(q̇, τ_s; θ)). Filtering is the exact discretisation of
    α/(s+β) for a piecewise-linear input (first-order hold), with ``scipy.signal.lfilter``.
    α defaults to β (unit DC gain: the filtered residual is in N·m). Filtered rows are used every
    0.05/(βh) samples (5 at β = 10 s⁻¹, 1 kHz): they are smooth over 1/β, so nothing is lost;
    at most every 10 ms, since the filter restarts with every run (a small β would otherwise
    leave a handful of rows and an exactly-determined, silently wrong fit).

Both fit M = I_m γ from the robot file unless ``fit_inertia`` (then M is one more linear
parameter: for drives the robot file does not describe, e.g. a plain motor log).

Choices where thesis and issue are silent (documented here, visible in the result):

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
- Passive compensation F_m per direction (Eq. (3.7), SPEC §2.1), rule: F_m = ``fm_fraction``
  (default 0.9) × the lowest friction the joint shows while sliding in that direction at zero load,
  min_{q̇} Fr(q̇, 0) + offset. It is the "constant part" below the breakaway that the compensation
  can cancel without ever driving the joint by itself (the Stribeck dip makes Fr non-monotone;
  a margin of 10 % covers parameter error). Predicted link-side external torque to move the joint
  in passive mode: γ·(Fc + Fs + offset) without, γ·(Fc + Fs + offset − F_m) with compensation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.signal import lfilter, savgol_filter

from .errors import BadInput, MissingSignal, NotConverged, UsageError
from .log import JointLog
from .results import envelope
from .robot import FRICTION_KEYS, Friction, RobotModel

SCHEMA = "mrrtool.friction/1"
PARAMS = FRICTION_KEYS  # ("B", "Fc", "Fs", "Ftau", "g1", "g2")
METHODS = ("lsq", "filtered")
UNITS = {"B": "N m s/rad", "Fc": "N m", "Fs": "N m", "Ftau": "s^2/rad^2", "g1": "1/(N m)", "g2": "1/(N m)^2"}
FTAU_GRID = np.logspace(0.0, 4.0, 13)
_LOWER = {"B": 0.0, "Fc": 0.0, "Fs": 0.0, "Ftau": 1e-3, "g1": -np.inf, "g2": -np.inf, "M": 0.0}
UNITS_M = "kg m^2 (I_m gamma, motor-side torque per link acceleration)"


# --------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class BinnedFriction:
    """Observed friction binned by velocity (Fig. 2.4 style), load-normalised to τ_s = 0.

    ``velocity`` is the mean q̇ in each bin (rad/s), ``mean``/``std`` the friction torque
    (N·m, motor side) there, ``count`` the samples; ``model_velocity``/``model`` the fitted
    Eq. (2.22) curve at zero load.
    """

    velocity: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    count: np.ndarray
    model_velocity: np.ndarray
    model: np.ndarray

    def to_dict(self) -> dict:
        return {k: getattr(self, k).tolist() for k in
                ("velocity", "mean", "std", "count", "model_velocity", "model")}


@dataclass(frozen=True)
class JointFrictionFit:
    """Identified friction of one joint (all torques motor side unless named link side)."""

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

    @property
    def reduction(self) -> tuple[float, float]:
        """Predicted fraction of external torque removed by the compensation, per direction."""
        return tuple(
            (1.0 - w / wo) if wo > 0 else 0.0
            for w, wo in zip(self.passive_torque_with, self.passive_torque_without)
        )

    def to_dict(self) -> dict:
        fr = self.friction
        return {
            "name": self.name,
            **{k: getattr(fr, k) for k in PARAMS},
            "ci95": {k: (list(v) if v is not None else None) for k, v in self.ci95.items()},
            "fixed": list(self.fixed),
            "M": self.M,
            "M_fitted": self.M_fitted,
            "nominal": {k: getattr(self.nominal, k) for k in PARAMS},
            "units": {**UNITS, "M": UNITS_M},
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


@dataclass(frozen=True)
class FrictionFit:
    """Result of :func:`identify_friction`: one :class:`JointFrictionFit` per joint."""

    method: str
    joints: tuple[JointFrictionFit, ...]
    settings: dict[str, Any]
    notes: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    robot: str = ""
    skipped: tuple[str, ...] = ()

    @property
    def warnings(self) -> tuple[str, ...]:
        """Every joint's excitation warnings, then the joints that could not be fitted."""
        return tuple(w for j in self.joints for w in j.warnings) + self.skipped

    def joint(self, name: str) -> JointFrictionFit:
        for j in self.joints:
            if j.name == name:
                return j
        raise BadInput(f"friction fit has no joint {name!r}; joints are {[j.name for j in self.joints]}")

    def friction_map(self) -> dict[str, Friction]:
        return {j.name: j.friction for j in self.joints}

    def compensation_map(self) -> dict[str, tuple[float, float]]:
        return {j.name: j.F_m for j in self.joints}

    def to_dict(self) -> dict:
        out = envelope(SCHEMA, list(self.inputs))
        out.update({
            "method": self.method,
            "robot": self.robot,
            "settings": self.settings,
            "joints": [j.to_dict() for j in self.joints],
            "warnings": list(self.warnings),
            "skipped": list(self.skipped),
            "notes": list(self.notes),
        })
        return out


# --------------------------------------------------------------------------------------
# filters


def exp_filter_coefficients(alpha: float, beta: float, h: float) -> tuple[float, float, float]:
    """(a, b0, b1) of y[k+1] = a y[k] + b0 u[k+1] + b1 u[k]: f(t) = α e^{−βt} convolved with a
    piecewise-linear input, exactly (SPEC §3.2)."""
    a = math.exp(-beta * h)
    c = (1.0 - a) / (beta * h)
    return a, alpha / beta * (1.0 - c), alpha / beta * (c - a)


class SegmentFilter:
    """x ↦ f * x restarted (zero state) at each sample's segment start ``start[k]`` (SPEC §3.2).

    One ``lfilter`` over the whole record, then the carried-over state is removed:
    y_seg[k] = y[k] − a^{k−k0} y[k0] (exact for a first-order recursion), so stuck phases
    between runs never leak into a run.
    """

    def __init__(self, start: np.ndarray, coef: tuple[float, float, float]):
        self.start = start
        self.a, self.b0, self.b1 = coef
        self.decay = np.power(self.a, (np.arange(start.size) - start).astype(float))
        # the carried-over state matters only until a^{k−k0} has decayed below rounding
        self._near = np.flatnonzero(self.decay > 1e-17)
        self._near_start = start[self._near]
        self._near_decay = self.decay[self._near]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """x (N,) or (N, K)."""
        if x.ndim == 2:
            return np.column_stack([self(c) for c in np.ascontiguousarray(x.T)])
        y = lfilter([self.b0, self.b1], [1.0, -self.a], x)
        y[self._near] -= self._near_decay * y[self._near_start]
        return y


# --------------------------------------------------------------------------------------
# the model and its Jacobian


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """a·b without BLAS: multithreaded BLAS level-1/2 calls are 5-20x slower than this loop
    on a busy machine (measured on the shared 2-core box), and they gain nothing at p ≤ 7."""
    return float(np.einsum("i,i->", a, b))


def _mv(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A (k, n) times b (n,) without BLAS (see ``_dot``)."""
    return np.einsum("ij,j->i", A, b)


def _model(p: dict, dq, s, tl, atl, tl2):
    """Eq. (2.22) with g_l of Eq. (2.23) on tl = τ_s/γ; returns Fr, e^{−Fτ q̇²}, g_l."""
    e = np.exp(-p["Ftau"] * dq * dq)
    gl = 1.0 + p["g1"] * atl + p["g2"] * tl2
    fr = p["B"] * dq + (p["Fc"] * gl + p["Fs"] * e) * s
    return fr, e, gl


class _Design:
    """The columns Eq. (2.22) is built from, already filtered (``filtered``) and restricted to
    the fitted rows: D = q̇, S = sign q̇, A = |τ_l| sign q̇, T = τ_l² sign q̇ once; E = e sign q̇ and
    Q = q̇² e sign q̇ per value of Fτ (cached). Then

        Fr = B D + Fc (S + g1 A + g2 T) + Fs E
        ∂Fr/∂[B, Fc, Fs, Fτ, g1, g2] = [D, S + g1 A + g2 T, E, −Fs Q, Fc A, Fc T]
    """

    def __init__(self, dq, s, atl, tl2, idx, filt=None, K=None):
        self.dq, self.s, self.idx, self.filt, self.K = dq, s, idx, filt, K
        self.dq2 = dq * dq
        self.D, self.S = self.rows(dq), self.rows(s)
        self.A, self.T = self.rows(atl * s), self.rows(tl2 * s)
        self._es = (None, None)
        self._E = (None, None)
        self._Q = (None, None)

    def rows(self, x):
        """Filter (if filtered) and keep the fitted rows of a full-length (N,) column."""
        return (self.filt(x) if self.filt is not None else x)[self.idx]

    def _es_full(self, ftau):
        if self._es[0] != ftau:
            self._es = (ftau, np.exp(-ftau * self.dq2) * self.s)
        return self._es[1]

    def E_sub(self, ftau: float, step: int):
        """E on every ``step``-th fitted row (unfiltered design only)."""
        rows = self.idx[::step]
        dq = self.dq[rows]
        return np.exp(-ftau * dq * dq) * self.s[rows]

    def E(self, ftau: float):
        if self._E[0] != ftau:
            self._E = (ftau, self.rows(self._es_full(ftau)))
        return self._E[1]

    def Q(self, ftau: float):
        if self._Q[0] != ftau:
            self._Q = (ftau, self.rows(self.dq2 * self._es_full(ftau)))
        return self._Q[1]

    def model(self, p):
        E = self.E(p["Ftau"])
        fr = p["B"] * self.D + p["Fc"] * (self.S + p["g1"] * self.A + p["g2"] * self.T) + p["Fs"] * E
        return fr if self.K is None else fr + p["M"] * self.K

    def jacobian(self, p, names):
        f = p["Ftau"]
        cols = {"B": lambda: self.D, "Fc": lambda: self.S + p["g1"] * self.A + p["g2"] * self.T,
                "Fs": lambda: self.E(f), "Ftau": lambda: -p["Fs"] * self.Q(f),
                "g1": lambda: p["Fc"] * self.A, "g2": lambda: p["Fc"] * self.T, "M": lambda: self.K}
        Jt = np.empty((len(names), self.D.size))  # transposed: contiguous rows, fast JᵀJ
        for i, k in enumerate(names):
            Jt[i] = cols[k]()
        return Jt


# --------------------------------------------------------------------------------------
# the estimator


@dataclass(frozen=True)
class _Prepared:
    t: np.ndarray
    h: float
    dq: np.ndarray  # model input q̇
    dq_raw: np.ndarray
    ddq: np.ndarray  # SG q̈ (lsq, plots)
    tau: np.ndarray
    tau_s: np.ndarray | None
    notes: tuple[str, ...] = field(default=())


def identify_friction(
    log: JointLog,
    robot: RobotModel,
    method: str = "lsq",
    joints: Sequence[str | int] | None = None,
    *,
    alpha: float | None = None,
    beta: float = 10.0,
    sg_window: float = 0.021,
    v_min: float = 1e-3,
    fm_fraction: float = 0.9,
    fit_inertia: bool = False,
    fix: Sequence[str] = (),
    inputs: Sequence[str] = (),
) -> FrictionFit:
    """Identify Eq. (2.22) friction per joint from a log.

    Parameters
    ----------
    log : JointLog with ``tau_cmd`` and ``dq`` or ``q``; ``tau_s`` enables the load term.
    robot : gives γ, M = I_m γ (Eq. (3.1)) and the nominal friction used as fallback for
        parameters the data cannot determine.
    method : ``"lsq"`` (Eq. (3.1) without δ, q̈ by Savitzky–Golay) or ``"filtered"``
        (SPEC §3.2, no q̈).
    joints : names or 1-based numbers; default all joints of the log.
    alpha, beta : filter f(t) = α e^{−βt} (1/s); α defaults to β (unit DC gain, so the filtered
        residual is in N·m).
    sg_window : Savitzky–Golay window, s (polynomial order 3).
    v_min : lower limit of the stiction dead band, rad/s.
    fit_inertia : also fit the reflected inertia M of Eq. (3.1) (a linear term: q̈ for ``lsq``,
        its filtered form for ``filtered``) instead of taking M = I_m γ from the robot file —
        for logs of drives the robot file does not describe.
    fm_fraction : F_m as a fraction of the lowest sliding friction per direction.
    fix : parameters to hold at the robot's nominal values.
    inputs : file paths recorded in the result's envelope.

    Raises
    ------
    MissingSignal (exit 3) when ``tau_cmd`` or both ``q`` and ``dq`` are absent;
    NotConverged (exit 4) when no joint has enough moving samples or the fit fails.
    """
    if method not in METHODS:
        raise UsageError(f"--method {method}: expected one of {', '.join(METHODS)}")
    bad = [k for k in fix if k not in PARAMS]
    if bad:
        raise UsageError(f"cannot fix {bad}: parameters are {', '.join(PARAMS)}")
    if not (0.0 < fm_fraction <= 1.0):
        raise UsageError(f"fm_fraction must be in (0, 1], got {fm_fraction}")
    if beta <= 0 or (alpha is not None and alpha <= 0):
        raise UsageError(f"filter needs alpha, beta > 0, got alpha={alpha}, beta={beta}")
    alpha = beta if alpha is None else alpha
    src = log.meta.get("source", "log")
    _require_signals(log, src)
    if log.n_samples < 50:
        raise BadInput(f"{src}: {log.n_samples} samples; friction identification needs at least 50")
    names = (list(dict.fromkeys(log.joint_names[log.joint_index(j)] for j in joints)) if joints  # each once
             else list(log.joint_names))
    for n in names:
        if n not in robot.joint_names:
            raise BadInput(f"{src}: joint {n!r} is not in robot {robot.name} (joints "
                           f"{list(robot.joint_names)}); pass --robot with a matching file")
    prep, notes = _prepare(log, sg_window, src)
    guard = max(1, int(round(0.5 * sg_window / prep.h)))
    fits, skipped = [], []
    for name in names:
        j = log.joint_index(name)
        try:
            fits.append(_fit_joint(prep, j, name, robot.joint(name), method, alpha, beta, v_min,
                                   fm_fraction, tuple(fix), src, guard, fit_inertia))
        except NotConverged as err:
            if joints:  # asked for by name: the user wants to know
                raise
            skipped.append(f"{err} (joint skipped)")
    if not fits:
        raise NotConverged(skipped[0] if len(skipped) == 1 else
                           f"{src}: no joint could be fitted; first: {skipped[0]}")
    settings = {"alpha": alpha, "beta": beta, "sg_window": sg_window, "sg_polyorder": 3,
                "v_min": v_min, "fm_fraction": fm_fraction, "fixed_by_user": list(fix),
                "sample_rate_hz": 1.0 / prep.h,
                "model": "Eq. (2.22), g_l on tau_s/gamma (SPEC 7.1); Eq. (3.1) without delta"}
    return FrictionFit(method=method, joints=tuple(fits), settings=settings, notes=tuple(notes),
                       inputs=tuple(str(p) for p in inputs), robot=robot.name, skipped=tuple(skipped))


def _require_signals(log: JointLog, src: str) -> None:
    missing = []
    if log.tau_cmd is None:
        missing.append("tau_cmd (motor torque command)")
    if log.dq is None and log.q is None:
        missing.append("dq or q (joint velocity or angle)")
    if missing:
        have = ", ".join(log.signals) or "none"
        topics = log.meta.get("topics_present")
        hint = f"; topics/columns present: {', '.join(topics)}" if topics else ""
        raise MissingSignal(
            f"{src}: identify-friction needs {' and '.join(missing)} but the log has only "
            f"[{have}]{hint}; map them with --topic tau_cmd=NAME --topic dq=NAME"
        )


def _prepare(log: JointLog, sg_window: float, src: str):
    notes = []
    t = log.t
    steps = np.diff(t)
    h = float(np.median(steps))
    signals = {s: getattr(log, s) for s in ("q", "dq", "tau_cmd", "tau_s")}
    if np.max(np.abs(steps - h)) > 0.01 * h:
        tu = t[0] + h * np.arange(int(round((t[-1] - t[0]) / h)) + 1)
        tu = tu[tu <= t[-1] + 1e-12]
        for k, v in signals.items():
            if v is not None:
                signals[k] = np.column_stack([np.interp(tu, t, v[:, j]) for j in range(v.shape[1])])
        notes.append(f"{src}: sample times vary by more than 1 %; resampled to a uniform "
                     f"{1.0 / h:.6g} Hz grid by linear interpolation")
        t = tu
    win = max(5, int(round(sg_window / h)) | 1)
    win = min(win, len(t) if len(t) % 2 else len(t) - 1)
    if signals["dq"] is not None:
        dq_raw = signals["dq"]
        dq = savgol_filter(dq_raw, win, 3, axis=0)
        ddq = savgol_filter(dq_raw, win, 3, deriv=1, delta=h, axis=0)
    else:
        q = signals["q"]
        dq = savgol_filter(q, win, 3, deriv=1, delta=h, axis=0)
        ddq = savgol_filter(q, win, 3, deriv=2, delta=h, axis=0)
        dq_raw = dq
        notes.append(f"{src}: no dq in the log; velocity derived from q by a Savitzky-Golay "
                     f"differentiator ({win} samples)")
    return _Prepared(t=t, h=h, dq=dq, dq_raw=dq_raw, ddq=ddq, tau=signals["tau_cmd"],
                     tau_s=signals["tau_s"]), notes


def _segments(moving: np.ndarray, sign: np.ndarray, min_len: int):
    """Runs of moving samples of one direction: keep mask, each sample's run start, run count.

    Runs shorter than ``min_len`` are dropped; samples not kept point at themselves.
    """
    n = moving.size
    brk = moving.copy()
    brk[1:] &= ~moving[:-1] | (sign[1:] != sign[:-1])
    run_id = np.cumsum(brk) - 1
    starts = np.flatnonzero(brk)
    start_of = np.arange(n)
    keep = moving.copy()
    if starts.size:
        rid = run_id[moving]
        start_of[moving] = starts[rid]
        lengths = np.bincount(rid, minlength=starts.size)
        keep[moving] = lengths[rid] >= min_len
        n_runs = int(np.sum(lengths >= min_len))
    else:
        n_runs = 0
    start_of[~keep] = np.flatnonzero(~keep)
    return keep, start_of.astype(np.int64), n_runs


def _resolution(x: np.ndarray) -> float:
    """Smallest step between distinct values of x (0 when x looks continuous)."""
    u = np.unique(x)
    if u.size < 2:
        return 0.0
    if u.size > 0.2 * x.size:
        return 0.0
    return float(np.min(np.diff(u)))


def _noise_sigma(x: np.ndarray, h: float) -> float:
    """Robust σ of the high-frequency part of x (MAD of second differences / sqrt(6))."""
    d2 = np.diff(x, 2)
    if d2.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def _fit_joint(prep: _Prepared, j: int, name: str, joint, method, alpha, beta, v_min,
               fm_fraction, fix_user, src, guard, fit_inertia=False) -> JointFrictionFit:
    where = f"{src}: joint {name}"
    gamma, M = joint.gear_ratio, joint.M
    nominal = joint.friction
    h = prep.h
    dq_model = (prep.dq_raw if method == "filtered" else prep.dq)[:, j]
    dq_s = prep.dq[:, j]
    tau = prep.tau[:, j]
    has_load = prep.tau_s is not None
    tau_s = prep.tau_s[:, j] if has_load else np.zeros_like(tau)
    tl = tau_s / gamma
    warnings: list[str] = []
    late_warnings: list[str] = []

    sigma_v = _noise_sigma(prep.dq_raw[:, j], h)
    v_db = max(v_min, 4.0 * sigma_v)
    moving = np.abs(dq_s) > v_db
    notes: list[str] = []
    # at the motor torque limit the delivered torque is not the command: leave those samples out
    # (a command far above the limit means the robot file does not describe this drive)
    saturated = np.abs(tau) >= 0.995 * joint.torque_limit
    n_sat = int(np.sum(saturated & moving))
    tau_max = float(np.max(np.abs(tau)))
    if n_sat and tau_max > 1.5 * joint.torque_limit:
        late_warnings.append(
            f"{where}: tau_cmd reaches {tau_max:.3g} N m, far above the robot file's torque limit "
            f"{joint.torque_limit:g} N m: wrong --robot or units? (samples above the limit kept)")
        n_sat = 0
    elif n_sat:
        moving &= ~saturated
        notes.append(f"{where}: {n_sat} moving samples with |tau_cmd| at the torque limit "
                     f"{joint.torque_limit:g} N m left out (delivered torque unknown there)")
    if method == "lsq":
        # the SG window around a stuck sample is contaminated: drop half a window around
        stuck = np.convolve((~moving).astype(float), np.ones(2 * guard + 1), mode="same") > 0
        moving &= ~stuck
    sign = np.sign(dq_s)
    keep, start, n_runs = _segments(moving, sign, min_len=max(10, int(round(0.05 / h))))
    n_fit = int(keep.sum())
    if n_fit < 50:
        raise NotConverged(
            f"{where}: only {n_fit} samples move faster than the dead band {v_db:.3g} rad/s "
            f"(max |dq| = {np.max(np.abs(dq_s)):.3g} rad/s); need runs at constant speeds of "
            "0.01-1 rad/s in both directions"
        )

    # --- excitation checks (a priori) -----------------------------------------------
    fixed = set(fix_user)
    v_abs = np.abs(dq_s[keep])
    n_need = max(50, int(0.005 * n_fit))
    n_pos, n_neg = int(np.sum(dq_s[keep] > 0)), int(np.sum(dq_s[keep] < 0))
    qs_nom = 1.0 / math.sqrt(nominal.Ftau) if nominal.Ftau > 0 else 0.1
    n_low = int(np.sum(v_abs < qs_nom))
    tl_k = np.abs(tl[keep])
    lo_l, hi_l = (np.percentile(tl_k, [5, 95]) if has_load else (0.0, 0.0))
    g1_ref = max(abs(nominal.g1), 1.0)
    excitation = {
        "dead_band": v_db, "velocity_noise": sigma_v, "runs": n_runs,
        "speed_range": [float(v_abs.min()), float(v_abs.max())],
        "samples_positive": n_pos, "samples_negative": n_neg,
        "samples_below_stribeck_velocity": n_low, "stribeck_velocity_reference": qs_nom,
        "load_range_link_side": [float(lo_l * gamma), float(hi_l * gamma)] if has_load else None,
        "saturated_samples": n_sat,
    }
    if min(n_pos, n_neg) < n_need:
        which = "negative" if n_neg < n_need else "positive"
        warnings.append(
            f"{where}: no {which}-direction motion above the dead band ({min(n_pos, n_neg)} samples): "
            f"friction is assumed symmetric and F_m for the {which} direction is extrapolated; "
            f"need runs with dq {'<' if which == 'negative' else '>'} 0")
    if not has_load:
        if not {"g1", "g2"} <= fixed:
            warnings.append(
                f"{where}: the log has no tau_s (torque sensor): g1, g2 are not identifiable and held "
                f"at nominal (load term off, tau_s taken as 0); Fc is the Coulomb level at the log's "
                f"unknown load")
        fixed |= {"g1", "g2"}
    elif g1_ref * (hi_l - lo_l) < 0.1 and not {"g1", "g2"} <= fixed:
        need = 0.1 * gamma / g1_ref
        warnings.append(
            f"{where}: no load variation (|tau_s| spans {lo_l * gamma:.3g}..{hi_l * gamma:.3g} N m link "
            f"side): g1, g2 are not identifiable and held at nominal; need loads varying over "
            f">= {need:.3g} N m link side (several levels from 0 to ~{3 * need:.3g} N m)")
        fixed |= {"g1", "g2"}
    if n_low < n_need and not {"Fs", "Ftau"} <= fixed:
        warnings.append(
            f"{where}: {n_low} samples below the Stribeck velocity {qs_nom:.3g} rad/s (1/sqrt(Ftau) "
            f"nominal; slowest run {v_abs.min():.3g} rad/s): Fs, Ftau are not identifiable and held at "
            f"nominal; need constant-speed runs between ~{max(0.2 * qs_nom, v_db):.3g} and "
            f"{2 * qs_nom:.3g} rad/s")
        fixed |= {"Fs", "Ftau"}
    # (B needs no a priori check: over a narrow speed range the interval check below catches
    # a B confounded with the Stribeck term, and on the thesis trajectory, 0.11 rad/s at most,
    # B is still found to ±2 %.)

    # --- the regression target --------------------------------------------------------
    s = np.sign(dq_s)  # the run direction (smoothed velocity), also for the filtered model
    atl, tl2 = np.abs(tl), tl * tl
    idx = np.flatnonzero(keep)
    if method == "filtered":
        # filtered signals are smooth over 1/β: every D-th row carries (nearly) all the information
        idx = idx[:: max(1, min(int(0.05 / (beta * h)), int(round(0.01 / h))))]
    if method == "lsq":
        filt = None
        y = tau - tau_s / gamma
        K = prep.ddq[:, j]
    else:
        filt = SegmentFilter(start, exp_filter_coefficients(alpha, beta, h))
        dq_raw = prep.dq_raw[:, j]
        # f*(M q̈) = α M q̇ − β f*(M q̇) − α e^{−β(t−t0)} M q̇(t0), SPEC §3.2, per run
        K = alpha * dq_raw - beta * filt(dq_raw) - alpha * filt.decay * dq_raw[start]
        y = filt(tau - tau_s / gamma)
    # K is q̈ (lsq) or f*q̈ by parts (filtered): the inertia term is M K
    if not fit_inertia:
        y = y - M * K
    yk = y[idx]
    design = _Design(dq_model, s, atl, tl2, idx, filt, K[idx] if fit_inertia else None)

    # --- fit; a load factor the data cannot even sign is held at nominal and the fit redone ---
    p0 = {**{k: getattr(nominal, k) for k in PARAMS}, "M": M}
    while True:
        free = [k for k in PARAMS if k not in fixed] + (["M"] if fit_inertia else [])
        sol, unpack = _solve(design, yk, p0, fixed, free, where)
        half95 = _half_widths(sol.jac.T, sol.fun, free)
        p = unpack(sol.x)
        weak = [k for k in ("g2", "g1") if k in free
                and not half95[k] < abs(p[k])]  # 95 % interval contains zero: sign unknown
        if not weak:
            break
        k = weak[0]
        warnings.append(
            f"{where}: {k} is not determined by these data ({p[k]:.4g} ± {half95[k]:.3g}, the 95 % "
            f"interval contains 0): held at nominal {p0[k]:g} and refitted; "
            f"{_hint(k, gamma, qs_nom, hi_l * gamma, half95[k] / max(abs(p[k]), 1e-12))}")
        fixed.add(k)
    r = sol.fun
    rms = float(np.sqrt(np.mean(r * r)))
    ci95 = {k: ((float(p[k] - half95[k]), float(p[k] + half95[k])) if k in half95 else None)
            for k in (*PARAMS, "M")}
    if not fit_inertia:
        del ci95["M"]
    for k in free:
        lo, hi = ci95[k]
        half = half95[k]
        if not np.isfinite(half) or half > 0.5 * max(abs(p[k]), 1e-12):
            warnings.append(
                f"{where}: {k} = {p[k]:.4g} is poorly determined by these data (95 % interval "
                f"[{lo:.4g}, {hi:.4g}]); "
                f"{_hint(k, gamma, qs_nom, hi_l * gamma, half / max(abs(p[k]), 1e-12))}")
    fr_hat = Friction(**{k: float(p[k]) for k in PARAMS})
    yc = yk - yk.mean()
    explained = 1.0 - _dot(r, r) / max(_dot(yc, yc), 1e-300)
    excitation["variance_explained"] = explained
    if explained < 0.5:
        warnings.append(
            f"{where}: the model explains only {100 * max(explained, 0):.0f} % of the torque variance "
            f"(rms {rms:.3g} N m): check gamma = {gamma:g} and M = I_m gamma = {p['M']:.4g} of the robot "
            "file (or --fit-inertia), and that tau_cmd is motor-side N m and dq link-side rad/s")
    res = _resolution(tau)
    excitation["tau_cmd_resolution"] = res
    if res > 0.25 * (fr_hat.Fc + fr_hat.Fs):
        warnings.append(
            f"{where}: tau_cmd is quantised to {res:.3g} N m, comparable to the friction level "
            f"Fc + Fs = {fr_hat.Fc + fr_hat.Fs:.3g} N m: need a torque (or current) signal with "
            f"resolution below {0.05 * max(fr_hat.Fc + fr_hat.Fs, 1e-12):.2g} N m")
    qs = 1.0 / math.sqrt(fr_hat.Ftau) if fr_hat.Ftau > 0 else qs_nom
    excitation["stribeck_velocity_identified"] = qs
    if "Ftau" not in fixed and int(np.sum(v_abs < qs)) < n_need:
        warnings.append(f"{where}: identified Stribeck velocity {qs:.3g} rad/s lies below almost all "
                        f"samples (slowest run {v_abs.min():.3g} rad/s): Fs, Ftau rest on extrapolation")

    # --- raw-equation residual, direction offsets, F_m -----------------------------------
    M = float(p["M"])
    y_eq = tau - tau_s / gamma - M * prep.ddq[:, j]
    fr_eq, _, gl_eq = _model(p, dq_s, np.sign(dq_s), tl, atl, tl2)
    r_eq = (y_eq - fr_eq)[keep]
    rms_eq = float(np.sqrt(np.mean(r_eq * r_eq)))
    asym = []
    for d in (1.0, -1.0):
        # extra friction *magnitude* c in direction d: y − Fr ≈ c sign q̇ there
        ind = ((s == d) & keep).astype(float)
        g = design.rows(d * ind)
        den = _dot(g, g)
        asym.append(float(-_dot(r, g) / den) if den > 0 and np.sum(ind) >= n_need else 0.0)
    asym = tuple(asym)
    vgrid = np.geomspace(1e-9, max(5.0 * qs, 2.0 * float(v_abs.max()), 1e-3), 6001)
    fr_min = float(np.min(_model(p, vgrid, 1.0, 0.0, 0.0, 0.0)[0]))
    brk = tuple(max(0.0, fr_hat.Fc + fr_hat.Fs + c) for c in asym)
    fm = tuple(max(0.0, fm_fraction * (fr_min + c)) for c in asym)
    without = tuple(gamma * b for b in brk)
    with_ = tuple(gamma * max(0.0, b - f) for b, f in zip(brk, fm))

    binned = _binned(dq_s[keep], (y_eq - fr_hat.Fc * (gl_eq - 1.0) * np.sign(dq_s))[keep], p, v_abs.max())
    return JointFrictionFit(
        name=name, gear_ratio=gamma, friction=fr_hat, nominal=nominal, ci95=ci95,
        fixed=tuple(k for k in PARAMS if k in fixed), rms=rms, rms_equation=rms_eq, n_samples=n_fit,
        asymmetry=asym, breakaway=brk, F_m=fm, passive_torque_without=without,
        passive_torque_with=with_, warnings=tuple(warnings + late_warnings), excitation=excitation,
        binned=binned,
        converged=bool(sol.success), nfev=int(sol.nfev), M=M, M_fitted=bool(fit_inertia),
        notes=tuple(notes),
    )


def _solve(design: _Design, yk: np.ndarray, p0: dict, fixed: set, free: list, where: str):
    """Grid start (:func:`_initial`) and Levenberg–Marquardt for the ``free`` parameters."""
    p_start = _initial(p0, fixed, design, yk)

    def unpack(x):
        p = dict(p0)
        p.update(zip(free, x))
        return p

    def fun(x):
        return design.model(unpack(x)) - yk

    def jac(x):
        return design.jacobian(unpack(x), free)

    x0 = np.array([p_start[k] for k in free])
    lb = np.array([_LOWER[k] for k in free])
    x0 = np.maximum(x0, np.where(np.isfinite(lb), lb + 1e-9, x0))
    sol = _levenberg_marquardt(fun, jac, x0, lb)
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise NotConverged(f"{where}: friction fit did not converge ({sol.message}); "
                           "check the excitation or hold parameters at nominal with --fix")
    return sol, unpack


@dataclass(frozen=True)
class _Solution:
    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray  # transposed Jacobian Jᵀ (p, n)
    nfev: int
    success: bool
    message: str


def _levenberg_marquardt(fun, jac, x0, lb, max_iter: int = 200, ftol: float = 1e-12,
                         xtol: float = 1e-10) -> _Solution:
    """Bounded (projected) Levenberg–Marquardt with Marquardt's diagonal scaling; ``jac``
    returns the transposed Jacobian (p, n).

    Works on the p×p normal equations (p ≤ 6), so one step costs one Jacobian evaluation and a
    JᵀJ product; scipy's ``least_squares`` (trust-region, SVD of the N×p Jacobian every step)
    was several times slower on 10-minute 1 kHz logs for the same answer.
    """
    x = np.array(x0, dtype=float)
    r = fun(x)
    cost = _dot(r, r)
    nfev, lam = 1, 1e-3
    if not np.isfinite(cost):
        return _Solution(x, r, jac(x), nfev, False, "non-finite residual at the start")
    J = jac(x)
    for _ in range(max_iter):
        A = J @ J.T
        g = _mv(J, r)
        d = np.maximum(np.diag(A), 1e-300)
        # active set: parameters on their bound whose gradient points outwards stay there
        on_bound = np.isfinite(lb) & (x <= np.where(np.isfinite(lb), lb, 0.0) + 1e-12)
        free = ~(on_bound & (g > 0))
        if not free.any():
            return _Solution(x, r, J, nfev, True, "all parameters on their bounds")
        Af, gf = A[np.ix_(free, free)], g[free]
        improved = False
        while lam < 1e16:
            dx = np.zeros_like(x)
            try:
                dx[free] = np.linalg.solve(Af + lam * np.diag(d[free]), -gf)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = np.maximum(x + dx, lb)
            r_new = fun(x_new)
            nfev += 1
            cost_new = _dot(r_new, r_new)
            if np.isfinite(cost_new) and cost_new <= cost:
                improved = True
                break
            lam *= 10.0
        if not improved:
            return _Solution(x, r, J, nfev, True, "no further decrease (at the minimum)")
        step = np.max(np.abs(x_new - x) / (np.abs(x) + xtol))
        drop = (cost - cost_new) / max(cost, 1e-300)
        x, r, cost = x_new, r_new, cost_new
        J = jac(x)
        lam = max(lam / 10.0, 1e-12)
        if drop < ftol or step < xtol:
            return _Solution(x, r, J, nfev, True, "converged")
    return _Solution(x, r, J, nfev, False, f"no convergence in {max_iter} iterations")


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


def _initial(p0: dict, fixed: set, design: _Design, yk) -> dict:
    """Grid over Fτ; with Fτ fixed the model is linear in [B, Fc, Fc g1, Fc g2, Fs]."""
    grid = [p0["Ftau"]] if "Ftau" in fixed else FTAU_GRID
    base_cols, names = [], []
    y0 = yk.copy()
    if "B" in fixed:
        y0 -= p0["B"] * design.D
    else:
        base_cols.append(design.D)
        names.append("B")
    if {"g1", "g2"} <= fixed:
        gl_s = design.S + p0["g1"] * design.A + p0["g2"] * design.T
        if "Fc" in fixed:
            y0 -= p0["Fc"] * gl_s
        else:
            base_cols.append(gl_s)
            names.append("Fc")
    else:
        base_cols += [design.S, design.A, design.T]
        names += ["Fc", "Fcg1", "Fcg2"]
    if design.K is not None:
        base_cols.append(design.K)
        names.append("M")
    # normal equations: the Gram of the fixed columns once, only the e column per grid point;
    # unfiltered, a subsample of rows is plenty for a starting value
    step = 1 if design.filt is not None else max(1, yk.size // 100_000)
    X0 = np.array(base_cols)[:, ::step] if base_cols else np.zeros((0, yk[::step].size))  # (k, n)
    y0 = y0[::step]
    G0, b0, yy = X0 @ X0.T, _mv(X0, y0), _dot(y0, y0)
    best = None
    cols = names + ([] if "Fs" in fixed else ["Fs"])
    nonneg = np.array([k in ("B", "Fc", "Fs", "M") for k in cols])
    for ftau in grid:
        e_col = design.E(float(ftau)) if step == 1 else design.E_sub(float(ftau), step)
        if "Fs" in fixed:
            y = y0 - p0["Fs"] * e_col
            G, b, c = G0, _mv(X0, y), _dot(y, y)
        else:
            xe = _mv(X0, e_col)
            G = np.block([[G0, xe[:, None]], [xe[None, :], np.array([[_dot(e_col, e_col)]])]])
            b, c = np.append(b0, _dot(e_col, y0)), yy
        if G.shape[0] == 0:
            coef, rss = np.zeros(0), c
        else:
            coef = _bounded_normal_solve(G, b, nonneg)
            rss = c - 2.0 * float(b @ coef) + float(coef @ G @ coef)
        if best is None or rss < best[0]:
            best = (rss, ftau, coef)
    _, ftau, coef = best
    p = dict(p0)
    vals = dict(zip(cols, coef))
    if "Ftau" not in fixed:
        p["Ftau"] = float(ftau)
    for k in ("B", "Fc", "Fs", "M"):
        if k in vals:
            p[k] = max(float(vals[k]), 1e-6)
    if "Fcg1" in vals:
        p["g1"] = float(vals["Fcg1"]) / p["Fc"]
        p["g2"] = float(vals["Fcg2"]) / p["Fc"]
        for k in ("g1", "g2"):
            if k in fixed:
                p[k] = p0[k]
    return p


def _bounded_normal_solve(G: np.ndarray, b: np.ndarray, nonneg: np.ndarray) -> np.ndarray:
    """argmin xᵀGx − 2bᵀx with x_i ≥ 0 where ``nonneg``: the linear least-squares problem given by
    its normal equations, solved as ‖Rx − R⁻ᵀb‖ with G = RᵀR (B, Fc, Fs, M cannot be negative;
    clipping an unconstrained solution gave poor starts on narrow speed ranges)."""
    from scipy.optimize import lsq_linear

    k = G.shape[0]
    scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
    Gs = G / np.outer(scale, scale) + 1e-12 * np.eye(k)
    bs = b / scale
    try:
        R = np.linalg.cholesky(Gs).T
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(G, b, rcond=None)[0]
    z = np.linalg.solve(R.T, bs)
    lb = np.where(nonneg, 0.0, -np.inf)
    sol = lsq_linear(R, z, bounds=(lb, np.full(k, np.inf)), method="bvls")
    return sol.x / scale


def _half_widths(J: np.ndarray, r: np.ndarray, names) -> dict[str, float]:
    """Half-widths of 95 % intervals: the larger of the classical s²(JᵀJ)⁻¹ and the sandwich
    covariance with a batch-means long-run covariance of the score (coloured residuals)."""
    n, k = J.shape
    if k == 0:
        return {}
    A = J.T @ J
    try:
        Ainv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return {nm: np.inf for nm in names}
    dof = max(n - k, 1)
    s2 = _dot(r, r) / dof
    cov_iid = s2 * Ainv
    L = _block_length(r)
    nb = n // L
    if nb >= 2 * k:
        G = (J[: nb * L] * r[: nb * L, None]).reshape(nb, L, k).sum(axis=1)
        omega = G.T @ G * (n / (nb * L)) * (n / dof)
        cov_hac = Ainv @ omega @ Ainv
        var = np.maximum(np.diag(cov_iid), np.diag(cov_hac))
    else:
        var = np.diag(cov_iid) * L
    sd = np.sqrt(np.maximum(var, 0.0))
    return {nm: float(1.96 * sd[i]) for i, nm in enumerate(names)}


def _block_length(r: np.ndarray) -> int:
    """Block length for batch means: 10 × the lag where the residual ACF first drops below 1/e."""
    x = r[: 1 << 17] - r[: 1 << 17].mean()
    n_all, n = r.size, x.size
    m = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(x, m)
    acf = np.fft.irfft(spec * np.conj(spec), m)[: min(n, 5000)]
    if acf[0] <= 0:
        return 1
    acf = acf / acf[0]
    below = np.flatnonzero(acf < math.exp(-1.0))
    lag = int(below[0]) if below.size else acf.size
    return int(min(max(20, 10 * lag), max(n_all // 20, 1)))


def _binned(v: np.ndarray, f: np.ndarray, p: dict, vmax: float, nbins: int = 60) -> BinnedFriction:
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
    model = _model(p, mv, np.sign(mv), 0.0, 0.0, 0.0)[0]
    return BinnedFriction(velocity=sv[ok] / c, mean=mean, std=std, count=cnt[ok],
                          model_velocity=mv, model=model)
