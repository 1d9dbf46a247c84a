"""Centralized vs distributed fault detection, the thesis's argument (sec. 5.3), on two rigs:
prints tables, asserts nothing.

Joint j2 is detected with the distributed estimator (Eq. 5.21, j2's own signals) and the
centralized one (Eq. 5.15, which subtracts δ_f computed from j1's q, q̇), each with the default
residual evaluation (glr) and the thesis's sliding window.

Rigs (``RIGS``):

- ``Table 5.1``: the thesis's experiment as ``sim.scenarios.fault_experiment`` runs it on
  ``mrr-2link`` (every joint 0.5·10°·(1 − cos(12πt/30))). There δ_2 = I_m2 q̈_1 (Eq. 3.5, parallel
  axes) is 3 % of j2's residual (RMS): the centralized estimator has next to nothing to subtract.
- ``coupled``: a rig chosen so that δ_f is measurable. δ_i of Eq. (3.5) is coupling in the
  *motor* dynamics only (the link dynamics are in τ_s, which both estimators read alike), so a
  heavier link 2, a payload or gravity do not change it; what does is I_m2 and j1's acceleration.
  So: ``tests/data/robots/mrr-2link-coupled.toml`` (Table 5.1's arm with a 10× rotor on j2) and j1
  tracking 45° with n = 30 (q̈_1 up to 3.9 rad/s², q̇_1 up to 1.2 rad/s), j2 the thesis's reference.

Per seed and rig: runs without a fault, with a fault on j1 and with a fault on j2 at T_f
(free-swinging, ramp ϑ = 1 N·m/s and saturated in turn), and two small ramps on j2 (``SMALL_RAMPS``,
whose filtered size reaches δ_f's within 100–200 ms: where knowing δ_f could buy a shorter delay),
their T_f drawn within one period of the coupled rig's j1 before T_f so that δ_f's phase at the
fault varies. j1's sensor is healthy, has failed, or is missing from the log:

- frozen: j1's encoder reading stops at its last value at t_fail (``sim.sensor_faults``);
- slip: j1's reading jumps by one motor revolution of counts at t_fail (a missed index pulse);
- columns absent: the log has no j1/q, j1/dq columns;
- NaN gap: j1's q and q̇ are empty for 0.5 s from t_fail.

t_fail is drawn per run after the detectors' learning time. The missing-signal logs go through a
CSV file and ``read_log(..., drop_incomplete_joints=True)``, as ``detect-faults`` reads them. Per
case and estimator: j2's delay (median and worst), false alarms on j2, how many runs could be
analysed (else the message), and in how many j2's residual and alarms are bit for bit those of the
same run with healthy sensors (for the distributed estimator true by construction: it reads
nothing of j1). Sizes: δ_f = f * δ_2 (``faults.estimator.filtered_coupling``) RMS and peak, j2's
residual RMS under each estimator, the filtered fault f * ζ 10 and 100 ms after T_f, and, before
the filter, δ_2 against the prediction error's noise (what glr tests).

    .venv/bin/python bench/bench_centralized.py [--seeds 6]      # 30-s runs, T_f = 29 s
    .venv/bin/python bench/bench_centralized.py --quick          # 1 seed, 12-s runs, T_f = 11 s
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from mrrtool import load_robot, read_log, write_log
from mrrtool.errors import MrrError
from mrrtool.faults.detector import detect_multi
from mrrtool.faults.estimator import EstimatorSettings, filtered_coupling
from mrrtool.faults.filters import lowpass
from mrrtool.faults.thresholds import parse_threshold
from mrrtool.io.csvlog import csv_stamp, sidecar_path
from mrrtool.sim.scenarios import FAULT_KINDS, fault_experiment
from mrrtool.sim.sensor_faults import encoder_failure

COUPLED_ROBOT = Path(__file__).resolve().parents[1] / "tests" / "data" / "robots" / "mrr-2link-coupled.toml"
#: rig name -> (robot, fault_experiment keywords of its motion)
RIGS = {
    "Table 5.1": ("mrr-2link", {}),
    "coupled": (str(COUPLED_ROBOT), {"amp_deg": (45.0, 10.0), "cycles": (30.0, 12.0)}),
}
ESTIMATORS = ("distributed", "centralized")
METHODS = ("glr", "sliding")
SENSORS = ("healthy", "frozen", "slip", "columns absent", "NaN gap")
SMALL_RAMPS = (0.02, 0.005)  # N·m/s, on j2
GAP_S = 0.5
PHASE_S = 2.0  # the small ramps' T_f is drawn in [T_f − PHASE_S, T_f]


def runs(rig: str, seeds: int, duration: float, t_f: float):
    """(seed, fault joint or None, fault label, log) of every simulated run of ``rig``."""
    robot, motion = RIGS[rig]
    common = dict(noise="realistic", duration=duration, fault_time=t_f, **motion)
    for seed in range(seeds):
        kind = FAULT_KINDS[seed % len(FAULT_KINDS)]
        yield seed, None, "none", fault_experiment(robot, seed=seed, **common)
        for joint in ("j1", "j2"):
            yield seed, joint, kind, fault_experiment(robot, seed=seed, fault=kind, fault_joint=joint, **common)
        rng = np.random.default_rng(seed)
        for rate in SMALL_RAMPS:  # T_f anywhere in one period of the coupled rig's j1 (2 s): δ_f's phase varies
            yield seed, "j2", f"ramp {rate:g}", fault_experiment(
                robot, seed=seed, fault="ramp", fault_joint="j2", ramp_rate=rate,
                **{**common, "fault_time": t_f - PHASE_S * float(rng.random())})


def through_csv(log, folder: Path, name: str, t_fail: float | None):
    """``log`` written to CSV with j1's q and q̇ columns removed (``t_fail`` None) or empty for
    ``GAP_S`` from ``t_fail``, read back as ``detect-faults`` reads it."""
    import pandas as pd

    path = folder / f"{name}.csv"
    write_log(log, path)
    table = pd.read_csv(path)  # floats read back exactly (round-trip parser)
    if t_fail is None:
        table = table.drop(columns=["j1/q", "j1/dq"])
    else:
        gap = (table["time"] >= t_fail) & (table["time"] < t_fail + GAP_S)
        table.loc[gap, ["j1/q", "j1/dq"]] = np.nan
    table.to_csv(path, index=False)
    # the sidecar made to describe the edited CSV (else it is stale and its truth, T_f, ignored)
    side = Path(sidecar_path(str(path)))
    data = path.read_bytes()
    header = json.loads(side.read_text())
    header.update(columns=list(table.columns), **csv_stamp(len(data), hashlib.sha256(data).hexdigest()))
    side.write_text(json.dumps(header))
    return read_log(path, drop_incomplete_joints=True)


def sensor_variant(log, robot, sensor: str, t_fail: float, folder: Path, name: str):
    if sensor == "healthy":
        return log
    if sensor in ("frozen", "slip"):
        return encoder_failure(log, robot, "j1", sensor, t_fail)
    return through_csv(log, folder, name, None if sensor == "columns absent" else t_fail)


def unfiltered(e: np.ndarray, h: float) -> np.ndarray:
    """The prediction error before the filter f = α e^{−βt}, (e[k] − e^{−βh} e[k−1]) / (α h): what the
    glr and cusum tests see (``faults.thresholds``; their exact discretisation differs slightly)."""
    s = EstimatorSettings()
    return (e[1:] - np.exp(-s.beta * h) * e[:-1]) / (s.alpha * h)


def _cell() -> dict:
    return {m: {"delay": [], "false": 0, "ok": 0, "runs": 0, "same": 0, "refused": None, "missed": 0}
            for m in METHODS}


def study(rig: str, seeds: int, duration: float, t_f: float, fail_window: tuple[float, float],
          folder: Path) -> tuple[dict, dict]:
    """Per (case, estimator) and method: j2's delays, false alarms, runs analysed, refusal, runs
    bit-identical to healthy sensors; and per run (``sizes``) with healthy sensors before T_f: δ_f's
    RMS and peak, j2's residual RMS per estimator, the filtered fault 10 and 100 ms after T_f (per fault); per
    encoder failure max |Δe| of j2's centralized residual."""
    robot = load_robot(RIGS[rig][0])
    specs = [parse_threshold(m) for m in METHODS]
    rng = np.random.default_rng(2013)
    rows: dict = {}
    sizes: dict = {"delta_rms": [], "delta_peak": [], "e_distributed": [], "e_centralized": [], "frozen": [], "slip": [],
                   "u_noise": [], "u_delta": [],
                   "fault": {}}
    for _seed, fjoint, label, log in runs(rig, seeds, duration, t_f):
        t_fail = float(rng.uniform(*fail_window))
        small = label.startswith("ramp ")
        sensors = ("healthy",) if fjoint == "j1" or small else SENSORS
        healthy: dict = {}
        for sensor in sensors:
            data = sensor_variant(log, robot, sensor, t_fail, folder, sensor.replace(" ", "-"))
            for est in ESTIMATORS:
                case = ("healthy, fault on j1" if fjoint == "j1" else f"healthy, j2 {label} N·m/s" if small
                        else sensor)
                row = rows.setdefault((case, est), _cell())
                try:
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
        before = log.t < t_f
        if fjoint is None:
            delta = filtered_coupling(robot.joints, log.q, log.dq, EstimatorSettings(), float(log.t[1] - log.t[0]))
            sizes["delta_rms"].append(float(np.sqrt(np.mean(delta[before, 1] ** 2))))
            sizes["delta_peak"].append(float(np.max(np.abs(delta[before, 1]))))
            for est in ESTIMATORS:
                sizes[f"e_{est}"].append(float(np.sqrt(np.mean(healthy[est][0].joint("j2").e[before] ** 2))))
            u_d, u_c = (unfiltered(healthy[est][0].joint("j2").e, float(log.t[1] - log.t[0]))[before[1:]]
                        for est in ESTIMATORS)
            sizes["u_noise"].append(float(np.std(u_c)))
            sizes["u_delta"].append(float(np.sqrt(np.mean((u_d - u_c) ** 2))))
        if fjoint == "j2":
            s = EstimatorSettings()
            zeta = log.tau_cmd[:, 1] - log.truth_series["tau_act_j2"]
            zf = lowpass(zeta, s.alpha, s.beta, float(log.t[1] - log.t[0]))
            k = np.searchsorted(log.t, log.truth_values["fault_time"] + np.array([0.010, 0.100]))
            sizes["fault"].setdefault(label, []).append(np.abs(zf[np.minimum(k, log.n_samples - 1)]))
    return rows, sizes


