"""An analysis' options, declared once: keyword, default, accepted values, unit and help.

Each analysis lists its options as :class:`Option` objects (a table in its library module, or
the ``metadata`` of a settings dataclass's fields, read by :func:`field_options`). The library
checks a keyword value with :meth:`Option.check` (the Python API and ``mrrtool batch`` go
through :func:`check_options`); the command line builds its click options from the same objects
(``mrrtool.commands._options``), so a default, a range or a unit cannot differ between the two.
This module imports no numerics and no click (docs/design.md, "Adding an analysis").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from .errors import InvalidParameter
from .validate import check_finite, check_int, range_text

Kind = Literal["float", "int", "choice", "flag", "text", "file", "robot", "floats", "window", "assignment"]


@dataclass(frozen=True)
class Option:
    """One keyword option of an analysis.

    Attributes
    ----------
    name : str
        The library keyword (``"max_radius_sigma"``); the command line spells it
        ``--max-radius-sigma`` unless ``flag`` says otherwise.
    default : Any
        The value when the option is not given; ``None`` for "not given" (then ``default_text``
        says what the analysis does instead).
    help : str
        One or two sentences for ``--help`` and the documentation.
    kind : str
        ``"float"`` (finite, within ``min``/``max``), ``"int"``, ``"choice"`` (one of
        ``choices``), ``"flag"`` (True/False), ``"text"`` (a string, checked by ``parse`` when
        given), ``"floats"`` (``count`` finite numbers: a sequence, or comma-separated text),
        ``"window"`` (``(t0, t1)`` seconds, either side None; text ``"T0:T1"``) or
        ``"assignment"`` (``(name, number)``; text ``"NAME=VALUE"``).
    min, max : float or None
        Bounds of a number (each element of ``floats``, the number of an ``assignment``);
        inclusive unless ``min_open`` / ``max_open``.
    min_open, max_open : bool
        Whether the bounds are excluded.
    choices : tuple of str
        The accepted values of a ``choice``.
    count : int or None
        How many numbers a ``floats`` value has (None: any number of them).
    multiple : bool
        The option is repeatable: its value is a tuple of such values (an ``assignment`` may
        also be given as a mapping).
    unit : str
        The unit of a number (``"s"``, ``"m"``, ``"N·m"``), shown in the help.
    metavar : str or None
        The value's placeholder in the command line's help.
    flag : str or None
        The command-line name without ``--`` when it is not the keyword's (``"rate"``).
    default_text : str or None
        What ``--help`` shows as the default when ``default`` is None or computed.
    parse : callable or None
        For ``text``: ``parse(value)`` raises :class:`~mrrtool.errors.InvalidParameter` for a
        value it does not accept (its ``problem`` is reported against this option).
    """

    name: str
    default: Any = None
    help: str = ""
    kind: Kind = "float"
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    choices: tuple[str, ...] = ()
    count: int | None = None
    multiple: bool = False
    unit: str = ""
    metavar: str | None = None
    flag: str | None = None
    default_text: str | None = None
    parse: Callable[[str], Any] | None = None

    @property
    def cli_flag(self) -> str:
        """The command-line spelling, ``--max-radius-sigma``."""
        return "--" + (self.flag or self.name.replace("_", "-"))

    @property
    def bounds(self) -> dict[str, Any]:
        """``min``, ``max``, ``min_open``, ``max_open`` as keywords of ``validate.check_finite``."""
        return {"min": self.min, "max": self.max, "min_open": self.min_open, "max_open": self.max_open}

    def check(self, value: Any) -> Any:
        """The value checked and normalised (a tuple for ``multiple`` and ``floats``).

        Raises
        ------
        InvalidParameter
            Naming ``name``, for a value the option does not accept.
        """
        if not self.multiple:
            return self.check_value(value)
        if value is None:
            return ()
        if isinstance(value, Mapping) and self.kind == "assignment":
            value = list(value.items())
        elif isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            value = [value]
        return tuple(self.check_value(v) for v in value)

    def check_value(self, value: Any) -> Any:
        """One value checked and normalised (one element of a ``multiple`` option)."""
        if value is None and self.kind != "flag" and self.default is None:
            return None
        if self.kind == "flag":
            if not isinstance(value, bool):
                raise InvalidParameter(self.name, f"expected True or False, got {value!r}")
            return value
        if self.kind == "float":
            return check_finite(self.name, _number(self.name, value), **self.bounds)
        if self.kind == "int":
            return check_int(self.name, value, min=_int_bound(self.min), max=_int_bound(self.max))
        if self.kind == "choice":
            if value not in self.choices:
                raise InvalidParameter(self.name, f"expected one of {', '.join(self.choices)}, got {value!r}")
            return value
        if self.kind in ("text", "file", "robot"):
            if not isinstance(value, str):
                raise InvalidParameter(self.name, f"expected text, got {value!r}")
            if self.parse is not None:
                try:
                    self.parse(value)
                except InvalidParameter as err:
                    raise InvalidParameter(self.name, err.problem) from None
            return value
        if self.kind == "floats":
            return self._floats(value)
        if self.kind == "window":
            return self._window(value)
        return self._assignment(value)

    def _floats(self, value: Any) -> tuple[float, ...]:
        cells = [c for c in value.split(",") if c.strip()] if isinstance(value, str) else list(_sequence(self.name, value))
        what = f"{self.count} comma-separated numbers" if self.count else "comma-separated numbers"
        if self.count is not None and len(cells) != self.count:
            raise InvalidParameter(self.name, f"{_shown(value)}: expected {what}, got {len(cells)}")
        try:
            return tuple(check_finite(self.name, _number(self.name, c), **self.bounds) for c in cells)
        except InvalidParameter as err:
            raise InvalidParameter(self.name, f"{_shown(value)}: expected {what}; {err.problem}") from None

    def _window(self, value: Any) -> tuple[float | None, float | None]:
        parts = value.split(":") if isinstance(value, str) else list(_sequence(self.name, value))
        if len(parts) != 2:
            raise InvalidParameter(self.name, f"{_shown(value)}: expected T0:T1 in seconds, e.g. 2.0:5.5 or :5.5")
        try:
            lo, hi = (None if p is None or (isinstance(p, str) and not p.strip()) else check_finite(self.name, p)
                      for p in parts)
        except InvalidParameter as err:
            raise InvalidParameter(self.name, f"{_shown(value)}: T0 and T1 must be finite numbers (seconds); "
                                              f"{err.problem}") from None
        if lo is not None and hi is not None and not lo < hi:
            raise InvalidParameter(self.name, f"{_shown(value)}: T0 must be below T1")
        return lo, hi

    def _assignment(self, value: Any) -> tuple[str, float]:
        if isinstance(value, str):
            key, sep, number = value.partition("=")
            if not sep or not key.strip():
                raise InvalidParameter(self.name, f"{value!r}: expected NAME=VALUE, e.g. lambda=30")
        else:
            pair = list(_sequence(self.name, value))
            if len(pair) != 2 or not isinstance(pair[0], str):
                raise InvalidParameter(self.name, f"{value!r}: expected a (name, value) pair")
            key, number = pair
        try:
            return key.strip(), check_finite(key.strip(), _number(key.strip(), number), min=self.min, max=self.max)
        except InvalidParameter as err:
            raise InvalidParameter(self.name, f"{_shown(value)}: {err.problem}") from None

    def describe_default(self) -> str | None:
        """The default as ``--help`` shows it, or None for no default."""
        if self.default_text is not None:
            return self.default_text
        if self.default is None or self.kind == "flag":
            return None
        if self.kind == "floats" or self.multiple:
            return ",".join(f"{v:g}" for v in self.default) if self.default else None
        if isinstance(self.default, float):
            return f"{self.default:g}"
        return str(self.default)

    def range_text(self) -> str:
        """``"a finite number > 0 and <= 86400"`` for a number's bounds."""
        return range_text(self.min, self.max, min_open=self.min_open, max_open=self.max_open)


