"""``mrrtool simulate passive-test``: Table 3.1, torque to turn a passive joint."""

from __future__ import annotations

import click

from ...robot import load_robot
from ...sim.scenarios import passive_test
from .._base import Command
from .._common import warn
from .._types import Finite
from . import scenario_options, write_simulated
from .fault_experiment import _joint_index


@click.command("passive-test", cls=Command)
@scenario_options("mobile-mrr", None)
@click.option("--joint", default="j1", show_default=True, metavar="J", help="The passive joint.")
@click.option("--friction", type=click.Choice(["static", "lugre"]), default="static", show_default=True,
              help="Plant friction: static Eq. (2.22) or LuGre Eq. (2.16).")
@click.option("--hand-speed", type=Finite(0, 10, min_open=True), default=0.04, show_default=True,
              help="Speed of the pushing hand's target, rad/s (torque rises at 200 N·m/rad x this).")
def command(robot_spec, noise, seed, duration, out, fmt, joint, friction, hand_speed):
    """A compliant hand turns a passive joint (Eq. 3.7) in both directions, without and with the
    friction compensation F_m; the other joints hold. Analyse with
    `mrrtool replay-controller passive LOG`.

    \b
    Example:
      mrrtool simulate passive-test -o passive.csv && mrrtool replay-controller passive passive.csv
    """
    robot = load_robot(robot_spec)
    joint = robot.joints[_joint_index(robot, joint)].name
    log = passive_test(robot=robot, joint=joint, noise=noise, seed=seed, duration=duration, friction=friction,
                       hand_speed=hand_speed)
    for note in log.meta.get("notes", []):
        warn(note)
    return write_simulated(log, out, fmt)
