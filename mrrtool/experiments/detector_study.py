"""The randomised detector study behind ``mrrtool evaluate-detector``.

Each run ``i`` (seed ``seed + i``) simulates the thesis's fault experiment (``mrrtool.sim.scenarios.
fault_experiment``) with, drawn at random: the sensor seed; the torque-sensor noise level
(× U(0.5, 2) of the robot's ``sensors.torque_noise``); parameter drift (the plant's B, Fc, Fs, Fτ
each × U(1 − drift, 1 + drift), the detector keeps the robot's nominal θ as θ̂(0) — the thesis's
"±30 %"); the fault type (none, free-swinging, ramp, saturated, equally likely), joint and time
T_f ~ U(10, 25) s; the fault size (ramp ϑ log-uniform in [0.005, 1] N·m/s, saturation level
τ_max ~ U(0.03, 0.3) N·m, so the step ζ at T_f ranges from a few mN·m up). Runs end 1 s after
T_f (30 s without fault).

Every residual-evaluation method sees the same runs and the same estimator pass; further
estimators (e.g. the generalized-momentum observer) run on the same runs, their results keyed
``ESTIMATOR/METHOD``. Per method:
detection rate (alarm on the faulty joint within 1 s of T_f), delay median and 95th percentile per
fault type, false alarms per hour of fault-free data (alarm episodes on any joint before T_f, or in
the whole fault-free run, divided by that time — robot hours, all joints watched at once), the
smallest ramp rate above which every ramp was detected, and the same for the step size
|τ_act − τ_cmd| at T_f of saturation faults; the isolation accuracy per fault type (the share of
detected runs named correctly); and the delay against the size of the fault's effect at T_f
(|τ_cmd| free-swinging, ϑ ramp, |τ_act − τ_cmd| saturated), in three groups of equal count.
``adaptive`` uses ρc, tc calibrated per run on a separate 30 s fault-free run of the same drifted
robot (another sensor seed) — as a user would
calibrate their own robot once.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ..errors import InvalidParameter
from ..faults.settings import EstimatorSettings, ThresholdSpec, parse_threshold
from ..log import JointLog
from ..options import check_options
from ..results import envelope
from ..robot import Friction, RobotModel, load_robot
from .detector_study_options import DEFAULT_METHODS, OPTIONS

SCHEMA = "mrrtool.detector-evaluation/1"
FAULTS = (None, "free-swinging", "ramp", "saturated")


@dataclass(frozen=True)
class RunSpec:
    index: int
    seed: int
    fault: str | None
    joint: str
    fault_time: float
    ramp_rate: float
    torque_max: float
    noise_scale: float
    drift: tuple[float, ...]  # per joint × 4 multipliers, flattened
    duration: float


def draw_runs(n: int, seed: int, robot: RobotModel, drift: float = 0.3, duration: float = 30.0) -> list[RunSpec]:
    """The random draws of runs 0 … n − 1 (module docstring)."""
    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n):
        fault = FAULTS[int(rng.integers(0, len(FAULTS)))]
        joint = robot.joint_names[int(rng.integers(0, robot.n_joints))]
        tf = float(rng.uniform(10.0, min(25.0, duration - 1.5)))
        runs.append(RunSpec(
            index=i, seed=seed + i, fault=fault, joint=joint, fault_time=tf,
            ramp_rate=float(10 ** rng.uniform(math.log10(0.005), 0.0)),
            torque_max=float(rng.uniform(0.03, 0.3)),
            noise_scale=float(rng.uniform(0.5, 2.0)),
            drift=tuple(float(x) for x in rng.uniform(1 - drift, 1 + drift, size=4 * robot.n_joints)),
            duration=(tf + 1.0) if fault else duration,
        ))
    return runs


def _plant(robot: RobotModel, run: RunSpec) -> RobotModel:
    """The simulated robot of a run: friction drifted, torque-sensor noise scaled."""
    fr = {}
    for k, j in enumerate(robot.joints):
        m = run.drift[4 * k: 4 * k + 4]
        f = j.friction
        fr[j.name] = Friction(B=f.B * m[0], Fc=f.Fc * m[1], Fs=f.Fs * m[2], Ftau=f.Ftau * m[3], g1=f.g1, g2=f.g2)
    sensors = dataclasses.replace(robot.sensors, torque_noise=robot.sensors.torque_noise * run.noise_scale)
    return dataclasses.replace(robot.with_friction(fr), sensors=sensors)


def simulate_run(robot: RobotModel, run: RunSpec) -> JointLog:
    """The fault experiment of one run: the drifted, noisier plant, the detector's nominal ``robot``."""
    from ..sim.scenarios import fault_experiment  # the compiled kernels: only where a run is simulated

    return fault_experiment(robot=_plant(robot, run), fault=run.fault, fault_joint=run.joint,
                            fault_time=run.fault_time, ramp_rate=run.ramp_rate, torque_max=run.torque_max,
                            noise="realistic", seed=run.seed, duration=run.duration, nominal=robot)