def _number(name: str, value: Any) -> Any:
    """A number as given; True/False are refused (``float(True)`` would pass as 1)."""
    if isinstance(value, bool):
        raise InvalidParameter(name, f"expected a number, got {value!r}")
    return value


def _int_bound(bound: float | None) -> int | None:
    return None if bound is None else int(bound)


def _sequence(name: str, value: Any) -> Sequence:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise InvalidParameter(name, f"expected a sequence, got {value!r}")
    return list(value)


def _shown(value: Any) -> str:
    return repr(value) if isinstance(value, str) else repr(tuple(value)) if isinstance(value, Iterable) else repr(value)


def option(**spec: Any) -> dict[str, Option]:
    """Dataclass field metadata declaring the field as an option (:func:`field_options`).

    Takes :class:`Option`'s fields but ``name`` and ``default`` (the field's own).
    """
    return {"option": Option(name="", **spec)}


def field_options(settings: type, names: Sequence[str] | None = None) -> tuple[Option, ...]:
    """The options a settings dataclass declares on its fields (``metadata=option(...)``).

    Each is named and defaulted by its field; ``names`` picks and orders them (default: all).
    """
    declared = {f.name: f for f in dataclasses.fields(settings) if "option" in f.metadata}
    chosen = list(declared) if names is None else list(names)
    out = []
    for name in chosen:
        f = declared[name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[operator]
        out.append(dataclasses.replace(f.metadata["option"], name=name, default=default))
    return tuple(out)


def check_fields(settings: Any) -> None:
    """Check every option-declaring field of a settings object (its ``__post_init__`` calls this)."""
    for opt in field_options(type(settings)):
        opt.check(getattr(settings, opt.name))


def check_options(table: Sequence[Option], given: Mapping[str, Any]) -> dict[str, Any]:
    """Every option of ``table`` with its checked value: given, else its default.

    Raises
    ------
    InvalidParameter
        Naming the keyword: one ``table`` does not have, or a value its option refuses.
    """
    by_name = {o.name: o for o in table}
    for key in given:
        if key not in by_name:
            known = ", ".join(sorted(by_name)) or "none"
            raise InvalidParameter(key, f"not an option of this analysis; options: {known}")
    return {o.name: o.check(given[o.name]) if o.name in given else o.check(o.default) for o in table}
