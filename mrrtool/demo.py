"""The whole story in one run: every analysis on the bundled samples (or fresh simulations),
assembled into one report (``mrrtool demo``, ``mrrtool report``).

An ``AnalysisJob`` names one analysis (``kind``), the logs it reads, the robot and the
parameters. ``run_job`` reads the logs, calls the analysis' library function and its plot
functions (``mrrtool/plots/*.py``) — the same ones the single commands use — and returns the
report ``Section``s. A job that fails becomes a ``failed`` section; the others still run.
``run_jobs`` runs jobs on a small process pool (each job is independent).

Samples: ``data/samples/`` holds ``manifest.json`` (written by ``scripts/make_samples.py``)
naming each sample's role; ``find_samples()`` looks in ``$MRRTOOL_SAMPLES``, the source
checkout, and ``<prefix>/share/mrrtool/samples`` (where ``pip install .`` puts them).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import BadInput, MrrError, UsageError
from .report import Report, ReportFigure, Section, failed_section, fmt, make_report, section_from_result
from .robot import BUILTIN, RobotModel, load_robot, robot_to_toml

MANIFEST = "manifest.json"


@dataclass(frozen=True)
class AnalysisJob:
    """One analysis to run and present: ``kind`` is a key of ``RUNNERS``."""

    kind: str
    key: str
    title: str
    logs: tuple[str, ...]
    robot: str | None = None
    params: dict[str, Any] = field(default_factory=dict)


#: a runner returns its sections and the robots it used
Runner = Callable[[AnalysisJob], tuple[list[Section], list[RobotModel]]]
RUNNERS: dict[str, Runner] = {}
DEFAULT_ROBOT = {"friction": "mrr-2link", "replay": "mrr-2link", "passive": "mrr-2link",
                 "faults": "mrr-2link", "door": "mobile-mrr", "door-task": "mobile-mrr"}


def runner(kind: str):
    def register(fn: Runner) -> Runner:
        RUNNERS[kind] = fn
        return fn

    return register


# --------------------------------------------------------------------------------------
# running


def load(job: AnalysisJob, path: str | None = None):
    """Read a job's log and pick its robot: the job's, else the one the log records (a
    built-in), else the kind's default; restricted to the log's joints. Returns (log, robot)."""
    from .io import read_log

    path = path or job.logs[0]
    given = load_robot(job.robot) if job.robot else None
    log = read_log(path, robot=given)
    if given is None:
        recorded = log.meta.get("robot")
        given = load_robot(recorded if recorded in BUILTIN else DEFAULT_ROBOT.get(job.kind, "mrr-2link"))
    return log, given.for_joints(log.joint_names)


def run_job(job: AnalysisJob) -> tuple[list[Section], dict[str, str]]:
    """Run one job; return its sections and the robot files it used (name → TOML)."""
    import dataclasses

    start = time.perf_counter()
    try:
        fn = RUNNERS.get(job.kind)
        if fn is None:
            raise UsageError(f"unknown analysis {job.kind!r}; known: {', '.join(sorted(RUNNERS))}")
        sections, robots = fn(job)
        robots = {r.name: robot_to_toml(r) for r in robots}
    except MrrError as err:
        sections, robots = [_failed(job, str(err), start, err.exit_code)], {}
    except ImportError as err:  # an analysis module this build does not have
        sections, robots = [_failed(job, f"analysis not available: {err}", start, 70)], {}
    except Exception as err:
        sections, robots = [_failed(job, f"internal error: {type(err).__name__}: {err}", start, 70)], {}
    # the job's wall time goes on its first section
    if sections and sections[0].seconds is None:
        sections[0] = dataclasses.replace(sections[0], seconds=time.perf_counter() - start)
    return sections, robots


def _failed(job: AnalysisJob, message: str, start: float, exit_code: int) -> Section:
    return failed_section(job.key, job.title, message, job.params, inputs=job.logs, robot=job.robot,
                          seconds=time.perf_counter() - start, exit_code=exit_code)


def run_jobs(jobs: Sequence[AnalysisJob], workers: int = 1,
             on_done: Callable[[AnalysisJob, list[Section]], None] | None = None
             ) -> tuple[list[Section], dict[str, str]]:
    """Run jobs (``workers`` processes when > 1); sections come back in job order."""
    results: list[tuple[list[Section], dict[str, str]]] = []
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            results.append(run_job(job))
            if on_done:
                on_done(job, results[-1][0])
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            futures = [pool.submit(run_job, job) for job in jobs]
            for job, fut in zip(jobs, futures):
                results.append(fut.result())
                if on_done:
                    on_done(job, results[-1][0])
    sections = [s for secs, _ in results for s in secs]
    robots: dict[str, str] = {}
    for _, r in results:
        robots.update(r)
    return sections, robots


def build_report(jobs: Sequence[AnalysisJob], title: str, workers: int = 1, intro: str = "",
                 on_done=None) -> Report:
    sections, robots = run_jobs(jobs, workers, on_done)
    return make_report(title, sections, robots, intro)


# --------------------------------------------------------------------------------------
# samples


def find_samples(explicit: str | Path | None = None) -> Path | None:
    """The folder holding the samples' manifest: ``explicit`` (must have one), else
    $MRRTOOL_SAMPLES, the source checkout's data/samples, the install's share/mrrtool/samples
    (pyproject ``data-files``); None when there is none."""
    import sysconfig

    if explicit:
        if not (Path(explicit) / MANIFEST).is_file():
            raise UsageError(f"--samples {explicit}: no {MANIFEST} there (make one with scripts/make_samples.py)")
        return Path(explicit)
    candidates = [Path(os.environ["MRRTOOL_SAMPLES"])] if os.environ.get("MRRTOOL_SAMPLES") else []
    candidates.append(Path(__file__).resolve().parent.parent / "data" / "samples")
    for prefix in dict.fromkeys((sysconfig.get_path("data"), sys.prefix)):
        candidates.append(Path(prefix) / "share" / "mrrtool" / "samples")
    for c in candidates:
        if (c / MANIFEST).is_file():
            return c
    return None


def load_manifest(folder: Path) -> dict:
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise BadInput(f"{folder / MANIFEST}: cannot read the samples manifest: {err}") from None
    if data.get("schema") != "mrrtool.samples/1":
        raise BadInput(f"{folder / MANIFEST}: expected schema mrrtool.samples/1, found {data.get('schema')!r}")
    return data


def plots(module: str, calls: Sequence[tuple[str, tuple, dict, str]]) -> tuple[list[ReportFigure], list[str]]:
    """Call plot functions ``mrrtool.plots.<module>.<name>(*args, **kwargs)``.

    Returns the rendered figures and a note for each figure that could not be made (a plot
    module not in this build, or a plot that raised) — the section still shows its numbers.
    """
    import importlib

    figs, notes = [], []
    try:
        mod = importlib.import_module(f"mrrtool.plots.{module}")
    except ImportError as err:
        return [], [f"figures not available: mrrtool.plots.{module}: {err}"]
    for name, args, kwargs, title in calls:
        fn = getattr(mod, name, None)
        if fn is None:
            notes.append(f"figure '{title}' not available: mrrtool.plots.{module}.{name} missing")
            continue
        try:
            fig = fn(*args, **kwargs)
        except MrrError as err:
            notes.append(f"figure '{title}' not drawn: {err}")
            continue
        except Exception as err:
            notes.append(f"figure '{title}' failed: {type(err).__name__}: {err}")
            continue
        if fig is not None:
            figs.append(ReportFigure.from_matplotlib(fig, title))
    return figs, notes


# --------------------------------------------------------------------------------------
# the analyses


@runner("friction")
def _friction(job: AnalysisJob):
    from .friction_id import PARAMS, identify_friction

    log, robot = load(job)
    params = {"method": "lsq", **job.params}
    fit = identify_friction(log, robot, inputs=job.logs, **params)
    figs, notes = plots("friction", [("plot_friction", (fit,), {}, "friction vs velocity (Fig. 2.4 style)")])
    truth = log.truth.get("friction") if isinstance(log.truth.get("friction"), dict) else {}
    key, table = [], [("joint", "parameter", "estimate", "95 % interval", "truth", "error")]
    for j in fit.joints:
        t = truth.get(j.name, {}) if isinstance(truth, dict) else {}
        errs = []
        for k in PARAMS:
            v, tv, ci = getattr(j.friction, k), t.get(k), j.ci95.get(k)
            err = 100.0 * (v - tv) / tv if tv else None
            if k in j.fixed:
                errs.append(f"{k} fixed")
            elif err is not None:
                errs.append(f"{k} {err:+.1f} %")
            table.append((j.name, k + (" (fixed)" if k in j.fixed else ""), fmt(v),
                          "–" if ci is None else f"[{fmt(ci[0])}, {fmt(ci[1])}]", fmt(tv),
                          "–" if err is None else f"{err:+.1f} %"))
        if errs:
            key.append((f"{j.name} vs truth", ", ".join(errs)))
        else:
            key.append((f"{j.name} B, Fc, Fs", f"{fmt(j.friction.B)}, {fmt(j.friction.Fc)}, {fmt(j.friction.Fs)}"))
        key.append((f"{j.name} RMS, F_m", f"{fmt(j.rms, 'N·m', 3)}, F_m [{fmt(j.F_m[0], '', 3)}, {fmt(j.F_m[1], '', 3)}] N·m"))
    notes += list(fit.warnings)
    used = {**params, **fit.settings}
    return [section_from_result(job.key, job.title, fit, figs, used, robot.name, notes,
                                key_figures=key, table=table)], [robot]


@runner("door")
def _door(job: AnalysisJob):
    from .door import estimate_door

    start = time.perf_counter()
    log, robot = load(job)
    dparams = dict(job.params.get("door", {}))
    est = estimate_door(log, robot, inputs=job.logs, **dparams)
    figs, notes = plots("door", [("plot_door_estimate", (est,), {}, "knob arc, fitted circle, hinge and base")])
    d, tv = est.to_dict(), log.truth_values
    hinge_t = tv.get("hinge") if isinstance(tv.get("hinge"), (list, tuple)) else [None, None]
    rows = [("radius r", "radius_m", d["radius_m"], tv.get("radius"), "m"),
            ("knob height h", "knob_height_m", d["knob_height_m"], tv.get("knob_height"), "m"),
            ("hinge x in {B}", "hinge_x", d["hinge_in_base_m"][0], hinge_t[0], "m"),
            ("hinge y in {B}", "hinge_y", d["hinge_in_base_m"][1], hinge_t[1], "m"),
            ("θ2d", "theta2d_rad", d["theta2d_rad"], None, "rad"), ("θ3d", "theta3d_rad", d["theta3d_rad"], None, "rad")]
    table = [("quantity", "estimate", "95 % interval", "truth", "error")]
    for label, k, v, t, unit in rows:
        ci = d["ci95"].get(k)
        table.append((label, fmt(v, unit), "–" if not ci else f"[{fmt(ci[0])}, {fmt(ci[1])}]", fmt(t),
                      "–" if t is None else f"{1e3 * (v - t):+.1f} mm" if unit == "m" else "–"))
    key = [("radius", fmt(d["radius_m"], "m") + ("" if tv.get("radius") is None else
                                                  f" (truth {fmt(tv['radius'])}, {1e3 * (d['radius_m'] - tv['radius']):+.1f} mm)")),
           ("hinge in base", f"[{d['hinge_in_base_m'][0]:.3f}, {d['hinge_in_base_m'][1]:.3f}] m, {d['hinge_side']} side"),
           ("knob height h", fmt(d["knob_height_m"], "m")), ("arc", f"{d['arc_deg']:.1f}° over {d['n_samples']} samples")]
    used = {"method": est.method, "window_s": list(est.window), "max_radius_sigma_m": est.max_radius_sigma, **dparams}
    door = section_from_result(job.key, job.title, est, figs, used, robot.name,
                               notes + list(est.warnings), key_figures=key, table=table,
                               seconds=time.perf_counter() - start)
    return [door, *_path_sections(job, est, robot)], [robot]


def _path_sections(job: AnalysisJob, est, robot: RobotModel) -> list[Section]:
    key = f"{job.key}-path"
    title = "Base path planning" + (job.title[job.title.index(":"):] if ":" in job.title else "")
    start = time.perf_counter()
    pparams = dict(job.params.get("path", {}))
    try:
        from .planning import plan_path

        path = plan_path(est, robot, **{"inputs": job.logs, **pparams})
    except (MrrError, ImportError) as err:
        return [failed_section(key, title, str(err), pparams, inputs=job.logs, robot=robot.name,
                               seconds=time.perf_counter() - start, exit_code=getattr(err, "exit_code", 70))]
    figs, notes = plots("path", [("plot_base_path", (path,), {}, "door, margin band, path and base footprints (Figs. 4.5–4.7)")])
    d = path.to_dict()
    used = {"open_angle_deg": d["open_angle_deg"], "limits": d["limits"], **pparams}
    return [section_from_result(key, title, path, figs, used, robot.name, notes + list(path.warnings),
                                seconds=time.perf_counter() - start)]


@runner("faults")
def _faults(job: AnalysisJob):
    from .faults.detector import detect
    from .faults.thresholds import parse_threshold

    log, robot = load(job)
    params = {"threshold": "cusum", **job.params}
    kwargs = {k: v for k, v in params.items() if k not in ("threshold",)}
    det = detect(log, robot, threshold=parse_threshold(params["threshold"]), inputs=job.logs, **kwargs)
    figs, notes = plots("faults", [("plot_detection", (det,), {}, "τ_f vs τ̂_f, residual with threshold, zoom at the alarm")])
    table = [("joint", "alarm", "first alarm", "isolated as", "delay", "false alarms", "peak |e|", "threshold")]
    for j in det.to_dict()["joints"]:
        conf = j.get("fault_confidence")
        table.append((j["name"], fmt(j["alarm"]), fmt(j["first_alarm_s"], "s", 6),
                      "–" if not j.get("fault_type") else j["fault_type"] + ("" if conf is None else f" ({conf:.0%})"),
                      fmt(j.get("delay_ms"), "ms", 3), fmt(j.get("false_alarms")),
                      fmt(j["peak_residual"], "N·m", 3), fmt(j["threshold"], "N·m", 3)))
    used = {"estimator": det.estimator.to_dict(), "threshold": det.threshold.to_dict(), **kwargs}
    return [section_from_result(job.key, job.title, det, figs, used, robot.name, notes + list(det.notes),
                                table=table)], [robot]


# --------------------------------------------------------------------------------------
# making the samples (scripts/make_samples.py, ``mrrtool demo --simulate``)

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


def simulate_sample(spec: SampleSpec, folder: str | Path | None = None):
    """The JointLog of one sample; an excerpt reads its source sample back from ``folder``."""
    p = dict(spec.params)
    if spec.scenario == "excerpt":
        from .io import read_log

        src_path = Path(folder or ".") / p["of"]
        if not src_path.is_file():
            raise UsageError(f"sample {spec.file}: excerpt of {p['of']} needs that sample first")
        src = read_log(src_path)
        return src.window(src.t[0], src.t[0] + p["seconds"])
    if spec.scenario == "door_task":
        from .experiments.door_task import simulate_door_task

        return simulate_door_task(**p)
    from .sim import scenarios

    return getattr(scenarios, spec.scenario)(**p)


def prepare_sample(log, spec: SampleSpec):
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
    from .io import write_log
    from .results import sha256_of

    path = Path(folder) / spec.file
    path.parent.mkdir(parents=True, exist_ok=True)
    write_log(prepare_sample(simulate_sample(spec, folder), spec), path)
    return {"file": spec.file, "roles": list(spec.roles), "title": spec.title, "scenario": spec.scenario,
            "params": spec.params, "rate_hz": spec.rate_hz, "bytes": path.stat().st_size,
            "sha256": sha256_of(path)}


def make_samples(folder: str | Path, seed: int = 1, specs: Sequence[SampleSpec] | None = None,
                 on_done: Callable[[SampleSpec, Path], None] | None = None, workers: int = 1) -> dict:
    """Simulate every sample into ``folder`` and write its ``manifest.json``; return the manifest.

    Simulations run on ``workers`` processes; excerpts are cut afterwards from the written files.
    """
    from . import __version__
    from .output import dumps, write_text

    folder = Path(folder)
    specs = list(specs or sample_specs(seed))
    entries: dict[str, dict] = {}

    def finish(spec, entry):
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
    manifest = {"schema": "mrrtool.samples/1", "made_by": "scripts/make_samples.py (mrrtool.demo.make_samples)",
                "mrrtool_version": __version__, "seed": seed, "decimals": SAMPLE_DECIMALS,
                "samples": [entries[s.file] for s in specs]}
    write_text(folder / MANIFEST, dumps(manifest) + "\n")
    return manifest


# --------------------------------------------------------------------------------------
# the demo's jobs


def demo_jobs(manifest: dict, folder: str | Path) -> list[AnalysisJob]:
    """The demo's analyses over the samples of ``manifest`` (files relative to ``folder``)."""
    folder = Path(folder)

    def files(role):
        return [(str(folder / e["file"]), e) for e in manifest.get("samples", []) if role in e.get("roles", ())]

    jobs = []
    for path, e in files("friction"):
        jobs.append(AnalysisJob("friction", "friction", "Friction identification", (path,), None,
                                {"method": "lsq"}))
    for path, e in files("replay"):
        jobs.append(AnalysisJob("replay", "replay", "Controller replay (open loop)", (path,)))
    for path, e in files("passive"):
        jobs.append(AnalysisJob("passive", "passive", "Passive-mode compensation test", (path,)))
    for path, e in files("door"):
        jobs.append(AnalysisJob("door", "door", "Door estimation", (path,)))
    task = files("door-task")
    if task:
        jobs.append(AnalysisJob("door-task", "door-task", "Door task: multi-mode vs all-active",
                                tuple(p for p, _ in task)))
    for path, e in files("faults"):
        stem = Path(e["file"]).name.split(".")[0]
        jobs.append(AnalysisJob("faults", stem, f"Fault detection: {e['title']}", (path,)))
    fmt = files("formats")
    if fmt:
        jobs.append(AnalysisJob("formats", "formats", "Log formats (every reader)", tuple(p for p, _ in fmt)))
    return jobs


