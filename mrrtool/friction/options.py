"""The friction identification's options and names, apart from its numerics.

``METHODS`` (the two estimators, module docstring of ``identification``), ``MODELS`` (Eq. (2.22),
its per-direction form, or the better of the two), ``SCHEMA`` of the result and ``OPTIONS``, the
options of ``identify_friction``. This module imports no numpy: building the options (``--help``)
does not load the fits.
"""

from __future__ import annotations

from ..options import Option
from ..robot_keys import FRICTION_KEYS
from ..validate import BETA_MIN, GAIN_MAX

SCHEMA = "mrrtool.friction/2"
METHODS = ("lsq", "filtered")
MODELS = ("thesis", "asymmetric", "auto")

#: the options of ``identify_friction`` (``mrrtool identify-friction``, the Python API, ``batch``)
OPTIONS = (
    Option("method", "lsq", kind="choice", choices=METHODS,
           help="lsq: least squares on Eq. (3.1) with q'' from a Savitzky-Golay differentiator; "
                "filtered: the acceleration-free form through f(t) = alpha e^(-beta t) of Eq. (5.6)-(5.13)."),
    Option("model", "thesis", kind="choice", choices=MODELS,
           help="thesis: Eq. (2.22), symmetric; asymmetric: B, Fc, Fs, Ftau per direction of motion "
                "(g1, g2 shared); auto: fit both, keep the one the data support (BIC; both printed)."),
    Option("joints", (), kind="text", multiple=True, flag="joint", metavar="J",
           help="Joint name or 1-based number (repeatable) [default: all]."),
    Option("beta", 10.0, min=BETA_MIN, max=GAIN_MAX, unit="1/s",
           help="Filter pole beta, 1/s (filtered method); alpha = beta."),
    Option("fix", (), kind="choice", choices=FRICTION_KEYS, multiple=True,
           help="Hold a parameter at the robot file's nominal value (repeatable)."),
    Option("fm_fraction", 0.9, min=0, max=1, min_open=True,
           help="Passive compensation F_m as a fraction of the lowest sliding friction per direction."),
    Option("fit_inertia", False, kind="flag",
           help="Also fit the reflected inertia M (for drives the robot file does not describe)."),
    Option("force", False, kind="flag",
           help="Answer even when the joint model explains less than half of a joint's torque variance (gravity, "
                "load or inertia the model does not hold); the result is marked forced."),
)
