"""``--quiet`` on every command: no progress display and no informational ``mrrtool: ...`` lines
on stderr; warnings, errors and the results stay."""

from __future__ import annotations

import click

_KEY = "mrrtool.quiet"


def _remember(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if value:
        ctx.find_root().meta[_KEY] = True


def quiet_option() -> click.Option:
    """The ``--quiet`` option ``_base.Command`` gives every command (not passed to the function)."""
    return click.Option(["--quiet"], is_flag=True, expose_value=False, is_eager=True, callback=_remember,
                        help="No progress and no informational messages on stderr (warnings and errors stay).")


def quiet() -> bool:
    """Whether the running command was given ``--quiet``."""
    ctx = click.get_current_context(silent=True)
    return bool(ctx is not None and ctx.find_root().meta.get(_KEY))
