"""The click classes every subcommand is built from.

``Command`` turns a library :class:`~mrrtool.errors.InvalidParameter` (which names a Python
parameter) into a usage error naming the command-line option; ``Group`` makes its
sub-commands such commands; ``DefaultGroup`` runs a default sub-verb when the first argument is
not one of its own (``detect-faults LOG`` = ``detect-faults run LOG``).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import click

from ..errors import EnvironmentFailure, InvalidParameter, ModelMismatch, NotConverged
from ._quiet import quiet_option
from ._types import InputFile, OutputFile


class Command(click.Command):
    """A click command that reports library parameter errors against its own options.

    ``flags`` maps a library parameter name to the click parameter name where the two differ
    (``{"window_s": "window"}``); otherwise the click parameter of the same name is used (the
    options made from a library table, ``_options.library_options``, carry the library's names).
    Before the command runs, every :class:`OutputFile` value is compared with every
    :class:`InputFile` value (the same file through symlinks, hard links, relative paths): no
    input is ever overwritten. An input that is a named pipe is read once into a temporary file
    (:func:`~mrrtool.io.detect.read_once`) which the command reads instead (not with
    ``--follow``, which reads the pipe as it comes). While it runs, standard output is
    :func:`~mrrtool.output.checked_stdout` (every byte written or an error, exit 74); running
    out of memory is exit 74 too, in one line.
    """

    def __init__(self, *args, flags: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.flags = dict(flags or {})
        if not any(p.name == "quiet" for p in self.params):
            self.params.append(quiet_option())

    def invoke(self, ctx: click.Context):
        from ..output import checked_stdout  # here, not at the top: --help loads no numpy

        refuse_output_over_input(ctx, self.params)
        try:
            with checked_stdout(), contextlib.ExitStack() as stack:
                read_pipes_once(ctx, self.params, stack)
                return super().invoke(ctx)
        except MemoryError as exc:
            raise EnvironmentFailure(f"{ctx.command_path}: out of memory ({exc or 'the system refused more'}); "
                                     "free memory, raise the limit (ulimit -v) or give a smaller input") from None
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
    except (OSError, RuntimeError):  # RuntimeError: a symlink loop (refused when read or written)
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


def read_pipes_once(ctx: click.Context, params: list[click.Parameter], stack: contextlib.ExitStack) -> None:
    """Replace each :class:`InputFile` value that is a named pipe by a copy of what it delivers."""
    if ctx.params.get("follow"):
        return
    from ..io.detect import read_once

    for param in (p for p in params if isinstance(p.type, InputFile) and p.name in ctx.params):
        value = ctx.params[param.name]
        if isinstance(value, (tuple, list)):
            ctx.params[param.name] = type(value)(stack.enter_context(read_once(v)) if isinstance(v, str) else v
                                                 for v in value)
        elif isinstance(value, str):
            ctx.params[param.name] = stack.enter_context(read_once(value))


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
