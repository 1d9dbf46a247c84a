"""``mrrtool robot list|show NAME|FILE``."""

import click

from ..robot import BUILTIN, load_robot, robot_to_toml
from ._base import Group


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
    for name in BUILTIN:
        robot = load_robot(name)
        click.echo(f"{name:12s} {robot.n_joints} joints  {robot.description}")


@command.command("show", flags={"robot_spec": "spec"})
@click.argument("spec", metavar="NAME|FILE")
def show(spec):
    """Print a complete, commented robot TOML (a built-in or a file, validated)."""
    click.echo(robot_to_toml(load_robot(spec)), nl=False)
