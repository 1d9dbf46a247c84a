"""Joint friction: the load-dependent Stribeck and LuGre models and their identification.

Modules: ``model`` (Eq. (2.16)-(2.28): the friction the simulator and the controllers use),
``excitation`` (what a friction run must contain; ideal sweeps for tests), ``data`` (a log's
usable samples and what they excite), ``fit`` (the numerics of the fits: filters, designs,
solves, intervals) and ``identification`` (``identify_friction`` and its result
``FrictionFit``).
"""

from .identification import FitOptions, FrictionFit, JointFrictionFit, identify_friction
from .model import LuGre, g_load, regressor, stribeck, stribeck_directional

__all__ = ["FitOptions", "FrictionFit", "JointFrictionFit", "LuGre", "g_load", "identify_friction", "regressor",
           "stribeck", "stribeck_directional"]
