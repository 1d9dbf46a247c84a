"""``mrrtool evaluate-detector --runs N``: the randomised fault-detection study (``experiments.detector_study``)."""

from __future__ import annotations

import sys

import click

from ..faults.estimator import ADAPTATIONS, EstimatorSettings
from ..output import dumps
from ..robot import load_robot
from ._base import Command
from ._common import emit_json, info, write_output
from ._types import COUNT, SEED, Finite, Int, OutputFile, RobotSpec, Threshold


@click.command("evaluate-detector", cls=Command, flags={"method": "methods", "value": "methods"})
@click.option("--runs", type=Int(1, 100_000), default=200, show_default=True, help="Number of randomised simulations.")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed of run 0 (run i uses seed + i).")
@click.option("--method", "methods", type=Threshold(), multiple=True, metavar="METHOD",
              help="Residual evaluation to compare (repeatable): bound, adaptive, sliding, cusum, fixed:VALUE "
                   "[default: bound, adaptive, sliding, cusum].")
@click.option("--adaptation", type=click.Choice(ADAPTATIONS), default="gradient", show_default=True)
@click.option("--drift", type=Finite(0, 1, max_open=True), default=0.3, show_default=True,
              help="Parameter drift: plant θ × U(1 ± DRIFT).")
@click.option("--robot", "robot_spec", type=RobotSpec(), default="mrr-2link", show_default=True, metavar="NAME|FILE")
@click.option("--jobs", type=COUNT, default=1, show_default=True, help="Worker processes.")
@click.option("--json", "as_json", is_flag=True, help="Machine output (schema mrrtool.detector-evaluation/1).")
@click.option("-o", "--out", type=OutputFile(), default=None, metavar="FILE",
              help="Also write the full JSON (with every run) here.")
def command(runs, seed, methods, adaptation, drift, robot_spec, jobs, as_json, out):
    """Detection rate, delays, false alarms per hour and smallest detectable faults per method.

    \b
    Example:
      mrrtool evaluate-detector --runs 300 --jobs 2 -o study.json
    """
    from ..experiments.detector_study import DEFAULT_METHODS, evaluate_detector

    robot = load_robot(robot_spec)
    tty = sys.stderr.isatty()

    def progress(done, total):
        if tty:
            click.echo(f"\rmrrtool: run {done}/{total}", err=True, nl=done == total)

    ev = evaluate_detector(runs, seed=seed, methods=tuple(methods) or DEFAULT_METHODS, robot=robot,
                           estimator=EstimatorSettings(adaptation=adaptation), drift=drift, jobs=jobs, progress=progress)
    doc = ev.to_dict()
    if out:
        write_output(out, dumps(doc) + "\n")
        info(f"wrote {out}")
    if as_json:
        doc = dict(doc)
        doc.pop("runs")
        emit_json(doc)
        return 0
    hours = next(iter(ev.summary.values()))["fault_free_hours"]
    click.echo(f"evaluate-detector: {runs} runs, {hours:.2f} h fault-free, adaptation {adaptation}, drift ±{drift:.0%}")
    click.echo(f"{'method':12s} {'FA/h':>7s} {'det%':>5s} " + " ".join(
        f"{f[:5] + ' med/p95 ms':>20s}" for f in ("free-swinging", "ramp", "saturated")) + f" {'min ramp':>9s} {'min step':>9s}")
    for lab, m in ev.summary.items():
        cells = []
        for f in ("free-swinging", "ramp", "saturated"):
            p = m["per_fault"][f]
            med = "-" if p["delay_median_ms"] is None else f"{p['delay_median_ms']:.0f}"
            p95 = "-" if p["delay_p95_ms"] is None else f"{p['delay_p95_ms']:.0f}"
            rate = "-" if p["detection_rate"] is None else f"{100 * p['detection_rate']:.0f}%"
            cells.append(f"{med + '/' + p95 + ' (' + rate + ')':>20s}")
        fa = m["false_alarms_per_hour"]
        dr = m["detection_rate"]
        mr = m["smallest_detectable_ramp_rate"]
        ms = m["smallest_detectable_step"]
        click.echo(f"{lab:12s} {fa if fa is None else round(fa, 1):>7} {('-' if dr is None else f'{100 * dr:.0f}'):>5s} "
                   + " ".join(cells) + f" {('-' if mr is None else f'{mr:.3g}'):>9s} {('-' if ms is None else f'{ms:.3g}'):>9s}")
    return 0
