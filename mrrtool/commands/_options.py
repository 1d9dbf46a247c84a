"""Click options made from the library's :class:`~mrrtool.options.Option` tables.

A command takes its analysis' options with ``@library_options(table)``: each option becomes a
click option with the same default, range, choices, unit and help, whose value reaches the
command under the library keyword. ``mrrtool batch`` parses ``--args`` with the same options.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import click

from ..errors import InvalidParameter
from ..options import Option
from ._types import Finite, FiniteList, InputFile, Int, NameValue, RobotSpec, TimeWindow


class _Text(click.ParamType):
    """A text option checked by the library (``Option.parse``), kept as text."""

    def __init__(self, opt: Option):
        self.opt = opt
        self.name = opt.metavar or "TEXT"

    def convert(self, value, param, ctx):
        try:
            return self.opt.check_value(value)
        except InvalidParameter as err:
            self.fail(err.problem, param, ctx)


def _type(opt: Option) -> Any:
    if opt.kind == "float":
        return Finite(**opt.bounds)
    if opt.kind == "int":
        return Int(_whole(opt.min), _whole(opt.max))
    if opt.kind == "choice":
        return click.Choice(opt.choices)
    if opt.kind == "floats":
        return FiniteList(opt.count, **opt.bounds)
    if opt.kind == "window":
        return TimeWindow()
    if opt.kind == "assignment":
        return NameValue(opt.min, opt.max)
    if opt.kind == "file":
        return InputFile()
    if opt.kind == "robot":
        return RobotSpec()
    return _Text(opt)


def _whole(bound: float | None) -> int | None:
    return None if bound is None else int(bound)


def _help(opt: Option) -> str:
    text = opt.help
    shown = opt.describe_default()
    if opt.default_text is not None:
        text += f" [default: {shown}]"
    return text


def click_option(opt: Option) -> Callable:
    """The click option of ``opt`` (its value arrives under ``opt.name``)."""
    flags = [opt.cli_flag]
    if opt.kind == "flag":
        return click.option(*flags, opt.name, is_flag=True, help=_help(opt))
    default: Any = opt.default
    if opt.kind == "floats" and default is not None:
        default = ",".join(f"{v:g}" for v in default)
    return click.option(*flags, opt.name, type=_type(opt), default=default, multiple=opt.multiple,
                        show_default=opt.default is not None and opt.default_text is None and opt.default != (),
                        metavar=opt.metavar, help=_help(opt))


def library_options(table: Sequence[Option]) -> Callable:
    """Decorator adding the click options of ``table``, in its order."""

    def decorate(func):
        for opt in reversed(table):
            func = click_option(opt)(func)
        return func

    return decorate


def values_of(table: Sequence[Option], params: dict[str, Any]) -> dict[str, Any]:
    """The library keywords of ``table`` from a command's click parameters."""
    return {opt.name: params[opt.name] for opt in table}
