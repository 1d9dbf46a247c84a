"""Reports: one self-contained HTML page (and a Markdown twin) from analysis results + figures.

The data model is small:

- ``ReportFigure`` — one rendered figure (SVG, or PNG when the SVG would be too large), kept as
  bytes so the HTML embeds it as a ``data:`` URI (no external assets, opens without a server);
- ``Section`` — one analysis: its ``to_dict()`` result, the figures made by the analysis' own
  plot functions, the parameters used, the inputs with sha256, the robot it ran on, a status
  and a one-line finding with key figures for the summary table;
- ``Report`` — the sections, the robot files (``robot_to_toml``) and the mrrtool version.

``section_from_result`` builds a section from any result dict; the finding and key figures come
from the ``summary`` of the registry analysis whose results carry that ``schema``
(:mod:`mrrtool.analyses`; the summaries are the ``*_summary`` functions below) with a generic
fallback, so a new analysis appears in the report as soon as it has a ``to_dict()``.
``render_html`` / ``render_markdown`` present a Report; ``write_report`` writes both atomically.
The analyses are run by the callers (``mrrtool.demo``, ``mrrtool report``), never here.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import json
import re
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import __version__, analyses
from .analyses import Summary
from .errors import InvalidParameter
from .output import atomic_path, to_jsonable, write_text
from .results import envelope, sha256_of

STATUS_ORDER = ("failed", "finding", "warning", "ok")
#: key figures shown per analysis in the summary table (all of them in its section)
SUMMARY_FIGURES = 4
#: an SVG larger than this is replaced by a PNG (dense time series make huge SVGs)
MAX_SVG_BYTES = 600_000


# --------------------------------------------------------------------------------------
# data model


@dataclass(frozen=True)
class ReportFigure:
    """A rendered figure: ``mime`` is ``image/svg+xml`` or ``image/png``."""

    title: str
    mime: str
    data: bytes
    caption: str = ""

    @property
    def extension(self) -> str:
        return "svg" if self.mime == "image/svg+xml" else "png"

    @property
    def data_uri(self) -> str:
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"

    @classmethod
    def from_matplotlib(cls, fig, title: str, caption: str = "", fmt: str = "svg") -> ReportFigure:
        """Render a matplotlib Figure (SVG; PNG if the SVG exceeds ``MAX_SVG_BYTES``)."""
        if fmt == "svg":
            buf = io.BytesIO()
            fig.savefig(buf, format="svg")
            data = buf.getvalue()
            if len(data) <= MAX_SVG_BYTES:
                return cls(title, "image/svg+xml", _strip_svg_header(data), caption)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        return cls(title, "image/png", buf.getvalue(), caption)


@dataclass(frozen=True)
class Section:
    """One analysis in the report.

    ``status``: ``ok`` (ran, nothing to flag), ``finding`` (ran and found something, e.g. a fault
    alarm), ``warning`` (ran with a caveat), ``failed`` (did not produce a result; ``error`` says
    why). ``key_figures`` are (label, formatted value) pairs for the summary table.
    """

    key: str
    title: str
    status: str = "ok"
    finding: str = ""
    key_figures: tuple[tuple[str, str], ...] = ()
    figures: tuple[ReportFigure, ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    result: dict[str, Any] | None = None
    inputs: tuple[dict[str, Any], ...] = ()
    robot: str | None = None
    notes: tuple[str, ...] = ()
    error: str | None = None
    seconds: float | None = None
    table: tuple[tuple[str, ...], ...] = ()  # optional detail table: header row, then rows
    exit_code: int = 0  # for a failed section: the exit code of its error (docs/cli.md)

    def __post_init__(self) -> None:
        if self.status not in STATUS_ORDER:
            raise ValueError(f"section {self.key}: status must be one of {STATUS_ORDER}, got {self.status!r}")
        if not re.fullmatch(r"[A-Za-z0-9_-]+", self.key):
            raise ValueError(f"section key {self.key!r}: use letters, digits, '-' and '_' only")

    def to_dict(self) -> dict:
        """The section without figure bytes (titles and sizes only)."""
        return {
            "key": self.key, "title": self.title, "status": self.status, "finding": self.finding,
            "key_figures": dict(self.key_figures), "parameters": self.parameters,
            "figures": [{"title": f.title, "mime": f.mime, "bytes": len(f.data)} for f in self.figures],
            "robot": self.robot, "inputs": list(self.inputs), "notes": list(self.notes),
            "error": self.error, "exit_code": self.exit_code, "seconds": self.seconds, "table": [list(r) for r in self.table],
            "result": self.result,
        }


@dataclass(frozen=True)
class Report:
    """A run's report: sections in order, the robot files used and when it was made."""

    title: str
    sections: tuple[Section, ...]
    robots: dict[str, str] = field(default_factory=dict)
    created: str = ""
    intro: str = ""

    @property
    def inputs(self) -> list[dict[str, Any]]:
        """Every input file of every section, once, in order of appearance."""
        seen, out = set(), []
        for s in self.sections:
            for item in s.inputs:
                if item.get("path") not in seen:
                    seen.add(item.get("path"))
                    out.append(dict(item))
        return out

    @property
    def exit_code(self) -> int:
        """The worst exit code of the sections (0 when every analysis produced a result)."""
        return max((s.exit_code for s in self.sections), default=0)

    @property
    def status(self) -> str:
        """The most serious section status."""
        statuses = {s.status for s in self.sections}
        return next((s for s in STATUS_ORDER if s in statuses), "ok")

    def to_dict(self) -> dict:
        out = envelope("mrrtool.report/1")
        out["inputs"] = self.inputs
        out.update({"title": self.title, "created": self.created, "status": self.status, "exit_code": self.exit_code,
                    "robots": sorted(self.robots), "sections": [s.to_dict() for s in self.sections]})
        return out


