"""Figures. One module per analysis (``plots/friction.py``, ``plots/door.py``...), each
function ``fn(result, ...) -> Figure`` building a :class:`matplotlib.figure.Figure` directly: no
``pyplot``, no backend chosen on import, no global state. The registry
(:mod:`mrrtool.analyses`) names each analysis' plot function."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..output import atomic_path


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0),
               **kwargs: Any) -> tuple[Figure, np.ndarray]:
    """A Figure (not registered with pyplot) and its axes array, always 2-D."""
    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, **kwargs)
    return fig, axes


def save_figure(fig: Figure, path: str | Path, inputs: tuple = ()) -> Path:
    """Save atomically through the Figure's own canvas; the format comes from the extension
    (png, svg, pdf)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_path(path, inputs) as tmp:
        fig.savefig(tmp, format=fmt, dpi=120)
    return path
