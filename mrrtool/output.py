"""Writing outputs safely: atomic files (temp + rename), never over an input, JSON helpers."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .errors import UsageError


@contextlib.contextmanager
def atomic_path(path: str | Path, inputs: tuple = ()) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it over ``path``.

    On an exception the temporary file (or folder) is removed and ``path`` is untouched.
    Refuses a ``path`` that is one of ``inputs`` or an existing folder (never deleted).
    """
    target = Path(path)
    refuse_overwrite_input(target, inputs)
    if target.is_dir():
        raise UsageError(f"output {target} is an existing folder; give a file name")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()  # the writer creates it (file or folder)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()


def refuse_overwrite_input(target: Path, inputs: tuple) -> None:
    for src in inputs:
        if str(src) == "-":
            continue
        try:
            same = Path(src).exists() and target.exists() and os.path.samefile(src, target)
        except OSError:
            same = False
        if same or Path(src).resolve() == target.resolve():
            raise UsageError(f"output {target} is the input file; choose another output path")


def write_text(path: str | Path, text: str, inputs: tuple = ()) -> None:
    """Write text atomically; ``-`` means stdout is handled by the caller."""
    with atomic_path(path, inputs) as tmp:
        tmp.write_text(text)


def to_jsonable(value: Any) -> Any:
    """numpy scalars/arrays → Python; non-finite floats → None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_default(value: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays (exact values, NaN kept)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store a {type(value).__name__} as JSON")


def dumps(value: Any) -> str:
    return json.dumps(to_jsonable(value), indent=2)
