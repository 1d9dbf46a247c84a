"""mrrtool — analyses for mobile modular and reconfigurable robots from their joint logs.

Public API (docs/cli.md, "Python API"; every analysis with the command line's defaults)::

    import mrrtool
    log = mrrtool.read_log("run.mcap", robot=mrrtool.load_robot("mrr-2link"))
    detection = mrrtool.detect_faults(log, threshold="cusum")
    detection.to_dataframe()

The names below are imported when first used (module ``__getattr__``), so ``import mrrtool``
loads no numpy, scipy or click.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

from .errors import BadInput, InvalidParameter, MissingSignal, MrrError, NotConverged, UsageError

#: public name -> the module that defines it
_LAZY = {
    "JointLog": "mrrtool.log",
    "RobotModel": "mrrtool.robot",
    "load_robot": "mrrtool.robot",
    "read_log": "mrrtool.io",
    "write_log": "mrrtool.io",
    "identify_dynamics": "mrrtool.api",
    "identify_friction": "mrrtool.api",
    "estimate_door": "mrrtool.api",
    "plan_path": "mrrtool.api",
    "detect_faults": "mrrtool.api",
    "replay_controller": "mrrtool.api",
    "simulate": "mrrtool.api",
    "analyse": "mrrtool.api",
    "plot": "mrrtool.api",
    "samples_dir": "mrrtool.experiments.samples",
}

__all__ = [
    "__version__",
    *_LAZY,
    "MrrError",
    "BadInput",
    "InvalidParameter",
    "MissingSignal",
    "NotConverged",
    "UsageError",
]


def __getattr__(name: str) -> Any:
    """The lazily exported names; a submodule (``mrrtool.io``) by its name."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
