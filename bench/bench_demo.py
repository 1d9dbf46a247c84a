"""How long `mrrtool demo` takes, per analysis and in total (the demo's budget: under a minute
on a 2-core machine). Prints figures, asserts nothing. The machine may be shared: figures
measured while other work runs are pessimistic.

    .venv/bin/python bench/bench_demo.py [--simulate] [--jobs N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from mrrtool.demo import build_report, demo_jobs
from mrrtool.experiments.samples import find_samples, load_manifest, make_samples
from mrrtool.report import write_report


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--simulate", action="store_true", help="time simulating the samples too")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    print(f"cpus available: {len(os.sched_getaffinity(0))}, load average: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        if args.simulate or find_samples() is None:
            folder = f"{tmp}/logs"
            manifest = make_samples(folder, seed=1)
            print(f"simulate samples: {time.perf_counter() - t0:6.2f} s")
        else:
            folder = find_samples()
            manifest = load_manifest(folder)
        t1 = time.perf_counter()
        report = build_report(demo_jobs(manifest, folder), "bench", workers=args.jobs)
        t2 = time.perf_counter()
        paths = write_report(report, f"{tmp}/out")
        t3 = time.perf_counter()
        for s in report.sections:
            sec = f"{s.seconds:6.2f} s" if s.seconds is not None else "   (in the one above)"
            print(f"  {s.title:45s} {s.status:8s} {sec}  {len(s.figures)} figure(s)")
        size = paths["html"].stat().st_size
        print(f"analyses ({args.jobs} workers): {t2 - t1:6.2f} s")
        print(f"write report:          {t3 - t2:6.2f} s  (report.html {size / 1e6:.2f} MB)")
        print(f"demo total:            {t3 - t0:6.2f} s")


if __name__ == "__main__":
    main()
