"""``mrrtool plan-path DOOR_JSON``: the base path that opens the door (thesis sec. 4.5.3)."""

from __future__ import annotations

import json
import math
import sys

import click

from .. import analyses
from ..door.estimation import door_estimate_from_dict
from ..errors import BadInput, UsageError
from ..planning import OPTIONS
from ._base import Command
from ._common import check_plot_path, emit_json, info, robot_option, warn, write_plot
from ._options import library_options
from ._types import InputFile, OutputFile


def _read_door(path: str):
    try:
        text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    except OSError as err:
        raise BadInput(f"{path}: cannot read the door estimate: {err.strerror}") from None
    except UnicodeDecodeError:
        raise BadInput(f"{path}: not a text file; expected the JSON of `mrrtool estimate-door --json`") from None
    src = "stdin" if path == "-" else path
    if not text.strip():
        raise BadInput(f"{src}: empty; expected the JSON of `mrrtool estimate-door --json`")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise BadInput(f"{src}: not JSON ({err.msg} at line {err.lineno}); expected `estimate-door --json` output") from None
    return door_estimate_from_dict(doc, source=src)


@click.command("plan-path", cls=Command)
@click.argument("door_json", type=InputFile(), metavar="DOOR_JSON")
@robot_option(default="mobile-mrr")
@library_options(OPTIONS)
@click.option("-o", "--out", type=OutputFile(), metavar="FILE",
              help="Path samples: .csv (+ FILE.json sidecar), .json, .tum (evo), .mcap or .bag (nav_msgs/Path), "
                   "or - for CSV on stdout.")
@click.option("--format", "fmt", type=click.Choice(["csv", "json", "tum", "mcap", "bag"]), default=None,
              help="Format of -o when the extension does not tell.")
@click.option("--json", "as_json", is_flag=True, help="Print the mrrtool.path/1 summary on stdout.")
@click.option("--plot", type=OutputFile(), callback=check_plot_path, metavar="FILE",
              help="Figure: door, margin band, path, footprints, joint angles.")
def command(door_json, robot_spec, out, fmt, as_json, plot, **options):
    """Plan the base path that pulls the door open (safe margin, Hermite spline Eq. 4.10-4.14).

    DOOR_JSON is the output of `estimate-door --json` (a file, or - for stdin). The path is in
    the door frame (hinge at the origin, closed leaf on x, opening towards +y), checked at every
    sample (reach, joint limits, collision) and by Monte-Carlo with base tracking errors.

    \b
    Example:
      mrrtool estimate-door run.mcap --json | mrrtool plan-path - -o path.csv --plot path.png
      mrrtool plan-path door.json -o path.tum && evo_traj tum path.tum --plot
    """
    if out == "-" and as_json:
        raise UsageError("-o - and --json both write to stdout; choose one")
    if out == "-" and fmt in ("mcap", "bag"):
        raise UsageError(f"-o - writes CSV, JSON or TUM to stdout, not --format {fmt}; give a file name")
    if out and out != "-":
        from ..io.pathfile import path_format

        path_format(out, fmt)  # a bad extension is a usage error before any planning
    est = _read_door(door_json)
    bp = analyses.get("plan-path").run_on(est, robot_spec, inputs=(door_json,), **options)
    for w in bp.warnings:
        warn(w)
    for mc in bp.monte_carlo:
        if mc["success_rate"] < 1.0:
            warn(f"Monte-Carlo with {mc['tracking_error_m'] * 100:.0f} cm tracking error: "
                 f"{mc['success_rate'] * 100:.1f} % of {mc['runs']} runs stay within every constraint")
    if out:
        from ..io.pathfile import path_csv_text, path_json_text, path_tum_text, write_path

        if out == "-":
            texts = {"json": path_json_text, "tum": path_tum_text}
            sys.stdout.write(texts.get(fmt or "csv", path_csv_text)(bp))
        else:
            write_path(bp, out, fmt, inputs=(door_json,))
            info(f"wrote {out}: {bp.t.size} samples, {bp.duration:.2f} s")
    if as_json:
        emit_json(bp.to_dict())
    elif out != "-":
        click.echo(_human(bp))
    write_plot(plot, "plan-path", bp, (door_json,))
    return 0


def _human(bp) -> str:
    v = bp.validation
    lines = [
        f"base path to {math.degrees(bp.open_angle):.1f} deg (hinge {'right' if bp.side > 0 else 'left'}): "
        f"{bp.length:.3f} m in {bp.duration:.2f} s, {len(bp.knots)} knots, {v['cusps']} cusp(s)",
        f"  door angle {math.degrees(bp.door_angle[0]):.1f} -> {v['final_door_angle_deg']:.1f} deg; "
        f"hold theta2d {math.degrees(bp.theta2d):.2f} deg, theta3d {math.degrees(bp.theta3d):.2f} deg",
        f"  every sample valid: {'yes' if v['all_valid'] else 'NO'}; min q4 margin {v['min_q4_margin_deg']:.1f} deg, "
        f"min leaf clearance {v['min_clearance_m'] * 100:.1f} cm, max |q4| {v['max_abs_q4_deg']:.1f} deg",
        f"  base limits respected: {'yes' if v['within_base_limits'] else 'NO'} (max v {v['max_speed_mps']:.3f} m/s, "
        f"max omega {v['max_yaw_rate_radps']:.3f} rad/s, max wheel {v['max_wheel_speed_mps']:.3f} m/s)",
    ]
    for mc in bp.monte_carlo:
        q4 = mc["min_q4_margin_deg"]
        lines.append(
            f"  Monte-Carlo {mc['tracking_error_m'] * 100:.0f} cm: {mc['success_rate'] * 100:.1f} % of {mc['runs']} runs valid, "
            f"min q4 margin {'-' if q4 is None else f'{q4:.1f}'} deg, min clearance {mc['min_clearance_m'] * 100:.1f} cm"
        )
    return "\n".join(lines)