def method_label(estimator: EstimatorSettings, spec: ThresholdSpec) -> str:
    """``cusum`` for the thesis's distributed estimator, ``momentum/cusum`` for another."""
    return spec.label if estimator.estimator == "distributed" else f"{estimator.estimator}/{spec.label}"


def _effect(log: JointLog, robot: RobotModel, run: RunSpec) -> float | None:
    """The size of the fault's effect at T_f: |τ_cmd(T_f)| (free-swinging), ϑ (ramp), |τ_act − τ_cmd| (saturated)."""
    if run.fault is None:
        return None
    if run.fault == "ramp":
        return run.ramp_rate
    k = int(np.searchsorted(log.t, run.fault_time))
    tau_cmd = cast(np.ndarray, log.tau_cmd)[k, robot.joint_names.index(run.joint)]  # the simulator records every signal
    if run.fault == "free-swinging":
        return float(abs(tau_cmd))
    return float(abs(log.truth_series[f"tau_act_{run.joint}"][k] - tau_cmd))


def _one(args) -> dict:
    """Simulate, (calibrate,) detect and score one run for every estimator and method."""
    from ..faults.calibrate import calibrate
    from ..faults.detector import detect_multi
    from ..sim.scenarios import fault_experiment

    robot, run, specs, estimators, calibrate_adaptive = args
    log = simulate_run(robot, run)
    t = log.t
    tf = run.fault_time if run.fault else None
    free_time = (tf if tf is not None else float(t[-1])) - float(t[0])
    effect = _effect(log, robot, run)
    methods: dict[str, dict] = {}
    # ρc, tc measured on a separate fault-free run of the same (drifted) robot
    cal_log = fault_experiment(robot=_plant(robot, run), fault=None, noise="realistic", seed=run.seed + 1_000_003,
                               duration=30.0, nominal=robot) if calibrate_adaptive else None
    for estimator in estimators:
        calibration = None if cal_log is None else calibrate(cal_log, robot, estimator=estimator).joints
        dets = detect_multi(log, robot, specs, estimator=estimator, calibration=calibration, isolate_faults=True)
        methods.update(_score(dets, run, t, tf))
    return {"run": dataclasses.asdict(run), "fault_free_s": free_time, "effect": effect,
            "step": effect if run.fault == "saturated" else None, "methods": methods}


def _score(dets, run: RunSpec, t: np.ndarray, tf: float | None) -> dict[str, dict]:
    """False alarms, delay and isolation of each detection of one run."""
    from ..faults.thresholds import alarm_episodes

    methods: dict[str, dict] = {}
    for det in dets:
        spec = det.threshold
        fa = 0
        delay = None
        iso = conf = None
        for j in det.joints:
            starts = alarm_episodes(j.alarm)
            if tf is None:
                fa += int(starts.size)
            else:
                fa += int(np.sum(t[starts] < tf))
            if tf is not None and j.name == run.joint:
                after = np.flatnonzero(j.alarm & (t >= tf) & (t <= tf + 1.0))
                if after.size:
                    delay = round(float((t[after[0]] - tf) * 1e3), 6)
                    iso = j.isolation.fault_type if j.isolation else None
                    conf = j.isolation.confidence if j.isolation else None
        methods[method_label(det.estimator, spec)] = {"false_alarms": fa, "delay_ms": delay, "isolated_as": iso,
                                                      "confidence": conf}
    return methods


