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

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidParameter
from ..jit import njit
from .filters import coefficients
from .settings import DEFAULT_METHOD, METHODS, STATISTICS, ThresholdSpec, parse_threshold  # apart from the kernels
from .steps import (
    METHOD_CODES,
    ResidualTest,
    innovation_sample,
    residual_buffers,
    residual_memory,
    residual_step,
)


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


__all__ = ["DEFAULT_METHOD", "METHODS", "STATISTICS", "JointCalibration", "ThresholdSpec", "alarm_episodes",
           "evaluate", "parse_threshold"]
