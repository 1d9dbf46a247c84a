"""Joint friction: the load-dependent Stribeck and LuGre models and their identification.

Modules: ``model`` (Eq. (2.16)-(2.28): the friction the simulator and the controllers use),
``excitation`` (what a friction run must contain; ideal sweeps for tests), ``data`` (a log's
usable samples and what they excite), ``fit`` (the numerics of the fits: filters, designs,
solves, intervals), ``identification`` (``identify_friction`` and its result ``FrictionFit``)
and ``options`` (its options and names, without numpy). The names below are imported on first
use (PEP 562): importing ``options`` (``--help``) does not load the fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .identification import FitOptions, FrictionFit, JointFrictionFit, identify_friction
    from .model import LuGre, g_load, regressor, stribeck, stribeck_directional

_EXPORTS = {**dict.fromkeys(("FitOptions", "FrictionFit", "JointFrictionFit", "identify_friction"), ".identification"),
            **dict.fromkeys(("LuGre", "g_load", "regressor", "stribeck", "stribeck_directional"), ".model")}
__all__ = ["FitOptions", "FrictionFit", "JointFrictionFit", "LuGre", "g_load", "identify_friction", "regressor",
           "stribeck", "stribeck_directional"]
__getattr__ = lazy_exports(__name__, _EXPORTS)