@dataclass(frozen=True)
class Evaluation:
    """Result of :func:`evaluate_detector`: every run's outcome and the per-method summary.

    Attributes
    ----------
    runs : tuple of dict
        Per run: ``run`` (its draws: seed, fault type, joint, ``fault_time`` s, ``ramp_rate``
        N·m/s, ``torque_max`` N·m, noise scale, drift multipliers, ``duration`` s),
        ``fault_free_s`` (s of fault-free data), ``effect`` (the fault's size at T_f: N·m, or
        N·m/s for a ramp; None without fault), ``step`` (the saturation step, N·m) and
        ``methods``: per method label ``false_alarms``, ``delay_ms``, ``isolated_as``,
        ``confidence``.
    methods : tuple of str
        The method labels, ``METHOD`` for the distributed estimator and ``ESTIMATOR/METHOD`` for
        the others (``method_label``).
    estimator : EstimatorSettings
        The main estimator's settings.
    summary : dict
        Per method label: ``fault_free_hours``, ``false_alarms`` and ``false_alarms_per_hour``,
        ``detection_rate``, ``per_fault`` (runs, detection rate, delay median and 95th
        percentile in ms, isolation accuracy), ``delay_by_effect``,
        ``smallest_detectable_ramp_rate`` (N·m/s) and ``smallest_detectable_step`` (N·m).
    settings : dict
        ``runs``, ``seed``, ``drift``, ``duration`` (s), the further ``estimators`` and how
        ``adaptive`` was calibrated.
    """

    runs: tuple[dict, ...]
    methods: tuple[str, ...]
    estimator: EstimatorSettings
    summary: dict
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Schema ``mrrtool.detector-evaluation/1``."""
        d = envelope(SCHEMA, [])
        d.update(settings=self.settings, estimator=self.estimator.to_dict(), methods=self.summary,
                 runs=list(self.runs))
        return d


def _smallest_detectable(sizes_detected: list[tuple[float, bool]]) -> float | None:
    """Smallest size s such that every run with size ≥ s was detected (None if the largest was missed)."""
    if not sizes_detected:
        return None
    pts = sorted(sizes_detected)
    ok = None
    for size, det in reversed(pts):
        if not det:
            break
        ok = size
    return ok


EFFECT_BINS = 3


def _delay_by_effect(results: list[dict], label: str, fault: str) -> list[dict]:
    """The runs of one fault type in ``EFFECT_BINS`` groups of equal count by the size of the
    fault's effect at T_f (``_effect``), smallest first: size range, detection rate, delay median."""
    rs = sorted((r for r in results if r["run"]["fault"] == fault and r.get("effect") is not None),
                key=lambda r: r["effect"])
    rows = []
    for group in np.array_split(np.arange(len(rs)), min(EFFECT_BINS, len(rs))) if rs else []:
        sel = [rs[i] for i in group]
        got = [r["methods"][label]["delay_ms"] for r in sel if r["methods"][label]["delay_ms"] is not None]
        rows.append({"effect_min": sel[0]["effect"], "effect_max": sel[-1]["effect"], "runs": len(sel),
                     "detection_rate": len(got) / len(sel),
                     "delay_median_ms": float(np.median(got)) if got else None})
    return rows


def summarise(results: list[dict], labels: tuple[str, ...]) -> dict:
    """Per method: false alarms per hour, detection rates, delays and smallest detected faults."""
    hours = sum(r["fault_free_s"] for r in results) / 3600.0
    summary = {}
    for lab in labels:
        m = {"fault_free_hours": hours}
        fa = sum(r["methods"][lab]["false_alarms"] for r in results)
        m["false_alarms"] = fa
        m["false_alarms_per_hour"] = fa / hours if hours > 0 else None
        per = {}
        all_det = []
        for fault in FAULTS[1:]:
            rs = [r for r in results if r["run"]["fault"] == fault]
            delays = [r["methods"][lab]["delay_ms"] for r in rs]
            got = [d for d in delays if d is not None]
            iso_ok = [r["methods"][lab]["isolated_as"] == fault for r in rs if r["methods"][lab]["delay_ms"] is not None]
            per[fault] = {
                "runs": len(rs),
                "detection_rate": (len(got) / len(rs)) if rs else None,
                "delay_median_ms": float(np.median(got)) if got else None,
                "delay_p95_ms": float(np.percentile(got, 95)) if got else None,
                "isolation_accuracy": (float(np.mean(iso_ok)) if iso_ok else None),
            }
            all_det += [d is not None for d in delays]
        m["per_fault"] = per
        m["detection_rate"] = float(np.mean(all_det)) if all_det else None
        ramps = [(r["run"]["ramp_rate"], r["methods"][lab]["delay_ms"] is not None) for r in results
                 if r["run"]["fault"] == "ramp"]
        steps = [(r["step"], r["methods"][lab]["delay_ms"] is not None) for r in results
                 if r["run"]["fault"] == "saturated"]
        m["delay_by_effect"] = {f: _delay_by_effect(results, lab, f) for f in FAULTS[1:]}
        m["smallest_detectable_ramp_rate"] = _smallest_detectable(ramps)
        m["smallest_detectable_step"] = _smallest_detectable(steps)
        summary[lab] = m
    return summary


