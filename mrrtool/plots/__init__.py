"""Figures. One module per analysis (``plots/friction.py``, ``plots/door.py``...), each
function ``fn(result, ...) -> Figure`` building a :class:`matplotlib.figure.Figure` directly: no
``pyplot``, no backend chosen on import, no global state. The registry
(:mod:`mrrtool.analyses`) names each analysis' plot function.

matplotlib keeps its configuration and font cache in ``~/.config/matplotlib`` and
``~/.cache/matplotlib``; when it cannot write there (a read-only home) it says so in lines of its
own on stderr. Before it is imported, ``MPLCONFIGDIR`` is then pointed to a folder of this user in
the temporary directory (kept, so the font cache is built once), unless it is set already.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def matplotlib_folders() -> None:
    """Set ``MPLCONFIGDIR`` to a private temporary folder when matplotlib's own are not writable."""
    if os.environ.get("MPLCONFIGDIR"):
        return
    home = Path.home()
    config = Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config") / "matplotlib"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "matplotlib"
    if _writable(config) and _writable(cache):
        return
    uid = os.getuid() if hasattr(os, "getuid") else 0
    folder = Path(tempfile.gettempdir()) / f"mrrtool-matplotlib-{uid}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        owned = folder.lstat()
        if folder.is_symlink() or owned.st_uid != uid or owned.st_mode & 0o077:  # not ours alone
            raise PermissionError(str(folder))
    except OSError:
        folder = Path(tempfile.mkdtemp(prefix="mrrtool-matplotlib-"))
    os.environ["MPLCONFIGDIR"] = str(folder)


matplotlib_folders()

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..output import atomic_path  # noqa: E402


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
