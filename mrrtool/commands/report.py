"""``mrrtool report``: run analyses on logs and write one self-contained HTML report + Markdown."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import click

from ..door.options import OPTIONS as DOOR_OPTIONS
from ..errors import BadInput
from ..friction.options import OPTIONS as FRICTION_OPTIONS
from ._base import Command
from ._common import emit_json, info, log_options, warn
from ._options import library_options
from ._types import COUNT, InputFile, OutputFile, RobotSpec

#: the analyses ``report`` runs: (option, registry analysis, section label, help)
KINDS = (
    ("friction", "identify-friction", "Friction identification", "identify friction, Eq. (2.22), on LOG (a friction sweep)"),
    ("replay", "replay-controller", "Controller replay", "replay the distributed controller, Eq. (3.11)-(3.35), on LOG"),
    ("active", "active-experiment", "Active-mode experiment",
     "draw the active-mode experiment's four figures, Figs. 3.4-3.7, per joint and replay its controller, on LOG"),
    ("passive", "replay-controller passive", "Passive-mode test", "passive-mode compensation test (Table 3.1 layout) on LOG"),
    ("door", "estimate-door", "Door estimation", "estimate the door from LOG's trial opening and plan the base path"),
    ("door-task", "door-task", "Door-opening run", "door-opening wrench and joint traces of LOG (a door-task run)"),
    ("faults", "detect-faults", "Fault detection", "distributed fault detection, Eq. (5.21)-(5.23), on LOG"),
)


def _options(func):
    for option, _, _, help_ in reversed(KINDS):
        func = click.option(f"--{option}", f"{option.replace('-', '_')}_logs", type=InputFile(), multiple=True, metavar="LOG",
                            help=f"{help_[0].upper()}{help_[1:]} (repeatable).")(func)
    return func


@click.command("report", cls=Command)
@_options
@click.option("--result", "result_files", type=InputFile(), multiple=True, metavar="JSON",
              help="Add sections from a saved --json result of any command, or from `mrrtool batch` "
                   "JSON lines (one section per log) (repeatable; no figures).")
@click.option("--robot", "robot_spec", type=RobotSpec(), default=None, metavar="NAME|FILE",
              help="Robot for every analysis [default: the robot the log names, else mrr-2link for joint-level logs, "
                   "mrr-3dof for --active, mobile-mrr for door logs].")
@log_options
@library_options([o for o in DOOR_OPTIONS if o.name in ("ee_frame", "base_frame", "ee_topic")])
@library_options([o for o in FRICTION_OPTIONS if o.name == "model"])
@click.option("-o", "--out", "out_dir", type=OutputFile(), required=True, metavar="DIR",
              help="Folder for report.html (self-contained), report.md (+ report-figures/) and report.json.")
@click.option("--title", default="mrrtool report", show_default=True, help="Report title.")
@click.option("-j", "--jobs", type=COUNT, default=1, show_default=True,
              help="Analyses run in parallel processes.")
@click.option("--json", "as_json", is_flag=True, help="Print the report's data (schema mrrtool.report/1) instead of the summary.")
@click.option("--markdown", "as_markdown", is_flag=True,
              help="Print the report as Markdown (figures listed by title) instead of the summary, e.g. for a CI log.")
def command(friction_logs, replay_logs, active_logs, passive_logs, door_logs, door_task_logs, faults_logs,
            result_files, robot_spec, log_reader, ee_frame, base_frame, ee_topic, model, out_dir, title, jobs, as_json,
            as_markdown):
    """Run the analyses asked for and write one report: a summary table first, then a section
    per analysis with its plots, the parameters used, the robot file, the input files with
    sha256 and the mrrtool version. The HTML embeds every figure; it opens without a server.
    An analysis that fails is reported in its section and the others still run; the exit code
    is then the worst failure's (3 bad input, 4 not converged...), after the report is written.

    \b
    Example:
      mrrtool report --friction sweep.csv --faults ramp.mcap --faults free.mcap -o out/
      mrrtool detect-faults run.bag --json > det.json; mrrtool report --result det.json -o out/
      mrrtool batch detect-faults nightly/*.mcap > n.jsonl; mrrtool report --result n.jsonl -o out/
    """
    from ..demo import AnalysisJob, build_report  # the report and the analyses (numpy): not at --help
    from ..report import check_out_dir, make_report, write_report

    check_out_dir(out_dir)
    given = {"friction": friction_logs, "replay": replay_logs, "active": active_logs, "passive": passive_logs,
             "door": door_logs, "door-task": door_task_logs, "faults": faults_logs}
    read = dict(log_reader.keywords)  # how every log is read: --topic, --profile, --sort
    poses = {k: v for k, v in (("ee_frame", ee_frame), ("base_frame", base_frame), ("ee_topic", ee_topic)) if v}
    params = {"friction": {"model": model}, "door": {"door": poses}}
    jobs_list = []
    for option, analysis, label, _ in KINDS:
        logs = given[option]
        for n, log in enumerate(logs, 1):
            key = option if len(logs) == 1 else f"{option}-{n}"
            jobs_list.append(AnalysisJob(analysis, key, f"{label}: {Path(log).name}", (log,), robot_spec,
                                         params.get(option, {}), read))
    if not jobs_list and not result_files:
        raise click.UsageError("nothing to report: give at least one of --friction/--replay/--active/--passive/"
                               "--door/--door-task/--faults LOG or --result JSON")
    report = build_report(jobs_list, title, workers=jobs) if jobs_list else make_report(title, [])
    extra = [sec for n, path in enumerate(result_files, 1) for sec in _result_sections(path, n)]
    if extra:
        report = make_report(report.title, [*report.sections, *extra], robots=report.robots, intro=report.intro)
    paths = write_report(report, out_dir, inputs=tuple([*result_files, *(path for j in jobs_list for path in j.logs)]))
    info(f"wrote {paths['html']}, {paths['markdown']} and {paths['json']}")
    emit_report(report, as_json, as_markdown)
    return report.exit_code


def emit_report(report, as_json: bool, as_markdown: bool, footer: str = "") -> None:
    """The report on stdout: its data (--json), its Markdown (--markdown) or the summary."""
    from ..report import render_markdown

    if as_json:
        emit_json(report.to_dict())
    elif as_markdown:
        click.echo(render_markdown(report, figure_dir=None)[0], nl=False)
    else:
        click.echo(summary_text(report))
        if footer:
            click.echo(footer)


def _result_sections(path: str, n: int) -> list:
    """Sections from a saved ``--json`` result, or from ``mrrtool batch`` JSON lines (one each)."""
    from ..report import failed_section, section_from_result

    try:
        text = Path(path).read_text()
    except OSError as err:
        raise BadInput(f"{path}: cannot read: {err.strerror}") from None
    try:
        docs = [json.loads(text)]
    except json.JSONDecodeError as whole:
        docs = _json_lines(path, text, whole)
    sections = []
    for k, data in enumerate(docs, 1):
        key = f"result-{n}" if len(docs) == 1 else f"result-{n}-{k}"
        code = 0  # a batch record's exit code stays the section's (1: a finding with --fail-on-fault)
        if isinstance(data, dict) and "exit_code" in data and "log" in data:  # a batch record
            name = Path(str(data["log"])).name
            if not isinstance(data["exit_code"], int):
                raise BadInput(f"{path}: record {k}: exit_code must be an integer, found {data['exit_code']!r}")
            if "error" in data:
                sections.append(failed_section(key, f"batch: {name}", str(data["error"]), inputs=[str(data["log"])],
                                               exit_code=data["exit_code"]))
                continue
            code = data["exit_code"]
            data = data.get("result")
        if not isinstance(data, dict) or "schema" not in data:
            raise BadInput(f"{path}: expected a mrrtool --json result with a 'schema' key (record {k})")
        label = str(data["schema"]).split("/")[0].removeprefix("mrrtool.")
        section = section_from_result(key, f"{label}: {Path(path).name}" if len(docs) == 1 else
                                      f"{label}: {Path(str(docs[k - 1].get('log', path))).name}",
                                      data, notes=[f"from saved result {path}"])
        sections.append(dataclasses.replace(section, exit_code=code))
    return sections


def _json_lines(path: str, text: str, whole: json.JSONDecodeError) -> list:
    """The records of ``mrrtool batch`` JSON lines; a line that is not JSON (a record cut short
    by a full disk or a killed batch) is skipped with a warning naming its line number. Not
    JSON lines at all (no line an object) is BadInput."""
    docs, bad = [], []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            docs.append(json.loads(line))
        except json.JSONDecodeError as cut:
            bad.append((number, cut))
    if not docs or not all(isinstance(d, dict) for d in docs):
        raise BadInput(f"{path}: neither a JSON result (a command's --json) nor JSON lines (mrrtool batch): {whole}")
    for number, err in bad:
        warn(f"{path}: line {number}, column {err.colno}: not a JSON record ({err.msg}; cut short?); skipped")
    return docs


def summary_text(report, figures: int = 1) -> str:
    """The summary table as plain text: one line per analysis and its first key figure(s)."""
    from ..report import plain

    width = min(60, max((len(s.title) for s in report.sections), default=10))
    lines = [f"{plain(report.title)} — overall {report.status}"]
    for s in report.sections:
        lines.append(f"  {s.status:<8} {plain(s.title[:width]):<{width}}  {plain(s.finding)}")
        for k, v in s.key_figures[:figures]:
            lines.append(f"  {'':<8} {'':<{width}}    {plain(k)}: {plain(v)}")
    return "\n".join(lines)
