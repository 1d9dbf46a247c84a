"""What every analysis result's ``to_dict()`` starts with: schema, tool version, inputs."""

from __future__ import annotations

import hashlib
from pathlib import Path

from . import __version__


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


def sha256_of(path: str | Path) -> str | None:
    """sha256 of a file, or of a folder's files in name order (ROS2 bags); None if absent."""
    p = Path(path)
    files = sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else [p]
    digest = hashlib.sha256()
    try:
        for f in files:
            with open(f, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()
