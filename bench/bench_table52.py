"""Table 5.2 conditions: what it takes to reach the thesis's 2–3 ms delays from θ̂(0) = θ ± 30 %.

The thesis (sec. 5.4, Table 5.2) injects free-swinging, ramp (ϑ = 1) and saturated faults at
T_f = 29 s on each joint of the 2-link MRR (Table 5.1) and starts the estimator from θ ± 30 %, with
the gains of sec. 5.5 and real sensors. This study runs the simulator's fault experiment
(``fault_experiment``) and the detector (``detect_multi``) for the thesis's residual evaluation
(``sliding``, Remark 7) and the default (``glr``; in A also ``cusum``) and prints, per fault type and joint, the delay
in ms and the false alarms:

A. the three conditions side by side: θ̂(0) = θ without noise, θ̂(0) = θ ± 30 % without noise,
   θ̂(0) = θ ± 30 % with realistic noise;
B. from θ ± 30 %: the adaptation gain Γ (× 1 … × 10⁴ of the thesis's diag(3.5, 2, 2.25, 3)), the
   normalized law (λ_n = 2, 10, 50 1/s) and the rls law, with and without noise, and where each leaves j1's
   estimate after a fault-free run (θ̂ / θ for B, Fc, Fs, Fτ: is it still the joint's friction?);
C. from θ ± 30 %, realistic noise: the excitation time before the fault, T_f = 4, 9, 19, 29, 59,
   119 s (the same phase of the 5 s sigmoid period, so the joint moves alike at T_f): what the
   detector does while θ̂ is still wrong;
D. from θ ± 30 %, no noise: the glr's scale floor, which sets whether the adaptation transient
   on a noise-free residual is an alarm;
E. Table 5.2 with the thesis's own evaluation (``sliding``) from every one of the 16 sign patterns
   of θ̂(0) = θ (1 ± 30 %), realistic noise, T_f = 29 s: the thesis's gradient law at its gains
   against the ``rls`` law (beyond the thesis, which makes θ̂ converge; bench_adaptation.py), one
   row per pattern and a summary (median and range of the delays, false alarms, fault types
   named right; ``glr`` alongside in the summary).

Both readings of the ramp, Eq. (5.4), are run: ``ramp`` is ϑ (t − T_f) (docs/design.md,
Interpretations of the thesis), ``ramp (5.4)`` the literal ϑ t, a ϑ·T_f = 29 N·m step at T_f,
clipped at the motor's 0.3 N·m, then rising. A cell is "j1 / j2" delay in ms ("—": no alarm in the
0.25 s after T_f; "*": measured while a false alarm that started before T_f was still on). "FA"
counts false alarms, alarm episodes starting before T_f on either joint (in B also those of
fault-free 30 s runs with the hand pulses, seeds 1–4); "healthy after T_f" the episodes on the
healthy joint after the fault, which reaches it through the links. Findings: docs/design.md,
"Table 5.2 conditions".

Run: .venv/bin/python bench/bench_table52.py   (about 3 min of CPU, 6 min on the shared machine; asserts nothing;
``bench_table52.py E`` runs only E, about 1.5 min of CPU)
"""

from __future__ import annotations

import functools
import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from mrrtool import load_robot
from mrrtool.faults.detector import detect_multi, perturbed_theta
from mrrtool.faults.estimator import THESIS_GAMMA, EstimatorSettings
from mrrtool.faults.thresholds import alarm_episodes, parse_threshold
from mrrtool.sim.scenarios import fault_experiment

