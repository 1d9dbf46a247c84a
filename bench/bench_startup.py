"""Start-up time: what a shell pipeline pays on every call, as ratios to peers of the same run.

Interleaved runs (each round runs every case once, in turn), medians printed:

- ``mrrtool --help`` and the ``--help`` of every command and sub-verb (found from the click group)
  against ``python -c "import numpy, pandas"`` run in the same rounds: the median of the rounds'
  ratios, wall and CPU time (target: at most 0.4x each: no numpy, numba or scipy at --help);
- ``mrrtool plan-path door.json`` against the same import (target: at most 1.5x);
- the warm start of the compiled kernels: in one process, the first short simulation (kernels
  loaded from numba's cache) minus the second (target: at most 0.3 s), next to numba's own floor:
  the first call of one trivial cached kernel (numba initialises its typing and target registries
  on first use, whatever the number of kernels);
- numba's first run: the same short simulation in a fresh process with an empty numba cache
  folder, minus the warm run of the same script (the one-off compile; target: at most 2 s, or the
  one-line note on stderr, whose presence is printed) -- ``--cold-rounds`` of the rounds run it;
- a home folder nobody can write to and no cache folder set: the same run must exit 0 (compiling
  without a cache, with its note); the read-only install itself is checked by tests/test_jit.py
  (a copy of the package with every write permission removed).

mrrtool's bytecode cache is compiled first, as an install does (``--as-is``: as found; with
PYTHONDONTWRITEBYTECODE=1 a working tree's edited modules are otherwise compiled on every run,
about 0.1 s of ``plan-path``). Figures only, no assertions. The machine is shared: figures
measured while other jobs run are pessimistic, the ratios less so.

    .venv/bin/python bench/bench_startup.py [--rounds 7] [--cold-rounds 1] [--help-rounds 5] [--as-is]
"""

from __future__ import annotations

import argparse
import os
import resource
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
    return _run(command)[0]


def _run(command: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) of ``command`` as a process of its own."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def help_commands() -> list[list[str]]:
    """``[]`` (``mrrtool --help``) and every command and sub-verb path, from the click group."""
    import click

    from mrrtool.cli import cli

    ctx = click.Context(cli)
    found: list[list[str]] = [[]]
    pending: list[tuple[list[str], click.Command]] = [([], cli)]
    while pending:
        path, group = pending.pop(0)
        for name in group.list_commands(ctx):
            sub = group.get_command(ctx, name)
            found.append([*path, name])
            if isinstance(sub, click.Group):
                pending.append(([*path, name], sub))
    return found


def _help_table(rounds: int) -> None:
    """Every ``--help`` beside the peer import, interleaved; the median ratio per command."""
    peer = [sys.executable, "-c", "import numpy, pandas"]
    cases = {" ".join(["mrrtool", *args, "--help"]): [EXE, *args, "--help"] for args in help_commands()}
    ratios: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    peers: list[tuple[float, float]] = []
    for _ in range(rounds):
        for name, command in cases.items():
            (pw, pc), (w, c) = _run(peer), _run(command)
            peers.append((pw, pc))
            ratios[name].append((w / pw, c / pc))
    print(f"--help as a ratio to `import numpy, pandas` in the same rounds (median of {rounds}; "
          f"peer {statistics.median(w for w, _ in peers) * 1e3:.0f} ms wall, "
          f"{statistics.median(c for _, c in peers) * 1e3:.0f} ms CPU; target <= 0.4x)")
    for name, values in ratios.items():
        wall, cpu = statistics.median(w for w, _ in values), statistics.median(c for _, c in values)
        print(f"  {name:<45} wall {wall:4.2f}x  cpu {cpu:4.2f}x{'' if max(wall, cpu) <= 0.4 else '  over'}")


def _seconds_printed(script: Path) -> float:
    out = subprocess.run([sys.executable, str(script)], check=True, capture_output=True, text=True)
    return float(out.stdout)


def _first_run(script: Path, **env: str) -> tuple[float, int, str]:
    """Wall time, exit code and stderr of ``script`` in a fresh process with the given
    environment (numba's and the user cache folder variables removed first)."""
    environment = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    environment.update(env)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=environment)
    return time.perf_counter() - t0, out.returncode, out.stderr