@dataclass(frozen=True)
class FormatCheck:
    """Every reader on the same excerpt: what each file holds and how far it is from the CSV."""

    files: tuple[dict[str, Any], ...]
    reference: str
    inputs: tuple[str, ...] = ()

    @property
    def max_difference(self) -> float:
        return max((f["max_abs_difference"] for f in self.files if f["max_abs_difference"] is not None), default=0.0)

    def to_dict(self) -> dict:
        from .results import envelope

        out = envelope("mrrtool.formats/1", list(self.inputs))
        out.update(reference=self.reference, max_abs_difference=self.max_difference, files=list(self.files))
        return out


def compare_logs(a, b) -> float:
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


@runner("formats")
def _formats(job: AnalysisJob):
    from .io import read_log
    from .summary import summarize

    logs = {p: read_log(p) for p in job.logs}
    reference = next((p for p in job.logs if p.endswith((".csv", ".csv.gz"))), job.logs[0])
    files, key = [], []
    for p in job.logs:
        s = summarize(p)
        diff = compare_logs(logs[p], logs[reference])
        files.append({"file": Path(p).name, "format": s.format, "samples": s.n_samples, "duration_s": s.duration_s,
                      "topics": len(s.topics), "joints": list(s.joint_names),
                      "signals": sorted(s.signals), "max_abs_difference": diff})
        same = "identical to the CSV" if diff == 0 else f"max |Δ| to the CSV {fmt(diff)}"
        key.append((Path(p).name, f"{s.format}, {s.n_samples} samples, {len(s.topics)} topics/columns, {same}"))
    result = FormatCheck(tuple(files), Path(reference).name, tuple(job.logs))
    worst = result.max_difference
    finding = (f"{len(files)} formats read; every signal identical to the CSV" if worst == 0 else
               f"{len(files)} formats read; largest difference to the CSV {fmt(worst)}")
    status = "ok" if worst < 1e-9 else "warning"
    return [section_from_result(job.key, job.title, result, (), {}, None, status=status, finding=finding,
                                key_figures=key)], []


