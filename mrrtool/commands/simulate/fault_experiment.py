"""``mrrtool simulate fault-experiment``: the thesis's fault-detection run (sec. 5.4)."""

from __future__ import annotations

import click

from ...errors import UsageError
from ...robot import load_robot
from ...sim.plant import RAMP_ORIGINS
from ...sim.scenarios import FAULT_KINDS, fault_experiment
from ...validate import DAY_S
from .._base import Command
from .._types import Finite
from . import scenario_options, write_simulated


@click.command("fault-experiment", cls=Command)
@scenario_options("mrr-2link", 30.0)
@click.option("--fault", type=click.Choice(("none",) + FAULT_KINDS), default="none", show_default=True,
              help="Actuator fault injected at --fault-time (Eq. 5.1, 5.4).")
@click.option("--fault-joint", default="j1", show_default=True, metavar="J", help="Faulty joint (name or 1-based number).")
@click.option("--fault-time", type=Finite(0, DAY_S), default=29.0, show_default=True, help="Fault time T_f, s.")
@click.option("--ramp-rate", type=Finite(-1e3, 1e3), default=1.0, show_default=True,
              help="Ramp fault: tau_act = tau_cmd - rate*(t - T_f), N·m/s (docs/design.md, Interpretations of the thesis).")
@click.option("--ramp-origin", type=click.Choice(RAMP_ORIGINS), default="fault", show_default=True,
              help="Ramp fault: 'fault' counts t from T_f; 'start' reads Eq. (5.4) literally, "
                   "tau_act = tau_cmd - rate*t from the start of the run (a rate*T_f step at T_f).")
@click.option("--torque-max", type=Finite(0, 1e4), default=None,
              help="Saturated fault level, N·m motor side [default: the joint's torque_limit].")
@click.option("--friction", type=click.Choice(["static", "lugre"]), default="static", show_default=True,
              help="Plant friction: static Eq. (2.22) or LuGre Eq. (2.16).")
@click.option("--no-pulses", is_flag=True, help="Leave out the hand torque pulses on link 1.")
def command(robot_spec, noise, seed, duration, out, fmt, fault, fault_joint, fault_time, ramp_rate,
            ramp_origin, torque_max, friction, no_pulses):
    """2-link MRR tracking 0.5·10°·(1 − cos(12πt/30)) at 1 kHz with the distributed controller,
    hand torques ±3 N·m on link 1 at 8 s and 14 s, optional fault. Truth (fault type/joint/time,
    true friction, delivered torque) is stored in the log.

    \b
    Examples:
      mrrtool simulate fault-experiment -o nominal.csv
      mrrtool simulate fault-experiment --fault ramp --fault-joint j2 --ramp-rate 0.05 -o ramp.mcap
    """
    robot = load_robot(robot_spec)
    joint = robot.joints[_joint_index(robot, fault_joint)].name
    log = fault_experiment(robot=robot, fault=None if fault == "none" else fault, fault_joint=joint,
                           fault_time=fault_time, ramp_rate=ramp_rate, ramp_origin=ramp_origin, torque_max=torque_max,
                           noise=noise, seed=seed, duration=duration, friction=friction, pulses=not no_pulses)
    return write_simulated(log, out, fmt)


def _joint_index(robot, spec: str) -> int:
    if spec in robot.joint_names:
        return robot.joint_names.index(spec)
    if spec.isdigit() and 1 <= int(spec) <= robot.n_joints:
        return int(spec) - 1
    raise UsageError(f"--joint/--fault-joint {spec}: robot {robot.name} has joints {', '.join(robot.joint_names)}")
