"""``mrrtool identify-dynamics LOG --robot FILE``: base inertial parameters and joint friction of a URDF arm."""

from __future__ import annotations

import click

from .. import analyses
from ..dynamics.options import OPTIONS, SCHEMA
from ..errors import BadInput, MissingSignal, UsageError
from ._base import Command
from ._common import emit_json, info, log_options, optional_robot, robot_option, warn
from ._options import library_options
from ._types import InputFile


@click.command("identify-dynamics", cls=Command)
@click.argument("log_path", type=InputFile(), metavar="LOG")
@robot_option()
@log_options
@library_options(OPTIONS)
@click.option("--json", "as_json", is_flag=True, help=f"Print the result as JSON (schema {SCHEMA}).")
def command(log_path, robot_spec, log_reader, as_json, **options):
    """Identify the base inertial parameters and each joint's friction (Fc, B per direction) jointly
    by weighted least squares on the rigid-body joint-torque regressor of the robot file's chain,
    from q (dq) and the measured joint torque (tau_s, or tau_cmd x gear ratio). The last 30 % of
    the log (--holdout) validates the fit. Needs Pinocchio: pip install 'mrrtool[dynamics]'.

    \b
    Examples:
      mrrtool robot from-urdf panda.urdf -o panda.toml
      mrrtool simulate excitation --robot panda.toml -o excitation.csv
      mrrtool identify-dynamics excitation.csv --robot panda.toml --json
      mrrtool identify-dynamics run.bag --robot panda.toml --inertia urdf --friction sigmoid
    """
    from ..io.errors import NoSignal  # the readers: not at --help

    robot = optional_robot(robot_spec)
    if robot is None:
        raise UsageError("identify-dynamics needs --robot FILE, a robot file with the arm's kinematic chain "
                         "(mrrtool robot from-urdf URDF -o FILE makes one)")
    if robot.chain is None:
        raise BadInput(f"{robot_spec}: robot {robot.name} has no kinematic chain; identify-dynamics needs a robot "
                       "file made by mrrtool robot from-urdf (joint origins, axes and link inertias)")
    try:
        log = log_reader(log_path, robot, digest=as_json)  # --json names the log by its sha256
    except NoSignal as err:
        raise BadInput(f"{err}; identify-dynamics needs q and a measured torque: map columns with "
                       "--topic q=NAME --topic tau_s=NAME") from None
    try:
        fit = analyses.get("identify-dynamics").run(log, robot, inputs=(log_path,), **options)
    except MissingSignal as err:
        mapping = " ".join(f"--topic {signal}=NAME" for signal in err.signals)
        raise MissingSignal(f"{err}; map them with {mapping}", signals=err.signals) from None
    for note in fit.notes:
        info(note)
    for message in fit.warnings:
        warn(message)
    if as_json:
        emit_json(fit.to_dict())
    else:
        click.echo(_table(fit))
    return 0


def _table(fit) -> str:
    from ..dynamics.friction import UNITS

    lines = [f"dynamics fit (robot {fit.robot}, chain {fit.chain['base']} -> {fit.chain['tip']}, friction "
             f"{fit.friction_model}, inertia {fit.inertia}, torque {fit.torque_signal}, {fit.samples['fit']} samples, "
             f"condition number {fit.condition_number:.3g})"]
    validation = {v.name: v for v in fit.validation}
    for j in fit.joints:
        lines.append("")
        lines.append(f"joint {j.name}: {j.n_samples} samples, fit rms {j.rms_fit:.3g} N m")
        for key, value in j.values.items():
            ci = j.ci95.get(key)
            interval = "(grid)" if ci is None else f"[{ci[0]:.4g}, {ci[1]:.4g}]"
            lines.append(f"  {key:7s} {value:11.4g} {interval:>25s}  {UNITS[key]}")
        if j.name in validation:
            v = validation[j.name]
            lines.append(f"  validation: rms {v.rms:.3g} N m of {v.torque_rms:.3g} N m, {v.explained_percent:.2f} % explained")
    if fit.base_parameters is not None:
        c = fit.consistency
        lines.append("")
        lines.append(f"{len(fit.base_parameters['names'])} base inertial parameters; physically consistent within "
                     f"their 95 % intervals: {'yes' if c.consistent else 'no'} (worst {c.worst_sigma:.3g} half-widths)")
    return "\n".join(lines)