def make_report(title: str, sections: Iterable[Section], *, robots: dict[str, str] | None = None,
                intro: str = "") -> Report:
    """A Report stamped with the current UTC time."""
    created = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    return Report(title, tuple(sections), dict(robots or {}), created, intro)


# --------------------------------------------------------------------------------------
# sections from results


def section_from_result(
    key: str,
    title: str,
    result: Any,
    *,
    figures: Sequence[ReportFigure] = (),
    parameters: dict[str, Any] | None = None,
    robot: str | None = None,
    notes: Sequence[str] = (),
    status: str | None = None,
    finding: str | None = None,
    key_figures: Sequence[tuple[str, str]] | None = None,
    seconds: float | None = None,
    table: Sequence[Sequence[Any]] = (),
) -> Section:
    """A section from an analysis result (an object with ``to_dict()`` or its dict).

    Status, finding and key figures default to the summariser for the result's schema.
    """
    data = to_jsonable(result.to_dict() if hasattr(result, "to_dict") else dict(result))
    auto_status, auto_finding, auto_figures = summarise(data)
    inputs = data.get("inputs")  # a saved result's may be anything: keep the {"path", "sha256"} items
    inputs = tuple(i for i in inputs if isinstance(i, dict)) if isinstance(inputs, list) else ()
    return Section(
        key=key, title=title, status=status or auto_status,
        finding=auto_finding if finding is None else finding,
        key_figures=tuple(auto_figures if key_figures is None else key_figures),
        figures=tuple(figures), parameters=to_jsonable(dict(parameters or {})), result=data,
        inputs=inputs, robot=robot, notes=tuple(notes), seconds=seconds,
        table=tuple(tuple(str(c) for c in row) for row in table),
    )


def failed_section(key: str, title: str, error: str, *, parameters: dict[str, Any] | None = None,
                   inputs: Sequence[str | Path] = (), robot: str | None = None,
                   seconds: float | None = None, exit_code: int = 70) -> Section:
    """A section for an analysis that raised instead of producing a result."""
    return Section(key=key, title=title, status="failed", finding=f"failed: {error}",
                   parameters=to_jsonable(dict(parameters or {})), robot=robot,
                   inputs=tuple({"path": str(p), "sha256": sha256_of(p)} for p in inputs), error=error, seconds=seconds,
                   exit_code=exit_code)


