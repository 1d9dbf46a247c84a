"""The built-in integrator: plant (joint modules + links + sensors), scenarios (the thesis's experiments, simulated).

See ``plant.py`` for the physics and documented choices, ``scenarios.py`` for the scenarios.
The plant's names below are imported on first use (PEP 562): importing a submodule of this
package (the scenarios' option tables) does not load the compiled kernels with the plant.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .plant import Fault, PlantOptions, SimRun, simulate

__all__ = ["Fault", "PlantOptions", "SimRun", "simulate"]
__getattr__ = lazy_exports(__name__, dict.fromkeys(__all__, ".plant"))
