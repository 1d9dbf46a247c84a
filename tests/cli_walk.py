"""The click tree of ``mrrtool``: every leaf command, through the lazily discovered groups."""

from __future__ import annotations

from collections.abc import Iterator

import click

from mrrtool.cli import cli


def commands(group: click.Group = cli, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], click.Command]]:
    """(path, command) of every leaf command, e.g. (("detect-faults", "run"), <Command run>)."""
    ctx = click.Context(group)
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        assert cmd is not None
        if isinstance(cmd, click.Group):
            yield from commands(cmd, (*path, name))
        else:
            yield (*path, name), cmd
