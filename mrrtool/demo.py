"""The whole story in one run: every analysis on the bundled samples (or fresh simulations),
assembled into one report (``mrrtool demo``, ``mrrtool report``).

An ``AnalysisJob`` names one analysis of the registry (:mod:`mrrtool.analyses`) by ``kind``, the
logs it reads, the robot and the options. ``run_job`` calls the analysis' ``section`` function
(below, one per analysis), which runs the registry's library runner and plot function — the same
ones the single commands use — and returns the report ``Section``s. A job that fails becomes a
``failed`` section; the others still run. ``run_jobs`` runs jobs on a small process pool (each job
is independent). The samples themselves come from :mod:`mrrtool.experiments.samples`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import analyses
from .analyses import Analysis
from .errors import BadInput, MrrError
from .experiments.samples import SAMPLE_DECIMALS, compare_logs
from .log import JointLog
from .report import Report, ReportFigure, Section, failed_section, fmt, make_report, section_from_result
from .robot import RobotModel, robot_to_toml


@dataclass(frozen=True)
class AnalysisJob:
    """One analysis to run and present: ``kind`` is the name of a registry analysis.

    Attributes
    ----------
    kind : str
        The registry analysis (``"estimate-door"``).
    key, title : str
        The section's anchor and heading.
    logs : tuple of str
        The files it reads.
    robot : str or None
        A built-in robot or a robot file; None: the log's, else the analysis' default.
    params : dict
        The analysis' options (for ``estimate-door``: ``{"door": {...}, "path": {...}}``).
    read : dict
        How the logs are read: ``topics``, ``profile``, ``sort`` of ``io.read_log``.
    """

    kind: str
    key: str
    title: str
    logs: tuple[str, ...]
    robot: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    read: dict[str, Any] = field(default_factory=dict)


#: what an analysis' ``section`` function returns: its sections and the robots it used
Sections = tuple[list[Section], list[RobotModel]]
#: a figure to draw: (positional arguments, keyword arguments, title)
FigureCall = tuple[tuple[Any, ...], dict[str, Any], str]


# --------------------------------------------------------------------------------------
# running


def run_job(job: AnalysisJob) -> tuple[list[Section], dict[str, str]]:
    """Run one job; return its sections and the robot files it used (name → TOML)."""
    start = time.perf_counter()
    robots: dict[str, str] = {}
    try:
        analysis = analyses.get(job.kind)
        if analysis.section is None:
            raise MrrError(f"analysis {job.kind!r} has no report section")
        sections, used = analyses.load_attribute(analysis.section)(analysis, job)
        robots = {r.name: robot_to_toml(r) for r in used}
    except MrrError as err:
        sections = [_failed(job, str(err), start, err.exit_code)]
    except ImportError as err:  # an analysis module this build does not have
        sections = [_failed(job, f"analysis not available: {err}", start, 70)]
    except Exception as err:
        sections = [_failed(job, f"internal error: {type(err).__name__}: {err}", start, 70)]
    # the job's wall time goes on its first section
    if sections and sections[0].seconds is None:
        sections[0] = dataclasses.replace(sections[0], seconds=time.perf_counter() - start)
    return sections, robots


def _failed(job: AnalysisJob, message: str, start: float, exit_code: int) -> Section:
    return failed_section(job.key, job.title, message, parameters=job.params, inputs=job.logs, robot=job.robot,
                          seconds=time.perf_counter() - start, exit_code=exit_code)


def run_jobs(jobs: Sequence[AnalysisJob], *, workers: int = 1,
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


def build_report(jobs: Sequence[AnalysisJob], title: str, *, workers: int = 1, intro: str = "",
                 on_done: Callable[[AnalysisJob, list[Section]], None] | None = None) -> Report:
    """Run ``jobs`` and assemble their sections into one Report."""
    sections, robots = run_jobs(jobs, workers=workers, on_done=on_done)
    return make_report(title, sections, robots=robots, intro=intro)


def options(analysis: Analysis, params: dict[str, Any]) -> dict[str, Any]:
    """A job's options: the analysis' report defaults, overridden by the job's ``params``."""
    return {**analysis.report_options, **params}


