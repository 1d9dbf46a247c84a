"""What every analysis result's ``to_dict()`` starts with: schema, tool version, inputs."""

from __future__ import annotations

from pathlib import Path

from . import __version__
from .digests import sha256_of  # the reader's digest where it hashed the file as it read it

__all__ = ["envelope", "sha256_of", "table"]


def envelope(schema: str, inputs: list[str | Path] | tuple = ()) -> dict:
    """``{"schema": "mrrtool.x/1", "mrrtool_version": ..., "inputs": [{"path", "sha256"}]}``."""
    return {
        "schema": schema,
        "mrrtool_version": __version__,
        "inputs": [{"path": str(p), "sha256": sha256_of(p)} for p in inputs if str(p) != "-"],
    }


def table(rows: list[dict], index: str | None = "name"):
    """A pandas DataFrame of a result's rows (one dict per joint, ...): nested dicts flattened to
    ``key.sub`` columns (``ci95.B``), lists kept as cells; indexed by ``index``."""
    import pandas as pd

    frame = pd.DataFrame([_flat(r) for r in rows])
    return frame.set_index(index) if index and index in frame else frame


def _flat(row: dict, prefix: str = "") -> dict:
    out: dict = {}
    for key, value in row.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