def print_table(rows: dict, runs_per_row: str, t_f: float) -> None:
    print("| j1's sensor | estimator | runs analysed | j2 delay glr, median / max ms | j2 false alarms glr "
          "| j2 delay sliding, median / max ms | j2 false alarms sliding | j2 bit-identical to healthy |")
    print("|---|---|---|---|---|---|---|---|")
    cases = sorted({c for c, _ in rows}, key=lambda c: (not c.startswith("healthy"), "j2 ramp" in c,
                                                         SENSORS.index(c) if c in SENSORS else 0, c))
    messages = []
    for est in ESTIMATORS:
        for label in cases:
            g = rows[(label, est)]["glr"]
            ran = f"{g['ok']}/{g['runs']}"
            if g["refused"]:
                messages.append(g["refused"])
                ran += f" (refused, exit {g['refused'][0]} [{len(messages)}])"
            cells = []
            for m in METHODS:
                c = rows[(label, est)][m]
                who = "j1: " if label.endswith("fault on j1") else ""
                if c["delay"]:
                    d = f"{who}{np.median(c['delay']):.0f} / {max(c['delay']):.0f}"
                    d += f" ({c['missed']} missed)" if c["missed"] else ""
                else:
                    d = f"— ({c['missed']} missed)" if c["missed"] else "—"
                cells += [d, str(c["false"]) if c["ok"] else "—"]
            same = "—" if label.startswith("healthy") else (f"{g['same']}/{g['ok']}" if g["ok"] else "—")
            if est == "distributed" and same != "—":
                same += " (by construction)"
            print(f"| {label} | {est} | {ran} | {' | '.join(cells)} | {same} |")
    print()
    for k, (_, text) in enumerate(messages, 1):
        print(f"[{k}] {text}")
    print(f"false alarms: alarm episodes on j2 ({runs_per_row}; no fault: the whole run; fault on j2: before "
          f"T_f = {t_f:g} s, the small ramps' in [{t_f - PHASE_S:g}, {t_f:g}] s). Delays over the runs with a fault "
          "on j2 (on j1 in the fault-on-j1 row).")


