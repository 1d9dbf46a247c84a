"""CSV read speed: ``mrrtool.read_log`` against ``pandas.read_csv`` on the same canonical file.

The 6-joint JointState recording of ``bench_read.py`` (``--n`` rows at 1 kHz, position, velocity
and torque: 19 float columns written with Python's shortest round-trip repr) is read in fresh
interpreters, timed after the imports, in interleaved rounds (each round runs every case once, in
turn); medians of the wall time printed, each as a ratio to the faster peer of the same run
(target: at most 1.2x), and of the CPU time (less disturbed by other jobs on a shared machine).
Peers: ``pandas.read_csv`` with the C engine (its default float converter, and
``float_precision="round_trip"``), with the pyarrow engine when pyarrow is installed, and
``polars.read_csv`` when polars is installed (neither is a dependency; the fastest peer is the
reference). ``--before DIR`` (a folder with an older ``mrrtool`` package) adds that code as a
case of the same rounds. Every case's values are checked to be bit-identical to the file's
repr text (the 17-digit round trip). Figures only; the machine is shared, so absolute figures
measured while other jobs run are pessimistic, the ratios less so.

    .venv/bin/python bench/bench_csv.py [--n 600000] [--rounds 5] [--before DIR]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

CASES = {
    "pandas c round_trip": "pandas-rt",
    "pandas c default": "pandas",
    "pandas pyarrow": "pyarrow",
    "polars read_csv": "polars",
    "mrrtool read_log": "mrrtool",
}


def measure(kind: str, path: str) -> None:
    """Run in a subprocess: one read, print seconds and a checksum of the float bits."""
    import numpy as np
    import pandas as pd

    if kind == "mrrtool":
        import mrrtool.io.csvlog  # noqa: F401 -- the reader's own module, imported like pandas above
        from mrrtool.io import read_log

        t0, c0 = time.perf_counter(), time.process_time()
        log = read_log(path)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        block = np.column_stack([c for name, c in log.columns().items() if name != "time"])
    elif kind == "polars":
        import polars as pl

        t0, c0 = time.perf_counter(), time.process_time()
        frame = pl.read_csv(path)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        block = frame.drop("time").to_numpy()
    else:
        options = {"pandas-rt": {"engine": "c", "float_precision": "round_trip"},
                   "pandas": {"engine": "c"}, "pyarrow": {"engine": "pyarrow"}}[kind]
        t0, c0 = time.perf_counter(), time.process_time()
        frame = pd.read_csv(path, **options)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        block = frame.drop(columns="time").to_numpy()
    bits = np.ascontiguousarray(block).view(np.uint64)
    print(json.dumps({"seconds": seconds, "cpu": cpu, "rows": int(block.shape[0]),
                      "checksum": int(np.bitwise_xor.reduce(bits * np.uint64(2654435761), axis=None))}))


def exact_checksum(path: Path, rows: int) -> int:
    """The checksum of the first ``rows`` rows' values parsed with Python's exact ``float``."""
    import numpy as np

    with open(path) as fh:
        fh.readline()
        values = [[float(x) for x in line.split(",")[1:]] for _, line in zip(range(rows), fh)]
    bits = np.asarray(values).view(np.uint64)
    return int(np.bitwise_xor.reduce(bits * np.uint64(2654435761), axis=None))


def run(kind: str, path: Path, tree: str | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=tree) if tree else None
    out = subprocess.run([sys.executable, __file__, "--measure", kind, str(path)], check=True,
                         capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=600_000, help="rows (default 600 000 = 10 min at 1 kHz)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--before", help="folder with an older mrrtool package, measured in the same rounds")
    parser.add_argument("--measure", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        return measure(*args.measure)
    from bench_read import generate

    path = generate(args.n)["csv"]
    optional = {"pyarrow": "pyarrow", "polars": "polars"}  # peers run only where installed
    cases = {name: (kind, None) for name, kind in CASES.items()
             if kind not in optional or importlib.util.find_spec(optional[kind]) is not None}
    if args.before:
        cases["mrrtool before"] = ("mrrtool", args.before)
    times: dict[str, list[float]] = {name: [] for name in cases}
    cpu: dict[str, list[float]] = {name: [] for name in cases}
    sums: dict[str, set[int]] = {name: set() for name in cases}
    for _ in range(args.rounds):
        for name, (kind, tree) in cases.items():
            r = run(kind, path, tree)
            times[name].append(r["seconds"])
            cpu[name].append(r["cpu"])
            sums[name].add(r["checksum"])
    median = {name: statistics.median(v) for name, v in times.items()}
    cpu_median = {name: statistics.median(v) for name, v in cpu.items()}
    peers = [n for n in cases if not n.startswith("mrrtool")]
    fastest = min(peers, key=median.__getitem__)
    size = path.stat().st_size
    print(f"CSV read of {path.name} ({size / 1e6:.0f} MB, {args.n} rows x 19 floats); nproc={os.cpu_count()}, "
          f"medians of {args.rounds} interleaved rounds; peer: {fastest}")
    for name in cases:
        print(f"  {name:<22} {median[name]:7.3f} s  {args.n / median[name] / 1e6:5.2f} M rows/s  "
              f"{median[name] / median[fastest]:5.2f}x the peer   CPU {cpu_median[name]:6.3f} s "
              f"{cpu_median[name] / cpu_median[fastest]:5.2f}x")
    mrrtool_sum = sums["mrrtool read_log"]
    small = exact_checksum(path, args.n)
    print("exact (bits equal to Python's float of the repr text): "
          + ", ".join(f"{n}: {'yes' if sums[n] == {small} else 'NO'}" for n in cases)
          + ("" if len(mrrtool_sum) == 1 else " (mrrtool differed between rounds!)"))
    print(f"load average after the run: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