def figures(analysis: Analysis, calls: Sequence[FigureCall]) -> tuple[list[ReportFigure], list[str]]:
    """Draw the analysis' figures, ``analysis.draw(*args, **kwargs)`` per call.

    Returns the rendered figures and a note for each figure that could not be made (a plot
    module not in this build, or a plot that raised) — the section still shows its numbers.
    """
    figs, notes = [], []
    for args, kwargs, title in calls:
        try:
            fig = analysis.draw(*args, **kwargs)
        except ImportError as err:
            notes.append(f"figure '{title}' not available: {analysis.plot}: {err}")
            continue
        except MrrError as err:
            notes.append(f"figure '{title}' not drawn: {err}")
            continue
        except Exception as err:
            notes.append(f"figure '{title}' failed: {type(err).__name__}: {err}")
            continue
        figs.append(ReportFigure.from_matplotlib(fig, title))
    return figs, notes


# --------------------------------------------------------------------------------------
# the demo's jobs


def demo_jobs(manifest: dict, folder: str | Path) -> list[AnalysisJob]:
    """The demo's analyses over the samples of ``manifest`` (files relative to ``folder``)."""
    folder = Path(folder)

    def files(role: str) -> list[tuple[str, dict]]:
        return [(str(folder / e["file"]), e) for e in manifest.get("samples", []) if role in e.get("roles", ())]

    jobs = []
    for path, _ in files("friction"):
        jobs.append(AnalysisJob("identify-friction", "friction", "Friction identification", (path,), None,
                                {"method": "lsq"}))
    for path, _ in files("replay"):
        jobs.append(AnalysisJob("replay-controller", "replay", "Controller replay (open loop)", (path,)))
    for path, _ in files("passive"):
        jobs.append(AnalysisJob("replay-controller passive", "passive", "Passive-mode compensation test", (path,)))
    for path, _ in files("door"):
        jobs.append(AnalysisJob("estimate-door", "door", "Door estimation", (path,)))
    task = files("door-task")
    if task:
        jobs.append(AnalysisJob("door-task", "door-task", "Door task: multi-mode vs all-active",
                                tuple(p for p, _ in task)))
    for path, e in files("faults"):
        stem = Path(e["file"]).name.split(".")[0]
        jobs.append(AnalysisJob("detect-faults", stem, f"Fault detection: {e['title']}", (path,)))
    fmt_files = files("formats")
    if fmt_files:
        jobs.append(AnalysisJob("formats", "formats", "Log formats (every reader)", tuple(p for p, _ in fmt_files)))
    return jobs


# --------------------------------------------------------------------------------------
# each analysis as report sections (the registry's ``section`` functions)


def friction_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Friction identification with a per-parameter table against the log's truth."""
    from .friction.identification import PARAMS

    log, robot = analysis.read(job.logs[0], job.robot, **job.read, digest=True)
    params = options(analysis, job.params)
    fit = analysis.run(log, robot, inputs=job.logs, **params)
    figs, notes = figures(analysis, [((fit,), {}, "friction vs velocity (Fig. 2.4 style)")])
    truth = log.truth.get("friction") if isinstance(log.truth.get("friction"), dict) else {}
    key, table = [], [("joint", "parameter", "estimate", "95 % interval", *(("truth", "error") if truth else ()))]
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
            versus = (fmt(tv), "–" if err is None else f"{err:+.1f} %")
            table.append((j.name, k + (" (fixed)" if k in j.fixed else ""), fmt(v),
                          "–" if ci is None else f"[{fmt(ci[0])}, {fmt(ci[1])}]", *(versus if truth else ())))
        if errs:
            key.append((f"{j.name} vs truth", ", ".join(errs)))
        else:
            key.append((f"{j.name} B, Fc, Fs", f"{fmt(j.friction.B)}, {fmt(j.friction.Fc)}, {fmt(j.friction.Fs)}"))
        key.append((f"{j.name} RMS, F_m", f"{fmt(j.rms, 'N·m', 3)}, F_m [{fmt(j.F_m[0], '', 3)}, {fmt(j.F_m[1], '', 3)}] N·m"))
    notes += list(fit.warnings)
    used = {**params, **fit.settings}
    return [section_from_result(job.key, job.title, fit, figures=figs, parameters=used, robot=robot.name, notes=notes,
                                key_figures=key, table=table)], [robot]


