"""Centralized vs distributed fault detection, the thesis's argument (sec. 5.3): prints a table,
asserts nothing.

The 2-link MRR of Table 5.1 runs the thesis's fault experiment (``sim.scenarios.fault_experiment``,
30 s, realistic noise) per seed: without a fault, with a fault on j1 and with a fault on j2 at
29 s (free-swinging, ramp ϑ = 1 N·m/s and saturated in turn). Joint j2 is then detected with the
distributed estimator (Eq. 5.21, j2's own signals) and the centralized one (Eq. 5.15, δ_f from
j1's q, q̇), each with the default residual evaluation (glr) and the thesis's sliding window, while
j1's sensor is healthy, has failed, or is missing from the log:

- frozen: j1's encoder reading stops at its last value at t_fail (``sim.sensor_faults``);
- slip: j1's reading jumps by one motor revolution of counts at t_fail (a missed index pulse);
- columns absent: the log has no j1/q, j1/dq columns;
- NaN gap: j1's q and q̇ are empty for 0.5 s from t_fail.

t_fail is drawn per run in [11, 28] s (after the detectors' learning time). The missing-signal
logs go through a CSV file and ``read_log(..., drop_incomplete_joints=True)``, as ``detect-faults``
reads them. Per case and estimator: j2's delay (median and worst over the runs with a j2 fault),
false alarms on j2 (alarm episodes before T_f, and anywhere in runs without a j2 fault), how many
runs could be analysed (else the message), and in how many j2's residual and alarms are bit for
bit those of the same run with healthy sensors.

    .venv/bin/python bench/bench_centralized.py [--seeds 6]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from mrrtool import load_robot, read_log, write_log
from mrrtool.errors import MrrError
from mrrtool.faults.detector import detect_multi
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.thresholds import parse_threshold
from mrrtool.io.csvlog import sidecar_path
from mrrtool.sim.scenarios import FAULT_KINDS, fault_experiment
from mrrtool.sim.sensor_faults import encoder_failure

ESTIMATORS = ("distributed", "centralized")
METHODS = ("glr", "sliding")
SENSORS = ("healthy", "frozen", "slip", "columns absent", "NaN gap")
GAP_S = 0.5


def runs(seeds: int):
    """(seed, fault joint or None, log) of every simulated run."""
    for seed in range(seeds):
        kind = FAULT_KINDS[seed % len(FAULT_KINDS)]
        yield seed, None, fault_experiment(noise="realistic", seed=seed)
        for joint in ("j1", "j2"):
            yield seed, joint, fault_experiment(noise="realistic", seed=seed, fault=kind, fault_joint=joint)


def through_csv(log, folder: Path, name: str, t_fail: float | None):
    """``log`` written to CSV with j1's q and q̇ columns removed (``t_fail`` None) or empty for
    ``GAP_S`` from ``t_fail``, read back as ``detect-faults`` reads it."""
    import pandas as pd

    path = folder / f"{name}.csv"
    write_log(log, path)
    table = pd.read_csv(path)  # floats read back exactly (round-trip parser)
    side = sidecar_path(str(path))
    header = json.loads(Path(side).read_text())
    if t_fail is None:
        table = table.drop(columns=["j1/q", "j1/dq"])
        header["columns"] = [c for c in header["columns"] if c not in ("j1/q", "j1/dq")]
        Path(side).write_text(json.dumps(header))
    else:
        gap = (table["time"] >= t_fail) & (table["time"] < t_fail + GAP_S)
        table.loc[gap, ["j1/q", "j1/dq"]] = np.nan
    table.to_csv(path, index=False)
    return read_log(path, drop_incomplete_joints=True)


def sensor_variant(log, robot, sensor: str, t_fail: float, folder: Path, name: str):
    if sensor == "healthy":
        return log
    if sensor in ("frozen", "slip"):
        return encoder_failure(log, robot, "j1", sensor, t_fail)
    return through_csv(log, folder, name, None if sensor == "columns absent" else t_fail)


def study(robot, seeds: int, folder: Path) -> tuple[dict, dict]:
    """Per (case, estimator) and method: j2's delays, false alarms, runs analysed, refusal, runs
    bit-identical to healthy sensors; and per run (``sizes``): with healthy sensors max
    |e_centralized − e_distributed| of j2 before T_f (the filtered coupling δ_f) and the RMS of j2's
    distributed residual; per encoder failure max |Δe| of j2's centralized residual."""
    specs = [parse_threshold(m) for m in METHODS]
    rng = np.random.default_rng(2013)
    rows: dict = {}
    sizes: dict = {"coupling": [], "noise": [], "frozen": [], "slip": []}
    for _seed, fjoint, log in runs(seeds):
        t_fail = float(rng.uniform(11.0, 28.0))
        sensors = ("healthy",) if fjoint == "j1" else SENSORS
        healthy: dict = {}
        for est in ESTIMATORS:
            for sensor in sensors:
                label = "healthy, fault on j1" if fjoint == "j1" else sensor
                row = rows.setdefault((label, est), {m: {"delay": [], "false": 0, "ok": 0, "runs": 0, "same": 0,
                                                         "refused": None, "missed": 0} for m in METHODS})
                try:
                    data = sensor_variant(log, robot, sensor, t_fail, folder, sensor.replace(" ", "-"))
                    dets = detect_multi(data, robot, specs, estimator=EstimatorSettings(estimator=est), history=True)
                except MrrError as err:
                    for m in METHODS:
                        row[m]["runs"] += 1
                        row[m]["refused"] = row[m]["refused"] or (err.exit_code, str(err).replace(f"{folder}/", ""))
                    continue
                healthy.setdefault(est, dets)
                if est == "centralized" and sensor in ("frozen", "slip"):
                    sizes[sensor].append(float(np.max(np.abs(dets[0].joint("j2").e - healthy[est][0].joint("j2").e))))
                for m, det, ref in zip(METHODS, dets, healthy[est]):
                    cell, j2, r2 = row[m], det.joint("j2"), ref.joint("j2")
                    cell["runs"] += 1
                    cell["ok"] += 1
                    cell["false"] += j2.false_alarms or 0
                    if fjoint is not None:
                        delay = det.joint(fjoint).delay_ms
                        cell["missed"] += delay is None
                        cell["delay"] += [] if delay is None else [delay]
                    cell["same"] += bool(np.array_equal(j2.e, r2.e) and np.array_equal(j2.alarm, r2.alarm))
        before = log.t < 29.0
        e_d, e_c = (healthy[est][0].joint("j2").e[before] for est in ESTIMATORS)
        sizes["coupling"].append(float(np.max(np.abs(e_c - e_d))))
        sizes["noise"].append(float(np.sqrt(np.mean(e_d ** 2))))
    return rows, sizes


