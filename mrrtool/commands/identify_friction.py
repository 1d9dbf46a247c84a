"""``mrrtool identify-friction LOG``: Eq. (2.22) friction parameters per joint."""

from __future__ import annotations

import click

from .. import analyses
from ..errors import BadInput, MissingSignal, NotConverged, UsageError
from ..friction.options import OPTIONS, SCHEMA
from ._base import Command
from ._common import (
    check_plot_path,
    emit_json,
    info,
    log_options,
    optional_robot,
    robot_option,
    warn,
    write_output,
    write_plot,
)
from ._options import library_options
from ._types import InputFile, OutputFile


@click.command("identify-friction", cls=Command)
@click.argument("log_path", type=InputFile(), metavar="LOG")
@robot_option()
@log_options
@library_options(OPTIONS)
@click.option("--json", "as_json", is_flag=True, help=f"Print the result as JSON (schema {SCHEMA}).")
@click.option("--strict", is_flag=True, help="Exit 4 when the data do not excite a parameter.")
@click.option("--write-robot", "robot_out", type=OutputFile(), metavar="FILE",
              help="Write the robot TOML with the identified friction (asymmetric: [joints.friction_negative] "
                   "too) and F_m per direction ('-' for stdout).")
@click.option("--plot", "plot_out", type=OutputFile(), callback=check_plot_path, metavar="FILE",
              help="Friction vs velocity figure (png, svg, pdf).")
def command(log_path, robot_spec, log_reader, as_json, strict, robot_out, plot_out, **options):
    """Identify B, Fc, Fs, Ftau, g1, g2 of Eq. (2.22) per joint from tau_cmd, tau_s and q/dq.

    Parameters the data cannot determine (no tau_s, no load variation, no slow runs) are held at
    the robot file's nominal values and named in a warning, with the data that would be needed.

    \b
    Examples:
      mrrtool simulate friction-sweep -o sweep.csv
      mrrtool identify-friction sweep.csv --json          # robot from the log (mrr-2link)
      mrrtool identify-friction sweep.csv --method filtered --write-robot mine.toml --plot fr.png
      mrrtool identify-friction joint.csv --topic dq=velocity --topic tau_cmd=friction --model auto
      mrrtool identify-friction motor.csv --topic dq=velocity --topic tau_cmd=torque --fit-inertia
    """
    from ..io.errors import NoSignal  # the readers: not at --help
    from ..robot import robot_for_log, robot_to_toml  # numpy: not at --help

    if robot_out == "-" and as_json:
        raise UsageError("--write-robot - and --json both want stdout; write the robot to a file")
    robot = optional_robot(robot_spec)
    try:
        log = log_reader(log_path, robot, digest=as_json)  # --json names the log by its sha256
    except NoSignal as err:
        raise BadInput(f"{err}; identify-friction needs tau_cmd and dq or q (tau_s for the load term): "
                       "map columns with --topic tau_cmd=NAME --topic dq=NAME [--topic tau_s=NAME]") from None
    if robot is None:
        robot = robot_for_log(log)
        where = "the log's robot" if log.meta.get("robot") == robot.name else "the default robot"
        info(f"no --robot given; using {where} {robot.name} for gear ratios, rotor inertias and "
             "nominal friction")
    robot = robot.for_joints(log.joint_names, log.meta.get("source", "log"))
    try:
        fit = analyses.get("identify-friction").run(log, robot, inputs=(log_path,), **options)
    except MissingSignal as err:
        mapping = " ".join(f"--topic {signal}=NAME" for signal in err.signals)
        raise MissingSignal(f"{err}; map them with {mapping}", signals=err.signals) from None
    for note in (*fit.notes, *(n for j in fit.joints for n in j.notes)):
        info(note)
    for message in fit.warnings:
        warn(message)
    write_plot(plot_out, "identify-friction", fit, (log_path,))
    if robot_out:
        new = _with_compensation(robot.with_friction(fit.friction_map(), fit.negative_map()), fit)
        write_output(robot_out, robot_to_toml(new), inputs=(log_path,))
        if robot_out != "-":
            info(f"wrote {robot_out}")
    if as_json:
        emit_json(fit.to_dict())
    elif robot_out != "-":  # with --write-robot -, stdout carries the TOML only
        click.echo(_table(fit))
    if strict and fit.warnings:
        raise NotConverged(f"{log_path}: --strict: {len(fit.warnings)} excitation warning(s); "
                           f"first: {fit.warnings[0]}")
    return 0


def _with_compensation(robot, fit):
    """The robot with F_m of the fit as passive_compensation (RobotModel has no setter)."""
    import dataclasses

    fm = fit.compensation_map()
    joints = tuple(dataclasses.replace(j, passive_compensation=fm[j.name]) if j.name in fm else j
                   for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def _table(fit) -> str:
    from ..friction.fit import base_name
    from ..friction.identification import UNITS

    lines = [f"friction fit ({fit.method}, model {fit.model}, robot {fit.robot})"]
    for j in fit.joints:
        lines.append("")
        lines.append(f"joint {j.name}: {j.model} model, {j.n_samples} samples, rms {j.rms:.3g} N m "
                     f"(equation residual {j.rms_equation:.3g} N m)")
        if j.selection:
            for m in ("thesis", "asymmetric"):
                if m in j.selection:
                    c = j.selection[m]
                    lines.append(f"  {m:10s} BIC {c['bic']:12.1f}  rms {c['rms']:.4g} N m  "
                                 f"({c['n_params']} parameters)" + ("  <- chosen" if m == j.model else ""))
        lines.append(f"  {'param':8s} {'estimate':>11s} {'95 % interval':>25s} {'nominal':>10s}  unit")
        for k in j.params:
            ci = j.ci95[k]
            ci_txt = "fixed (nominal)" if ci is None else _interval(ci)
            lines.append(f"  {k:8s} {j.value(k):11.4g} {ci_txt:>25s} {j.nominal_value(k):10.4g}  "
                         f"{UNITS[base_name(k)]}")
        if j.M_fitted:
            lines.append(f"  {'M':8s} {j.M:11.4g} {_interval(j.ci95['M']):>25s}  (fitted inertia, kg m^2)")
        red = j.reduction
        lines.append(f"  passive F_m [pos, neg] = [{j.F_m[0]:.4g}, {j.F_m[1]:.4g}] N m (motor side)")
        lines.append(f"  external torque to move (link side): without {j.passive_torque_without[0]:.3g} / "
                     f"{j.passive_torque_without[1]:.3g} N m, with {j.passive_torque_with[0]:.3g} / "
                     f"{j.passive_torque_with[1]:.3g} N m -> {100 * red[0]:.0f} % / {100 * red[1]:.0f} % less")
    return "\n".join(lines)


def _interval(ci) -> str:
    return f"[{ci[0]:.4g}, {ci[1]:.4g}]"