def print_sizes(sizes: dict) -> None:
    def med(key):
        v = sizes[key]
        return f"{np.median(v):.2g} (max {max(v):.2g})"

    print(f"j2 before T_f, healthy sensors, no fault (median over runs): δ_f = f * δ_2 RMS {med('delta_rms')} N·m, "
          f"peak {med('delta_peak')} N·m; residual RMS distributed {med('e_distributed')} N·m, centralized "
          f"{med('e_centralized')} N·m; ratio {np.median(np.divide(sizes['e_distributed'], sizes['e_centralized'])):.2f}")
    print(f"unfiltered (what glr tests): δ_2 RMS {med('u_delta')} N·m against the prediction error's noise, std "
          f"{med('u_noise')} N·m (centralized)")
    for kind in ("frozen", "slip"):
        print(f"j1 encoder {kind}: j2's centralized residual moves by max {med(kind)} N·m (median over runs)")
    print("filtered fault |f * ζ| on j2 10 ms / 100 ms after T_f (median over runs): "
          + ", ".join(f"{k} {np.median([x[0] for x in v]):.2g} / {np.median([x[1] for x in v]):.2g} N·m"
                      for k, v in sorted(sizes["fault"].items())))


def _delay(cell: dict) -> str:
    """median / max ms of a cell's delays, and how many runs missed."""
    text = f"{np.median(cell['delay']):.0f} / {max(cell['delay']):.0f}" if cell["delay"] else "—"
    return text + (f" ({cell['missed']} missed)" if cell["missed"] else "")


