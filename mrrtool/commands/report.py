"""``mrrtool report``: run analyses on logs and write one self-contained HTML report + Markdown."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..demo import AnalysisJob, build_report
from ..errors import BadInput
from ..report import make_report, section_from_result, write_report
from ._common import emit_json, info

KINDS = (
    ("friction", "Friction identification", "identify friction, Eq. (2.22), on LOG (a friction sweep)"),
    ("replay", "Controller replay", "replay the distributed controller, Eq. (3.11)-(3.35), on LOG"),
    ("passive", "Passive-mode test", "passive-mode compensation test (Table 3.1 layout) on LOG"),
    ("door", "Door estimation and base path", "estimate the door from LOG's trial opening and plan the base path"),
    ("door-task", "Door-opening run", "door-opening wrench and joint traces of LOG (a door-task run)"),
    ("faults", "Fault detection", "distributed fault detection, Eq. (5.21)-(5.23), on LOG"),
)


def _options(func):
    for kind, _, help_ in reversed(KINDS):
        func = click.option(f"--{kind}", f"{kind.replace('-', '_')}_logs", multiple=True, metavar="LOG",
                            help=f"{help_[0].upper()}{help_[1:]} (repeatable).")(func)
    return func


@click.command("report")
@_options
@click.option("--result", "result_files", multiple=True, metavar="JSON",
              help="Add a section from a saved --json result of any command (repeatable; no figures).")
@click.option("--robot", "robot_spec", default=None, metavar="NAME|FILE",
              help="Robot for every analysis [default: mrr-2link for joint-level logs, mobile-mrr for door logs].")
@click.option("-o", "--out", "out_dir", required=True, metavar="DIR",
              help="Folder for report.html (self-contained), report.md (+ report-figures/) and report.json.")
@click.option("--title", default="mrrtool report", show_default=True, help="Report title.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Analyses run in parallel processes.")
@click.option("--json", "as_json", is_flag=True, help="Print the report's data (schema mrrtool.report/1) instead of the summary.")
def command(friction_logs, replay_logs, passive_logs, door_logs, door_task_logs, faults_logs,
            result_files, robot_spec, out_dir, title, jobs, as_json):
    """Run the analyses asked for and write one report: a summary table first, then a section
    per analysis with its plots, the parameters used, the robot file, the input files with
    sha256 and the mrrtool version. The HTML embeds every figure; it opens without a server.

    \b
    Example:
      mrrtool report --friction sweep.csv --faults ramp.mcap --faults free.mcap -o out/
      mrrtool detect-faults run.bag --json > det.json; mrrtool report --result det.json -o out/
    """
    given = {"friction": friction_logs, "replay": replay_logs, "passive": passive_logs,
             "door": door_logs, "door-task": door_task_logs, "faults": faults_logs}
    jobs_list = []
    for kind, label, _ in KINDS:
        logs = given[kind]
        for n, log in enumerate(logs, 1):
            key = kind if len(logs) == 1 else f"{kind}-{n}"
            jobs_list.append(AnalysisJob(kind, key, f"{label}: {Path(log).name}", (log,), robot_spec))
    if not jobs_list and not result_files:
        raise click.UsageError("nothing to report: give at least one of --friction/--replay/--passive/"
                               "--door/--door-task/--faults LOG or --result JSON")
    report = build_report(jobs_list, title, workers=jobs) if jobs_list else make_report(title, [])
    extra = [_result_section(path, n) for n, path in enumerate(result_files, 1)]
    if extra:
        report = make_report(report.title, [*report.sections, *extra], report.robots, report.intro)
    paths = write_report(report, out_dir, inputs=tuple([*result_files, *(l for j in jobs_list for l in j.logs)]))
    info(f"wrote {paths['html']}, {paths['markdown']} and {paths['json']}")
    if as_json:
        emit_json(report.to_dict())
    else:
        click.echo(summary_text(report))
    return 0


def _result_section(path: str, n: int):
    try:
        data = json.loads(Path(path).read_text())
    except OSError as err:
        raise BadInput(f"{path}: cannot read: {err.strerror}") from None
    except json.JSONDecodeError as err:
        raise BadInput(f"{path}: not a JSON result (from a command's --json): {err}") from None
    if not isinstance(data, dict) or "schema" not in data:
        raise BadInput(f"{path}: expected a mrrtool --json result with a 'schema' key")
    name = str(data["schema"]).split("/")[0].removeprefix("mrrtool.")
    return section_from_result(f"result-{n}", f"{name}: {Path(path).name}", data,
                               notes=[f"from saved result {path}"])


def summary_text(report, figures: int = 1) -> str:
    """The summary table as plain text: one line per analysis and its first key figure(s)."""
    width = min(60, max((len(s.title) for s in report.sections), default=10))
    lines = [f"{report.title} — overall {report.status}"]
    for s in report.sections:
        lines.append(f"  {s.status:<8} {s.title[:width]:<{width}}  {s.finding}")
        for k, v in s.key_figures[:figures]:
            lines.append(f"  {'':<8} {'':<{width}}    {k}: {v}")
    return "\n".join(lines)
