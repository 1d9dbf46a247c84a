"""``mrrtool profile list|show NAME|FILE``."""

from pathlib import Path

import click

from ._base import Group


@click.group("profile", cls=Group)
def command():
    """Robot-stack profiles: where a stack publishes each signal, and its torque sides.

    \b
    Example:
      mrrtool profile show franka > my-stack.toml   # edit, then --profile my-stack.toml
      mrrtool identify-friction panda.bag --profile franka --robot panda.toml
    """


@command.command("list")
def list_profiles():
    """List the built-in profiles."""
    from ..profiles import BUILTIN_PROFILES, load_profile  # numpy: not at --help

    for name in BUILTIN_PROFILES:
        click.echo(f"{name:13s} {load_profile(name).description}")


@command.command("show", flags={"profile": "spec"})
@click.argument("spec", metavar="NAME|FILE")
def show(spec):
    """Print a profile's TOML (a built-in, or a file once it is validated)."""
    from ..profiles import BUILTIN_PROFILES, builtin_text, load_profile

    load_profile(spec)
    click.echo(builtin_text(spec) if spec in BUILTIN_PROFILES else Path(spec).read_text(encoding="utf-8"), nl=False)
