"""Start-up time: what a shell pipeline pays on every call, as ratios to peers of the same run.

Interleaved runs (each round runs every case once, in turn), medians printed:

- ``mrrtool --help`` against ``python -c "import numpy, pandas"`` (target: at most 1.0x);
- ``mrrtool plan-path door.json`` against the same import (target: at most 1.5x);
- the warm start of the compiled kernels: in one process, the first short simulation (kernels
  loaded from numba's cache) minus the second (target: at most 0.3 s), next to numba's own floor:
  the first call of one trivial cached kernel (numba initialises its typing and target registries
  on first use, whatever the number of kernels).

Figures only, no assertions. The machine is shared: figures measured while other jobs run are
pessimistic, the ratios less so.

    .venv/bin/python bench/bench_startup.py [--rounds 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXE = str(Path(sys.executable).with_name("mrrtool"))
WARM_START = """\
import time
from mrrtool.sim.scenarios import fault_experiment
t0 = time.perf_counter(); fault_experiment(duration=0.01)
t1 = time.perf_counter(); fault_experiment(duration=0.01)
print(2 * t1 - t0 - time.perf_counter())
"""
NUMBA_FLOOR = """\
import time, numba
@numba.njit(cache=True)
def one(x):
    return x + 1.0
t0 = time.perf_counter(); one(1.0)
print(time.perf_counter() - t0)
"""


def _wall(command: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0


def _seconds_printed(script: Path) -> float:
    out = subprocess.run([sys.executable, str(script)], check=True, capture_output=True, text=True)
    return float(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    rounds = parser.parse_args().rounds
    with tempfile.TemporaryDirectory() as tmp:
        warm_start, numba_floor = Path(tmp) / "warm_start.py", Path(tmp) / "numba_floor.py"
        warm_start.write_text(WARM_START)
        numba_floor.write_text(NUMBA_FLOOR)  # a file: numba caches only functions with a source file
        door = Path(tmp) / "door.json"
        door.write_text(subprocess.run([EXE, "estimate-door", "data/samples/door-task.csv.gz", "--json"],
                                       check=True, capture_output=True, text=True, cwd=ROOT).stdout)
        cases = {
            "import numpy, pandas": lambda: _wall([sys.executable, "-c", "import numpy, pandas"]),
            "mrrtool --help": lambda: _wall([EXE, "--help"]),
            "mrrtool plan-path door.json": lambda: _wall([EXE, "plan-path", str(door), "-o",
                                                          str(Path(tmp) / "path.csv")]),
            "kernel warm start": lambda: _seconds_printed(warm_start),
            "numba floor": lambda: _seconds_printed(numba_floor),
        }
        for script in (warm_start, numba_floor):  # compile once if the cache is cold
            _seconds_printed(script)
        times: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(rounds):
            for name, run in cases.items():
                times[name].append(run())
    median = {name: statistics.median(values) for name, values in times.items()}
    peer = median["import numpy, pandas"]
    print(f"median of {rounds} interleaved rounds")
    print(f"  import numpy, pandas          {peer * 1e3:7.0f} ms  (peer)")
    for name, target in (("mrrtool --help", 1.0), ("mrrtool plan-path door.json", 1.5)):
        print(f"  {name:<29} {median[name] * 1e3:7.0f} ms  {median[name] / peer:4.2f}x the peer "
              f"(target <= {target}x)")
    print(f"  kernel warm start (cache load) {median['kernel warm start'] * 1e3:6.0f} ms  (target <= 300 ms)")
    print(f"  numba floor (one trivial kernel) {median['numba floor'] * 1e3:4.0f} ms  "
          f"-> warm start {median['kernel warm start'] / median['numba floor']:.2f}x numba's floor")


if __name__ == "__main__":
    main()