@runner("replay")
def _replay(job: AnalysisJob):
    from .replay import replay_open_loop

    log, robot = load(job)
    params = dict(job.params)
    res = replay_open_loop(log, robot, overrides=params or None, inputs=job.logs)
    figs, notes = plots("control", [("plot_replay", (res,), {}, "tracking, error, torque sensor and command (Figs. 3.4–3.7)")])
    key, table = [], [("joint", "samples", "RMS |τ replayed − τ logged|", "max", "tracking RMS", "tracking max")]
    for j in res.joints:
        key.append((j.name, f"τ replay diff RMS {fmt(j.tau_rms_diff, 'N·m', 3)}, tracking max "
                            f"{fmt(j.logged_tracking_max_deg if j.logged_tracking_max_deg is not None else j.tracking_max_deg, '°', 3)}"))
        table.append((j.name, j.n_compared, fmt(j.tau_rms_diff, "N·m", 3), fmt(j.tau_max_diff, "N·m", 3),
                      fmt(j.logged_tracking_rms_deg if j.logged_tracking_rms_deg is not None else j.tracking_rms_deg, "°", 3),
                      fmt(j.logged_tracking_max_deg if j.logged_tracking_max_deg is not None else j.tracking_max_deg, "°", 3)))
    worst = max((j.tau_max_diff or 0.0 for j in res.joints), default=0.0)
    finding = (f"open-loop replay of Eq. (3.11)–(3.35) over {log.duration:.1f} s: max |Δτ| {fmt(worst, 'N·m', 3)} "
               "to the logged command")
    notes += list(res.notes)
    if any(v != 0 for v in SAMPLE_DECIMALS.values()) and "sample" in log.meta:
        notes.append("the sample's signals are rounded (manifest 'decimals'), so the replay differs from the "
                     "logged command by about the rounding, not by numerical precision")
    used = {"gains": res.gains.to_dict(), **res.settings, **params}
    return [section_from_result(job.key, job.title, res, figs, used, robot.name, notes, finding=finding,
                                key_figures=key, table=table)], [robot]