def slip_scan(robot, counts=(16, 256, 1024, 4096, 8192, 16384)) -> list[tuple[int, float, int]]:
    """Per slip size (counts): the jump of j2's centralized residual and its glr false alarms, on
    the no-fault run of seed 0 with the slip at 20 s."""
    log = fault_experiment(noise="realistic", seed=0)
    settings = EstimatorSettings(estimator="centralized")
    base = detect_multi(log, robot, [parse_threshold("glr")], estimator=settings, history=True)[0].joint("j2")
    out = []
    for c in counts:
        det = detect_multi(encoder_failure(log, robot, "j1", "slip", 20.0, counts=c), robot,
                           [parse_threshold("glr")], estimator=settings, history=True)[0].joint("j2")
        out.append((c, float(np.max(np.abs(det.e - base.e))), det.false_alarms or 0))
    return out


def print_table(rows: dict, seeds: int) -> None:
    print("| j1's sensor | estimator | runs analysed | j2 delay glr, median / max ms | j2 false alarms glr "
          "| j2 delay sliding, median / max ms | j2 false alarms sliding | j2 bit-identical to healthy |")
    print("|---|---|---|---|---|---|---|---|")
    order = ("healthy", "healthy, fault on j1") + SENSORS[1:]
    messages = []
    for (label, est), row in sorted(rows.items(), key=lambda kv: (ESTIMATORS.index(kv[0][1]), order.index(kv[0][0]))):
        g = row["glr"]
        ran = f"{g['ok']}/{g['runs']}"
        if g["refused"]:
            messages.append(g["refused"])
            ran += f" (refused, exit {g['refused'][0]} [{len(messages)}])"
        cells = []
        for m in METHODS:
            c = row[m]
            who = "j1: " if label.endswith("fault on j1") else ""
            if c["delay"]:
                d = f"{who}{np.median(c['delay']):.0f} / {max(c['delay']):.0f}"
                d += f" ({c['missed']} missed)" if c["missed"] else ""
            else:
                d = "—"
            cells += [d, str(c["false"]) if c["ok"] else "—"]
        same = "—" if label.startswith("healthy") else (f"{g['same']}/{g['ok']}" if g["ok"] else "—")
        print(f"| {label} | {est} | {ran} | {' | '.join(cells)} | {same} |")
    print()
    for k, (_, text) in enumerate(messages, 1):
        print(f"[{k}] {text}")
    print(f"false alarms: alarm episodes on j2 in {2 * seeds} runs per row (no fault: the whole 30 s; fault on j2: "
          f"before T_f = 29 s); the fault-on-j1 row: its {seeds} runs. Delays over the runs with a j2 fault (j1's "
          "delay in the fault-on-j1 row).")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=6)
    args = ap.parse_args()
    robot = load_robot("mrr-2link")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        rows, sizes = study(robot, args.seeds, Path(tmp))
    scan = slip_scan(robot)
    print(f"{args.seeds} seeds x (no fault, fault on j1, fault on j2; kinds {', '.join(FAULT_KINDS)} in turn), "
          f"30 s each, realistic noise; {time.perf_counter() - start:.0f} s")
    print()
    print_table(rows, args.seeds)
    print()
    med = {k: (float(np.median(v)), max(v)) for k, v in sizes.items()}
    print(f"healthy sensors: the filtered coupling δ_f of j2 (max |e_centralized − e_distributed| before T_f) is "
          f"{med['coupling'][0]:.2g} N·m (median over runs, max {med['coupling'][1]:.2g}); j2's distributed "
          f"residual has RMS {med['noise'][0]:.2g} N·m")
    for kind in ("frozen", "slip"):
        print(f"j1 encoder {kind}: j2's centralized residual moves by max {med[kind][0]:.2g} N·m (median over runs, "
              f"max {med[kind][1]:.2g})")
    print("slip of j1's encoder at 20 s (seed 0, no fault), centralized j2: counts -> residual jump N·m, glr false alarms")
    for c, jump, fa in scan:
        print(f"  {c:6d} counts ({c * 360 / (4 * robot.sensors.encoder_lines * robot.joint('j1').gear_ratio):.4f}°"
              f" link): {jump:.2g} N·m, {fa} false alarm{'s' if fa != 1 else ''}")

if __name__ == "__main__":
    main()
