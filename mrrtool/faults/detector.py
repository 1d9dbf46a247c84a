"""The per-joint fault-detection pipeline and its result, ``Detection`` (schema ``mrrtool.detection/1``).

For each joint, using ONLY that joint's τ_cmd, τ_s, q̇ (the distributed property of sec. 5.3;
``centralized`` also reads the lower joints' q, q̇ for δ_f, Eq. 5.15):
filters (Eq. 5.6–5.13) → estimator + adaptive law (Eq. 5.21–5.23) → residual evaluation
(Eq. 5.19–5.20, 5.44, Remark 7, CUSUM) → isolation of the first alarm → truth comparison.

Truth comparison (logs from ``mrrtool simulate fault-experiment``): ``truth_fault_s`` = T_f on the
faulty joint; ``delay_ms`` = first alarm at or after T_f minus T_f; ``false_alarms`` = alarm
episodes (rising edges) before T_f on the faulty joint and anywhere on the other joints.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from ..display import Displayed
from ..errors import BadInput, InvalidParameter, MissingSignal
from ..log import JointLog
from ..results import envelope, table
from ..robot import Friction, RobotModel, named_joint
from ..validate import check_finite
from .estimator import EstimatorSettings, JointRegression, adaptive_law, filtered_coupling, front_end, m0_for
from .filters import timing_jitter
from .isolation import Isolation, isolate, span
from .joint_pass import run_pass
from .thresholds import JointCalibration, ThresholdSpec, alarm_episodes, require_calibration, residual_test

SCHEMA = "mrrtool.detection/1"
#: joint-samples above which ``detect`` runs the joints in threads by default (the kernels release
#: the GIL; below, ~0.1 s of work at the slowest method, a pool is not worth starting)
THREADED_SIZE = 100_000


@dataclass(frozen=True, eq=False)
class JointHistory:
    """Per-sample values of one joint (kept when asked: ``detect(history=True)``).

    Attributes
    ----------
    e : (N,) ndarray
        Prediction error e(t), Eq. (5.14), N·m (filtered, motor side).
    stat : (N,) ndarray
        The tested statistic: |e| (N·m), or the unitless CUSUM/GLR statistic
        (``ThresholdSpec.unit``).
    threshold : (N,) ndarray
        The threshold per sample, in the statistic's unit; alarm where stat > threshold.
    regression : JointRegression
        r, Y_f, the raw τ_cmd and the stick flags (τ_f is filtered from it on demand).
    theta : (N, 4) ndarray
        θ̂ = [B, Fc, Fs, Fτ] used at each sample (motor side).
    """

    e: np.ndarray  # (N,) prediction error, N·m (filtered)
    stat: np.ndarray  # (N,) tested statistic (|e|, or the CUSUM/GLR statistic)
    threshold: np.ndarray  # (N,)
    regression: JointRegression  # r, Y_f, ...; τ_f is filtered from it on demand
    theta: np.ndarray  # (N, 4) θ̂ used at each sample


@dataclass(frozen=True, eq=False)
class JointDetection:
    """The detection of one joint: alarms, the first alarm's isolation, summary figures.

    Torques are motor side; the residual and its statistic are filtered by f(t) of Eq. (5.6).

    Attributes
    ----------
    name : str
        Joint name.
    alarm : (N,) bool ndarray
        Alarm per sample (statistic > threshold).
    theta0 : (4,) ndarray
        θ̂(0) = [B, Fc, Fs, Fτ] the estimator started from (N·m·s/rad, N·m, N·m, s²/rad²).
    theta_final : (4,) ndarray
        θ̂ after the last sample, same units.
    first_alarm_s : float or None
        Time of the first alarm, s on the log's time base; None without alarm.
    isolation : Isolation or None
        Which fault explains the residual after the first alarm (``fault_type``,
        ``confidence``, ``onset_s``...); None without alarm or with ``isolate_faults=False``.
    peak_residual : float
        max |e| over the log, N·m.
    peak_stat : float
        Largest value of the statistic, in the unit of ``ThresholdSpec.unit``.
    level : float
        The threshold at the first alarm, or where the statistic came closest to it.
    closest_s : float
        Time where statistic / threshold was largest, s.
    history : JointHistory or None
        Per-sample values, kept with ``detect(history=True)``; else None.
    truth_fault_s : float or None
        T_f of the log's ground truth on the faulty joint, s; None elsewhere or without truth.
    delay_ms : float or None
        First alarm at or after T_f minus T_f, ms (faulty joint only; None if none).
    false_alarms : int or None
        Alarm episodes before T_f on the faulty joint, anywhere on the others; None without
        ground truth.
    is_fault_joint : bool or None
        Whether the ground truth puts the fault on this joint; None without ground truth.
    alarm_any : bool
        Whether the joint alarmed at all (property).
    e, stat, threshold : (N,) ndarray
        ``history``'s e (N·m), statistic and threshold (properties; need the history).
    regression : JointRegression
        ``history``'s regression (property; needs the history).
    tau_f : (N,) ndarray
        τ_f = f * τ_cmd, Eq. (5.6), N·m (property; needs the history).
    tau_hat_f : (N,) ndarray
        τ̂_f = τ_f − e, Eq. (5.14), N·m (property; needs the history).
    """

    name: str
    alarm: np.ndarray  # (N,) bool
    theta0: np.ndarray
    theta_final: np.ndarray
    first_alarm_s: float | None
    isolation: Isolation | None
    peak_residual: float  # max |e|, N·m
    peak_stat: float
    level: float  # the threshold at the first alarm, or where the statistic came closest to it
    closest_s: float  # where statistic / threshold was largest, s
    history: JointHistory | None = None
    truth_fault_s: float | None = None
    delay_ms: float | None = None
    false_alarms: int | None = None
    is_fault_joint: bool | None = None

    def _history(self) -> JointHistory:
        if self.history is None:
            raise InvalidParameter("history", f"joint {self.name}: the per-sample history was not kept; "
                                   "detect with history=True")
        return self.history

    @property
    def e(self) -> np.ndarray:
        """Prediction error e(t), Eq. (5.14), N·m."""
        return self._history().e

    @property
    def stat(self) -> np.ndarray:
        """The tested statistic per sample (``history`` needed)."""
        return self._history().stat

    @property
    def threshold(self) -> np.ndarray:
        """The threshold per sample (``history`` needed)."""
        return self._history().threshold

    @property
    def regression(self) -> JointRegression:
        """r, Y_f and the raw command of the joint (``history`` needed)."""
        return self._history().regression

    @functools.cached_property
    def tau_f(self) -> np.ndarray:
        """The filtered command τ_f = f * τ_cmd, Eq. (5.6), N·m."""
        return self.regression.tau_f

    @property
    def tau_hat_f(self) -> np.ndarray:
        """τ̂_f = τ_f − e, Eq. (5.14)."""
        return self.tau_f - self.e

    @property
    def alarm_any(self) -> bool:
        """Whether the joint alarmed at all."""
        return self.first_alarm_s is not None

    def to_dict(self, t: np.ndarray) -> dict:
        """The joint's entry of ``Detection.to_dict()["joints"]``.

        Parameters
        ----------
        t : ndarray
            The detection's time base (not read: every figure is already in seconds).

        Returns
        -------
        dict
            Alarm, first alarm, isolation, peaks, threshold, alarm episodes and fraction, θ̂ at
            start and end, and the truth comparison when there is one.
        """
        d = {
            "name": self.name,
            "alarm": self.alarm_any,
            "first_alarm_s": self.first_alarm_s,
            "fault_type": self.isolation.fault_type if self.isolation else None,
            "fault_confidence": self.isolation.confidence if self.isolation else None,
            "change_time_s": self.isolation.onset_s if self.isolation else None,
            "isolation": self.isolation.to_dict() if self.isolation else None,
            "peak_residual": self.peak_residual,
            "peak_stat": self.peak_stat,
            "threshold": self.level,
            "closest_s": self.closest_s,
            "alarm_episodes": int(alarm_episodes(self.alarm).size),
            "alarm_fraction": float(np.mean(self.alarm)),
            "theta_hat_initial": dict(zip(("B", "Fc", "Fs", "Ftau"), map(float, self.theta0))),
            "theta_hat_final": dict(zip(("B", "Fc", "Fs", "Ftau"), map(float, self.theta_final))),
        }
        if self.false_alarms is not None:
            d.update(truth_fault_s=self.truth_fault_s, delay_ms=self.delay_ms, false_alarms=self.false_alarms,
                     fault_joint=self.is_fault_joint)
        return d


@dataclass(frozen=True, eq=False, repr=False)
class Detection(Displayed):
    """Result of :func:`detect`: the residual evaluation of every joint (schema ``mrrtool.detection/1``).

    Attributes
    ----------
    t : (N,) ndarray
        The log's sample times, s.
    joints : tuple of JointDetection
        One per joint, in the log's order.
    estimator : EstimatorSettings
        The estimator settings used.
    threshold : ThresholdSpec
        The residual evaluation used.
    inputs : tuple of str
        Input paths recorded in the result.
    truth : dict
        The log's ground truth the joints were compared with: ``fault_type``, ``fault_joint``
        and ``fault_time`` (s); empty without truth.
    notes : tuple of str
        Remarks on the run (timing jitter, a sliding window that fills late).
    any_alarm : bool
        Whether any joint alarmed (property).
    """

    t: np.ndarray
    joints: tuple[JointDetection, ...]
    estimator: EstimatorSettings
    threshold: ThresholdSpec
    inputs: tuple = ()
    truth: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def any_alarm(self) -> bool:
        """Whether any joint alarmed."""
        return any(j.alarm_any for j in self.joints)

    def joint(self, name: str) -> JointDetection:
        """The detection of the joint called ``name``.

        Parameters
        ----------
        name : str
            A joint name.

        Returns
        -------
        JointDetection
            That joint's detection.

        Raises
        ------
        BadInput
            No such joint in the detection.
        """
        return named_joint(self.joints, name, f"no joint {name!r} in the detection")

    def to_dataframe(self):
        """One row per joint (index: name): alarm, first alarm time, fault type, delay, ..."""
        return table(self.to_dict()["joints"])

    def to_dict(self) -> dict:
        """The detection as a JSON-ready document (schema ``mrrtool.detection/1``)."""
        d = envelope(SCHEMA, list(self.inputs))
        d.update(
            estimator=self.estimator.to_dict(),
            threshold=self.threshold.to_dict() | {"label": self.threshold.label, "unit": self.threshold.unit},
            duration_s=float(self.t[-1] - self.t[0]),
            n_samples=int(self.t.size),
            any_alarm=self.any_alarm,
            joints=[j.to_dict(self.t) for j in self.joints],
            notes=list(self.notes),
        )
        if self.truth:
            d["truth"] = self.truth
        return d


def perturbed_theta(nominal: Friction, pct: float, pattern=(1, -1, 1, -1)) -> np.ndarray:
    """θ̂(0) = nominal · (1 + s_j pct/100) with alternating signs s_j (the thesis's "±30 %").

    Parameters
    ----------
    nominal : Friction
        The joint's nominal friction (θ = [B, Fc, Fs, Fτ]).
    pct : float
        Size of the perturbation, %.
    pattern : sequence of 4 float
        The signs s_j.

    Returns
    -------
    (4,) ndarray
        θ̂(0).
    """
    return nominal.theta * (1 + np.asarray(pattern, dtype=float) * pct / 100.0)


def detect(log: JointLog, robot: RobotModel, *, estimator: EstimatorSettings | None = None,
           threshold: ThresholdSpec | None = None, calibration: dict[str, JointCalibration] | None = None,
           theta0: dict[str, np.ndarray] | None = None, theta0_pct: float = 0.0, isolate_faults: bool = True,
           history: bool = False, workers: int | None = None, inputs: tuple = ()) -> Detection:
    """Detect actuator faults in every joint of ``log``, each from its own signals only.

    Per joint, one compiled pass (``joint_pass``): filters and regressor, prediction error and
    adaptive law, residual evaluation; then isolation of the first alarm (``isolation.isolate``)
    and, for simulated logs with ground truth, the detection delay and false alarms (module
    docstring).

    Parameters
    ----------
    log : JointLog
        Needs ``dq``, ``tau_cmd``, ``tau_s`` (and ``q`` for the centralized estimator), at least
        10 samples at a (nearly) uniform step.
    robot : RobotModel
        Gives M = I_m γ, γ, the nominal θ (``Joint.friction``) and τ_max of each joint.
    estimator : EstimatorSettings, optional
        Filter, estimator and adaptive-law settings; default the thesis's (sec. 5.5).
    threshold : ThresholdSpec, optional
        Residual evaluation; default ``glr`` (the CUSUM for steps and the slope GLR for drifts,
        the best in the detector study; the thesis's sliding window of Remark 7 is ``sliding``).
    calibration : dict of str to JointCalibration, optional
        ρc, tc per joint for the ``adaptive`` threshold (and the CUSUM scale), from ``calibrate``.
    theta0 : dict of str to array, optional
        Initial estimates θ̂(0) per joint; default the nominal θ perturbed by ``theta0_pct``.
    theta0_pct : float
        θ̂(0) = nominal · (1 ± theta0_pct/100), signs +, −, +, − (the thesis used 30).
    isolate_faults : bool
        Classify the first alarm of each joint (free-swinging, saturated, ramp or unknown).
    history : bool
        Keep the per-sample e, statistic, threshold, θ̂ and regressor of every joint (for plots,
        ``residual_log`` and analysis); without it a joint keeps its alarm flags and summary only,
        so detection needs little memory beyond the log.
    workers : int, optional
        Threads running the joints in parallel (the compiled pass releases the GIL); default one
        per core for logs of more than ``THREADED_SIZE`` joint-samples, else one.
    inputs : tuple of str
        Input paths recorded in the result.

    Returns
    -------
    Detection
        Residual, statistic, threshold and alarms per joint (``to_dict``: schema
        ``mrrtool.detection/1``).

    Raises
    ------
    MissingSignal
        The log lacks a signal the detector needs.
    BadInput
        Fewer than 10 samples, ground truth with a fault time that is not a number, a log joint
        the robot does not have, or drive values the robot file leaves as placeholders.
    InvalidParameter
        ``adaptive`` threshold without a calibration for a joint (parameter ``calibration``), or
        ``theta0_pct`` outside [0, 100], ``workers`` outside [1, 1024].

    References
    ----------
    Filters Eq. (5.6)–(5.13); prediction error Eq. (5.14), (5.21) (centralized (5.15)); adaptive
    law Eq. (5.22)–(5.23); thresholds Eq. (5.19)–(5.20), (5.44), Remark 7 and Appendix 2
    Eq. (2.9) (thesis ch. 5).

    Examples
    --------
    Two joints at constant speed whose commands are exactly their nominal friction (q̈ = 0);
    from 1.5 s joint 2's actuator stays at its level while the command rises by 0.05 N·m:

    >>> import numpy as np
    >>> from mrrtool import JointLog, load_robot
    >>> from mrrtool.faults import ThresholdSpec, detect
    >>> from mrrtool.friction.model import stribeck
    >>> robot = load_robot("mrr-2link")
    >>> t = np.arange(2001) * 1e-3
    >>> dq = np.tile([0.1, -0.2], (t.size, 1))
    >>> tau_cmd = np.column_stack([stribeck(dq[:, i], 0.0, j.friction, j.gear_ratio)
    ...                            for i, j in enumerate(robot.joints)])
    >>> tau_cmd[t >= 1.5, 1] += 0.05
    >>> log = JointLog(t=t, joint_names=("j1", "j2"), dq=dq, tau_cmd=tau_cmd, tau_s=np.zeros_like(dq))
    >>> det = detect(log, robot, threshold=ThresholdSpec(method="fixed", value=1e-3))
    >>> det.joint("j1").first_alarm_s is None, round(det.joint("j2").first_alarm_s, 3)
    (True, 1.523)
    >>> det.joint("j2").isolation.fault_type, det.joint("j2").isolation.onset_s
    ('saturated', 1.499)
    """
    threshold = threshold or ThresholdSpec()
    return detect_multi(log, robot, (threshold,), estimator=estimator, calibration=calibration, theta0=theta0,
                        theta0_pct=theta0_pct, isolate_faults=isolate_faults, history=history, workers=workers,
                        inputs=inputs)[0]


def detect_multi(log: JointLog, robot: RobotModel, thresholds: Sequence[ThresholdSpec], *,
                 estimator: EstimatorSettings | None = None, calibration: dict[str, JointCalibration] | None = None,
                 theta0: dict[str, np.ndarray] | None = None, theta0_pct: float = 0.0, isolate_faults: bool = True,
                 history: bool = False, workers: int | None = None, inputs: tuple = ()) -> list[Detection]:
    """``detect`` for several residual evaluations of the same log; one Detection each.

    Parameters
    ----------
    log : JointLog
        As in :func:`detect`.
    robot : RobotModel
        As in :func:`detect`.
    thresholds : sequence of ThresholdSpec
        The residual evaluations, all on the same estimator settings.
    estimator, calibration, theta0, theta0_pct, isolate_faults, history, workers, inputs
        As in :func:`detect`.

    Returns
    -------
    list of Detection
        One per entry of ``thresholds``, in that order.

    Raises
    ------
    MissingSignal, BadInput, InvalidParameter
        As :func:`detect`.
    """
    check_finite("theta0_pct", theta0_pct, min=0, max=100)
    estimator = estimator or EstimatorSettings()
    need = ("dq", "tau_cmd", "tau_s") + (("q",) if estimator.estimator == "centralized" else ())
    log.require(*need, what="detect-faults")
    if estimator.estimator == "centralized":
        _require_lower_joints(log, robot)
    if log.n_samples < 10:
        raise BadInput(f"{log.meta.get('source', 'log')}: detect-faults needs at least 10 samples, found {log.n_samples}")
    robot = robot.for_joints(log.joint_names, log.meta.get("source", "log"))
    robot.require_values("fault detection")
    if workers is not None:
        check_finite("workers", workers, min=1, max=1024)
    dt = float(np.median(np.diff(log.t)))
    for spec in thresholds:
        require_calibration(spec, calibration or {}, robot.joint_names)
    notes = []
    jit = timing_jitter(log.t)
    if jit > 0.01:
        notes.append(f"sample times deviate up to {jit:.0%} from the median step {dt * 1e3:.3f} ms; "
                     "filters use the median step")
    delta = None
    if estimator.estimator == "centralized":
        delta = filtered_coupling(robot.joints, cast(np.ndarray, log.q), cast(np.ndarray, log.dq), estimator, dt)
    truth = _truth(log)
    tt = log.t - log.t[0]

    def one_joint(i: int) -> list[JointDetection]:
        jt = robot.joints[i]
        th0 = (np.asarray(theta0[jt.name], dtype=float) if theta0 and jt.name in theta0
               else perturbed_theta(jt.friction, theta0_pct))
        return [_detect_joint(log, tt, dt, i, jt, th0, estimator, spec, (calibration or {}).get(jt.name),
                              np.empty((0, log.n_joints)) if delta is None else delta, isolate_faults, history,
                              truth)
                for spec in thresholds]

    big = log.n_samples * log.n_joints > THREADED_SIZE
    n_workers = workers or (min(log.n_joints, os.cpu_count() or 1) if big else 1)
    if n_workers > 1 and log.n_joints > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(min(n_workers, log.n_joints)) as pool:
            per_joint = list(pool.map(one_joint, range(log.n_joints)))
    else:
        per_joint = [one_joint(i) for i in range(log.n_joints)]
    return [Detection(t=log.t, joints=tuple(dets[s] for dets in per_joint), estimator=estimator, threshold=spec,
                      inputs=tuple(inputs), truth=truth, notes=tuple(notes + _blind_start(spec, log.t)))
            for s, spec in enumerate(thresholds)]


def _require_lower_joints(log: JointLog, robot: RobotModel) -> None:
    """The centralized δ_f of a joint (Eq. 5.15) needs q, q̇ of every joint below it in the robot."""
    order = robot.joint_names
    for name in log.joint_names:
        below = order[:order.index(name)] if name in order else ()
        missing = [b for b in below if b not in log.joint_names]
        if missing:
            raise MissingSignal(f"{log.meta.get('source', 'log')}: the centralized estimator needs q and dq of "
                                f"{', '.join(missing)} (below {name} in robot {robot.name}) for δ_f of Eq. (5.15); "
                                f"the log has joints {list(log.joint_names)}; the distributed estimator needs "
                                "only each joint's own signals", signals=("q", "dq"))


def _detect_joint(log: JointLog, tt: np.ndarray, dt: float, i: int, jt, th0: np.ndarray, estimator: EstimatorSettings,
                  spec: ThresholdSpec, cal: JointCalibration | None, delta: np.ndarray, isolate_faults: bool,
                  history: bool, truth: dict) -> JointDetection:
    """One joint, one residual evaluation: the compiled pass, then isolation of its first alarm."""
    tau_cmd, tau_s = (cast(np.ndarray, x)[:, i] for x in (log.tau_cmd, log.tau_s))
    nominal = jt.friction
    fe = front_end(estimator, jt, nominal, dt)

    def law():  # the rls law's covariance is updated in place: a fresh law for every pass
        return adaptive_law(estimator, nominal.theta, m0_for(nominal, estimator), dt)

    test = residual_test(spec, dt, *estimator.filter_gains, nominal.theta, cal)
    n = log.n_samples
    alarm = np.empty(n, dtype=np.bool_)
    signals = (log.dq, log.tau_cmd, log.tau_s, delta, i)  # whole arrays: one compiled pass (``run_pass``)
    summary, hist = run_pass(fe, law(), test, th0, *signals, tt, alarm, keep=(0, n) if history else None)
    k = summary.first_alarm if summary.first_alarm >= 0 else None
    iso = None
    if k is not None and isolate_faults:
        lo, hi = span(k, n, dt)
        window = hist if history else run_pass(fe, law(), test, th0, *signals, tt, alarm, n=hi, keep=(lo, hi))[1]
        a, b = lo - window.lo, hi - window.lo
        kf = max(0, k - int(round(0.1 / dt))) - window.lo
        Yf = window.Yf[a:b]
        e_frozen = window.r[a:b] - Yf @ window.theta[kf]
        iso = isolate(log.t[lo:hi], e_frozen, tau_cmd[lo:hi], k - lo, jt.torque_limit, *estimator.filter_gains, dt,
                      search=change_search(log.t, k, summary.last_quiet), stuck=window.stuck[a:b], Yf=Yf,
                      brk=window.brk[a:b], load=tau_s[lo:hi] / jt.gear_ratio)
    kept = None
    if history:
        alpha, beta = estimator.filter_gains
        reg = JointRegression(r=hist.r, Yf=hist.Yf, tau_cmd=tau_cmd, stuck=hist.stuck, brk=hist.brk,
                              stick_f=hist.stick_f, alpha=alpha, beta=beta, dt=dt, hold=estimator.hold)
        kept = JointHistory(e=hist.e, stat=hist.stat, threshold=hist.level, regression=reg, theta=hist.theta)
    level = summary.level_at_alarm if k is not None else summary.level_at_closest
    jd = JointDetection(name=jt.name, alarm=alarm, theta0=th0, theta_final=np.array(summary.theta_final),
                        first_alarm_s=None if k is None else float(log.t[k]), isolation=iso,
                        peak_residual=float(summary.peak_residual), peak_stat=float(summary.peak_stat),
                        level=float(level), closest_s=float(log.t[summary.closest]), history=kept)
    return _with_truth(jd, log.t, truth)


def change_search(t: np.ndarray, k: int, last_quiet: int, longest: float = 0.5) -> float:
    """How far before the alarm at ``k`` the isolation looks for the change time, s.

    Three times as long as the statistic has been above a fifth of its threshold
    (``last_quiet``: the last sample before the alarm where it was not, −1 if none; at least
    60 ms, at most ``longest``). A statistic that leaps to its threshold puts the change just
    before the alarm; one that creeps up (a slow drift) began long before.

    Parameters
    ----------
    t : (N,) ndarray
        Sample times, s.
    k : int
        Sample of the alarm.
    last_quiet : int
        Last sample before the alarm with the statistic at most a fifth of its threshold, −1 if
        none.
    longest : float
        Upper bound of the search, s.

    Returns
    -------
    float
        The search length, s.
    """
    rising = float(t[k] - t[last_quiet]) if last_quiet >= 0 else longest
    return min(longest, max(0.06, 3.0 * rising))


def _blind_start(spec: ThresholdSpec, t: np.ndarray) -> list[str]:
    """A note when the sliding window (Remark 7) fills only late in the log.

    Before it has, the threshold is |e| + ε (Eq. 5.44) and no alarm can be raised.
    """
    if spec.method != "sliding":
        return []
    blind, span = spec.window + spec.guard, float(t[-1] - t[0])
    if blind < 0.2 * span:
        return []
    return [f"sliding threshold: no alarm is possible before its {spec.window:g} s window "
            f"(+ {spec.guard:g} s guard) has filled, i.e. before t = {t[0] + blind:.1f} s, "
            f"{min(1.0, blind / span):.0%} of this {span:.1f} s log; use a shorter window or the cusum method"]


def _truth(log: JointLog) -> dict:
    tv = log.truth_values
    if "fault_type" not in tv and "fault_time" not in tv:
        return {}
    ftype = tv.get("fault_type")
    ftype = None if ftype in (None, "", "none") else str(ftype)
    tf = tv.get("fault_time") if ftype else None
    if tf is not None:
        try:
            tf = float(tf)
        except (TypeError, ValueError):
            raise BadInput(f"{log.meta.get('source', 'log')}: truth fault_time must be a number (s), "
                           f"found {tf!r}") from None
    return {"fault_type": ftype, "fault_joint": tv.get("fault_joint") if ftype else None, "fault_time": tf}


def _with_truth(jd: JointDetection, t: np.ndarray, truth: dict) -> JointDetection:
    if not truth or (truth.get("fault_type") is not None and truth.get("fault_time") is None):
        return jd  # no truth, or a fault without its time: nothing to compare against
    import dataclasses

    starts = alarm_episodes(jd.alarm)
    is_fault = truth.get("fault_type") is not None and truth.get("fault_joint") == jd.name
    if is_fault:
        tf = truth["fault_time"]
        false = int(np.sum(t[starts] < tf))
        after = np.flatnonzero(jd.alarm & (t >= tf))
        delay = round(float((t[after[0]] - tf) * 1e3), 6) if after.size else None
        return dataclasses.replace(jd, truth_fault_s=tf, delay_ms=delay, false_alarms=false, is_fault_joint=True)
    return dataclasses.replace(jd, truth_fault_s=None, delay_ms=None, false_alarms=int(starts.size),
                               is_fault_joint=False)


def residual_log(det: Detection, source: JointLog | None = None) -> JointLog:
    """The detection as a JointLog of its per-sample series, to write next to the original data.

    Its ``derived`` series carry, per joint, ``e_<j>``, ``threshold_<j>``, ``stat_<j>``,
    ``alarm_<j>`` (0/1), ``tau_f_<j>`` and ``tau_hat_f_<j>`` (CSV columns ``derived/...``, or a
    ``/mrrtool/derived`` JointState topic in a bag). Non-finite thresholds are written as the
    largest finite one.

    Parameters
    ----------
    det : Detection
        A detection made with ``history=True``.
    source : JointLog, optional
        The detected log, whose ``t0_ns`` the result keeps (default 0).

    Returns
    -------
    JointLog
        The series on the detection's time base, no joint signals.

    Raises
    ------
    InvalidParameter
        The detection kept no per-sample history (parameter ``history``).
    """
    series = {}
    for j in det.joints:
        thr = np.where(np.isfinite(j.threshold), j.threshold, np.nan)
        thr = np.nan_to_num(thr, nan=float(np.nanmax(thr)) if np.isfinite(thr).any() else 0.0)
        series.update({f"e_{j.name}": j.e, f"threshold_{j.name}": thr, f"stat_{j.name}": j.stat,
                       f"alarm_{j.name}": j.alarm.astype(float), f"tau_f_{j.name}": j.tau_f,
                       f"tau_hat_f_{j.name}": j.tau_hat_f})
    meta = {"scenario": "detect-faults residuals", "detection": {"threshold": det.threshold.label,
                                                               "estimator": det.estimator.estimator}}
    return JointLog(t=det.t, joint_names=tuple(j.name for j in det.joints), derived=series, meta=meta,
                    t0_ns=source.t0_ns if source is not None else 0)
