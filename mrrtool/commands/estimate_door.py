"""``mrrtool estimate-door LOG``: door radius, knob height, hinge and base pose (thesis sec. 4.5.2)."""

from __future__ import annotations

import functools
import math

import click

from .. import analyses
from ..door.options import OPTIONS
from ._base import Command
from ._common import check_plot_path, emit_json, flag_hints, info, log_options, robot_option, warn, write_output, write_plot
from ._options import library_options
from ._types import InputFile, OutputFile


@click.command("estimate-door", cls=Command)
@click.argument("log_path", type=InputFile(), metavar="LOG")
@robot_option(default="mobile-mrr")
@log_options
@library_options(OPTIONS)
@click.option("--strict", is_flag=True, help="Exit 4 when the arc is too short for --max-radius-sigma.")
@click.option("--json", "as_json", is_flag=True, help="Print the mrrtool.door/1 JSON on stdout.")
@click.option("-o", "--out", type=OutputFile(), metavar="FILE", help="Also write the JSON to FILE.")
@click.option("--plot", type=OutputFile(), callback=check_plot_path, metavar="FILE",
              help="Figure of the arc, fitted circle, hinge and base (png/svg/pdf).")
def command(log_path, robot_spec, log_reader, strict, as_json, out, plot, **options):
    """Estimate the door (radius r, knob height h, hinge) and the base pose from a trial opening.

    The base stands still while J2 pulls the door open a few degrees; the knob's arc (forward
    kinematics Eq. 4.3-4.5 of the logged q1..q5) is fitted with a circle, Eq. (4.6)-(4.8).
    With a robot file from `robot from-urdf` (its [chain]: Panda, UR5, any serial arm) the arc
    is the chain's forward kinematics of its joints, reported in the chain's base frame.
    The hinge comes out in the base frame without knowing the base heading; theta2d, theta3d
    follow from Eq. (4.9). With --ee-frame or --ee-topic the grasp pose comes from the log
    (any arm); the robot file then only gives {O} and theta2d for planning. The grasp's yaw
    turns with the door when the grasp is rigid: the default fit uses it (docs/design.md,
    "Door estimation from recorded poses").

    \b
    Examples:
      mrrtool estimate-door run.mcap --json | mrrtool plan-path - -o path.csv
      mrrtool estimate-door panda.bag --ee-frame panda_hand --base-frame panda_link0
    """
    with flag_hints():
        # the JSON names the log by its sha256: taken beside the read when the JSON is written
        read = functools.partial(log_reader, digest=bool(as_json or out))
        est = analyses.get("estimate-door").run_on(log_path, robot_spec, read=read,
                                                   topics=log_reader.keywords.get("topics"), **options)
    for w in est.warnings:
        warn(f"{log_path}: {w}")
    data = est.to_dict() if (as_json or out) else {}  # names the log by its sha256: only when written
    if out:
        from ..output import dumps  # numpy: not at --help

        write_output(out, dumps(data) + "\n", inputs=(log_path,))
        info(f"wrote {out}")
    if as_json:
        emit_json(data)
    else:
        click.echo(_human(est))
    write_plot(plot, "estimate-door", est, (log_path,))
    if strict and est.arc_too_short:
        return 4
    return 0


def _human(est) -> str:
    from ..door.estimation import PoseDoorEstimate

    ci = est.ci95

    def row(name, value, key=None, scale=1.0, unit="m"):
        iv = ci.get(key) if key else None
        txt = f"  {name:<26}{value * scale:>10.4f} {unit}"
        if iv:
            txt += f"   95% [{iv[0] * scale:.4f}, {iv[1] * scale:.4f}]"
        return txt

    x1, y1 = est.base_in_door_frame
    bx, by, byaw = est.base_pose
    fit = "pose-aided (position + yaw)" if est.fit == "pose-aided" else f"position-only ({est.method})"
    lines = [
        f"door estimate ({fit}, {est.n_samples} samples, window {est.window[0]:.3f}:{est.window[1]:.3f} s, "
        f"arc {est.arc_deg:.2f} deg)",
        f"  {'grasp pose from':<26}{est.pose_source}",
        row("radius r", est.radius, "radius_m"),
        row("knob height h (in base frame)" if isinstance(est, PoseDoorEstimate) else "knob height h (above {O})",
            est.knob_height, "knob_height_m"),
        row("hinge in base x", est.hinge_in_base[0], "hinge_in_base_x_m"),
        row("hinge in base y", est.hinge_in_base[1], "hinge_in_base_y_m"),
        f"  {'(x1, y1) in {G}':<26}{x1:>10.4f} {y1:.4f} m",
        f"  {'base pose in {G}':<26}{bx:>10.4f} {by:.4f} m, yaw {math.degrees(byaw):.2f} deg",
        f"  {'hinge side / opening':<26}{est.hinge_side:>10} / {est.opening_sense}",
        f"  {'door angle at end':<26}{math.degrees(est.door_angle_end):>10.2f} deg",
        *([row("theta2d", est.theta2d, "theta2d_rad", scale=180 / math.pi, unit="deg"),
           f"  {'theta3d':<26}{math.degrees(est.theta3d):>10.4f} deg"] if math.isfinite(est.theta2d)
          else [f"  {'theta2d, theta3d':<26}{'undefined':>10} (see the warning)"]),
        f"  {'rms residual':<26}{est.rms * 1000:>10.3f} mm",
    ]
    if est.yaw_noise is not None:
        lines.append(f"  {'orientation noise':<26}{est.yaw_noise * 1000:>10.3f} mrad")
    if est.grasp_check is not None:
        g = est.grasp_check
        lines.append(f"  {'rigid-grasp check':<26}{g.ratio:>10.4f} (arc / yaw increments, {g.z:+.1f} sigma from 1: "
                     f"{'rigid' if g.rigid else 'not rigid'})")
    return "\n".join(lines)
