"""Residual evaluation, deciding when e(t) is a fault: Eq. (5.18)–(5.20), (5.44), Remark 7.

Besides those, the bound of Appendix 2 Eq. (2.9), and a CUSUM change detector (sec. 5.4 names
it; the thesis does not build it; see docs/design.md, Departures from the thesis).

Every method returns ``stat`` (the quantity tested) and ``threshold`` series; alarm = stat > threshold.

- ``bound``: stat = |e|, ρ(t) = Σ_j |Y_f,j| max(|θ_lo,j − θ̂_j|, |θ_hi,j − θ̂_j|) + δ̄ + ε, App. 2 Eq. (2.9),
  with θ_lo/hi = nominal · (1 ∓ bound_pct/100) unless given.
- ``adaptive``: Eq. (5.44): ϱ = |e| + ε for t ≤ tc, ρc after (ρc, tc from ``calibrate``).
- ``sliding``: Remark 7: ρ(t) = margin · max |e| over the trailing window [t − G − W, t − G] (+ ε),
  active once a whole window has been seen (before: |e| + ε as in Eq. 5.44). The guard G keeps a
  fault's own onset out of its threshold. Longer W → fewer false alarms.
- ``fixed:VALUE``: ρ = VALUE (N·m, filtered torque).
- ``cusum``: two-sided CUSUM on the normalised *innovation* of e. The filtered residual obeys
  e[k] = a e[k−1] + b u[k] (a = e^{−βh}); w = (e[k] − a e[k−1]) / b recovers the unfiltered
  prediction error u, in which a fault is a *step* of size ζ rather than a slow rise. w is centred
  and scaled by exponentially weighted mean and mean-absolute-deviation (time constant
  ``baseline_s``, delayed by the guard), n = clip((w − μ)/s, ±clip), and
  g⁺ = max(0, g⁺ + n − ν), g⁻ = max(0, g⁻ − n − ν); stat = max(g⁺, g⁻), threshold = h.
  While the joint sticks, and for ``release_s`` after it breaks away, only deviations beyond a
  multiple of the nominal breakaway count and the baseline re-learns fast: at each reversal w steps
  by twice the friction error (see ``steps.cusum_update``).
- ``glr``: the CUSUM above for steps and, on the same normalised innovation n, the GLR test for a
  change in slope (Basseville & Nikiforov 1993, sec. 2.4.3; ``steps.slope_glr``) for drifts: the
  log-likelihood ratio of n_i = b (i − j + 1) after a change time j against n_i = 0, maximised
  over b and over j within the last ``glr_window`` seconds. stat = max(g/h, G/glr_h), threshold 1
  (both unitless). Beyond the thesis: docs/design.md, Fault isolation and drift detection.

The per-sample arithmetic of every method is in ``steps`` (compiled, shared with the streaming
detector); ``residual_test`` turns a ``ThresholdSpec`` into its constants for a given step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidParameter
from ..jit import njit
from ..options import check_fields, option
from ..validate import DAY_S, GAIN_MAX, check_finite
from .filters import coefficients
from .steps import (
    METHOD_CODES,
    ResidualTest,
    innovation_sample,
    residual_buffers,
    residual_memory,
    residual_step,
)

METHODS = ("bound", "adaptive", "sliding", "fixed", "cusum", "glr")
STATISTICS = ("cusum", "glr")  # methods whose statistic and threshold are unitless
DEFAULT_METHOD = "glr"  # the best in the detector study (docs/design.md, Fault isolation and drift detection)


@dataclass(frozen=True)
class ThresholdSpec:
    """Residual-evaluation settings (defaults documented in the module docstring).

    Torques are those of the residual e: motor side, N·m, filtered by f(t) of Eq. (5.6) unless
    named unfiltered. The ``cusum`` settings apply to ``glr`` too, whose step half is the CUSUM.

    Attributes
    ----------
    method : str
        One of ``METHODS``: ``bound``, ``adaptive``, ``sliding``, ``fixed``, ``cusum``, ``glr``.
    value : float or None
        ``fixed``: the constant threshold ρ, N·m (filtered); None for the other methods.
    eps : float
        ε of Eq. (5.44), N·m (filtered): allowance for one-sample discretisation mismatch, added
        to the ``bound``, ``adaptive`` and ``sliding`` levels.
    bound_pct : float
        ``bound``: θ within nominal ± this % (also the share of the filtered stick friction
        added to the level).
    delta_bar : float
        ``bound``: δ̄, allowance for |δ_f| in the distributed case, N·m (filtered).
    window : float
        ``sliding``: W, length of the trailing window, s.
    guard : float
        ``sliding``: G, gap between the window and the present sample, s.
    margin : float
        ``sliding``: factor on the window's maximum of |e|.
    drift : float
        ``cusum``: ν, subtracted per sample, in units of the residual scale.
    h : float
        ``cusum``: decision threshold of max(g⁺, g⁻) (unitless).
    baseline_s : float
        ``cusum``: time constant of the mean/scale tracker of the innovation, s (``glr``: also the
        forgetting of its baseline model).
    min_scale : float
        ``cusum``: floor of the scale of the innovation w, N·m (unfiltered).
    clip : float
        ``cusum``: the normalised innovation is clipped to ±clip (one-sample spikes cannot alarm
        alone).
    warmup : float
        ``cusum``: no decision before this time, s (baseline learning).
    release_s : float
        ``cusum``: while stuck and for this long after breakaway only large deviations count, s.
    release_tau : float
        ``cusum``: baseline time constant during that time, s.
    cusum_guard : float
        ``cusum``: delay of the baseline, s (below ``release_s``).
    stick_allow : float
        ``cusum``: while stuck, torque beyond (1 + this) × the nominal breakaway is a fault.
    glr_h : float
        ``glr``: decision threshold of the slope statistic (unitless).
    glr_window : float
        ``glr``: candidate change times lie within this many seconds before the sample, s.
    glr_stride : float
        ``glr``: spacing of the candidate change times, s.
    glr_warmup : float
        ``glr``: no slope decision before this time, s (the baseline model is learning).
    label : str
        The method as the user writes it, e.g. ``fixed:0.0002`` (property).
    unit : str
        Unit of the statistic and its threshold: ``"N·m"``, or ``""`` for ``cusum`` and ``glr``
        (property).

    Raises
    ------
    InvalidParameter
        An unknown ``method``, ``fixed`` without a positive ``value``, or a setting that is not
        finite or out of its range.
    """

    method: str = DEFAULT_METHOD
    value: float | None = None  # fixed
    eps: float = field(default=5e-5, metadata=option(  # ε of Eq. (5.44): one-sample discretisation mismatch
        min=0, max=GAIN_MAX, unit="N·m", help="ε allowance added to dead zones (N·m, filtered)."))
    bound_pct: float = field(default=50.0, metadata=option(min=0, max=100, unit="%",
                                                            help="bound: θ within nominal ± PCT %."))
    delta_bar: float = 0.0  # bound: |δ_f| allowance in the distributed case
    window: float = field(default=10.0, metadata=option(min=0, max=DAY_S, min_open=True, unit="s",
                                                         help="sliding: window W (s)."))
    guard: float = 0.2  # sliding: G, s (cusum has its own cusum_guard)
    margin: float = field(default=1.5, metadata=option(min=0, max=GAIN_MAX,
                                                        help="sliding: factor on the window maximum."))
    drift: float = field(default=2.0, metadata=option(min=0, max=GAIN_MAX,
                                                       help="cusum: drift ν (residual scales)."))
    h: float = field(default=20.0, metadata=option(min=0, max=GAIN_MAX, min_open=True, flag="cusum-h",
                                                    help="cusum, glr: decision threshold h of the CUSUM (unitless)."))
    baseline_s: float = 2.0  # cusum: time constant of the mean/scale tracker, s
    min_scale: float = 1e-4  # cusum: floor of the scale of w (N·m, unfiltered)
    clip: float = 10.0  # cusum: |n| clipped here (one-sample spikes cannot alarm alone)
    warmup: float = 2.0  # cusum: no decision before this time, s (baseline learning)
    release_s: float = 0.15  # cusum: no decision while stuck and this long after breakaway, s
    release_tau: float = 0.02  # cusum: baseline time constant during that time, s
    cusum_guard: float = 0.05  # cusum: delay of the baseline, s (must be < release_s)
    stick_allow: float = 0.5  # cusum: while stuck, torque beyond (1 + this) × nominal breakaway is a fault
    glr_h: float = field(default=30.0, metadata=option(
        min=0, max=GAIN_MAX, min_open=True,
        help="glr: decision threshold of the slope GLR (a log-likelihood ratio, unitless)."))
    glr_window: float = 1.0  # glr: candidate change times within this many seconds, s
    glr_stride: float = 0.005  # glr: spacing of the candidate change times, s
    glr_warmup: float = 5.0  # glr: no slope decision before this time, s (the baseline model is learning)

    def __post_init__(self):
        if self.method not in METHODS:
            raise InvalidParameter("method", "must be one of bound, adaptive, sliding, fixed:VALUE, cusum, glr; "
                                   f"got {self.method!r}")
        if self.method == "fixed" and (self.value is None or not self.value > 0):  # inf: never alarms
            raise InvalidParameter("value", f"fixed:VALUE needs a positive VALUE (N·m), got {self.value!r}")
        check_fields(self)
        check_finite("glr_window", self.glr_window, min=0, max=60.0, min_open=True)
        check_finite("glr_stride", self.glr_stride, min=0, max=self.glr_window, min_open=True)
        for name in ("delta_bar", "stick_allow"):
            check_finite(name, getattr(self, name), min=0, max=GAIN_MAX)
        for name in ("guard", "warmup", "release_s", "cusum_guard", "glr_warmup"):
            check_finite(name, getattr(self, name), min=0, max=DAY_S)
        for name in ("baseline_s", "release_tau", "min_scale", "clip"):
            check_finite(name, getattr(self, name), min=0, max=DAY_S, min_open=True)

    @property
    def label(self) -> str:
        """The method as the user writes it (``fixed:2e-4``)."""
        return f"fixed:{self.value:g}" if self.method == "fixed" else self.method

    @property
    def unit(self) -> str:
        """Unit of the statistic and its threshold.

        N·m (filtered torque), or "" for the unitless statistics of ``cusum`` and ``glr``.
        """
        return "" if self.method in STATISTICS else "N·m"

    def to_dict(self) -> dict:
        """The settings as JSON-ready values."""
        return dict(self.__dict__)


def parse_threshold(method: str, **overrides) -> ThresholdSpec:
    """``bound|adaptive|sliding|cusum|glr|fixed:VALUE`` → ThresholdSpec (``overrides``: other fields).

    Parameters
    ----------
    method : str
        A method name, or ``fixed:VALUE`` with VALUE the threshold in N·m (filtered).
    **overrides
        Other :class:`ThresholdSpec` fields (``window=5.0``...).

    Returns
    -------
    ThresholdSpec
        The validated settings.

    Raises
    ------
    InvalidParameter
        An unknown method (parameter ``method``), a ``fixed`` VALUE that is not a finite number
        > 0 (parameter ``value``), or an override out of range.
    """
    method = method.strip()
    if method.startswith("fixed"):
        _, _, val = method.partition(":")
        try:
            value = check_finite("value", val, min=0, max=GAIN_MAX, min_open=True)
        except InvalidParameter:
            raise InvalidParameter("value", f"{method}: expected fixed:VALUE with VALUE a finite number > 0 "
                                   f"and <= {GAIN_MAX:g} (N·m), e.g. fixed:2e-4") from None
        return ThresholdSpec(method="fixed", value=value, **overrides)
    return ThresholdSpec(method=method, **overrides)


@dataclass(frozen=True)
class JointCalibration:
    """ρc, tc of Eq. (5.44) for one joint, and the CUSUM scale, measured on a fault-free run.

    Attributes
    ----------
    rho_c : float
        ρc, the dead zone of the ``adaptive`` threshold after ``t_c``, N·m (filtered residual,
        motor side).
    t_c : float
        tc, the convergence time, s from the start of the log.
    scale : float or None
        Robust σ of the CUSUM innovation w after ``t_c``, N·m (unfiltered): a floor of the
        CUSUM's scale; None when too few samples followed ``t_c``.
    """

    rho_c: float
    t_c: float
    scale: float | None = None

    def to_dict(self) -> dict:
        """The calibration as JSON-ready values."""
        return {"rho_c": self.rho_c, "t_c": self.t_c, "scale": self.scale}


def residual_test(spec: ThresholdSpec, dt: float, alpha: float, beta: float, nominal,
                  calibration: JointCalibration | None) -> ResidualTest:
    """The constants of ``steps.residual_step`` for ``spec`` at step ``dt``, for one joint.

    Parameters
    ----------
    spec : ThresholdSpec
        The residual evaluation.
    dt : float
        Sample step, s.
    alpha, beta : float
        Gains of the filter f(t) = α e^{−βt} of Eq. (5.6) (``EstimatorSettings.filter_gains``).
    nominal : array_like
        The joint's nominal θ = [B, Fc, Fs, Fτ], (4,) (``bound``).
    calibration : JointCalibration or None
        The joint's ρc, tc (``adaptive``) and CUSUM scale floor, or None.

    Returns
    -------
    ResidualTest
        The per-step constants (windows and delays in samples).
    """
    window = max(1, int(round(spec.window / dt)))
    window += 1 - window % 2  # odd
    w_b0, w_b1, w_a = coefficients(alpha, beta, dt, "foh")
    frac = spec.bound_pct / 100.0
    lo0, lo1, lo2, lo3 = (float(x) for x in np.asarray(nominal, dtype=np.float64) * (1 - frac))
    hi0, hi1, hi2, hi3 = (float(x) for x in np.asarray(nominal, dtype=np.float64) * (1 + frac))
    cal = calibration
    stride = max(1, int(round(spec.glr_stride / dt)))
    return ResidualTest(
        method=METHOD_CODES[spec.method], value=float(spec.value or 0.0), eps=float(spec.eps),
        theta_lo=(lo0, lo1, lo2, lo3), theta_hi=(hi0, hi1, hi2, hi3), bound_frac=frac, delta_bar=float(spec.delta_bar),
        rho_c=float(cal.rho_c) if cal else np.inf, t_c=float(cal.t_c) if cal else 0.0,
        window=window, guard=max(0, int(round(spec.guard / dt))), margin=float(spec.margin),
        w_a=w_a, w_b=w_b0 + w_b1, lam=min(1.0, dt / spec.baseline_s), lam_fast=min(1.0, dt / spec.release_tau),
        cusum_guard=max(1, int(round(spec.cusum_guard / dt))), hold=int(round(spec.release_s / dt)),
        warmup=int(round(spec.warmup / dt)), drift=float(spec.drift), h=float(spec.h), clip=float(spec.clip),
        stick_allow=float(spec.stick_allow),
        floor=float(max(spec.min_scale, cal.scale) if cal and cal.scale else spec.min_scale),
        glr_h=float(spec.glr_h), glr_stride=stride, glr_slots=max(1, int(round(spec.glr_window / dt)) // stride),
        glr_delay=int(round(spec.glr_window / dt)), glr_lam=max(0.0, 1.0 - dt / spec.baseline_s),
        glr_warmup=int(round(spec.glr_warmup / dt)))


def evaluate(spec: ThresholdSpec, t: np.ndarray, e: np.ndarray, dt: float, Yf=None, theta=None, nominal=None,
             calibration: JointCalibration | None = None, alpha: float = 1.0, beta: float = 10.0,
             joint: str = "", stuck=None, stick_f=None, brk=None) -> tuple[np.ndarray, np.ndarray]:
    """(stat, threshold) series of the residual evaluation ``spec`` on a given residual e of one joint.

    See the module docstring; the detector itself evaluates inside its compiled pass
    (``joint_pass``), with the same step.

    ``Yf`` (N, 4) and ``theta`` (N, 4) are the filtered regressor and θ̂ (``bound``, ``glr``);
    ``stuck`` (bool), ``stick_f`` (filtered breakaway while stuck) and ``brk`` (nominal
    breakaway) as ``estimator.joint_regression`` gives them: ``bound`` adds bound_pct % of
    ``stick_f`` (the hold friction is as uncertain as the parameters), ``cusum`` and ``glr`` do not
    accumulate while the joint sticks. Missing series count as zero (never stuck).

    Parameters
    ----------
    spec : ThresholdSpec
        The residual evaluation.
    t : (N,) ndarray
        Sample times, s.
    e : (N,) ndarray
        The prediction error e(t) of Eq. (5.14), N·m (filtered, motor side).
    dt : float
        Sample step, s.
    Yf, theta : (N, 4) ndarray, optional
        Filtered regressor Y_f and θ̂ per sample.
    nominal : array_like, optional
        Nominal θ (4,) for ``bound``; default zeros.
    calibration : JointCalibration, optional
        ρc, tc of the joint; required for ``adaptive``.
    alpha, beta : float
        Gains of the filter f(t) = α e^{−βt} of Eq. (5.6).
    joint : str
        Joint name, for the error message.
    stuck : (N,) bool ndarray, optional
        Samples where the joint sticks.
    stick_f : (N,) ndarray, optional
        Filtered breakaway friction while stuck, N·m.
    brk : (N,) ndarray, optional
        Nominal breakaway ĝ_l F̂c + F̂s, N·m (unfiltered).

    Returns
    -------
    stat, threshold : (N,) ndarray
        The tested statistic and its threshold; alarm where stat > threshold.

    Raises
    ------
    InvalidParameter
        ``adaptive`` without ``calibration`` (parameter ``calibration``).
    """
    require_calibration(spec, {joint: calibration} if calibration is not None else {}, (joint,))
    e = np.asarray(e, dtype=np.float64)
    n = e.size

    def series(x, shape, dtype=np.float64):
        return np.zeros(shape, dtype=dtype) if x is None else np.asarray(x, dtype=dtype)

    test = residual_test(spec, dt, alpha, beta, np.zeros(4) if nominal is None else nominal, calibration)
    stat = np.empty(n)
    level = np.empty(n)
    _evaluate_loop(test, residual_buffers(test), residual_memory(test), np.asarray(t, dtype=np.float64) - t[0], e,
                   series(Yf, (n, 4)), series(theta, (n, 4)), series(stick_f, n), series(stuck, n, np.bool_),
                   series(brk, n), stat, level)
    return stat, level


@njit(cache=True, nogil=True)
def _evaluate_loop(test, buf, mem, tt, e, Yf, theta, stick_f, stuck, brk, stat, level):
    """``steps.residual_step`` over a whole joint."""
    for k in range(e.shape[0]):
        stat[k], level[k], mem = residual_step(test, buf, mem, k, tt[k], e[k],
                                               (Yf[k, 0], Yf[k, 1], Yf[k, 2], Yf[k, 3]),
                                               (theta[k, 0], theta[k, 1], theta[k, 2], theta[k, 3]), stick_f[k],
                                               stuck[k], brk[k])


def require_calibration(spec: ThresholdSpec, calibration: dict, joints) -> None:
    """The adaptive threshold (Eq. 5.44) needs ρc and tc of every joint it evaluates.

    Parameters
    ----------
    spec : ThresholdSpec
        The residual evaluation; only ``adaptive`` needs a calibration.
    calibration : dict of str to JointCalibration
        The calibration per joint name (``Calibration.joints``).
    joints : iterable of str
        The joints to be evaluated.

    Raises
    ------
    InvalidParameter
        ``adaptive`` and some of ``joints`` have no calibration (parameter ``calibration``).
    """
    missing = [j for j in joints if calibration.get(j) is None]
    if spec.method == "adaptive" and missing:
        raise InvalidParameter("calibration", f"the adaptive threshold needs ρc and tc for joints {missing}: "
                               "calibrate on a fault-free log of this robot first")


def innovation(e: np.ndarray, dt: float, alpha: float, beta: float) -> np.ndarray:
    """w[k] = (e[k] − a e[k−1]) / (b0 + b1): the filter of Eq. (5.6) undone (one-step), N·m; w[0] = 0.

    Parameters
    ----------
    e : (N,) ndarray
        Filtered residual e(t), N·m.
    dt : float
        Sample step, s.
    alpha, beta : float
        Gains of the filter f(t) = α e^{−βt} (first-order-hold discretisation).

    Returns
    -------
    (N,) ndarray
        The innovation w, N·m (unfiltered).
    """
    b0, b1, a = coefficients(alpha, beta, dt, "foh")
    w = np.empty(e.size)
    _innovation_loop(np.asarray(e, dtype=np.float64), a, b0 + b1, w)
    return w


@njit(cache=True, nogil=True)
def _innovation_loop(e, w_a, w_b, w):
    w[0] = 0.0
    for k in range(1, e.shape[0]):
        w[k] = innovation_sample(e[k], e[k - 1], w_a, w_b)


def alarm_episodes(alarm: np.ndarray) -> np.ndarray:
    """Indices where an alarm episode starts (rising edges).

    Parameters
    ----------
    alarm : (N,) bool ndarray
        Alarm flag per sample.

    Returns
    -------
    ndarray of int
        The samples where the flag turns on (sample 0 when the log starts in alarm).
    """
    a = alarm.astype(np.int8)
    starts = np.flatnonzero(np.diff(a, prepend=0) == 1)
    return starts


__all__ = ["METHODS", "JointCalibration", "ThresholdSpec", "alarm_episodes", "evaluate", "parse_threshold"]
