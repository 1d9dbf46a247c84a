"""The click classes every subcommand is built from.

``Command`` turns a library :class:`~mrrtool.errors.InvalidParameter` (which names a Python
parameter) into a usage error naming the command-line option; ``Group`` makes its
sub-commands such commands; ``DefaultGroup`` runs a default sub-verb when the first argument is
not one of its own (``detect-faults LOG`` = ``detect-faults run LOG``).
"""

from __future__ import annotations

import os
from pathlib import Path

import click

from ..errors import InvalidParameter, ModelMismatch, NotConverged
from ._types import InputFile, OutputFile


class Command(click.Command):
    """A click command that reports library parameter errors against its own options.

    ``flags`` maps a library parameter name to the click parameter name where the two differ
    (``{"window_s": "window"}``); otherwise the click parameter of the same name is used (the
    options made from a library table, ``_options.library_options``, carry the library's names).
    Before the command runs, every :class:`OutputFile` value is compared with every
    :class:`InputFile` value (the same file through symlinks, hard links, relative paths): no
    input is ever overwritten.
    """

    def __init__(self, *args, flags: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.flags = dict(flags or {})

    def invoke(self, ctx: click.Context):
        refuse_output_over_input(ctx, self.params)
        try:
            return super().invoke(ctx)
        except InvalidParameter as exc:
            raise self.usage_error(ctx, exc) from exc
        except ModelMismatch as exc:
            raise NotConverged(f"{exc.detail}; {self.flag_of(exc.override)} gives the numbers anyway "
                               "(marked as forced)") from None

    def flag_of(self, parameter: str) -> str:
        """The command-line spelling of library parameter ``parameter``."""
        name = self.flags.get(parameter, parameter)
        found = [p for p in self.params if p.name == name and isinstance(p, click.Option)]
        return found[0].opts[-1] if found else name

    def usage_error(self, ctx: click.Context, exc: InvalidParameter) -> click.UsageError:
        name = self.flags.get(exc.parameter, exc.parameter)
        for param in self.params:
            if param.name == name:
                return click.BadParameter(exc.problem, ctx=ctx, param=param)
        return click.UsageError(str(exc), ctx=ctx)


def _values(ctx: click.Context, param: click.Parameter) -> list[str]:
    value = ctx.params.get(param.name or "")
    values = value if isinstance(value, (tuple, list)) else [value]
    return [str(v) for v in values if v is not None]


def same_file(a: str, b: str) -> bool:
    """Whether paths ``a`` and ``b`` name one file (samefile when both exist, else resolved paths)."""
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def refuse_output_over_input(ctx: click.Context, params: list[click.Parameter]) -> None:
    """A usage error naming both options when an output path is one of the input files."""
    inputs = [(p, v) for p in params if isinstance(p.type, InputFile) for v in _values(ctx, p) if p.type.is_file(v)]
    for out in (p for p in params if isinstance(p.type, OutputFile)):
        for target in _values(ctx, out):
            if target == "-":
                continue
            for src, path in inputs:
                if same_file(target, path):
                    raise click.UsageError(
                        f"{_label(out, ctx)} {target} is the input file {_label(src, ctx)} {path}; "
                        "choose another output path", ctx=ctx)


def _label(param: click.Parameter, ctx: click.Context) -> str:
    return param.get_error_hint(ctx).strip("'").replace("'", "")


class Group(click.Group):
    """A click group whose sub-commands (``@group.command()``) are :class:`Command` s."""

    command_class = Command


Group.group_class = Group


class DefaultGroup(Group):
    """A group that runs ``default`` when the first argument is not one of its sub-verbs."""

    def __init__(self, *args, default: str = "run", **kwargs):
        super().__init__(*args, **kwargs)
        self.default = default

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if not args or (args[0] not in self.commands and args[0] not in ("-h", "--help")):
            args = [self.default, *args]
        return super().parse_args(ctx, args)