ROBOT = load_robot("mrr-2link")
JOINTS = ("j1", "j2")
FAULTS = (("free-swinging", "fault"), ("saturated", "fault"), ("ramp", "fault"), ("ramp", "start"))
EVALUATIONS = ("sliding", "glr")
SPECS = tuple(parse_threshold(e) for e in EVALUATIONS)
GLR_FLOORS = (1e-4, 1e-3, 1e-2)  # the glr's scale floor ``min_scale``, N·m (default first)
AFTER_S = 0.25  # run length after the fault, s
FAULT_FREE_S = 30.0  # the fault-free runs: the thesis's 30 s experiment
FAULT_FREE_SEEDS = (1, 2, 3, 4)
SETTINGS = (
    ("gradient, Γ × 1 (thesis)", EstimatorSettings()),
    ("gradient, Γ × 10", EstimatorSettings(gamma=tuple(10 * g for g in THESIS_GAMMA))),
    ("gradient, Γ × 100", EstimatorSettings(gamma=tuple(100 * g for g in THESIS_GAMMA))),
    ("gradient, Γ × 1000", EstimatorSettings(gamma=tuple(1000 * g for g in THESIS_GAMMA))),
    ("gradient, Γ × 10000", EstimatorSettings(gamma=tuple(10000 * g for g in THESIS_GAMMA))),
    ("normalized, λ_n = 2/s", EstimatorSettings(adaptation="normalized", normalized_rate=2.0)),
    ("normalized, λ_n = 10/s", EstimatorSettings(adaptation="normalized", normalized_rate=10.0)),
    ("normalized, λ_n = 50/s", EstimatorSettings(adaptation="normalized", normalized_rate=50.0)),
    ("rls, memory 30 s", EstimatorSettings(adaptation="rls")),
)
EXCITATION_S = (4.0, 9.0, 19.0, 29.0, 59.0, 119.0)
EXCITATION_SETTINGS = (0, 3, 6, 8)  # indices into SETTINGS
PATTERNS = tuple(itertools.product((1, -1), repeat=4))  # signs of θ̂(0) − θ for B, Fc, Fs, Fτ
PATTERN_LAWS = (("gradient, Γ thesis", EstimatorSettings()), ("rls, memory 30 s", EstimatorSettings(adaptation="rls")))
TRUE_TYPE = {"free-swinging": "free-swinging", "saturated": "saturated", "ramp": "ramp"}  # ramp (5.4): not judged


def fault_name(fault: str, origin: str) -> str:
    return "ramp (5.4)" if origin == "start" else fault


@functools.cache
def simulated(fault: str | None, origin: str, joint: str, noise: str, fault_time: float = 29.0, seed: int = 0):
    duration = fault_time + AFTER_S if fault else FAULT_FREE_S
    return fault_experiment(fault=fault, fault_joint=joint, noise=noise, fault_time=fault_time, seed=seed,
                            duration=duration, ramp_origin=origin)


def episodes_before(alarm: np.ndarray, t: np.ndarray, time_s: float) -> tuple[int, int]:
    """Alarm episodes (rising edges) starting before ``time_s`` and at or after it."""
    starts = alarm_episodes(alarm)
    before = int(np.sum(t[starts] < time_s))
    return before, starts.size - before


@dataclass
class Cell:
    """One fault type over both joints, for one residual evaluation."""

    delays: list[str] = field(default_factory=list)
    false_alarms: int = 0  # episodes before T_f, both joints
    healthy_after: int = 0  # episodes on the healthy joint after T_f (the fault felt through the links)
    names: list[str] = field(default_factory=list)

    @property
    def text(self) -> str:
        return " / ".join(self.delays)


def measure(fault: str, origin: str, noise: str, settings: EstimatorSettings, theta0_pct: float,
            fault_time: float = 29.0, specs: tuple = SPECS, pattern=(1, -1, 1, -1)) -> list[Cell]:
    """One Cell per residual evaluation of ``specs`` for ``fault`` at ``fault_time`` on j1 and on j2,
    from θ̂(0) = θ (1 + s_j theta0_pct / 100), s = ``pattern``."""
    cells = [Cell() for _ in specs]
    theta0 = {jt.name: perturbed_theta(jt.friction, theta0_pct, pattern) for jt in ROBOT.joints}
    for joint in JOINTS:
        log = simulated(fault, origin, joint, noise, fault_time)
        dets = detect_multi(log, ROBOT, specs, estimator=settings, theta0=theta0)
        for c, det in zip(cells, dets):
            faulty = det.joint(joint)
            healthy = det.joint("j2" if joint == "j1" else "j1")
            ongoing = bool(faulty.false_alarms) and faulty.delay_ms == 0
            c.delays.append("—" if faulty.delay_ms is None else f"{faulty.delay_ms:g}{'*' if ongoing else ''}")
            c.names.append(faulty.isolation.fault_type if faulty.isolation else "none")
            before, after = episodes_before(healthy.alarm, log.t, fault_time)
            c.false_alarms += faulty.false_alarms + before
            c.healthy_after += after
    return cells


