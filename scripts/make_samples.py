"""Regenerate the bundled sample logs in mrrtool/samples/ (reproducible: fixed seeds).

    .venv/bin/python scripts/make_samples.py [--out mrrtool/samples] [--seed 1]

Every sample comes from mrrtool's own simulator (``mrrtool.experiments.samples.sample_specs`` lists them:
scenario, parameters, what the demo uses each for); ``manifest.json`` records each file's
size and sha256. Signals are rounded far below sensor resolution (``SAMPLE_DECIMALS``) and the
ground-truth time series dropped (except door-task) to keep the set small (about 3-4 MB).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from mrrtool.experiments.samples import MANIFEST, make_samples

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "mrrtool" / "samples"), help="output folder")
    ap.add_argument("--seed", type=int, default=1, help="base seed of the simulations")
    ap.add_argument("--jobs", type=int, default=2, help="simulations run in parallel")
    args = ap.parse_args()
    out = Path(args.out)
    if out.exists():  # start clean so no stale sample survives
        for child in out.iterdir():
            if child.is_dir():
                shutil.rmtree(child)
            elif child.name == MANIFEST or child.suffix in (".gz", ".csv", ".mcap", ".db3", ".bag"):
                child.unlink()
    start = time.perf_counter()

    def done(spec, path):
        print(f"{path.stat().st_size / 1e3:8.1f} kB  {spec.file:36s} {spec.title}", file=sys.stderr)

    manifest = make_samples(out, seed=args.seed, on_done=done, workers=args.jobs)
    total = sum(e["bytes"] for e in manifest["samples"])
    print(f"{len(manifest['samples'])} samples, {total / 1e6:.2f} MB in {out} "
          f"({time.perf_counter() - start:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
