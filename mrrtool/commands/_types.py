"""Click parameter types: numbers checked for finiteness and range once (``mrrtool.validate``),
and the input/output file roles the output guard of ``_base.Command`` compares."""

from __future__ import annotations

import click

from ..errors import InvalidParameter
from ..validate import SEED_MAX, check_finite, check_int


class Finite(click.FloatRange):
    """A finite float within the bounds (``nan``, ``inf`` and out-of-range values are usage errors)."""

    def convert(self, value, param, ctx):
        try:
            return check_finite("value", click.FLOAT.convert(value, param, ctx),
                                min=self.min, max=self.max, min_open=self.min_open, max_open=self.max_open)
        except InvalidParameter as err:
            self.fail(err.problem, param, ctx)


class Int(click.IntRange):
    """An integer within the bounds."""

    def convert(self, value, param, ctx):
        try:
            return check_int("value", click.INT.convert(value, param, ctx),
                             min=self.min, max=self.max)
        except InvalidParameter as err:
            self.fail(err.problem, param, ctx)


SEED = Int(0, SEED_MAX)
#: ``--compression`` of a command writing ROS logs (default: the format's, zstd chunks in MCAP)
COMPRESSION = click.Choice(["none", "lz4", "bz2", "zstd"])
COUNT = Int(min=1)


class FiniteList(click.ParamType):
    """Comma-separated finite numbers within the bounds, ``count`` of them when given -> tuple."""

    name = "numbers"

    def __init__(self, count: int | None = None, min: float | None = None, max: float | None = None, *,
                 min_open: bool = False, max_open: bool = False):
        self.count = count
        self.bounds = {"min": min, "max": max, "min_open": min_open, "max_open": max_open}

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        cells = [c for c in str(value).split(",") if c.strip()]
        what = f"{self.count} comma-separated numbers" if self.count else "comma-separated numbers"
        if self.count is not None and len(cells) != self.count:
            self.fail(f"{value!r}: expected {what}, got {len(cells)}", param, ctx)
        try:
            return tuple(check_finite("value", c, **self.bounds) for c in cells)  # type: ignore[arg-type]
        except InvalidParameter as err:
            self.fail(f"{value!r}: expected {what}; {err.problem}", param, ctx)


class TimeWindow(click.ParamType):
    """``T0:T1`` in seconds, either side may be empty -> (t0 or None, t1 or None), t0 < t1."""

    name = "T0:T1"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(":")
        if len(parts) != 2:
            self.fail(f"{value!r}: expected T0:T1 in seconds, e.g. 2.0:5.5 or :5.5", param, ctx)
        try:
            lo, hi = (check_finite("value", p) if p.strip() else None for p in parts)
        except InvalidParameter as err:
            self.fail(f"{value!r}: T0 and T1 must be finite numbers (seconds); {err.problem}", param, ctx)
        if lo is not None and hi is not None and not lo < hi:
            self.fail(f"{value!r}: T0 must be below T1", param, ctx)
        return lo, hi


class NameValue(click.ParamType):
    """``NAME=VALUE`` with a finite number within the bounds -> (name, value)."""

    name = "NAME=VALUE"

    def __init__(self, min: float | None = None, max: float | None = None):
        self.min, self.max = min, max

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        key, sep, number = str(value).partition("=")
        if not sep or not key.strip():
            self.fail(f"{value!r}: expected NAME=VALUE, e.g. lambda=30", param, ctx)
        try:
            return key.strip(), check_finite(key.strip(), number, min=self.min, max=self.max)
        except InvalidParameter as err:
            self.fail(f"{value!r}: {err.problem}", param, ctx)


class Threshold(click.ParamType):
    """A residual evaluation ``bound|adaptive|sliding|cusum|glr|fixed:VALUE`` (checked, kept as text)."""

    name = "METHOD"

    def convert(self, value, param, ctx):
        from ..faults.thresholds import parse_threshold

        try:
            parse_threshold(value)
        except InvalidParameter as err:
            self.fail(err.problem, param, ctx)
        return value


class InputFile(click.ParamType):
    """A path the command reads (``-`` is stdin); the output guard keeps every output off it."""

    name = "file"

    def is_file(self, value: str) -> bool:
        return value != "-"


class RobotSpec(InputFile):
    """``--robot NAME|FILE``: an input file only when it is not a built-in robot name."""

    name = "NAME|FILE"

    def is_file(self, value: str) -> bool:
        from ..robot import BUILTIN  # here: the robot model loads numpy, --help must not

        return value not in BUILTIN


class OutputFile(click.ParamType):
    """A path the command writes (``-`` is stdout); refused when it is one of the inputs."""

    name = "file"