def summarise(data: dict) -> Summary:
    """(status, finding, key figures) of a result dict, by the summary of its schema's analysis."""
    analysis = analyses.for_schema(str(data.get("schema", "")))
    try:
        summary = analysis.summarise(data) if analysis is not None else None
        return summary if summary is not None else _generic_summary(data)
    except (KeyError, TypeError, ValueError, IndexError) as err:  # a schema that moved on
        status, finding, figs = _generic_summary(data)
        return status, f"{finding} (summary incomplete: {type(err).__name__} {err})", figs


def fmt(value: Any, unit: str = "", digits: int = 4) -> str:
    """A number in ``digits`` significant figures with its unit; ``–`` for None."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        text = f"{value:.{digits}g}"
        return f"{text} {unit}".strip()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v, "", digits) for v in value) + "]" + (f" {unit}" if unit else "")
    return str(value)


def _generic_summary(data: dict) -> Summary:
    skip = {"schema", "mrrtool_version", "inputs"}
    figs = [(k, fmt(v)) for k, v in data.items()
            if k not in skip and isinstance(v, (int, float, str, bool)) and len(str(v)) < 60][:8]
    return "ok", str(data.get("schema", "result")), figs


def _joints(data: dict) -> list[dict]:
    joints = data.get("joints", [])
    return list(joints.values()) if isinstance(joints, dict) else list(joints)


def friction_summary(data: dict) -> Summary:
    """Summary of an identify-friction result: parameters and fit RMS per joint."""
    joints = _joints(data)
    figs = []
    for j in joints:
        if j.get("model") == "asymmetric":  # schema version 2: per-direction parameters
            keys = ("Fc_pos", "Fc_neg", "B_pos", "B_neg")
            figs.append((f"{j['name']} {', '.join(keys)}", ", ".join(fmt(j.get(k)) for k in keys)))
        else:
            figs.append((f"{j['name']} B, Fc, Fs", f"{fmt(j.get('B'))}, {fmt(j.get('Fc'))}, {fmt(j.get('Fs'))}"))
        figs.append((f"{j['name']} RMS", fmt(j.get("rms"), "N·m")))
    warnings = [w for j in joints for w in j.get("warnings") or []]
    method = data.get("method")
    finding = f"Eq. (2.22) friction identified for {len(joints)} joint(s)" + (f" ({method})" if method else "")
    return ("warning" if warnings else "ok"), with_first_warning(finding, warnings), figs


def detection_summary(data: dict) -> Summary:
    """Summary of a detect-faults result: alarms per joint, checked against the truth if any.

    Without truth an alarm is a ``finding``. With truth (a simulated log) the status is the
    comparison: ``ok`` when the faulty joint alarmed and no other (a pass — an injected fault
    found is what should happen), ``warning`` for a missed fault or a false alarm."""
    joints = _joints(data)
    alarms = [j for j in joints if j.get("alarm")]
    figs = []
    for j in sorted(joints, key=lambda j: not j.get("alarm")):  # alarmed joints first
        if j.get("alarm"):
            text = f"alarm at {fmt(j.get('first_alarm_s'), 's', 6)}, {j.get('fault_type') or 'unknown'}"
            if j.get("delay_ms") is not None:
                text += f", delay {fmt(j.get('delay_ms'), 'ms', 3)}"
        else:
            text = "no alarm"
        if j.get("false_alarms"):
            text += f", {j['false_alarms']} false alarm(s)"
        figs.append((str(j.get("name")), text))
    if alarms:
        finding = "fault detected on " + ", ".join(
            f"{j['name']} ({j.get('fault_type') or 'unknown'})" for j in alarms)
    else:
        finding = "no fault detected"
    truth = data.get("truth") or {}
    if not (isinstance(truth, dict) and "fault_type" in truth):
        return ("finding" if alarms else "ok"), finding, figs
    # a log with ground truth (simulated): the verdict is the comparison with it
    expected = truth.get("fault_joint") if truth.get("fault_type") not in (None, "", "none") else None
    hit = [j for j in alarms if j.get("name") == expected]
    wrong = [j["name"] for j in alarms if j.get("name") != expected]
    if expected is None:
        finding += "; truth: no fault" + (f" (FALSE ALARM on {', '.join(wrong)})" if wrong else " (pass)")
    else:
        finding += f"; truth: {truth['fault_type']} on {expected} at {fmt(truth.get('fault_time'), 's', 6)}"
        if not hit:
            finding += " (MISSED)"
        else:
            isolated = hit[0].get("fault_type")
            finding += " (pass" + ("" if isolated == truth["fault_type"] else f", isolated as {isolated}") + ")"
        if wrong:
            finding += f" (FALSE ALARM on {', '.join(wrong)})"
    passed = (bool(hit) or expected is None) and not wrong
    return ("ok" if passed else "warning"), finding, figs


def door_summary(data: dict) -> Summary:
    """Summary of an estimate-door result: radius, knob height, hinge, arc, fit RMS."""
    ci = data.get("ci95") or {}

    def with_ci(name, unit, scale=1.0):
        v = data.get(name)
        lo_hi = ci.get(name)
        text = fmt(None if v is None else v * scale, unit)
        if lo_hi and all(x is not None for x in lo_hi):
            text += f" [{fmt(lo_hi[0] * scale)}, {fmt(lo_hi[1] * scale)}]"
        return text

    figs = [("radius", with_ci("radius_m", "m")), ("knob height h", with_ci("knob_height_m", "m")),
            ("hinge in base", fmt(data.get("hinge_in_base_m"), "m")), ("arc", fmt(data.get("arc_deg"), "°", 3)),
            ("fit RMS", fmt(None if data.get("rms_m") is None else data["rms_m"] * 1e3, "mm", 3))]
    warnings = list(data.get("warnings") or [])
    finding = f"door r = {fmt(data.get('radius_m'), 'm')} from a {fmt(data.get('arc_deg'), '°', 3)} arc"
    fit = "pose-aided" if data.get("fit") == "pose-aided" else data.get("method", "?")
    return ("warning" if warnings else "ok"), with_first_warning(f"{finding} ({fit})", warnings), figs


def path_summary(data: dict) -> Summary:
    """Summary of a plan-path result: length, final door angle, clearances, Monte Carlo success."""
    v = data.get("validation") or {}
    figs = [("length, duration", f"{fmt(data.get('length_m'), 'm', 3)}, {fmt(data.get('duration_s'), 's', 3)}"),
            ("final door angle", fmt(v.get("final_door_angle_deg", data.get("final_door_angle_deg")), "°", 3)),
            ("min clearance, q4 margin", f"{fmt(v.get('min_clearance_m'), 'm', 3)}, {fmt(v.get('min_q4_margin_deg'), '°', 3)}")]
    for mc in data.get("monte_carlo") or []:
        figs.append((f"success with {fmt(100 * mc['tracking_error_m'], 'cm', 3)} tracking error",
                     f"{fmt(100 * mc['success_rate'], '%', 3)} of {mc.get('runs')} runs"))
    ok = v.get("all_valid", True)
    finding = (f"base path to {fmt(data.get('open_angle_deg'), '°', 3)}: every sample valid" if ok else
               f"base path to {fmt(data.get('open_angle_deg'), '°', 3)}: {v.get('n_invalid')} samples INVALID")
    warnings = list(data.get("warnings") or [])
    status = "ok" if ok and not warnings else "warning"
    return status, with_first_warning(finding, warnings), figs


def with_first_warning(finding: str, warnings: list[str]) -> str:
    """A headline that names the first of a section's warnings (its status then says warning)."""
    if not warnings:
        return finding
    return finding + f"; warning: {warnings[0]}" + (f" (+{len(warnings) - 1} more)" if len(warnings) > 1 else "")


