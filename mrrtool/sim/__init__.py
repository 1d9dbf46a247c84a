"""The built-in integrator: plant (joint modules + links + sensors), scenarios (the thesis's experiments, simulated).

See ``plant.py`` for the physics and documented choices, ``scenarios.py`` for the scenarios.
"""

from .plant import Fault, PlantOptions, SimRun, simulate  # noqa: F401
