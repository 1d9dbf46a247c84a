"""``mrrtool evaluate-detector --runs N``: the randomised fault-detection study (``experiments.detector_study``)."""

from __future__ import annotations

import contextlib

import click

from ..experiments.detector_study_options import OPTIONS
from ..progress import progress_bar
from ._base import Command
from ._common import emit_json, info, write_output
from ._options import library_options
from ._quiet import quiet
from ._types import OutputFile, RobotSpec


@click.command("evaluate-detector", cls=Command)
@library_options(OPTIONS)
@click.option("--robot", "robot_spec", type=RobotSpec(), default="mrr-2link", show_default=True, metavar="NAME|FILE")
@click.option("--json", "as_json", is_flag=True, help="Machine output (schema mrrtool.detector-evaluation/1).")
@click.option("-o", "--out", type=OutputFile(), default=None, metavar="FILE",
              help="Also write the full JSON (with every run) here.")
def command(robot_spec, as_json, out, **options):
    """Detection rate, delays, false alarms per hour and smallest detectable faults per method.

    \b
    Example:
      mrrtool evaluate-detector --runs 300 --jobs 2 -o study.json
      mrrtool evaluate-detector --runs 80 --method glr --method sliding --estimator distributed --estimator momentum

    A second table gives, per fault type, the delay against the size of the fault's effect at T_f
    (|τ_cmd| for free-swinging, ϑ for ramps, |τ_act − τ_cmd| for saturation): the runs in three
    groups of equal count, smallest effects first.
    """
    from ..experiments.detector_study import run_detector_study  # numpy, the kernels: not at --help
    from ..output import dumps
    from ..robot import load_robot

    robot = load_robot(robot_spec)
    with progress_bar("evaluate-detector runs", quiet=quiet()) or contextlib.nullcontext() as bar:
        ev = run_detector_study(robot, progress=bar, **options)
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
    click.echo(f"evaluate-detector: {options['runs']} runs, {hours:.2f} h fault-free, adaptation "
               f"{options['adaptation']}, drift ±{options['drift']:.0%}")
    click.echo(_summary_table(ev.summary))
    click.echo("")
    click.echo(_effect_table(ev.summary))
    return 0


FAULT_NAMES = ("free-swinging", "ramp", "saturated")


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _summary_table(summary: dict) -> str:
    """Per method: false alarms, detection, delays (median/p95, detected %) and isolation per fault type."""
    width = max(12, *(len(lab) for lab in summary))
    lines = [f"{'method':{width}s} {'FA/h':>7s} {'det%':>5s} " + " ".join(
        f"{f[:5] + ' med/p95 ms (det)':>26s}" for f in FAULT_NAMES) + " " + " ".join(
        f"{'iso ' + f[:5]:>10s}" for f in FAULT_NAMES) + f" {'min ramp':>9s} {'min step':>9s}"]
    for lab, m in summary.items():
        cells = []
        for f in FAULT_NAMES:
            p = m["per_fault"][f]
            med = "-" if p["delay_median_ms"] is None else f"{p['delay_median_ms']:.0f}"
            p95 = "-" if p["delay_p95_ms"] is None else f"{p['delay_p95_ms']:.0f}"
            cells.append(f"{med + '/' + p95 + ' (' + _pct(p['detection_rate']) + ')':>26s}")
        iso = " ".join(f"{_pct(m['per_fault'][f]['isolation_accuracy']):>10s}" for f in FAULT_NAMES)
        fa = m["false_alarms_per_hour"]
        dr = m["detection_rate"]
        mr = m["smallest_detectable_ramp_rate"]
        ms = m["smallest_detectable_step"]
        lines.append(f"{lab:{width}s} {fa if fa is None else round(fa, 1):>7} {('-' if dr is None else f'{100 * dr:.0f}'):>5s} "
                     + " ".join(cells) + " " + iso
                     + f" {('-' if mr is None else f'{mr:.3g}'):>9s} {('-' if ms is None else f'{ms:.3g}'):>9s}")
    return "\n".join(lines)


def _effect_table(summary: dict) -> str:
    """Delay median (detected %) per group of effect size at T_f, per method and fault type."""
    lines = ["delay median ms (detected) by the size of the fault's effect at T_f "
             "(free-swinging |τ_cmd| N·m, ramp ϑ N·m/s, saturated |τ_act − τ_cmd| N·m):"]
    for lab, m in summary.items():
        for f in FAULT_NAMES:
            cells = [f"{r['effect_min']:.3g}–{r['effect_max']:.3g}: "
                     f"{'-' if r['delay_median_ms'] is None else format(r['delay_median_ms'], '.0f')} "
                     f"({_pct(r['detection_rate'])})" for r in m["delay_by_effect"][f]]
            lines.append(f"  {lab:16s} {f:14s} " + "   ".join(cells))
    return "\n".join(lines)
