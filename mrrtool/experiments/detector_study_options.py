"""The options of the detector study, apart from it (no numpy, no compiled kernel).

``DEFAULT_METHODS`` (the residual evaluations compared unless told) and ``OPTIONS``, the options
of ``mrrtool evaluate-detector`` (``detector_study.run_detector_study``; the robot is the
caller's). Building them (``--help``) loads neither the simulator nor the detector.
"""

from __future__ import annotations

from ..faults.settings import ESTIMATORS, EstimatorSettings, parse_threshold
from ..options import Option, field_options
from ..validate import SEED_MAX

DEFAULT_METHODS = ("bound", "adaptive", "sliding", "cusum", "glr")

#: the options of ``mrrtool evaluate-detector`` (``run_detector_study``; the robot is the caller's)
OPTIONS = (
    Option("runs", 200, kind="int", min=1, max=100_000, help="Number of randomised simulations."),
    Option("seed", 1, kind="int", min=0, max=SEED_MAX, help="Seed of run 0 (run i uses seed + i)."),
    Option("methods", (), kind="text", multiple=True, parse=parse_threshold, flag="method", metavar="METHOD",
           help="Residual evaluation to compare (repeatable): bound, adaptive, sliding, cusum, glr, fixed:VALUE.",
           default_text=", ".join(DEFAULT_METHODS)),
    Option("estimators", (), kind="choice", choices=ESTIMATORS, multiple=True, flag="estimator",
           help="Estimator to compare (repeatable), on the same runs with every method: distributed (the "
                "thesis's Eq. 5.21), momentum (generalized-momentum observer), centralized, nominal. Results of "
                "another than distributed read ESTIMATOR/METHOD.", default_text="distributed"),
    *field_options(EstimatorSettings, ("observer_gain", "adaptation")),
    Option("drift", 0.3, min=0, max=1, max_open=True, help="Parameter drift: plant θ × U(1 ± DRIFT)."),
    Option("jobs", 1, kind="int", min=1, help="Worker processes."),
)