# --------------------------------------------------------------------------------------
# rendering

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#1d2330;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em} h2{border-bottom:2px solid #dde3ec;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em} th,td{border:1px solid #d3d9e3;padding:.3em .6em;text-align:left;vertical-align:top}
th{background:#f1f4f9} .meta{color:#5a6475;font-size:.9em}
.status{font-weight:600;padding:.05em .5em;border-radius:.6em;font-size:.85em;white-space:nowrap}
.st-ok{background:#d9f2df;color:#185c2b}.st-finding{background:#fde2c8;color:#8a3b00}
.st-warning{background:#fff3bf;color:#6b5400}.st-failed{background:#f9d0d0;color:#8b1111}
figure{margin:1em 0;text-align:center} figure img{max-width:100%;height:auto;border:1px solid #e4e8ef}
figcaption{font-size:.88em;color:#4a5466}
pre{background:#f6f8fb;border:1px solid #e1e6ee;padding:.7em;overflow:auto;font-size:.82em;max-height:28em}
details{margin:.5em 0} summary{cursor:pointer;color:#24508f}
code{font-size:.9em}
"""  # noqa: E501 (one CSS rule per line)

# sets data-figures="N" on <body> once every image has decoded, data-figures-error otherwise
_SCRIPT = """
(function(){var imgs=Array.prototype.slice.call(document.images);
Promise.all(imgs.map(function(i){return i.decode();})).then(function(){
var bad=imgs.filter(function(i){return !(i.naturalWidth>0);}).length;
document.body.setAttribute(bad?'data-figures-error':'data-figures',bad?String(bad)+' empty':String(imgs.length));
}).catch(function(e){document.body.setAttribute('data-figures-error',String(e));});})();
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def render_html(report: Report) -> str:
    """The report as one self-contained HTML page (figures as data URIs, inline CSS)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{_e(report.title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{_e(report.title)}</h1>",
           f'<p class="meta">mrrtool {_e(__version__)} · {_e(report.created)} · overall status '
           f'{_status_html(report.status)}</p>']
    if report.intro:
        out.append(f"<p>{_e(report.intro)}</p>")
    out.append('<h2 id="summary">Summary</h2><table><tr><th>analysis</th><th>status</th>'
               "<th>what was found</th><th>key figures</th></tr>")
    for s in report.sections:
        figs = "<br>".join(f"{_e(k)}: <b>{_e(v)}</b>" for k, v in s.key_figures[:SUMMARY_FIGURES])
        out.append(f'<tr><td><a href="#{s.key}">{_e(s.title)}</a></td><td>{_status_html(s.status)}</td>'
                   f"<td>{_e(s.finding)}</td><td>{figs}</td></tr>")
    out.append("</table>")
    for s in report.sections:
        out.extend(_section_html(s))
    out.append('<h2 id="provenance">Inputs, robots and version</h2>')
    out.append(f"<p>mrrtool version <code>{_e(__version__)}</code>.</p>")
    if report.inputs:
        out.append("<table><tr><th>input file</th><th>sha256</th></tr>")
        for item in report.inputs:
            out.append(f"<tr><td><code>{_e(item.get('path'))}</code></td><td><code>{_e(item.get('sha256'))}</code></td></tr>")
        out.append("</table>")
    for name, toml in report.robots.items():
        out.append(f'<details id="robot-{_e(_slug(name))}"><summary>robot file: {_e(name)}</summary>'
                   f"<pre>{_e(toml)}</pre></details>")
    out.append(f"<script>{_SCRIPT}</script></body></html>")
    return "\n".join(out) + "\n"


def _section_html(s: Section) -> list[str]:
    out = [f'<h2 id="{s.key}">{_e(s.title)} {_status_html(s.status)}</h2>', f"<p>{_e(s.finding)}</p>"]
    if s.error:
        out.append(f"<p><b>Error:</b> <code>{_e(s.error)}</code></p>")
    if s.key_figures:
        out.append("<table>" + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in s.key_figures) + "</table>")
    if s.table:
        head, *rows = s.table
        out.append("<table><tr>" + "".join(f"<th>{_e(c)}</th>" for c in head) + "</tr>"
                   + "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows) + "</table>")
    for n, f in enumerate(s.figures, 1):
        alt = f.title or f"{s.title} figure {n}"
        caption = f"<figcaption>{_e(alt)}{(' — ' + _e(f.caption)) if f.caption else ''}</figcaption>"
        out.append(f'<figure><img src="{f.data_uri}" alt="{_e(alt)}">{caption}</figure>')
    for note in s.notes:
        out.append(f'<p class="meta">{_e(note)}</p>')
    details = []
    if s.parameters:
        details.append(("parameters used", json.dumps(s.parameters, indent=2, default=str)))
    if s.result is not None:
        details.append(("result (JSON)", json.dumps(_abridge(s.result), indent=2, default=str)))
    for label, text in details:
        out.append(f"<details><summary>{_e(label)}</summary><pre>{_e(text)}</pre></details>")
    meta = []
    if s.robot:
        meta.append(f'robot <a href="#robot-{_e(_slug(s.robot))}">{_e(s.robot)}</a>')
    for item in s.inputs:
        meta.append(f"input <code>{_e(item.get('path'))}</code> sha256 <code>{_e(str(item.get('sha256'))[:16])}…</code>")
    if s.seconds is not None:
        meta.append(f"{s.seconds:.2f} s")
    if meta:
        out.append(f'<p class="meta">{" · ".join(meta)}</p>')
    return out


def _status_html(status: str) -> str:
    return f'<span class="status st-{_e(status)}">{_e(status)}</span>'


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-") or "x"


def _abridge(value: Any, max_items: int = 12) -> Any:
    """Long lists shortened for display (the first items and a count)."""
    if isinstance(value, dict):
        return {k: _abridge(v, max_items) for k, v in value.items()}
    if isinstance(value, list):
        if len(value) > max_items:
            return [_abridge(v, max_items) for v in value[:max_items]] + [f"… {len(value) - max_items} more"]
        return [_abridge(v, max_items) for v in value]
    return value


def render_markdown(report: Report, figure_dir: str | None = "figures") -> tuple[str, dict[str, bytes]]:
    """The report as Markdown and the figure files it links (relative path → bytes).

    With ``figure_dir=None`` figures are listed by title only (for terminals and CI logs).
    """
    files: dict[str, bytes] = {}
    lines = [f"# {_md(report.title)}", "", f"mrrtool {__version__} · {report.created} · overall status **{report.status}**", ""]
    if report.intro:
        lines += [_md(report.intro), ""]
    lines += ["## Summary", "", "| analysis | status | what was found | key figures |", "|---|---|---|---|"]
    for s in report.sections:
        figs = "; ".join(f"{_md(k)}: **{_md(v)}**" for k, v in s.key_figures[:SUMMARY_FIGURES])
        lines.append(f"| [{_md(s.title)}](#{s.key}) | {s.status} | {_md(s.finding)} | {figs} |")
    for s in report.sections:
        lines += ["", f'<a id="{s.key}"></a>', f"## {_md(s.title)} — {s.status}", "", _md(s.finding), ""]
        if s.error:
            lines += [f"**Error:** {_md_code(s.error)}", ""]
        if s.key_figures:
            lines += ["| quantity | value |", "|---|---|"] + [f"| {_md(k)} | {_md(v)} |" for k, v in s.key_figures] + [""]
        if s.table:
            head, *rows = s.table
            lines += ["| " + " | ".join(_md(c) for c in head) + " |", "|" + "---|" * len(head)]
            lines += ["| " + " | ".join(_md(c) for c in r) + " |" for r in rows] + [""]
        for n, f in enumerate(s.figures, 1):
            title = _md(f.title or f"{s.title} figure {n}")
            if figure_dir is None:
                lines.append(f"- figure: {title}")
            else:
                rel = f"{figure_dir}/{s.key}-{n}.{f.extension}"
                files[rel] = f.data
                lines.append(f"![{title}]({rel})")
            lines.append("")
        lines += [f"> {_md(note)}" for note in s.notes]
        if s.parameters:
            lines += ["Parameters used:", "", _md_block(json.dumps(s.parameters, indent=2, default=str)), ""]
        meta = ([f"robot {_md_code(s.robot)}"] if s.robot else []) + [
            f"input {_md_code(i.get('path'))} (sha256 {_md_code(i.get('sha256'))})" for i in s.inputs]
        if meta:
            lines += ["; ".join(meta), ""]
    lines += ["", "## Inputs, robots and version", "", f"mrrtool version `{__version__}`", ""]
    if report.inputs:
        lines += ["| input file | sha256 |", "|---|---|"]
        lines += [f"| {_md_code(i.get('path'))} | {_md_code(i.get('sha256'))} |" for i in report.inputs] + [""]
    for name, toml in report.robots.items():
        lines += [f"Robot file {_md_code(name)}:", "", _md_block(toml.rstrip()), ""]
    return "\n".join(lines).rstrip() + "\n", files


#: Markdown punctuation that would start emphasis, code, links, tables or strikethrough
_MD_SPECIAL = re.compile(r"([\\`*_\[\]|~])")
#: control characters (newlines, ESC...) that would break a line, a table row or a terminal
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def _md(text: Any) -> str:
    """``text`` (from a log, a robot file or the command line) as literal Markdown text.

    One line; ``& < >`` as HTML entities (no raw HTML, no autolinks), Markdown punctuation
    backslash-escaped (no code spans, links, emphasis or table breaks), a leading block marker
    escaped (no heading or list).
    """
    out = html.escape(_CONTROL.sub(" ", str(text)), quote=False)
    return re.sub(r"^([#+=-])", r"\\\1", _MD_SPECIAL.sub(r"\\\1", out))


def _md_code(text: Any) -> str:
    """``text`` as literal inline code (HTML ``<code>``: a Markdown code span cannot escape a backtick)."""
    return f"<code>{_md(text)}</code>"


def _md_block(text: str) -> str:
    """``text`` as a literal preformatted block (an HTML ``<pre>`` block: no fence to break out of)."""
    return f"<pre>\n{html.escape(text, quote=False)}\n</pre>"


def plain(text: Any) -> str:
    """``text`` for a terminal line: control characters (newline, ESC...) shown as escapes."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], str(text))


def check_out_dir(out_dir: str | Path) -> Path:
    """``out_dir`` as a Path; InvalidParameter if it exists and is not a folder (e.g. an input file)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidParameter("out_dir", f"{out}: exists and is not a folder; the report needs an output folder")
    return out


def write_report(report: Report, out_dir: str | Path, *, name: str = "report", inputs: tuple = ()) -> dict[str, Path]:
    """Write ``DIR/NAME.html`` (self-contained), ``DIR/NAME.md`` + ``DIR/NAME-figures/`` and
    ``DIR/NAME.json`` (the report's data without figure bytes), each atomically. When writing
    fails (a full disk), a ``DIR`` this call created is removed with what it wrote, and in an
    existing ``DIR`` an empty figure folder; the files of an earlier report stay."""
    out = check_out_dir(out_dir)
    fig_dir = out / f"{name}-figures"
    made = [f for f in (out, *out.parents) if not f.exists()]  # the folders this call creates
    try:
        out.mkdir(parents=True, exist_ok=True)
        return _write_report_files(report, out, name, inputs)
    except BaseException:
        if made:  # holds only what this call wrote: no half report is left
            shutil.rmtree(made[-1], ignore_errors=True)
        elif fig_dir.is_dir() and not any(fig_dir.iterdir()):
            fig_dir.rmdir()
        raise


def _write_report_files(report: Report, out: Path, name: str, inputs: tuple) -> dict[str, Path]:
    paths = {"html": out / f"{name}.html", "markdown": out / f"{name}.md", "json": out / f"{name}.json"}
    write_text(paths["html"], render_html(report), inputs)
    md, files = render_markdown(report, figure_dir=f"{name}-figures")
    for rel, data in files.items():
        with atomic_path(out / rel, inputs) as tmp:
            tmp.write_bytes(data)
    # figures of an earlier report in the same folder that this one does not have
    fig_dir = out / f"{name}-figures"
    if fig_dir.is_dir():
        keep = {Path(rel).name for rel in files}
        for old in fig_dir.iterdir():
            if old.name not in keep and re.fullmatch(r"[A-Za-z0-9_-]+-\d+\.(svg|png)", old.name):
                old.unlink()
    write_text(paths["markdown"], md, inputs)
    from .output import dumps

    write_text(paths["json"], dumps(report.to_dict()) + "\n", inputs)
    return paths


def _strip_svg_header(data: bytes) -> bytes:
    """Drop matplotlib's XML prolog/DOCTYPE (harmless, but keeps data URIs smaller)."""
    text = data.decode("utf-8")
    start = text.find("<svg")
    return text[start:].encode("utf-8") if start > 0 else data


# --------------------------------------------------------------------------------------
# checking a page in a real browser (used by the tests; needs chromium or chrome)

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_browser() -> str | None:
    """A headless-capable browser: $MRRTOOL_BROWSER, else chromium/chrome on PATH, else None."""
    import os
    import shutil

    for name in (os.environ.get("MRRTOOL_BROWSER"), *BROWSERS):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@dataclass(frozen=True)
class BrowserCheck:
    """What a headless browser saw: console lines, the page's figure marker, the <body> tag."""

    console: tuple[str, ...]
    figures_decoded: int | None  # images decoded, from the page's own check (None: it did not run)
    figure_error: str | None
    body: str

    @property
    def ok(self) -> bool:
        return not self.console and self.figure_error is None and self.figures_decoded is not None


#: loads of a page ``browser_check`` tries before it reports an inconclusive one
LOADS = 3


def browser_check(page: str | Path, browser: str | None = None, profile: str | Path | None = None,
                  timeout: float = 120.0) -> BrowserCheck:
    """Load ``page`` in headless chromium, let its scripts run, and report what happened.

    The page's script (``render_html``) sets ``data-figures="N"`` on <body> once all N images
    decoded, or ``data-figures-error``; console messages (errors, failed loads) come from
    chromium's log on stderr (``:CONSOLE`` lines). The images decode on other threads while the
    page's virtual time runs out, so on a busy machine the DOM can be dumped before the script
    settled (neither attribute): such an inconclusive load is repeated, ``LOADS`` times at most.
    """
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError("no chromium/chrome found (apt-get install -y chromium, or set MRRTOOL_BROWSER)")
    for _ in range(LOADS):
        check = _load_once(browser, Path(page), profile, timeout)
        if check.figures_decoded is not None or check.figure_error is not None or check.console:
            break
    return check


def _load_once(browser: str, page: Path, profile: str | Path | None, timeout: float) -> BrowserCheck:
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="mrrtool-browser-") as tmp:
        cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
               f"--user-data-dir={profile or tmp}", "--enable-logging=stderr", "--v=0",
               "--virtual-time-budget=10000", "--dump-dom", page.resolve().as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{browser} exited with {proc.returncode}: {proc.stderr.strip()[-500:]}")
    console = tuple(ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln)
    m = re.search(r"<body[^>]*>", proc.stdout)
    body = m.group(0) if m else ""
    n = re.search(r'data-figures="(\d+)"', body)
    err = re.search(r'data-figures-error="([^"]*)"', body)
    return BrowserCheck(console, int(n.group(1)) if n else None, html.unescape(err.group(1)) if err else None, body)