def fault_free(noise: str, settings: EstimatorSettings) -> tuple[dict[str, int], str, str]:
    """{evaluation: alarm episodes} over the fault-free runs (with the hand pulses) of ``FAULT_FREE_SEEDS``,
    and, on the first of them, j1's final estimate θ̂(30 s) / θ (B, Fc, Fs, Fτ) and the 99th
    percentile of |e| over its last 5 s (the size of the residual a fault must exceed)."""
    seeds = FAULT_FREE_SEEDS if noise == "realistic" else FAULT_FREE_SEEDS[:1]  # no noise: seeds alike
    count = dict.fromkeys(EVALUATIONS, 0)
    ratios = spread = ""
    for seed in seeds:
        log = simulated(None, "fault", "j1", noise, seed=seed)
        dets = detect_multi(log, ROBOT, SPECS, estimator=settings, theta0_pct=30.0, history=not ratios)
        for e, det in zip(EVALUATIONS, dets):
            count[e] += sum(j.false_alarms for j in det.joints)
        if not ratios:
            truth = log.truth["friction"]["j1"]
            j1 = dets[0].joint("j1")
            ratios = ", ".join(f"{v / truth[k]:.2f}" for k, v in zip(("B", "Fc", "Fs", "Ftau"), j1.theta_final))
            spread = f"{np.percentile(np.abs(j1.e[log.t >= FAULT_FREE_S - 5.0]), 99):.2g}"
    return count, ratios, spread


def table(title: str, head: list[str], rows: list[list[str]]) -> None:
    print(f"\n{title}\n")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")


def columns(faults: list[str]) -> list[str]:
    """Column heads: per residual evaluation, one per fault, then its false alarms."""
    return [h for e in EVALUATIONS for h in [f"{e}: {f}" for f in faults] + [f"{e} FA"]]


def conditions() -> None:
    cases = (("θ̂(0) = θ, no noise", "none", 0.0), ("θ̂(0) = θ ± 30 %, no noise", "none", 30.0),
             ("θ̂(0) = θ ± 30 %, realistic noise", "realistic", 30.0))
    evaluations = ("sliding", "cusum", "glr")
    specs = tuple(parse_threshold(e) for e in evaluations)
    rows = []
    for fault, origin in FAULTS:
        for label, noise, pct in cases:
            cells = measure(fault, origin, noise, EstimatorSettings(), pct, specs=specs)
            row = [fault_name(fault, origin), label]
            for c in cells:
                row += [c.text, str(c.false_alarms), str(c.healthy_after)]
            rows.append(row + [" · ".join(", ".join(sorted(set(c.names))) for c in cells)])
    head = (["fault", "condition"] + [h for e in evaluations for h in (e, "FA", "healthy after T_f")]
            + ["named (" + " · ".join(evaluations) + ")"])
    table("A. Table 5.2 under its three conditions (thesis gains; delays j1 / j2 in ms; thesis: free-swinging 2 / 2, "
          "ramp 3 / 3, saturated 3 / 2)", head, rows)


def gains() -> None:
    for noise in ("none", "realistic"):
        rows = []
        for label, settings in SETTINGS:
            free, ratios, spread = fault_free(noise, settings)
            row = [label]
            runs = [measure(fault, origin, noise, settings, 30.0) for fault, origin in FAULTS]
            for k, e in enumerate(EVALUATIONS):
                cells = [r[k] for r in runs]
                row += [c.text for c in cells] + [f"{sum(c.false_alarms for c in cells)} + {free[e]}"]
            rows.append(row + [ratios, spread])
        n_free = len(FAULT_FREE_SEEDS) if noise == "realistic" else 1
        table(f"B. θ̂(0) = θ ± 30 %, {'realistic' if noise == 'realistic' else 'no'} noise: adaptation gain and law "
              f"(delays j1 / j2 in ms; FA: before T_f in the 8 fault runs + in {n_free} fault-free {FAULT_FREE_S:g} s run(s))",
              ["adaptation"] + columns([fault_name(f, o) for f, o in FAULTS])
              + ["j1 θ̂(30 s) / θ, fault-free", "j1 p99 of abs(e), 25–30 s, N·m"], rows)


