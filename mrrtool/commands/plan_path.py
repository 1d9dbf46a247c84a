"""``mrrtool plan-path DOOR_JSON``: the base path that opens the door (thesis sec. 4.5.3)."""

from __future__ import annotations

import json
import math
import sys

import click

from .. import analyses
from ..errors import BadInput, UsageError
from ..planning.settings import OPTIONS
from ._base import Command
from ._common import check_plot_path, emit_json, info, robot_option, warn, write_plot
from ._options import library_options
from ._types import COMPRESSION, Finite, InputFile, OutputFile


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
    from ..door.estimation import door_estimate_from_dict  # numpy: not at --help

    return door_estimate_from_dict(doc, source=src), doc


def _in_odom(bp, est, doc: dict, start_time: float | None):
    """The path in the odometry frame of the estimate's log, and its first stamp (ns).

    The path starts at the estimate's base pose in the door frame {G}; the log's base pose
    (``/odom``) at the end of the estimation window is the same pose in the odometry frame, which
    fixes the transform {G} → odom: yaw offset φ = ψ_odom − ψ_G, translation p_odom − R(φ) p_G.
    The stamps start at that time (the log's clock) unless ``start_time`` (s) is given.
    """
    import dataclasses

    import numpy as np

    from ..io import read_log

    logs = [str(i["path"]) for i in doc.get("inputs", []) if isinstance(i, dict) and i.get("path")]
    if not logs:
        raise BadInput(f"{doc.get('source', 'the door estimate')}: names no input log; --frame odom needs the "
                       "log it was estimated from (its base odometry)")
    log = read_log(logs[0])
    if log.base is None:
        raise BadInput(f"{logs[0]}: no base pose (odometry, /odom) to place the path in the odometry frame; "
                       "use --frame door")
    t_end = est.window[1]
    odom = np.array([np.interp(t_end, log.t, log.base[:, k]) for k in range(3)])
    phi = odom[2] - est.base_pose[2]
    c, s = math.cos(phi), math.sin(phi)
    tx = odom[0] - (c * est.base_pose[0] - s * est.base_pose[1])
    ty = odom[1] - (s * est.base_pose[0] + c * est.base_pose[1])
    moved = dataclasses.replace(bp, x=tx + c * bp.x - s * bp.y, y=ty + s * bp.x + c * bp.y, yaw=bp.yaw + phi)
    t0_ns = int(round(start_time * 1e9)) if start_time is not None else log.t0_ns + int(round(t_end * 1e9))
    return moved, t0_ns


@click.command("plan-path", cls=Command)
@click.argument("door_json", type=InputFile(), metavar="DOOR_JSON")
@robot_option(default="mobile-mrr")
@library_options(OPTIONS)
@click.option("-o", "--out", type=OutputFile(), metavar="FILE",
              help="Path samples: .csv (+ FILE.json sidecar), .json, .tum (evo), .mcap or .bag (nav_msgs/Path), "
                   "or - for CSV on stdout.")
@click.option("--format", "fmt", type=click.Choice(["csv", "json", "tum", "mcap", "bag"]), default=None,
              help="Format of -o when the extension does not tell.")
@click.option("--frame", type=click.Choice(["door", "odom"]), default="door", show_default=True,
              help="Frame of a .tum output: the door frame, or the odometry frame of the estimate's log (stamps on "
                   "its clock from the end of the estimation window), to compare with recorded odometry (evo_ape).")
@click.option("--start-time", type=Finite(), default=None, metavar="S",
              help="The first stamp of a .tum, .mcap or .bag output, s (Unix time or the log's clock) [default: 0; "
                   "with --frame odom the end of the estimation window].")
@click.option("--compression", type=COMPRESSION, default=None,
              help="Chunk compression of an .mcap output [default: zstd].")
@click.option("--json", "as_json", is_flag=True, help="Print the mrrtool.path/1 summary on stdout.")
@click.option("--plot", type=OutputFile(), callback=check_plot_path, metavar="FILE",
              help="Figure: door, margin band, path, footprints, joint angles.")
def command(door_json, robot_spec, out, fmt, frame, start_time, compression, as_json, plot, **options):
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
    if frame == "odom" and not out:
        raise UsageError("--frame odom places the -o samples: give -o PATH.tum")
    if out == "-" and fmt in ("mcap", "bag"):
        raise UsageError(f"-o - writes CSV, JSON or TUM to stdout, not --format {fmt}; give a file name")
    if out and out != "-":
        from ..io.pathfile import path_format

        kind = path_format(out, fmt)  # a bad extension is a usage error before any planning
        if frame == "odom" and kind != "tum":
            raise UsageError(f"--frame odom writes a TUM trajectory (.tum, for evo), not {kind}")
        if start_time is not None and kind in ("csv", "json"):
            raise UsageError(f"--start-time stamps a .tum, .mcap or .bag output; a {kind} path has times from 0")
        if compression not in (None, "none") and kind != "mcap":
            raise UsageError(f"--compression {compression}: only an .mcap path has chunk compression, not {kind}")
        if compression is not None and kind == "mcap":
            from ..io.writers import check_compression

            check_compression("ros2-mcap", compression)
    est, doc = _read_door(door_json)
    bp = analyses.get("plan-path").run_on(est, robot_spec, inputs=(door_json,), **options)
    for w in bp.warnings:
        warn(w)
    for mc in bp.monte_carlo:
        if mc["success_rate"] < 1.0:
            warn(f"Monte-Carlo with {mc['tracking_error_m'] * 100:.0f} cm tracking error: "
                 f"{mc['success_rate'] * 100:.1f} % of {mc['runs']} runs stay within every constraint")
    if out:
        from ..io.pathfile import path_csv_text, path_json_text, path_tum_text, write_path

        samples, t0_ns = bp, 0 if start_time is None else int(round(start_time * 1e9))
        if frame == "odom":
            samples, t0_ns = _in_odom(bp, est, doc, start_time)
        if out == "-":
            texts = {"json": path_json_text, "tum": lambda b: path_tum_text(b, t0_ns)}
            sys.stdout.write(texts.get(fmt or "csv", path_csv_text)(samples))
        else:
            write_path(samples, out, fmt, inputs=(door_json,), t0_ns=t0_ns, compression=compression)
            info(f"wrote {out}: {bp.t.size} samples, {bp.duration:.2f} s" + (", odometry frame" if frame == "odom" else ""))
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