def door_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Door estimation against the log's truth, then the base path planned from it."""
    start = time.perf_counter()
    dparams = dict(job.params.get("door", {}))
    robot = analysis.robot_for(None, job.robot)
    logs: list[JointLog] = []  # the joint log when the arc comes from the arm (not from recorded poses)
    reader = analysis.reader(**job.read, digest=True)  # the report names its inputs by digest

    def read(path: str, model: RobotModel) -> JointLog:
        logs.append(reader(path, model))
        return logs[-1]

    est = analysis.run_on(job.logs[0], robot, read=read, topics=job.read.get("topics"), **dparams)
    figs, notes = figures(analysis, [((est,), {}, "knob arc, fitted circle, hinge and base")])
    d, tv = est.to_dict(), (logs[0].truth_values if logs else {})
    hinge = tv.get("hinge")
    hinge_t = list(hinge) if isinstance(hinge, (list, tuple)) else [None, None]
    rows = [("radius r", "radius_m", d["radius_m"], tv.get("radius"), "m"),
            ("knob height h", "knob_height_m", d["knob_height_m"], tv.get("knob_height"), "m"),
            ("hinge x in {B}", "hinge_x", d["hinge_in_base_m"][0], hinge_t[0], "m"),
            ("hinge y in {B}", "hinge_y", d["hinge_in_base_m"][1], hinge_t[1], "m"),
            ("θ2d", "theta2d_rad", d["theta2d_rad"], None, "rad"), ("θ3d", "theta3d_rad", d["theta3d_rad"], None, "rad")]
    has_truth = tv.get("radius") is not None
    table = [("quantity", "estimate", "95 % interval", *(("truth", "error") if has_truth else ()))]
    for label, k, v, t, unit in rows:
        ci = d["ci95"].get(k)
        versus = (fmt(t), "–" if t is None else f"{1e3 * (v - t):+.1f} mm" if unit == "m" else "–")
        table.append((label, fmt(v, unit), "–" if not ci else f"[{fmt(ci[0])}, {fmt(ci[1])}]",
                      *(versus if has_truth else ())))
    vs_truth = ("" if tv.get("radius") is None else
                f" (truth {fmt(tv['radius'])}, {1e3 * (d['radius_m'] - tv['radius']):+.1f} mm)")
    key = [("radius", fmt(d["radius_m"], "m") + vs_truth),
           ("hinge in base", f"[{d['hinge_in_base_m'][0]:.3f}, {d['hinge_in_base_m'][1]:.3f}] m, {d['hinge_side']} side"),
           ("knob height h", fmt(d["knob_height_m"], "m")), ("arc", f"{d['arc_deg']:.1f}° over {d['n_samples']} samples")]
    used = {"method": est.method, "window_s": list(est.window), "max_radius_sigma_m": est.max_radius_sigma, **dparams}
    door = section_from_result(job.key, job.title, est, figures=figs, parameters=used, robot=robot.name,
                               notes=notes + list(est.warnings), key_figures=key, table=table,
                               seconds=time.perf_counter() - start)
    return [door, *_path_sections(job, est, robot)], [robot]


def _path_sections(job: AnalysisJob, est: Any, robot: RobotModel) -> list[Section]:
    planner = analyses.get("plan-path")
    key = f"{job.key}-path"
    title = "Base path planning" + (job.title[job.title.index(":"):] if ":" in job.title else "")
    start = time.perf_counter()
    pparams = dict(job.params.get("path", {}))
    try:
        path = planner.run(est, robot, **{"inputs": job.logs, **pparams})
    except (MrrError, ImportError) as err:
        return [failed_section(key, title, str(err), parameters=pparams, inputs=job.logs, robot=robot.name,
                               seconds=time.perf_counter() - start, exit_code=getattr(err, "exit_code", 70))]
    figs, notes = figures(planner, [((path,), {}, "door, margin band, path and base footprints (Figs. 4.5–4.7)")])
    d = path.to_dict()
    used = {"open_angle_deg": d["open_angle_deg"], "limits": d["limits"], **pparams}
    return [section_from_result(key, title, path, figures=figs, parameters=used, robot=robot.name,
                                notes=notes + list(path.warnings),
                                seconds=time.perf_counter() - start)]