def _compile_package() -> None:
    """Write mrrtool's bytecode cache, as ``pip install`` does: with PYTHONDONTWRITEBYTECODE=1 and
    sources newer than their cache (a working tree), every timed run would compile them again."""
    import mrrtool

    subprocess.run([sys.executable, "-m", "compileall", "-q", str(Path(mrrtool.__file__).parent)],
                   check=True, capture_output=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--cold-rounds", type=int, default=1, help="rounds that also compile from an empty cache")
    parser.add_argument("--help-rounds", type=int, default=5, help="rounds of the --help table (0: skip it)")
    parser.add_argument("--as-is", action="store_true",
                        help="leave mrrtool's bytecode cache as found (default: compile it first, as an install does)")
    args = parser.parse_args()
    rounds = args.rounds
    if not args.as_is:
        _compile_package()
    print("mrrtool's bytecode: " + ("as found" if args.as_is else "compiled first, as an install does"))
    if args.help_rounds:
        _help_table(args.help_rounds)
    with tempfile.TemporaryDirectory() as tmp:
        warm_start, numba_floor = Path(tmp) / "warm_start.py", Path(tmp) / "numba_floor.py"
        warm_start.write_text(WARM_START)
        numba_floor.write_text(NUMBA_FLOOR)  # a file: numba caches only functions with a source file
        door = Path(tmp) / "door.json"
        door.write_text(subprocess.run([EXE, "estimate-door", "mrrtool/samples/door-task.csv.gz", "--json"],
                                       check=True, capture_output=True, text=True, cwd=ROOT).stdout)
        cases = {
            "import numpy, pandas": lambda: _wall([sys.executable, "-c", "import numpy, pandas"]),
            "mrrtool plan-path door.json": lambda: _wall([EXE, "plan-path", str(door), "-o",
                                                          str(Path(tmp) / "path.csv")]),
            "kernel warm start": lambda: _seconds_printed(warm_start),
            "numba floor": lambda: _seconds_printed(numba_floor),
        }
        for script in (warm_start, numba_floor):  # compile once if the cache is cold
            _seconds_printed(script)
        times: dict[str, list[float]] = {name: [] for name in cases}
        cold: list[tuple[float, float]] = []  # (cold process, warm process) wall times
        notes: list[str] = []
        for r in range(rounds):
            for name, run in cases.items():
                times[name].append(run())
            if r < args.cold_rounds:
                empty = tempfile.mkdtemp(dir=tmp, prefix="numba-cold-")
                wall, code, err = _first_run(warm_start, NUMBA_CACHE_DIR=empty)
                if code:
                    raise SystemExit(f"cold run failed (exit {code}): {err.strip()[-300:]}")
                cold.append((wall, _first_run(warm_start, NUMBA_CACHE_DIR=empty)[0]))
                notes.append(next((line for line in err.splitlines() if "compiling" in line), ""))
        blocker = Path(tmp) / "not-a-folder"
        blocker.write_text("")  # a home below a regular file: nobody can create it
        _, unwritable_code, unwritable_err = _first_run(warm_start, HOME=str(blocker / "home"))
    median = {name: statistics.median(values) for name, values in times.items()}
    peer = median["import numpy, pandas"]
    print(f"median of {rounds} interleaved rounds")
    print(f"  import numpy, pandas          {peer * 1e3:7.0f} ms  (peer)")
    name = "mrrtool plan-path door.json"
    print(f"  {name:<29} {median[name] * 1e3:7.0f} ms  {median[name] / peer:4.2f}x the peer (target <= 1.5x)")
    print(f"  kernel warm start (cache load) {median['kernel warm start'] * 1e3:6.0f} ms  (target <= 300 ms)")
    print(f"  numba floor (one trivial kernel) {median['numba floor'] * 1e3:4.0f} ms  "
          f"-> warm start {median['kernel warm start'] / median['numba floor']:.2f}x numba's floor")
    if cold:
        compile_s = statistics.median(c - w for c, w in cold)
        print(f"  numba first run (empty cache)  {statistics.median(c for c, _ in cold):7.2f} s, of which compiling "
              f"{compile_s:.2f} s ({compile_s / statistics.median(w for _, w in cold):.1f}x the warm run of the "
              f"same script; target <= 2 s or a note); note on stderr: "
              + (f"yes ({notes[0].strip()!r})" if all(notes) else "NO"))
    note = next((line.strip() for line in unwritable_err.splitlines() if "compiling" in line), "none")
    print(f"  unwritable home, no cache folder set: exit {unwritable_code} (target 0), note: {note!r}; "
          "read-only install: tests/test_jit.py")


if __name__ == "__main__":
    main()
