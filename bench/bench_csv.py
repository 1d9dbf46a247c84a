"""CSV read speed and memory: ``mrrtool.read_log`` against pandas and polars on the same files.

The 6-joint JointState recording of ``bench_read.py`` (``--n`` rows at 1 kHz, position, velocity
and torque: 19 float columns written with Python's shortest round-trip repr) as ``.csv`` and as
``.csv.gz`` (gzip level 6 of the same text) is read in fresh interpreters, each timed after its
imports and a warm-up read of the same format (15 000 rows), mrrtool's after numba's start-up
(as in any process that ran one of its kernels, where its compiled CSV parser is used whatever
the file's size), in interleaved rounds (each round runs every case once, in turn). Printed per
file: medians of the wall time and of the CPU time, each also as ratios to ``pandas.read_csv``
(C engine) and ``polars.read_csv`` measured in the same rounds (polars only where installed:
``pip install polars``, not a dependency), and of the peak resident memory above the reader's
baseline, also as a ratio to the bytes of the arrays read (19 columns of float64); then
mrrtool's ratios to the faster peer, and the median time of the first read of each (but polars)
in a fresh interpreter, imports included (mrrtool's, below ``csvlog.KERNEL_BYTES``, on the
pandas path: numba not started). ``--before DIR`` (a folder with an older ``mrrtool`` package,
e.g. from ``git archive``) adds that code as a case of the same rounds. Every case's values are
checked to be bit-identical to Python's ``float`` of the file's text (the 17-digit round trip).
mrrtool's read includes the input's sha256, taken in the same pass (the ``--json`` inputs).
Figures only; on a shared machine, absolute figures measured while other jobs run are
pessimistic, the ratios less so.

    .venv/bin/python bench/bench_csv.py [--n 600000] [--rounds 5] [--before DIR]
"""

from __future__ import annotations

import argparse
import gzip
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

CASES = {"pandas read_csv": "pandas", "polars read_csv": "polars", "mrrtool read_log": "mrrtool"}
WARM_ROWS = 15_000  # the warm-up file: about 5 MB of text


def _read(kind: str, path: str):
    """One read of ``path`` by ``kind``: what the reader returns."""
    if kind == "mrrtool":
        from mrrtool.io import read_log

        return read_log(path)
    if kind == "polars":
        import polars as pl

        return pl.read_csv(path)
    import pandas as pd

    return pd.read_csv(path)


def _block(kind: str, result):
    """The float values (N, 18) of a read, time left out."""
    import numpy as np

    if kind == "mrrtool":
        return np.column_stack([c for name, c in result.columns().items() if name != "time"])
    return result.drop("time").to_numpy() if kind == "polars" else result.drop(columns="time").to_numpy()


def _start_numba() -> None:
    """numba started (its registries loaded), as by any analysis's first kernel: mrrtool's compiled
    CSV parser is then used whatever the file's size (``csv_blocks.compiled_code_runs``)."""
    from mrrtool.io.csvlog import parse_float_csv

    parse_float_csv(b"a\n1.5\n", 2, ["a"], [[0]], kernel=True)


def measure(kind: str, path: str, warm: str) -> None:
    """Run in a subprocess: a warm-up read of ``warm``, then one timed read of ``path``; print
    seconds, CPU seconds, peak RSS above the baseline and a checksum of the float bits."""
    import numpy as np
    from bench_read import _rss, _vm_hwm

    if warm != "-":  # "-": the first read of the interpreter, its imports timed with it
        if kind == "mrrtool" and importlib.util.find_spec("mrrtool.io.csv_kernel"):
            _start_numba()
        _read(kind, warm)
    baseline = _rss()
    t0, c0 = time.perf_counter(), time.process_time()
    result = _read(kind, path)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    peak = _vm_hwm() - baseline
    block = _block(kind, result)
    bits = np.ascontiguousarray(block).view(np.uint64)
    print(json.dumps({"seconds": seconds, "cpu": cpu, "rows": int(block.shape[0]), "peak": peak,
                      "arrays": int(block.shape[0]) * (block.shape[1] + 1) * 8,
                      "checksum": int(np.bitwise_xor.reduce(bits * np.uint64(2654435761), axis=None))}))


def exact_checksum(path: Path, rows: int) -> int:
    """The checksum of the first ``rows`` rows' values parsed with Python's exact ``float``."""
    import numpy as np

    with open(path) as fh:
        fh.readline()
        values = [[float(x) for x in line.split(",")[1:]] for _, line in zip(range(rows), fh)]
    bits = np.asarray(values).view(np.uint64)
    return int(np.bitwise_xor.reduce(bits * np.uint64(2654435761), axis=None))


