"""The built-in integrator: plant (joint modules + links + sensors), scenarios (the thesis's experiments, simulated).

See ``plant.py`` for the physics and documented choices, ``scenarios.py`` for the scenarios.
The plant's names below are imported on first use (PEP 562): importing a submodule of this
package (the scenarios' option tables) does not load the compiled kernels with the plant.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .plant import Fault, PlantOptions, SimRun, simulate

__all__ = ["Fault", "PlantOptions", "SimRun", "simulate"]


def __getattr__(name: str) -> Any:
    """The plant's export ``name``, imported now."""
    if name not in __all__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(".plant", __name__), name)
    globals()[name] = value
    return value
