"""``mrrtool simulate active-experiment``: the 3-DOF active-mode experiment (sec. 3.4.2, Figs. 3.4–3.7)."""

from __future__ import annotations

import click

from ...robot import load_robot
from ...sim.scenarios import ACTIVE_T_EX, active_experiment
from .._base import Command
from . import scenario_options, write_simulated


@click.command("active-experiment", cls=Command, flags={"robot": "robot_spec"})
@scenario_options("mrr-3dof", ACTIVE_T_EX)
@click.option("--friction", type=click.Choice(["static", "lugre"]), default="static", show_default=True,
              help="Plant friction: static Eq. (2.22) or LuGre Eq. (2.16).")
def command(robot_spec, noise, seed, duration, out, fmt, friction):
    """3-DOF MRR of Table 3.2, every joint active under the distributed controller
    (Eq. 3.11-3.35) at 1 kHz, tracking 0.5·Amp·(1 − cos(πnt/20)) with (Amp, n) = (30°, 4),
    (20°, 6), (15°, 8) for j1, j2, j3. The log holds the signals of Figs. 3.4-3.7 (reference and
    measured angle, tracking error, torque sensor, command) and the controller settings, so the
    controller replay reproduces the logged command and the report draws the four figures.

    \b
    Examples:
      mrrtool simulate active-experiment -o active.mcap
      mrrtool replay-controller active.mcap
      mrrtool report --active active.mcap -o report/
    """
    log = active_experiment(robot=load_robot(robot_spec), noise=noise, seed=seed, duration=duration,
                            friction=friction)
    return write_simulated(log, out, fmt)
