"""``mrrtool robot list|show NAME|FILE|from-urdf URDF``."""

import click

from ._base import Group
from ._common import info, write_output
from ._types import InputFile, OutputFile


@click.group("robot", cls=Group)
def command():
    """Built-in robots and robot files.

    \b
    Example:
      mrrtool robot show mobile-mrr > my-robot.toml   # edit, then --robot my-robot.toml
    """


@command.command("list")
def list_robots():
    """List the built-in robots."""
    from ..robot import BUILTIN, load_robot  # numpy: not at --help

    for name in BUILTIN:
        robot = load_robot(name)
        click.echo(f"{name:12s} {robot.n_joints} joints  {robot.description}")


@command.command("show", flags={"robot_spec": "spec"})
@click.argument("spec", metavar="NAME|FILE")
def show(spec):
    """Print a complete, commented robot TOML (a built-in or a file, validated)."""
    from ..robot import load_robot, robot_to_toml

    click.echo(robot_to_toml(load_robot(spec)), nl=False)


@command.command("from-urdf")
@click.argument("urdf", type=InputFile(), metavar="URDF")
@click.option("--arm-chain", nargs=2, metavar="BASE TIP", default=None,
              help="Links the arm's [chain] runs between (default: chosen from the tree when unambiguous); its "
                   "joints come first, and for the thesis's 5-joint door arm (ch. 4) they give [arm] link_lengths "
                   "and mount.")
@click.option("-o", "--out", type=OutputFile(), default="-", show_default=True, metavar="FILE",
              help="Robot TOML to write (- for stdout).")
def from_urdf(urdf, arm_chain, out):
    """Write a commented robot TOML from a URDF: joint names and limits from the URDF, the arm's
    whole serial chain ([chain]: origins, axes, limits, inertials), "FILL IN" placeholders for
    what a URDF does not carry (gear ratio, rotor inertia, motor torque limit, nominal friction).

    \b
    Example:
      mrrtool robot from-urdf arm.urdf --arm-chain base_link gripper_tip -o arm.toml
    """
    from ..urdf import urdf_to_robot_toml

    text = urdf_to_robot_toml(urdf, tuple(arm_chain) if arm_chain else None)
    write_output(out, text, inputs=(urdf,))
    if out != "-":
        info(f"wrote {out}; fill in the keys marked \"FILL IN\" before analyses that need them")