@runner("passive")
def _passive(job: AnalysisJob):
    from .replay import passive_analysis

    log, robot = load(job)
    params = dict(job.params)
    res = passive_analysis(log, inputs=job.logs, **params)
    figs, notes = plots("control", [("plot_passive", (res,), {}, "passive joint: torque needed with and without compensation")])
    table = [("direction", "without compensation", "with compensation", "ratio", "reduction")]
    key = []
    for direction, row in res.table.items():
        table.append((direction, fmt(row.get("without"), "N·m", 3), fmt(row.get("with"), "N·m", 3),
                      fmt(row.get("ratio"), "", 3), "–" if row.get("reduction") is None else f"{100 * row['reduction']:.0f} %"))
        key.append((f"{direction}", f"{fmt(row.get('without'), 'N·m', 3)} → {fmt(row.get('with'), 'N·m', 3)}"
                                    + ("" if row.get("reduction") is None else f" ({100 * row['reduction']:.0f} % less)")))
    finding = f"passive {res.joint}: external torque needed without → with compensation (Table 3.1 layout)"
    used = {"joint": res.joint, **params}
    return [section_from_result(job.key, job.title, res, figs, used, robot.name, notes + list(res.notes),
                                finding=finding, key_figures=key, table=table)], [robot]


DOOR_TASK_FIGURES = ("peak_wrist_force_n", "peak_lateral_force_n", "peak_wrist_torque_nm", "final_door_angle_deg",
                     "joint_limit_margin_deg", "peak_grasp_deflection_m")