def evaluate_detector(n_runs: int, *, seed: int = 1, methods: Sequence[str | ThresholdSpec] = DEFAULT_METHODS,
                      robot: RobotModel | None = None, estimator: EstimatorSettings | None = None,
                      estimators: Sequence[EstimatorSettings] = (), drift: float = 0.3,
                      duration: float = 30.0, jobs: int = 1,
                      progress: Callable[[int, int], None] | None = None) -> Evaluation:
    """Run the randomised detector study (module docstring) and summarise it per method.

    Parameters
    ----------
    n_runs : int
        Number of simulated runs; run i uses seed ``seed + i``.
    seed : int
        Seed of the draws and of run 0.
    methods : sequence of str or ThresholdSpec
        Residual evaluations to compare (``bound``, ``adaptive``, ``sliding``, ``cusum``, ``glr``,
        ``fixed:VALUE``); all see the same runs and the same estimation pass.
    robot : RobotModel, optional
        The nominal robot (default ``mrr-2link``); each run's plant drifts from it.
    estimator : EstimatorSettings, optional
        Detector settings (default the thesis's).
    estimators : sequence of EstimatorSettings
        Further estimators (e.g. ``momentum``) run on the same runs with every method; their
        results are labelled ``ESTIMATOR/METHOD`` (``method_label``).
    drift : float
        Plant parameters × U(1 − drift, 1 + drift), 0 ≤ drift < 1.
    duration : float
        Length of a fault-free run, s (faulty runs end 1 s after T_f).
    jobs : int
        Worker processes (fork).
    progress : callable, optional
        ``progress(done, total)`` after each run.

    Returns
    -------
    Evaluation
        Every run's outcome and the per-method summary (``to_dict``: schema
        ``mrrtool.detector-evaluation/1``).

    Raises
    ------
    InvalidParameter
        A method that ``parse_threshold`` does not know (parameter ``method`` or ``value``), or
        ``drift`` outside [0, 1).

    References
    ----------
    The thesis's fault experiment, sec. 5.5 and Table 5.2; thresholds Eq. (5.19)–(5.20),
    (5.44), Remark 7.

    Examples
    --------
    >>> from mrrtool.experiments.detector_study import evaluate_detector
    >>> ev = evaluate_detector(2, seed=3, methods=("cusum",), duration=12.0)
    >>> [(r["run"]["fault"], round(r["methods"]["cusum"]["delay_ms"], 1)) for r in ev.runs]
    [('saturated', 3.6), ('ramp', 21.1)]
    >>> ev.summary["cusum"]["false_alarms"], ev.summary["cusum"]["detection_rate"]
    (0, 1.0)
    """
    if not 0 <= drift < 1:  # also rejects nan; drift >= 1 would give the plant negative friction
        raise InvalidParameter("drift", f"expected 0 <= drift < 1 (plant θ × U(1 ± drift)), got {drift:g}")
    robot = robot or load_robot("mrr-2link")
    estimator = estimator or EstimatorSettings()
    specs = tuple(parse_threshold(m) if isinstance(m, str) else m for m in methods)
    adaptive = any(s.method == "adaptive" for s in specs)
    runs = draw_runs(n_runs, seed, robot, drift, duration)
    all_estimators = (estimator, *estimators)
    tasks = [(robot, r, specs, all_estimators, adaptive) for r in runs]
    results = []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork")) as ex:
            for res in ex.map(_one, tasks, chunksize=1):
                results.append(res)
                if progress:
                    progress(len(results), n_runs)
    else:
        for task in tasks:
            results.append(_one(task))
            if progress:
                progress(len(results), n_runs)
    labels = tuple(method_label(est, s) for est in all_estimators for s in specs)
    return Evaluation(runs=tuple(results), methods=labels, estimator=estimator, summary=summarise(results, labels),
                      settings={"runs": n_runs, "seed": seed, "drift": drift, "duration": duration,
                                "estimators": [e.to_dict() for e in estimators],
                                "adaptive_calibration": "per run, on a separate 30 s fault-free run of the same robot"})


def run_detector_study(robot: RobotModel | None = None, *, progress: Callable[[int, int], None] | None = None,
                       **options: Any) -> Evaluation:
    """``evaluate_detector`` with ``OPTIONS`` values (checked; unset ones their defaults): every
    estimator with the ``adaptation`` and ``observer_gain`` given, ``methods`` (default
    ``DEFAULT_METHODS``) on ``runs`` runs of ``robot`` (default ``mrr-2link``).

    Raises
    ------
    InvalidParameter
        Naming the keyword: an unknown option or a value out of its range.
    """
    values = check_options(OPTIONS, options)
    settings = [EstimatorSettings(estimator=name, adaptation=values["adaptation"], observer_gain=values["observer_gain"])
                for name in dict.fromkeys(values["estimators"] or ("distributed",))]
    return evaluate_detector(values["runs"], seed=values["seed"], methods=values["methods"] or DEFAULT_METHODS,
                             robot=robot, estimator=settings[0], estimators=settings[1:], drift=values["drift"],
                             jobs=values["jobs"], progress=progress)
