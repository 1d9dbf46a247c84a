"""How results and logs show in a notebook: a short ``repr`` and an HTML table.

``Displayed`` is a mixin for the frozen dataclasses the analyses return (and ``JointLog``): its
``__repr__`` is at most ``MAX_LINES`` lines — one per field, arrays by shape and dtype, long
sequences and maps by their length and first keys — instead of the dataclass repr that prints
every array; ``_repr_html_`` is the same as a table, followed by the first rows of
``to_dataframe()`` for a result with ``joints`` (its per-joint table; a log's samples are not
copied into a frame to be shown). The dataclasses using it are declared with ``repr=False``
so that the mixin's ``__repr__`` is the one used. ``plot()`` draws a result's figure with the
registry's plot function (``mrrtool.api.plot``).
"""

from __future__ import annotations

import dataclasses
import html
import importlib
from typing import Any

#: the most lines a repr has (a header line and the fields)
MAX_LINES = 20
_WIDTH = 90


def brief(value: Any) -> str:
    """One short line for a field's value."""
    if hasattr(value, "shape") and hasattr(value, "dtype"):  # a numpy array, without importing numpy
        if value.size <= 6 and value.dtype.kind in "fiub":
            return f"array([{', '.join(brief(v) for v in value.ravel().tolist())}])"
        return f"array{tuple(value.shape)} {value.dtype}"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        keys = [str(k) for k in value]
        shown = ", ".join(keys[:5]) + (", …" if len(keys) > 5 else "")
        return f"{{{shown}}} ({len(keys)} keys)" if keys else "{}"
    if isinstance(value, (list, tuple)):
        if len(value) <= 6 and all(isinstance(v, (int, float, str, bool)) or v is None for v in value):
            text = "(" + ", ".join(brief(v) if isinstance(v, float) else repr(v) for v in value) + ")"
        else:
            names = [getattr(v, "name", None) for v in value]
            text = (f"{len(value)} × {type(value[0]).__name__}" + (f" ({', '.join(map(str, names[:6]))})"
                                                                    if all(isinstance(n, str) for n in names) else "")
                    if value else "()")
        return text if len(text) <= _WIDTH else text[: _WIDTH - 1] + "…"
    if dataclasses.is_dataclass(value):
        return f"{type(value).__name__}(…)"
    text = repr(value)
    return text if len(text) <= _WIDTH else text[: _WIDTH - 1] + "…"


class Displayed:
    """Mixin: a concise ``__repr__`` (at most ``MAX_LINES`` lines) and ``_repr_html_``."""

    def display_rows(self) -> list[tuple[str, str]]:
        """(field, short value) for the fields that are set, in declaration order."""
        rows = []
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.name.startswith("_") or value is None or (isinstance(value, (dict, list, tuple)) and not value):
                continue
            rows.append((f.name, brief(value)))
        return rows

    def __repr__(self) -> str:
        rows = self.display_rows()
        shown = rows[: MAX_LINES - 2] if len(rows) > MAX_LINES - 1 else rows
        lines = [f"  {k}={v}" for k, v in shown]
        if len(shown) < len(rows):
            lines.append(f"  … {len(rows) - len(shown)} more: {', '.join(k for k, _ in rows[len(shown):])}"[:_WIDTH])
        return f"{type(self).__name__}(\n" + ",\n".join(lines) + ")"

    def plot(self, **options: Any) -> Any:
        """This result's figure (its command's ``--plot``): a matplotlib Figure, shown by Jupyter
        when it is a cell's value (``mrrtool.api.plot``, through the analysis registry)."""
        # the registry lives in the application layer: reached by name, as the commands reach it
        return importlib.import_module("mrrtool.api").plot(self, **options)

    def _repr_html_(self) -> str:
        cells = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td style='text-align:left'>"
                        f"<code>{html.escape(v)}</code></td></tr>" for k, v in self.display_rows())
        out = f"<div><strong>{html.escape(type(self).__name__)}</strong><table>{cells}</table>"
        to_dataframe = getattr(self, "to_dataframe", None)
        if callable(to_dataframe) and hasattr(self, "joints"):  # a result's per-joint table, not a whole log
            try:
                frame = to_dataframe()
            except Exception as err:  # a display must not raise: say why the table is missing
                out += f"<p>(no table: {html.escape(type(err).__name__)}: {html.escape(str(err))})</p>"
            else:
                out += frame.head(20).to_html(max_cols=12, float_format=lambda v: f"{v:.6g}")
        return out + "</div>"