def gzipped(path: Path) -> Path:
    """``path`` gzip-compressed (level 6) beside it, made once; no sidecar (the values are the CSV's)."""
    out = path.with_name(path.name + ".gz")
    if not out.exists():
        t = time.perf_counter()
        part = out.with_name(out.name + ".part")
        with open(path, "rb") as src, gzip.GzipFile(part, "wb", compresslevel=6, mtime=0) as dst:
            shutil.copyfileobj(src, dst, 1 << 22)
        part.rename(out)
        print(f"wrote {out} ({out.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    return out


def run(kind: str, path: Path, warm: Path, tree: str | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=tree) if tree else None
    out = subprocess.run([sys.executable, __file__, "--measure", kind, str(path), str(warm)], check=True,
                         capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=600_000, help="rows (default 600 000 = 10 min at 1 kHz)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--before", help="folder with an older mrrtool package, measured in the same rounds")
    parser.add_argument("--measure", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        return measure(*args.measure)
    from bench_read import generate

    plain, warm = generate(args.n)["csv"], generate(WARM_ROWS)["csv"]
    files = {".csv": (plain, warm), ".csv.gz": (gzipped(plain), gzipped(warm))}
    cases = {name: (kind, None) for name, kind in CASES.items()
             if kind != "polars" or importlib.util.find_spec("polars") is not None}
    if args.before:
        cases["mrrtool before"] = ("mrrtool", args.before)
    keys = [(ext, name) for ext in files for name in cases]
    figures: dict[tuple[str, str], list[dict]] = {key: [] for key in keys}
    firsts: dict[tuple[str, str], list[float]] = {(ext, name): [] for ext in files for name in cases
                                                  if name != "polars read_csv"}
    for _ in range(args.rounds):
        for ext, name in keys:
            kind, tree = cases[name]
            figures[ext, name].append(run(kind, *files[ext], tree))
        for ext, name in firsts:
            kind, tree = cases[name]
            firsts[ext, name].append(run(kind, files[ext][0], Path("-"), tree)["seconds"])
    small = exact_checksum(plain, args.n)
    peers = [name for name in cases if name in CASES and CASES[name] != "mrrtool"]
    print(f"CSV read, {args.n} rows x 19 floats; nproc={os.cpu_count()}, medians of {args.rounds} interleaved "
          f"rounds; wall and CPU time, each also as ratios to {' and '.join(CASES[p] for p in peers)} in the same "
          "rounds; peak: resident memory above the reader's baseline, and as a ratio to the arrays' bytes")
    for ext, (path, _) in files.items():
        med = {name: {k: statistics.median(r[k] for r in figures[ext, name]) for k in ("seconds", "cpu", "peak")}
               for name in cases}
        arrays = figures[ext, "mrrtool read_log"][0]["arrays"]
        print(f"{path.name} ({path.stat().st_size / 1e6:.0f} MB; arrays {arrays / 1e6:.0f} MB)")
        for name in cases:
            m = med[name]
            wall = " ".join(f"{m['seconds'] / med[peer]['seconds']:5.2f}x" for peer in peers)
            cpu = " ".join(f"{m['cpu'] / med[peer]['cpu']:5.2f}x" for peer in peers)
            exact = {r["checksum"] for r in figures[ext, name]} == {small}
            print(f"  {name:<18} wall {m['seconds']:6.3f} s {wall}   CPU {m['cpu']:6.3f} s {cpu}   "
                  f"peak {m['peak'] / 1e6:5.0f} MB {m['peak'] / arrays:4.2f}x arrays   exact: {'yes' if exact else 'NO'}")
        fastest = min(peers, key=lambda peer: med[peer]["seconds"])
        ours = med["mrrtool read_log"]
        print(f"  mrrtool / the faster peer ({fastest}): wall {ours['seconds'] / med[fastest]['seconds']:.2f}x, "
              f"CPU {ours['cpu'] / med[fastest]['cpu']:.2f}x; peak {ours['peak'] / arrays:.2f}x the arrays")
        first = {name: statistics.median(firsts[e, name]) for e, name in firsts if e == ext}
        print("  first read in a fresh interpreter (imports, no numba start-up before it): "
              + ", ".join(f"{name} {seconds:.3f} s" for name, seconds in first.items()))
    print(f"load average after the run: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
