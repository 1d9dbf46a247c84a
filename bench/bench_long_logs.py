"""Detection on long logs: fault times spread across a 30-minute fault experiment.

Each fault time T_f gets one fault configuration (type × joint, in turn: free-swinging, saturated,
ramp on j1 and j2), so every configuration sees fault times from early to late in the log and at
several phases of the 5 s trajectory period (T_f mod 5 s steps by 0.625 s: at the reversals the
joint rests; between them it slides at up to 0.11 rad/s). Each run is simulated once, from 0 to
T_f + ``--tail`` (the thesis's experiment with realistic noise, its default ramp ϑ = 1 N·m/s and
saturation level, the torque limit; the detector is causal, so the samples after the tail could
not change its decision at T_f), and detected with the defaults of ``mrrtool detect-faults``.

Per type × joint it prints: runs, detected (an alarm on the faulty joint within 1 s of T_f),
delay median / worst, type right (detected runs named correctly), the runs with a false alarm on
the healthy joint (anywhere in its log) and on the faulty joint before T_f; then every run.
``--phases``: instead, every configuration at 8 phases of one period from 20 s (logs of
T_f + 1.5 s). Prints figures, asserts nothing.

    .venv/bin/python bench/bench_long_logs.py [--quick] [--duration 1800] [--times 24] [--tail 5] [--seed 0] [--phases]

``--quick``: a 300 s log, 12 fault times (about a minute of CPU); the full run simulates about
6 h of robot time (≈ 8 min of CPU on an idle core).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from mrrtool import load_robot
from mrrtool.faults.detector import detect
from mrrtool.sim.scenarios import N_CYCLES, T_EX, fault_experiment

CONFIGS = tuple((kind, joint) for joint in ("j1", "j2") for kind in ("free-swinging", "saturated", "ramp"))
PERIOD = 2.0 * T_EX / N_CYCLES  # s, of q_d = 0.5·Amp(1 − cos(π n t / t_ex))
PHASES = 8


def fault_times(duration: float, n: int, first: float = 2.0, last_gap: float = 10.0) -> list[float]:
    """``n`` fault times from ``first`` to ``duration − last_gap``, moved within their trajectory
    period so that run i is at phase (i mod 8)/8 of it (the first at least ``first``)."""
    spread = np.linspace(first, duration - last_gap, n)
    out = []
    for i, tf in enumerate(spread):
        base = PERIOD * np.floor(tf / PERIOD) + PERIOD * (i % PHASES) / PHASES
        out.append(round(float(base if base >= first else base + PERIOD), 3))
    return out


def run_one(robot, kind: str, joint: str, tf: float, tail: float, seed: int) -> dict:
    log = fault_experiment(robot, fault=kind, fault_joint=joint, fault_time=tf, duration=tf + tail, seed=seed)
    det = detect(log, robot, workers=1)
    faulty = det.joint(joint)
    healthy = [j for j in det.joints if j.name != joint]
    iso = faulty.isolation
    detected = faulty.delay_ms is not None and faulty.delay_ms <= 1000.0
    return {"kind": kind, "joint": joint, "tf": tf, "phase": round((tf % PERIOD) / PERIOD, 3),
            "detected": detected, "delay_ms": faulty.delay_ms if detected else None,
            "named": iso.fault_type if iso is not None else None, "onset": iso.onset_s if iso is not None else None,
            "false_before": int(faulty.false_alarms or 0),
            "healthy": sum(int(j.false_alarms or 0) for j in healthy),
            "healthy_first": min((j.first_alarm_s for j in healthy if j.first_alarm_s is not None), default=None)}


def table(runs: list[dict]) -> str:
    head = (f"{'type':<14} {'joint':<5} {'runs':>4} {'detected':>8} {'delay med/worst ms':>19} {'type right':>10} "
            f"{'healthy-joint FA':>16} {'FA before T_f':>13}")
    lines = [head]
    for kind, joint in CONFIGS:
        rs = [r for r in runs if r["kind"] == kind and r["joint"] == joint]
        if not rs:
            continue
        det = [r for r in rs if r["detected"]]
        delays = [r["delay_ms"] for r in det]
        right = sum(r["named"] == kind for r in det)
        delay = f"{statistics.median(delays):.0f} / {max(delays):.0f}" if delays else "-"
        lines.append(f"{kind:<14} {joint:<5} {len(rs):>4} {len(det):>8} {delay:>19} "
                     f"{(f'{100 * right / len(det):.0f} %' if det else '-'):>10} "
                     f"{sum(r['healthy'] > 0 for r in rs):>16} {sum(r['false_before'] > 0 for r in rs):>13}")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 300 s log and 12 fault times")
    ap.add_argument("--duration", type=float, default=1800.0, help="length of the log the times spread over, s")
    ap.add_argument("--times", type=int, default=24, help="number of fault times (runs)")
    ap.add_argument("--tail", type=float, default=5.0, help="simulated time after T_f, s")
    ap.add_argument("--seed", type=int, default=0, help="sensor-noise seed of every run")
    ap.add_argument("--phases", action="store_true", help="every configuration at 8 phases from 20 s instead")
    args = ap.parse_args(argv)
    duration, n = (300.0, 12) if args.quick else (args.duration, args.times)
    robot = load_robot("mrr-2link")
    fault_experiment(robot, duration=0.01)  # compile the simulator before the clock starts
    t0 = time.process_time()
    if args.phases:
        runs = [run_one(robot, kind, joint, round(20.0 + PERIOD * p / PHASES, 3), 1.5, args.seed)
                for kind, joint in CONFIGS for p in range(PHASES)]
        what = f"{len(runs)} runs, every configuration at T_f = 20 s + k·{PERIOD / PHASES:g} s, k < {PHASES}"
    else:
        runs = []
        for i, tf in enumerate(fault_times(duration, n)):
            kind, joint = CONFIGS[i % len(CONFIGS)]
            runs.append(run_one(robot, kind, joint, tf, args.tail, args.seed))
        what = (f"{n} runs, fault times {runs[0]['tf']:g}-{runs[-1]['tf']:g} s of a {duration:g} s log, "
                f"tail {args.tail:g} s")
    cpu = time.process_time() - t0
    print(f"{what}, seed {args.seed}, detect-faults defaults; CPU {cpu:.0f} s")
    print(table(runs))
    print()
    print(f"{'T_f s':>9} {'phase':>6} {'type':<14} {'joint':<5} {'delay ms':>8} {'named':<14} {'change s':>10} "
          f"{'healthy FA':>10} {'first s':>9}")
    for r in runs:
        onset = f"{r['onset']:.3f}" if r["onset"] is not None else "-"
        first = f"{r['healthy_first']:.1f}" if r["healthy_first"] is not None else "-"
        delay = f"{r['delay_ms']:.0f}" if r["delay_ms"] is not None else "-"
        print(f"{r['tf']:>9.3f} {r['phase']:>6.3f} {r['kind']:<14} {r['joint']:<5} {delay:>8} {str(r['named']):<14} "
              f"{onset:>10} {r['healthy']:>10} {first:>9}")


if __name__ == "__main__":
    main()