def faults_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Fault detection with a per-joint table (alarm, isolation, delay, false alarms)."""
    log, robot = analysis.read(job.logs[0], job.robot, **job.read, digest=True)
    params = options(analysis, job.params)
    kwargs = {k: v for k, v in params.items() if k not in ("threshold",)}
    det = analysis.run(log, robot, inputs=job.logs, **params)
    figs, notes = figures(analysis, [((det,), {}, "τ_f vs τ̂_f, residual with threshold, zoom at the alarm")])
    truth = bool(det.truth)  # delays and false alarms need the fault's true time
    table = [("joint", "alarm", "first alarm", "isolated as", *(("delay", "false alarms") if truth else ()),
              "peak |e|", "threshold")]
    for j in det.to_dict()["joints"]:
        conf = j.get("fault_confidence")
        versus = (fmt(j.get("delay_ms"), "ms", 3), fmt(j.get("false_alarms")))
        table.append((j["name"], fmt(j["alarm"]), fmt(j["first_alarm_s"], "s", 6),
                      "–" if not j.get("fault_type") else j["fault_type"] + ("" if conf is None else f" ({conf:.0%})"),
                      *(versus if truth else ()), fmt(j["peak_residual"], "N·m", 3), fmt(j["threshold"], det.threshold.unit, 3)))
    used = {"estimator": det.estimator.to_dict(), "threshold": det.threshold.to_dict(), **kwargs}
    return [section_from_result(job.key, job.title, det, figures=figs, parameters=used, robot=robot.name,
                                notes=notes + list(det.notes),
                                table=table)], [robot]


def replay_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Open-loop controller replay: the recomputed command against the logged one."""
    log, robot = analysis.read(job.logs[0], job.robot, **job.read, digest=True)
    params = options(analysis, job.params)
    res = analysis.run(log, robot, inputs=job.logs, **params)
    figs, notes = figures(analysis, [((res,), {}, "tracking, error, torque sensor and command (Figs. 3.4–3.7)")])
    key, table = [], [("joint", "samples", "RMS |τ replayed − τ logged|", "max", "tracking RMS", "tracking max")]
    for j in res.joints:
        tracking_rms = j.logged_tracking_rms_deg if j.logged_tracking_rms_deg is not None else j.tracking_rms_deg
        tracking_max = j.logged_tracking_max_deg if j.logged_tracking_max_deg is not None else j.tracking_max_deg
        key.append((j.name, f"τ replay diff RMS {fmt(j.tau_rms_diff, 'N·m', 3)}, tracking max "
                            f"{fmt(tracking_max, '°', 3)}"))
        table.append((j.name, j.n_compared, fmt(j.tau_rms_diff, "N·m", 3), fmt(j.tau_max_diff, "N·m", 3),
                      fmt(tracking_rms, "°", 3), fmt(tracking_max, "°", 3)))
    worst = max((j.tau_max_diff or 0.0 for j in res.joints), default=0.0)
    finding = (f"open-loop replay of Eq. (3.11)–(3.35) over {log.duration:.1f} s: max |Δτ| {fmt(worst, 'N·m', 3)} "
               "to the logged command")
    notes += list(res.notes)
    if any(v != 0 for v in SAMPLE_DECIMALS.values()) and "sample" in log.meta:
        notes.append("the sample's signals are rounded (manifest 'decimals'), so the replay differs from the "
                     "logged command by about the rounding, not by numerical precision")
    used = {"gains": res.gains.to_dict(), **res.settings, **params}
    return [section_from_result(job.key, job.title, res, figures=figs, parameters=used, robot=robot.name, notes=notes,
                                finding=finding,
                                key_figures=key, table=table)], [robot]


