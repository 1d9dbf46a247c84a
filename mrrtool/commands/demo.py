"""``mrrtool demo [-o DIR] [--simulate]``: every analysis on the bundled samples, one report."""

from __future__ import annotations

import time
from importlib.resources import files
from pathlib import Path

import click

from ..errors import BadInput
from ..experiments.samples import find_samples, load_manifest, make_samples
from ._base import Command
from ._common import info
from ._types import COUNT, SEED, InputFile, OutputFile


@click.command("demo", cls=Command, flags={"folder": "samples_dir"})
@click.option("-o", "--out", "out_dir", type=OutputFile(), default="demo-out", show_default=True, metavar="DIR",
              help="Folder for report.html, report.md (+ report-figures/) and report.json.")
@click.option("--simulate", is_flag=True,
              help="Simulate fresh logs (into DIR/logs) instead of using the bundled samples.")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed for --simulate.")
@click.option("--samples", "samples_dir", type=InputFile(), default=None, metavar="DIR",
              help="Use the samples in DIR (a folder with manifest.json) [default: the bundled ones].")
@click.option("--where", is_flag=True,
              help="Print the folder of the samples the demo would use (the bundled ones: mrrtool.samples_dir()) and exit.")
@click.option("-j", "--jobs", type=COUNT, default=None,
              help="Analyses run in parallel processes [default: the CPU count].")
@click.option("--json", "as_json", is_flag=True, help="Print the report's data (schema mrrtool.report/1) instead of the summary.")
@click.option("--markdown", "as_markdown", is_flag=True,
              help="Print the report as Markdown (figures listed by title) instead of the summary, e.g. for a CI log.")
def command(out_dir, simulate, seed, samples_dir, where, jobs, as_json, as_markdown):
    """Run every analysis — friction identification, controller replay, door estimation, path
    planning, the door-task comparison (multi-mode vs all-active), fault detection on each
    fault type — on the bundled sample logs and write one report (DIR/report.html, self-contained,
    and DIR/report.md). Offline, headless, under a minute. Exit code 0 when every analysis
    produced a result, else the worst failure's, after the report is written. Without the
    bundled samples (a build without package data) the demo says so and exits 3; --simulate
    makes fresh ones instead.

    \b
    Example:
      mrrtool demo -o demo-out && xdg-open demo-out/report.html
      mrrtool demo --simulate -o fresh    # simulate the logs first (seeded)
      mrrtool demo --where                # where the bundled samples are
    """
    from ..batch import default_jobs  # the analyses (numpy): not at --help
    from ..demo import build_report, demo_jobs
    from ..report import check_out_dir, write_report
    from .report import emit_report

    start = time.perf_counter()
    found = None if simulate else find_samples(samples_dir)
    if found is None and not simulate:
        raise BadInput(f"{Path(str(files('mrrtool'))) / 'samples'}: the bundled sample logs are not installed "
                       "(no manifest.json there); run `mrrtool demo --simulate` to simulate them")
    if where:
        click.echo(str(found or Path(out_dir) / "logs"))
        return 0
    check_out_dir(out_dir)
    jobs = jobs or default_jobs()
    if found is None:
        folder = Path(out_dir) / "logs"
        info(f"simulating the sample logs into {folder} (seed {seed})")
        manifest = make_samples(folder, seed=seed, workers=jobs)
        source = f"freshly simulated logs (seed {seed}) in {folder}"
    else:
        folder = found
        manifest = load_manifest(folder)
        source = f"the bundled sample logs in {folder}"
    jobs_list = demo_jobs(manifest, folder)
    info(f"running {len(jobs_list)} analyses on {source}")

    def done(job, sections):
        for s in sections:
            info(f"  {s.title}: {s.status}" + (f" ({s.seconds:.1f} s)" if s.seconds is not None else ""))

    report = build_report(jobs_list, "mrrtool demo report", workers=jobs, on_done=done,
                          intro=f"Every mrrtool analysis on {source}. Each section's figures come from "
                                "the same library and plot functions the single commands use.")
    paths = write_report(report, out_dir)
    info(f"wrote {paths['html']} and {paths['markdown']} in {time.perf_counter() - start:.1f} s")
    emit_report(report, as_json, as_markdown, footer=f"report: {paths['html']}")
    return report.exit_code
