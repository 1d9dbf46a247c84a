"""Does θ̂ converge? The adaptive laws of chapter 5 against the excitation of the log.

Runs the estimator (``joint_regression``, ``estimate``) on simulated logs whose plant friction is
known, from θ̂(0) = θ · (1 ± 30 %) with every one of the 16 sign patterns, and prints:

A. the excitation of each log: the Gram matrix G = ∫ Y_fᵀ Y_f dt of the filtered regressor, its
   condition number (raw, and in relative parameters θ_j/θ_j, i.e. diag(θ) G diag(θ)), its
   eigenvalues per second, the correlation of the Fc and Fs columns, and what batch least squares
   on the same r and Y_f recovers (all samples; moving samples only; after the filter's first
   second; Fτ held at 1.3 θ, as a law that cannot move Fτ holds it). If least squares recovers θ,
   the regression (regressor, linearisation point, load terms, stick-aware sign, filter start) is
   right and only the law is at fault;
B. the thesis's gradient law's time constants 1/(Γ λ_i(G/T)) (``adaptation_time_constant``) and
   how long 30 % → 10 % takes along the slowest of them (ln 3 time constants), and whether the
   σ-modification is ever active (‖θ̂(0)‖ / M0 < 1: it is not);
C. the worst |θ̂/θ − 1| over the 16 patterns for B, Fc, Fs, Fτ at 10 s, 30 s and the end of the
   log, per law (gradient at the thesis's Γ and at Γ × 10⁴, normalized, rls), and the time after
   which B, Fc and Fs stay within 10 % for every pattern;
D. θ̂/θ over time on j1 for the patterns (+, −, +, −) (the detector's default) and (+, +, +, +).

Logs: ``friction_sweep`` as ``mrrtool simulate friction-sweep`` makes it (12 speeds × 4 loads,
realistic noise, 108 s), the same without noise and without loads (27 s), and the thesis's
fault-free fault experiment (30 s, realistic noise; ``fault_experiment``). Findings: docs/design.md,
"Adaptation: convergence against excitation".

Run: .venv/bin/python bench/bench_adaptation.py   (about 40 s of CPU; asserts nothing)
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from mrrtool import load_robot
from mrrtool.faults.estimator import (
    THESIS_GAMMA,
    EstimatorSettings,
    adaptation_time_constant,
    estimate,
    joint_regression,
    m0_for,
)
from mrrtool.sim.scenarios import fault_experiment, friction_sweep

ROBOT = load_robot("mrr-2link")
NAMES = ("B", "Fc", "Fs", "Fτ")
PATTERNS = tuple(itertools.product((1, -1), repeat=4))
PCT = 30.0
LAWS = (
    ("gradient, Γ thesis", EstimatorSettings()),
    ("gradient, Γ × 10⁴", EstimatorSettings(gamma=tuple(1e4 * g for g in THESIS_GAMMA))),
    ("normalized, λ_n 2/s", EstimatorSettings(adaptation="normalized")),
    ("rls, memory 30 s", EstimatorSettings(adaptation="rls")),
)
TIMES = (10.0, 30.0)
TRACE_TIMES = (1.0, 5.0, 10.0, 20.0, 30.0, 60.0, 100.0)


def logs() -> dict:
    return {
        "sweep (default: 4 loads, realistic noise)": friction_sweep(ROBOT),
        "sweep (no load, no noise)": friction_sweep(ROBOT, loads=[0.0], noise="none"),
        "fault experiment, fault-free (realistic noise)": fault_experiment(ROBOT),
    }


def regressions(log) -> dict:
    dt = float(log.t[1] - log.t[0])
    out = {}
    for i, jt in enumerate(ROBOT.joints):
        reg = joint_regression(log.dq[:, i], log.tau_cmd[:, i], log.tau_s[:, i], jt, jt.friction,
                               EstimatorSettings(), dt)
        out[jt.name] = (jt, reg, dt)
    return out


def ratios(x) -> str:
    return ", ".join(f"{v:.3f}" for v in x)


def least_squares(reg, th: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """θ/θ_plant of batch least squares r ≈ Y_f θ over the samples of ``mask``."""
    return np.linalg.lstsq(reg.Yf[mask], reg.r[mask], rcond=None)[0] / th


def excitation(name: str, regs: dict) -> None:
    print(f"\n### A/B. {name}\n")
    for jname, (jt, reg, dt) in regs.items():
        th = jt.friction.theta
        T = reg.r.size * dt
        G = reg.Yf.T @ reg.Yf * dt
        Gs = th[:, None] * G * th[None, :]
        lam = np.linalg.eigvalsh(Gs / T)
        Yn = reg.Yf / np.linalg.norm(reg.Yf, axis=0)
        corr = Yn.T @ Yn
        moving = ~reg.stuck
        late = np.arange(reg.r.size) * dt >= 1.0

        fixed = reg.Yf[:, 3] * 1.3 * th[3]
        held = np.linalg.lstsq(reg.Yf[:, :3], reg.r - fixed, rcond=None)[0] / th[:3]
        tc = adaptation_time_constant(reg.Yf)
        m0 = m0_for(jt.friction, EstimatorSettings())
        worst_norm = max(np.linalg.norm(th * (1 + np.array(p) * PCT / 100)) for p in PATTERNS) / m0
        print(f"{jname}: T = {T:.1f} s; cond G = {np.linalg.cond(G):.3g}, in relative parameters "
              f"{np.linalg.cond(Gs):.3g}; eig(diag θ · G/T · diag θ) = {', '.join(f'{v:.2g}' for v in lam)} (N·m)²")
        print(f"    column correlation Fc–Fs {corr[1, 2]:.3f}, B–Fc {corr[0, 1]:.3f}, Fc–Fτ {corr[1, 3]:.3f}")
        every = np.ones_like(moving)
        print(f"    least squares θ/θ: all samples {ratios(least_squares(reg, th, every))}; "
              f"moving {ratios(least_squares(reg, th, moving))}; after 1 s {ratios(least_squares(reg, th, late))}; "
              f"Fτ held at 1.3 θ → B, Fc, Fs {ratios(held)}")
        print(f"    gradient (thesis Γ) time constants 1/(Γ λ_i) = {', '.join(f'{v:.3g}' for v in tc)} s; "
              f"30 % → 10 % along the slowest B/Fc/Fs direction ≈ ln 3 · {tc[2]:.3g} = {np.log(3) * tc[2]:.3g} s; "
              f"max ‖θ̂(0)‖/M0 = {worst_norm:.2f} (σ-modification {'inactive' if worst_norm < 1 else 'active'})")


def runs(regs: dict, settings: EstimatorSettings) -> dict:
    """{joint: (t, (16, N, 4) θ̂/θ)} over the sign patterns."""
    out = {}
    for jname, (jt, reg, dt) in regs.items():
        th = jt.friction.theta
        m0 = m0_for(jt.friction, settings)
        traj = np.stack([estimate(reg, th * (1 + np.array(p) * PCT / 100), settings, dt, m0, th).theta / th
                         for p in PATTERNS])
        out[jname] = (np.arange(reg.r.size) * dt, traj)
    return out


def settle_time(t: np.ndarray, traj: np.ndarray, tol: float = 0.10) -> float | None:
    """The time after which |θ̂/θ − 1| ≤ tol for B, Fc, Fs and every pattern (None: never)."""
    bad = np.any(np.abs(traj[:, :, :3] - 1) > tol, axis=(0, 2))
    if bad[-1]:
        return None
    idx = np.flatnonzero(bad)
    return float(t[idx[-1] + 1]) if idx.size else 0.0


def convergence(name: str, regs: dict) -> dict:
    print(f"\n### C. {name}: worst |θ̂/θ − 1| over the 16 sign patterns of ±{PCT:g} % (B, Fc, Fs, Fτ)\n")
    head = ["law", "joint"] + [f"at {x:g} s" for x in TIMES] + ["at the end", "B, Fc, Fs within 10 % after"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    all_runs = {}
    for label, settings in LAWS:
        result = runs(regs, settings)
        all_runs[label] = result
        for jname, (t, traj) in result.items():
            cells = []
            for x in TIMES:
                k = int(np.searchsorted(t, x))
                cells.append(", ".join(f"{v:.2f}" for v in np.max(np.abs(traj[:, k] - 1), axis=0))
                             if k < t.size else "—")
            cells.append(", ".join(f"{v:.3f}" for v in np.max(np.abs(traj[:, -1] - 1), axis=0)))
            s = settle_time(t, traj)
            cells.append("never (in the log)" if s is None else f"{s:.1f} s")
            print(f"| {label} | {jname} | " + " | ".join(cells) + " |")
    return all_runs


def traces(name: str, all_runs: dict) -> None:
    print(f"\n### D. {name}: j1 θ̂/θ (B, Fc, Fs, Fτ) over time\n")
    for label, result in all_runs.items():
        t, traj = result["j1"]
        for p in ((1, -1, 1, -1), (1, 1, 1, 1)):
            i = PATTERNS.index(p)
            pts = [f"{x:g} s: {ratios(traj[i, int(np.searchsorted(t, x))])}" for x in TRACE_TIMES if x < t[-1]]
            print(f"{label}, ({', '.join('+' if s > 0 else '−' for s in p)}): " + "; ".join(pts)
                  + f"; end: {ratios(traj[i, -1])}")


def main() -> None:
    start = time.perf_counter()
    for name, log in logs().items():
        regs = regressions(log)
        excitation(name, regs)
        traces(name, convergence(name, regs))
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