def passive_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """The passive-mode test: torque needed per direction, without and with compensation, and
    the F_m identified from it (set value and the thesis's Table 3.1 beside)."""
    log, robot = analysis.read(job.logs[0], job.robot, **job.read, digest=True)
    params = options(analysis, job.params)
    res = analysis.run(log, robot, inputs=job.logs, **params)
    figs, notes = figures(analysis, [((res,), {}, "passive joint: torque needed with and without compensation")])
    table = [("direction", "without compensation", "with compensation", "ratio", "reduction",
              "F_m identified (95 %)", "F_m set", "thesis reduction")]
    key = []
    for direction, row in res.table.items():
        ident = res.identified[direction]
        fm = "–" if ident["F_m"] is None else (f"{ident['F_m']:.4f} N·m [{ident['F_m_ci95'][0]:.4f}, "
                                              f"{ident['F_m_ci95'][1]:.4f}]")
        table.append((direction, fmt(row.get("without"), "N·m", 3), fmt(row.get("with"), "N·m", 3),
                      fmt(row.get("ratio"), "", 3), "–" if row.get("reduction") is None else f"{100 * row['reduction']:.0f} %",
                      fm, fmt(ident["F_m_set"], "N·m", 4), f"{100 * ident['thesis_reduction']:.0f} %"))
        key.append((f"{direction}", f"{fmt(row.get('without'), 'N·m', 3)} → {fmt(row.get('with'), 'N·m', 3)}"
                                    + ("" if row.get("reduction") is None else f" ({100 * row['reduction']:.0f} % less)")))
    finding = f"passive {res.joint}: external torque needed without → with compensation (Table 3.1 layout)"
    used = {"joint": res.joint, **params}
    return [section_from_result(job.key, job.title, res, figures=figs, parameters=used, robot=robot.name,
                                notes=notes + list(res.notes),
                                finding=finding, key_figures=key, table=table)], [robot]


DOOR_TASK_FIGURES = ("peak_wrist_force_n", "peak_lateral_force_n", "peak_wrist_torque_nm", "final_door_angle_deg",
                     "joint_limit_margin_deg", "peak_grasp_deflection_m")


@dataclass(frozen=True)
class DoorTaskComparison:
    """Door-task runs side by side, from the figures each simulated run recorded (truth
    ``summary``, ``mrrtool.experiments.door_task``); ``ratios`` = all-active ÷ multi-mode."""

    runs: tuple[dict[str, Any], ...]
    ratios: dict[str, float]
    inputs: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        from .results import envelope

        out = envelope("mrrtool.door-task-logs/1", list(self.inputs))  # not simulate's comparison rows
        out.update(runs=list(self.runs), ratios=dict(self.ratios))
        return out


def compare_door_tasks(logs: Sequence[JointLog], *, inputs: Sequence[str]) -> DoorTaskComparison:
    """The door-task runs ``logs`` (read from ``inputs``) side by side; BadInput for a log that
    did not record a door-task summary."""
    runs = []
    for path, log in zip(inputs, logs):
        summary = log.truth_values.get("summary")
        if not isinstance(summary, dict):
            raise BadInput(f"{path}: no recorded door-task summary (truth 'summary'); is it a "
                           "`mrrtool simulate door-task` log?")
        tv = log.truth_values
        runs.append({"log": Path(path).name, "mode": summary.get("mode"), "base_error_m": tv.get("base_error"),
                     "heading_offset_deg": tv.get("heading_offset_deg"), **summary})
    multi = next((r for r in runs if r.get("mode") == "multi-mode"), None)
    active = next((r for r in runs if r.get("mode") == "all-active"), None)
    ratios = {}
    if multi and active:
        for k in ("peak_lateral_force_n", "peak_wrist_force_n", "peak_wrist_torque_nm"):
            if multi.get(k):
                ratios[k] = active[k] / multi[k]
    return DoorTaskComparison(tuple(runs), ratios, tuple(inputs))