@dataclass(frozen=True)
class DoorTaskComparison:
    """Door-task runs side by side, from the figures each simulated run recorded (truth
    ``summary``, ``mrrtool.sim.door_task``); ``ratios`` = all-active ÷ multi-mode."""

    runs: tuple[dict[str, Any], ...]
    ratios: dict[str, float]
    inputs: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        from .results import envelope

        out = envelope("mrrtool.door-task-comparison/1", list(self.inputs))
        out.update(runs=list(self.runs), ratios=dict(self.ratios))
        return out


@runner("door-task")
def _door_task(job: AnalysisJob):
    runs, calls, robots = [], [], []
    for path in job.logs:
        log, robot = load(job, path)
        robots.append(robot)
        summary = log.truth_values.get("summary")
        if not isinstance(summary, dict):
            raise BadInput(f"{path}: no recorded door-task summary (truth 'summary'); is it a "
                           "`mrrtool simulate door-task` log?")
        tv = log.truth_values
        runs.append({"log": Path(path).name, "mode": summary.get("mode"), "base_error_m": tv.get("base_error"),
                     "heading_offset_deg": tv.get("heading_offset_deg"), **summary})
        calls.append(("plot_door_task", (log,), {"threshold": summary.get("passive_threshold_nm")}, f"{summary.get('mode')}: door angle, wrist wrench and joint traces ({Path(path).name})"))
    figs, notes = plots("door_task", calls)
    multi = next((r for r in runs if r.get("mode") == "multi-mode"), None)
    active = next((r for r in runs if r.get("mode") == "all-active"), None)
    ratios = {}
    if multi and active:
        for k in ("peak_lateral_force_n", "peak_wrist_force_n", "peak_wrist_torque_nm"):
            if multi.get(k):
                ratios[k] = active[k] / multi[k]
    result = DoorTaskComparison(tuple(runs), ratios, tuple(job.logs))
    table = [("quantity", *[f"{r['mode']} ({r['log']})" for r in runs])]
    table.append(("success", *[fmt(r.get("success")) for r in runs]))
    for k in DOOR_TASK_FIGURES:
        table.append((k, *[fmt(r.get(k), "", 4) for r in runs]))
    table.append(("base error, m", *[fmt(r.get("base_error_m")) for r in runs]))
    key = [(f"{r['mode']}", f"{'success' if r.get('success') else 'FAILED'}, door {fmt(r.get('final_door_angle_deg'), '°', 3)}, "
                             f"peak wrist torque {fmt(r.get('peak_wrist_torque_nm'), 'N·m', 3)}, lateral force "
                             f"{fmt(r.get('peak_lateral_force_n'), 'N', 3)}") for r in runs]
    if "peak_lateral_force_n" in ratios:
        key.append(("internal force all-active ÷ multi-mode", f"{ratios['peak_lateral_force_n']:.1f}× (lateral), "
                                                             f"{ratios.get('peak_wrist_torque_nm', float('nan')):.1f}× (wrist torque)"))
    ok = all(r.get("success") for r in runs if r.get("mode") == "multi-mode")
    finding = ("multi-mode opening " + ("succeeded" if ok else "FAILED")
               + (f"; all-active builds {ratios['peak_lateral_force_n']:.1f}× the lateral (internal) force"
                  if "peak_lateral_force_n" in ratios else ""))
    return [section_from_result(job.key, job.title, result, figs, {}, robots[0].name if robots else None, notes,
                                status="ok" if ok else "warning", finding=finding, key_figures=key, table=table)], robots