def excitation() -> None:
    rows = []
    for tf in EXCITATION_S:
        for k in EXCITATION_SETTINGS:
            label, settings = SETTINGS[k]
            row = [f"{tf:g} s", label]
            runs = [measure(fault, origin, "realistic", settings, 30.0, tf) for fault, origin in FAULTS[:3]]
            for i in range(len(EVALUATIONS)):
                cells = [r[i] for r in runs]
                row += [c.text for c in cells] + [str(sum(c.false_alarms for c in cells))]
            rows.append(row)
    table("C. θ̂(0) = θ ± 30 %, realistic noise: excitation time before the fault (delays j1 / j2 in ms; "
          "FA before T_f in the 6 runs)", ["T_f", "adaptation"] + columns([fault_name(f, o) for f, o in FAULTS[:3]]), rows)


def scale_floor() -> None:
    specs = tuple(parse_threshold("glr", min_scale=f) for f in GLR_FLOORS)
    runs = [measure(fault, origin, "none", EstimatorSettings(), 30.0, specs=specs) for fault, origin in FAULTS]
    rows = []
    for k, floor in enumerate(GLR_FLOORS):
        cells = [r[k] for r in runs]
        rows.append([f"{floor:g}{' (default)' if k == 0 else ''}"] + [c.text for c in cells]
                    + [str(sum(c.false_alarms for c in cells))])
    table("D. θ̂(0) = θ ± 30 %, no noise, glr: its scale floor min_scale (N·m) against the adaptation transient "
          "(delays j1 / j2 in ms; FA before T_f in the 8 runs)",
          ["min_scale"] + [fault_name(f, o) for f, o in FAULTS] + ["FA"], rows)


def delay_summary(cells: list[Cell], k: int) -> str:
    """Median (min–max) of joint k's delays over ``cells``, and how many had no alarm."""
    vals = [float(c.delays[k].rstrip("*")) for c in cells if c.delays[k] != "—"]
    miss = len(cells) - len(vals)
    text = f"{np.median(vals):g} ({min(vals):g}–{max(vals):g})" if vals else "—"
    return text + (f", {miss} missed" if miss else "")


def sign_patterns() -> None:
    faults = [fault_name(f, o) for f, o in FAULTS]
    rows, summary = [], []
    for label, settings in PATTERN_LAWS:
        runs = {p: [measure(f, o, "realistic", settings, 30.0, pattern=p) for f, o in FAULTS] for p in PATTERNS}
        for p, cells in runs.items():
            sliding = [c[0] for c in cells]
            named = sum(n == TRUE_TYPE[f] for f, c in zip(faults, sliding) if f in TRUE_TYPE for n in c.names)
            rows.append([label, "(" + ", ".join("+" if x > 0 else "−" for x in p) + ")"] + [c.text for c in sliding]
                        + [str(sum(c.false_alarms for c in sliding)), f"{named}/{2 * len(TRUE_TYPE)}"])
        for k, e in enumerate(EVALUATIONS):
            for f, name in enumerate(faults):
                cells = [runs[p][f][k] for p in PATTERNS]
                named = sum(n == TRUE_TYPE[name] for c in cells for n in c.names) if name in TRUE_TYPE else None
                summary.append([label, e, name, delay_summary(cells, 0), delay_summary(cells, 1),
                                str(sum(c.false_alarms for c in cells)), str(sum(c.healthy_after for c in cells)),
                                "—" if named is None else f"{named}/{2 * len(cells)}"])
    table("E. Table 5.2 with the thesis's sliding window from every sign pattern of θ̂(0) = θ (1 ± 30 %), realistic "
          "noise, T_f = 29 s (delays j1 / j2 in ms; thesis: free-swinging 2 / 2, ramp 3 / 3, saturated 3 / 2)",
          ["adaptation", "signs (B, Fc, Fs, Fτ)"] + faults + ["FA", "named right (free-swinging, saturated, ramp)"],
          rows)
    table("E. summary over the 16 sign patterns (delays median (min–max) in ms; FA before T_f, healthy joint after "
          "T_f, fault types named right, all over the 16 patterns × 2 joints)",
          ["adaptation", "evaluation", "fault", "j1", "j2", "FA", "healthy after T_f", "named right"], summary)


def main() -> None:
    import sys

    start = time.perf_counter()
    if sys.argv[1:] == ["E"]:  # only the sign-pattern table
        sign_patterns()
    else:
        conditions()
        gains()
        excitation()
        scale_floor()
        sign_patterns()
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