def door_task_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Door-task runs (multi-mode vs all-active): success, peak forces, their ratios."""
    read = [analysis.read(path, job.robot, **job.read, digest=True) for path in job.logs]
    logs, robots = [log for log, _ in read], [robot for _, robot in read]
    result = analysis.run(logs, inputs=job.logs)
    calls: list[FigureCall] = [
        ((log,), {"threshold": run.get("passive_threshold_nm")},
         f"{run.get('mode')}: door angle, wrist wrench and joint traces ({Path(path).name})")
        for path, log, run in zip(job.logs, logs, result.runs)]
    figs, notes = figures(analysis, calls)
    runs, ratios = result.runs, result.ratios
    table = [("quantity", *[f"{r['mode']} ({r['log']})" for r in runs])]
    table.append(("success", *[fmt(r.get("success")) for r in runs]))
    for k in DOOR_TASK_FIGURES:
        table.append((k, *[fmt(r.get(k), "", 4) for r in runs]))
    table.append(("base error, m", *[fmt(r.get("base_error_m")) for r in runs]))
    key = [(f"{r['mode']}", f"{'success' if r.get('success') else 'FAILED'}, door {fmt(r.get('final_door_angle_deg'), '°', 3)}, "
                             f"peak wrist torque {fmt(r.get('peak_wrist_torque_nm'), 'N·m', 3)}, lateral force "
                             f"{fmt(r.get('peak_lateral_force_n'), 'N', 3)}") for r in runs]
    if "peak_lateral_force_n" in ratios:
        torque_ratio = ratios.get("peak_wrist_torque_nm", float("nan"))
        key.append(("internal force all-active ÷ multi-mode",
                    f"{ratios['peak_lateral_force_n']:.1f}× (lateral), {torque_ratio:.1f}× (wrist torque)"))
    ok = all(r.get("success") for r in runs if r.get("mode") == "multi-mode")
    finding = ("multi-mode opening " + ("succeeded" if ok else "FAILED")
               + (f"; all-active builds {ratios['peak_lateral_force_n']:.1f}× the lateral (internal) force"
                  if "peak_lateral_force_n" in ratios else ""))
    return [section_from_result(job.key, job.title, result, figures=figs, robot=robots[0].name if robots else None,
                                notes=notes,
                                status="ok" if ok else "warning", finding=finding, key_figures=key, table=table)], robots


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


def check_formats(logs: Sequence[JointLog], *, inputs: Sequence[str]) -> FormatCheck:
    """The same excerpt in every format (``logs`` read from ``inputs``), each compared with the CSV."""
    describe = analyses.get("inspect")
    by_path = dict(zip(inputs, logs))
    reference = next((p for p in inputs if p.endswith((".csv", ".csv.gz"))), inputs[0])
    files = []
    for p in inputs:
        s = describe.run(p)
        files.append({"file": Path(p).name, "format": s.format, "samples": s.n_samples, "duration_s": s.duration_s,
                      "topics": len(s.topics), "joints": list(s.joint_names),
                      "signals": sorted(s.signals), "max_abs_difference": compare_logs(by_path[p], by_path[reference])})
    return FormatCheck(tuple(files), Path(reference).name, tuple(inputs))


def formats_section(analysis: Analysis, job: AnalysisJob) -> Sections:
    """Every reader on the same excerpt: one line per file and its difference to the CSV."""
    from .io import read_log

    result = analysis.run([read_log(p, digest=True) for p in job.logs], inputs=job.logs)
    key = []
    for f in result.files:
        diff = f["max_abs_difference"]
        same = "identical to the CSV" if diff == 0 else f"max |Δ| to the CSV {fmt(diff)}"
        key.append((f["file"], f"{f['format']}, {f['samples']} samples, {f['topics']} topics/columns, {same}"))
    worst = result.max_difference
    finding = (f"{len(result.files)} formats read; every signal identical to the CSV" if worst == 0 else
               f"{len(result.files)} formats read; largest difference to the CSV {fmt(worst)}")
    status = "ok" if worst < 1e-9 else "warning"
    return [section_from_result(job.key, job.title, result, status=status, finding=finding,
                                key_figures=key)], []
