"""One rule for numeric parameters: finite and within a range.

Used by the library's entry points (raising :class:`~mrrtool.errors.InvalidParameter` with the
Python parameter's name) and by the command-line option types (``mrrtool.commands._types``), so a
value refused by one is refused by the other with the same words.
"""

from __future__ import annotations

import math
import operator

from .errors import InvalidParameter

SEED_MAX = 2**32 - 1  # numpy's legacy seeds and most robot loggers' seeds are 32-bit
DAY_S = 86400.0  # the longest duration or window that makes sense for one log, s
GAIN_MAX = 1e6  # bound of gains, poles and factors: larger values only overflow the filters
CONTROL_GAIN_MAX = 1e12  # bound of the controller gains of Eq. (3.20)-(3.35) (k2 = k3 = 1e7 by default)
BETA_MIN = 1e-6  # smallest filter pole β, 1/s: f(t) = α e^{−βt} of Eq. (5.6) with a subnormal β is no filter


def range_text(min: float | None = None, max: float | None = None, *, min_open: bool = False,
               max_open: bool = False) -> str:
    """``"a finite number > 0 and <= 86400"`` for the given bounds."""
    parts = []
    if min is not None:
        parts.append(f"{'>' if min_open else '>='} {min:g}")
    if max is not None:
        parts.append(f"{'<' if max_open else '<='} {max:g}")
    return "a finite number" + (" " + " and ".join(parts) if parts else "")


def check_finite(name: str, value: float | str, *, min: float | None = None, max: float | None = None,
                 min_open: bool = False, max_open: bool = False) -> float:
    """``value`` as a float when it is finite and within the bounds, else ``InvalidParameter(name)``.

    Parameters
    ----------
    name : str
        The parameter's name, for the error.
    value : float
        The value to check (anything ``float()`` accepts).
    min, max : float, optional
        Bounds; inclusive unless ``min_open`` / ``max_open``.

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    InvalidParameter
        ``value`` is not a number, not finite (nan, inf) or out of range.
    """
    expected = range_text(min, max, min_open=min_open, max_open=max_open)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameter(name, f"expected {expected}, got {value!r}") from None
    ok = math.isfinite(x)
    if ok and min is not None:
        ok = x > min if min_open else x >= min
    if ok and max is not None:
        ok = x < max if max_open else x <= max
    if not ok:
        raise InvalidParameter(name, f"expected {expected}, got {value!r}")
    return x


def check_int(name: str, value: int, *, min: int | None = None, max: int | None = None) -> int:
    """``value`` when it is an integer within ``[min, max]``, else ``InvalidParameter(name)``."""
    try:
        n = None if isinstance(value, bool) else operator.index(value)
    except TypeError:
        n = None
    if n is None or (min is not None and n < min) or (max is not None and n > max):
        bounds = [f">= {min}" if min is not None else "", f"<= {max}" if max is not None else ""]
        raise InvalidParameter(name, f"expected an integer {' and '.join(b for b in bounds if b)}, got {value!r}")
    return n


def check_seed(name: str, value: int | None) -> int | None:
    """A random seed: None or an integer in [0, 2**32 - 1]."""
    return None if value is None else check_int(name, value, min=0, max=SEED_MAX)
