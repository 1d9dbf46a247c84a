"""``mrrtool simulate friction-sweep``: constant-velocity runs for friction identification."""

from __future__ import annotations

import click

from ...robot import load_robot
from ...sim.scenarios import friction_sweep
from .._base import Command
from .._types import FiniteList
from . import scenario_options, write_simulated
from .fault_experiment import _joint_index


@click.command("friction-sweep", cls=Command)
@scenario_options("mrr-2link", None)
@click.option("--joint", "joints", multiple=True, metavar="J", help="Joint to sweep (repeatable) [default: all].")
@click.option("--speeds", type=FiniteList(None, 0, 1e3, min_open=True), default=None, metavar="V1,V2,...",
              help="Speeds, rad/s [default: 12 from 0.1/sqrt(Ftau) to the torque-limited maximum].")
@click.option("--loads", type=FiniteList(None, -1e4, 1e4), default=None, metavar="L1,L2,...",
              help="External link torques, N·m [default: 0, 0.2, 0.4, 0.53 x gear_ratio x torque_limit].")
@click.option("--friction", type=click.Choice(["static", "lugre"]), default="static", show_default=True,
              help="Plant friction: static Eq. (2.22) or LuGre Eq. (2.16).")
def command(robot_spec, noise, seed, duration, out, fmt, joints, speeds, loads, friction):
    """Constant-velocity runs in both directions over the Stribeck and viscous regions at several
    loads (Fig. 2.4 data). Truth: the plant's friction parameters; meta: the hold segments.
    The default length is about 110 s; --duration rescales every segment.

    \b
    Example:
      mrrtool simulate friction-sweep -o sweep.csv && mrrtool identify-friction sweep.csv
    """
    robot = load_robot(robot_spec)
    joints = [robot.joints[_joint_index(robot, j)].name for j in joints]
    log = friction_sweep(robot=robot, joints=joints or None, speeds=_list(speeds), loads=_list(loads),
                         noise=noise, seed=seed, friction=friction, duration=duration)
    return write_simulated(log, out, fmt)


def _list(values: tuple | None) -> list | None:
    return None if values is None else list(values)