def print_summary(results: dict) -> None:
    """One line per rig and estimator: what knowing δ_f buys with j1 healthy, what j1's sensor costs."""
    print("| rig | estimator | δ_f RMS / peak, N·m | j2 residual RMS, N·m | j2 delay, faults of ϑ ≥ 1 N·m/s class, "
          "glr; sliding (median / max ms) | j2 ramp 0.02 N·m/s: glr; sliding | j2 ramp 0.005 N·m/s: glr; sliding "
          "| false alarms, j1 healthy: glr; sliding | false alarms, j1 slip: glr; sliding | j1 frozen: false alarms; "
          "residual moves by | j1 columns absent / NaN gap: runs analysed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for rig, (rows, sizes) in results.items():
        for est in ESTIMATORS:
            def cells(case, what, est=est, rows=rows):
                return "; ".join(what(rows[(case, est)][m]) for m in METHODS)

            healthy_false = "; ".join(str(sum(row[m]["false"] for (c, e), row in rows.items()
                                              if e == est and c.startswith("healthy"))) for m in METHODS)
            ramps = [cells(f"healthy, j2 ramp {r:g} N·m/s", _delay) for r in SMALL_RAMPS]
            moved = f"{np.median(sizes['frozen']):.2g} N·m" if est == "centralized" else "0 (by construction)"
            missing = " / ".join(f"{rows[(c, est)]['glr']['ok']}/{rows[(c, est)]['glr']['runs']}"
                                 for c in ("columns absent", "NaN gap"))
            print(f"| {rig} | {est} | {np.median(sizes['delta_rms']):.2g} / {np.median(sizes['delta_peak']):.2g} "
                  f"| {np.median(sizes[f'e_{est}']):.2g} | {cells('healthy', _delay)} | {ramps[0]} | {ramps[1]} "
                  f"| {healthy_false} | {cells('slip', lambda c: str(c['false']))} "
                  f"| {cells('frozen', lambda c: str(c['false']))}; {moved} | {missing} |")


def slip_scan(robot, counts=(16, 256, 1024, 4096, 8192, 16384)) -> list[tuple[int, float, int]]:
    """Per slip size (counts): the jump of j2's centralized residual and its glr false alarms, on
    the no-fault run of seed 0 (Table 5.1 rig) with the slip at 20 s."""
    log = fault_experiment(noise="realistic", seed=0)
    settings = EstimatorSettings(estimator="centralized")
    base = detect_multi(log, robot, [parse_threshold("glr")], estimator=settings, history=True)[0].joint("j2")
    out = []
    for c in counts:
        det = detect_multi(encoder_failure(log, robot, "j1", "slip", 20.0, counts=c), robot,
                           [parse_threshold("glr")], estimator=settings, history=True)[0].joint("j2")
        out.append((c, float(np.max(np.abs(det.e - base.e))), det.false_alarms or 0))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=None, help="seeds per rig (default 6, --quick 1)")
    ap.add_argument("--quick", action="store_true", help="12-s runs, T_f = 11 s, no slip scan (CI-like)")
    args = ap.parse_args()
    seeds = args.seeds or (1 if args.quick else 6)
    duration, t_f, window = (12.0, 11.0, (9.0, 10.5)) if args.quick else (30.0, 29.0, (11.0, 28.0))
    results = {}
    for rig, (robot, motion) in RIGS.items():
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            rows, sizes = results[rig] = study(rig, seeds, duration, t_f, window, Path(tmp))
        print(f"## rig {rig}: robot {Path(robot).stem}, motion {motion or 'the thesis reference'}; {seeds} seeds x "
              f"(no fault, fault on j1, fault on j2; kinds {', '.join(FAULT_KINDS)} in turn; j2 ramps "
              f"{', '.join(f'{r:g}' for r in SMALL_RAMPS)} N·m/s), {duration:g} s each, realistic noise, t_fail in "
              f"[{window[0]:g}, {window[1]:g}] s; {time.perf_counter() - start:.0f} s")
        print()
        print_table(rows, f"{2 * seeds} runs per row, {seeds} in the fault-on-j1 and small-ramp rows", t_f)
        print_sizes(sizes)
        print()
    print("## summary")
    print()
    print_summary(results)
    print()
    if args.quick:
        return
    robot = load_robot("mrr-2link")
    print("slip of j1's encoder at 20 s (Table 5.1 rig, seed 0, no fault), centralized j2: counts -> residual "
          "jump N·m, glr false alarms")
    for c, jump, fa in slip_scan(robot):
        print(f"  {c:6d} counts ({c * 360 / (4 * robot.sensors.encoder_lines * robot.joint('j1').gear_ratio):.4f}°"
              f" link): {jump:.2g} N·m, {fa} false alarm{'s' if fa != 1 else ''}")


if __name__ == "__main__":
    main()
