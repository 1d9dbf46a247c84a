"""The bundled sample logs: what they are, how the simulator makes them, where they are found.

``sample_specs`` lists the samples (scenario, parameters, what the demo uses each for);
``make_samples`` simulates them into a folder with its ``manifest.json`` (``scripts/make_samples.py``,
``mrrtool demo --simulate``). The samples are package data, ``mrrtool/samples/``: ``samples_dir``
finds them with ``importlib.resources`` in every install (wheel, ``--user``, pipx, ``-e``, the
source tree); ``find_samples`` also honours ``$MRRTOOL_SAMPLES``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import BadInput, InvalidParameter, UsageError

if TYPE_CHECKING:
    from ..log import JointLog

MANIFEST = "manifest.json"

#: decimals kept per signal in the samples: far below each sensor's resolution or noise
#: (encoder 3.8e-6 rad, torque-sensor sigma 0.02 N m, wrist 0.2 N, odometry 1 mm), so the
#: analyses see the same data, and gzip sees fewer meaningless digits (about 2.5x smaller).
SAMPLE_DECIMALS = {"q": 8, "dq": 6, "tau_cmd": 6, "tau_s": 5, "q_des": 8, "base": 5, "wrench": 4}


@dataclass(frozen=True)
class SampleSpec:
    """One bundled sample: which scenario made it and what the demo uses it for."""

    file: str
    roles: tuple[str, ...]
    title: str
    scenario: str
    params: dict[str, Any]
    truth_series: bool = False  # keep ground-truth time series (door angle...) in the file
    rate_hz: float | None = None  # decimate to this rate (None: as simulated)


def sample_specs(seed: int = 1) -> list[SampleSpec]:
    """The bundled samples: short runs (fault near the end), one small log per format."""
    fault = dict(duration=10.5, fault_time=9.5, seed=seed)
    return [
        SampleSpec("friction-sweep.csv.gz", ("friction",), "friction sweep, mrr-2link",
                   "friction_sweep", dict(duration=30.0, seed=seed + 1)),
        SampleSpec("passive-test.csv.gz", ("passive",), "passive-mode test, mrr-2link j1",
                   "passive_test", dict(robot="mrr-2link", joint="j1", duration=10.0, seed=seed + 2)),
        SampleSpec("fault-free.csv.gz", ("replay", "faults"), "fault experiment, no fault (hand pulse at 8 s)",
                   "fault_experiment", dict(duration=10.5, seed=seed + 3)),
        SampleSpec("fault-free-swinging.csv.gz", ("faults",), "fault experiment, free-swinging j1 at 9.5 s",
                   "fault_experiment", dict(fault="free-swinging", fault_joint="j1", **fault)),
        SampleSpec("fault-ramp.csv.gz", ("faults",), "fault experiment, ramp 1 N·m/s on j2 at 9.5 s",
                   "fault_experiment", dict(fault="ramp", fault_joint="j2", ramp_rate=1.0, **fault)),
        SampleSpec("fault-saturated.csv.gz", ("faults",), "fault experiment, saturated j1 at 9.5 s",
                   "fault_experiment", dict(fault="saturated", fault_joint="j1", **fault)),
        SampleSpec("door-task.csv.gz", ("door", "door-task"), "door task, multi-mode, mobile-mrr",
                   "door_task", dict(seed=seed + 4), truth_series=True, rate_hz=50.0),
        SampleSpec("door-task-all-active.csv.gz", ("door-task",), "door task, all-active, 2 cm base error",
                   "door_task", dict(seed=seed + 4, all_active=True, base_error=0.02), truth_series=True,
                   rate_hz=50.0),
        SampleSpec("formats/fault-free-excerpt.bag", ("formats",), "2 s excerpt at 100 Hz (ROS1 bag)",
                   "excerpt", dict(of="fault-free.csv.gz", seconds=2.0), rate_hz=100.0),
        SampleSpec("formats/fault-free-excerpt.mcap", ("formats",), "2 s excerpt at 100 Hz (ROS2 MCAP)",
                   "excerpt", dict(of="fault-free.csv.gz", seconds=2.0), rate_hz=100.0),
        SampleSpec("formats/fault-free-excerpt.db3", ("formats",), "2 s excerpt at 100 Hz (ROS2 sqlite3)",
                   "excerpt", dict(of="fault-free.csv.gz", seconds=2.0), rate_hz=100.0),
        SampleSpec("formats/fault-free-excerpt.csv", ("formats",), "2 s excerpt at 100 Hz (CSV)",
                   "excerpt", dict(of="fault-free.csv.gz", seconds=2.0), rate_hz=100.0),
    ]


def simulate_sample(spec: SampleSpec, folder: str | Path | None = None) -> JointLog:
    """The JointLog of one sample; an excerpt reads its source sample back from ``folder``."""
    p = dict(spec.params)
    if spec.scenario == "excerpt":
        from ..io import read_log

        src_path = Path(folder or ".") / p["of"]
        if not src_path.is_file():
            raise UsageError(f"sample {spec.file}: excerpt of {p['of']} needs that sample first")
        src = read_log(src_path)
        return src.window(src.t[0], src.t[0] + p["seconds"])
    if spec.scenario == "door_task":
        from .door_task import simulate_door_task

        return simulate_door_task(**p)
    from ..sim import scenarios

    log: JointLog = getattr(scenarios, spec.scenario)(**p)
    return log


def prepare_sample(log: JointLog, spec: SampleSpec) -> JointLog:
    """Decimate, drop truth series (unless kept), round to SAMPLE_DECIMALS."""
    import numpy as np

    if spec.rate_hz and log.rate_hz > spec.rate_hz * 1.01:
        step = int(round(log.rate_hz / spec.rate_hz))
        log = log.select(np.arange(0, log.n_samples, step))
    truth = log.truth if spec.truth_series else log.truth_values
    changes: dict[str, Any] = {"truth": truth}
    for name, dec in SAMPLE_DECIMALS.items():
        value = getattr(log, name)
        if value is not None:
            changes[name] = np.round(value, dec)
    meta = dict(log.meta)
    meta["sample"] = {"file": spec.file, "title": spec.title, "decimals": SAMPLE_DECIMALS,
                      "rate_hz": spec.rate_hz, "truth_series_kept": spec.truth_series}
    changes["meta"] = meta
    return log.replace(**changes)


def make_sample(spec: SampleSpec, folder: str | Path) -> dict:
    """Simulate, prepare and write one sample; return its manifest entry."""
    from ..io import write_log
    from ..io.csvlog import sidecar_path
    from ..results import sha256_of

    path = Path(folder) / spec.file
    path.parent.mkdir(parents=True, exist_ok=True)
    write_log(prepare_sample(simulate_sample(spec, folder), spec), path)
    entry = {"file": spec.file, "roles": list(spec.roles), "title": spec.title, "scenario": spec.scenario,
             "params": spec.params, "rate_hz": spec.rate_hz, "bytes": path.stat().st_size,
             "sha256": sha256_of(path)}
    sidecar = sidecar_path(path)
    if sidecar.is_file():  # a CSV's start time, truth and metadata
        entry["sidecar"] = {"file": str(sidecar.relative_to(folder)), "bytes": sidecar.stat().st_size,
                            "sha256": sha256_of(sidecar)}
    return entry


def make_samples(folder: str | Path, *, seed: int = 1, specs: Sequence[SampleSpec] | None = None,
                 on_done: Callable[[SampleSpec, Path], None] | None = None, workers: int = 1) -> dict:
    """Simulate every sample into ``folder`` and write its ``manifest.json``; return the manifest.

    Simulations run on ``workers`` processes; excerpts are cut afterwards from the written files.
    """
    from .. import __version__
    from ..output import dumps, write_text

    folder = Path(folder)
    specs = list(specs or sample_specs(seed))
    entries: dict[str, dict] = {}

    def finish(spec: SampleSpec, entry: dict) -> None:
        entries[spec.file] = entry
        if on_done:
            on_done(spec, folder / spec.file)

    first = [s for s in specs if s.scenario != "excerpt"]
    if workers > 1 and len(first) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(first))) as pool:
            futures = [(spec, pool.submit(make_sample, spec, folder)) for spec in first]
            for spec, fut in futures:
                finish(spec, fut.result())
    else:
        for spec in first:
            finish(spec, make_sample(spec, folder))
    for spec in specs:
        if spec.scenario == "excerpt":
            finish(spec, make_sample(spec, folder))
    manifest = {"schema": "mrrtool.samples/1",
                "made_by": "scripts/make_samples.py (mrrtool.experiments.samples.make_samples)",
                "mrrtool_version": __version__, "seed": seed, "decimals": SAMPLE_DECIMALS,
                "samples": [entries[s.file] for s in specs]}
    write_text(folder / MANIFEST, dumps(manifest) + "\n")
    return manifest


def samples_dir() -> Path:
    """The folder of the bundled sample logs (``mrrtool/samples/``, with its ``manifest.json``).

    Found with :mod:`importlib.resources`, so it is the installed package's folder whichever way
    mrrtool was installed. Raises BadInput when the install has no samples there.

    Examples
    --------
    >>> import mrrtool
    >>> (mrrtool.samples_dir() / "manifest.json").is_file()
    True
    """
    from importlib.resources import files

    folder = Path(str(files("mrrtool") / "samples"))
    if not (folder / MANIFEST).is_file():
        raise BadInput(f"{folder}: the bundled samples are not installed (no {MANIFEST} there)")
    return folder


def find_samples(folder: str | Path | None = None) -> Path | None:
    """The folder holding the samples' manifest: ``folder`` (must have one), else
    $MRRTOOL_SAMPLES (must have one), else the package's (``samples_dir``); None when there is none."""
    hint = f"no {MANIFEST} there (make one with scripts/make_samples.py)"
    if folder:
        if not (Path(folder) / MANIFEST).is_file():
            raise InvalidParameter("folder", f"{folder}: {hint}")
        return Path(folder)
    env = os.environ.get("MRRTOOL_SAMPLES")
    if env:
        if not (Path(env) / MANIFEST).is_file():
            raise UsageError(f"$MRRTOOL_SAMPLES={env}: {hint}")
        return Path(env)
    try:
        return samples_dir()
    except BadInput:
        return None


def load_manifest(folder: Path) -> dict:
    """The manifest of the samples in ``folder``; BadInput if unreadable or of another schema."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise BadInput(f"{folder / MANIFEST}: cannot read the samples manifest: {err}") from None
    if data.get("schema") != "mrrtool.samples/1":
        raise BadInput(f"{folder / MANIFEST}: expected schema mrrtool.samples/1, found {data.get('schema')!r}")
    return data


def compare_logs(a: JointLog, b: JointLog) -> float:
    """Largest |a − b| over the time base and every signal both logs carry (inf if shapes differ)."""
    import numpy as np

    if a.n_samples != b.n_samples or a.joint_names != b.joint_names:
        return float("inf")
    diffs = [float(np.max(np.abs(a.t - b.t)))]
    for name in ("q", "dq", "tau_cmd", "tau_s", "q_des", "mode", "base", "wrench"):
        x, y = getattr(a, name), getattr(b, name)
        if x is not None and y is not None:
            diffs.append(float(np.max(np.abs(x - y))))
        elif (x is None) != (y is None):
            return float("inf")
    return max(diffs)
