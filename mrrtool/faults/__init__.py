"""Distributed actuator-fault detection of MRR joint modules (thesis ch. 5).

Pipeline per joint (only that joint's τ_cmd, τ_s, q̇ — the distributed property):

- ``filters``    f(t) = α e^{−βt} as exact discretisations (lfilter), the q̈-free term (Eq. 5.10–5.12)
- ``estimator``  r, Y_f, e = r − Y_f θ̂ (Eq. 5.14, 5.21; centralized Eq. 5.15), adaptive law with
                 switching σ-modification (Eq. 5.22–5.23) or a normalised-gradient variant; the
                 generalized-momentum observer (De Luca & Mattone 2003) as ``momentum``
- ``thresholds`` bound (Eq. 5.19–5.20, App. 2 Eq. 2.9), adaptive (Eq. 5.44), sliding (Remark 7),
                 fixed, CUSUM on the normalised innovation, and glr (the CUSUM beside a GLR
                 slope-change test for drifts, Basseville & Nikiforov; the default)
- ``settings``   the estimator's and the residual evaluation's settings (``EstimatorSettings``,
                 ``ThresholdSpec``) apart from the compiled kernels: the options and ``--help``
                 import no numba (the package's exports are imported on first use)
- ``steps``      the per-sample arithmetic of the three stages above, compiled once (numba) and
                 shared by the batch loops and the streaming detector
- ``joint_pass``  the batch path: the three stages in one compiled pass per joint, per-sample
                 history only when asked
- ``isolation``  free-swinging / ramp / saturated / unknown by a BIC hypothesis test on the residual
                 since the estimated change time (fault model Eq. 5.1, 5.4)
- ``detector``   ``detect`` → ``Detection`` (schema ``mrrtool.detection/1``)
- ``calibrate``  ρc, tc of Eq. (5.44) from a fault-free log
- ``stream``     streaming detection, sample by sample (``mrrtool.follow`` runs it on a growing log)

The randomised study of ``mrrtool evaluate-detector`` simulates robots, so it lives above this
package, in ``mrrtool.experiments.detector_study``.

Departures from the thesis (each documented where it is made, and in docs/design.md, Departures
from the thesis): a stick-aware friction sign (``estimator.friction_sign``: a resting joint holds
up to its breakaway), the normalised law, the CUSUM stage, isolation, the ε allowance of the dead
zones; docs/design.md, Fault isolation and drift detection: the isolation test, the slope GLR,
the momentum observer.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .calibrate import Calibration, calibrate, load_calibration
    from .detector import Detection, JointDetection, detect, detect_multi, residual_log
    from .settings import EstimatorSettings, ThresholdSpec, parse_threshold
    from .thresholds import JointCalibration

#: each export → its module, imported on first use: the options and settings (``settings``,
#: ``options``) import no compiled kernel (and no numba)
_EXPORTS = {
    "Calibration": "calibrate", "calibrate": "calibrate", "load_calibration": "calibrate",
    "Detection": "detector", "JointDetection": "detector", "detect": "detector", "detect_multi": "detector",
    "residual_log": "detector", "EstimatorSettings": "settings", "ThresholdSpec": "settings",
    "parse_threshold": "settings", "JointCalibration": "thresholds",
}

__all__ = ["Calibration", "Detection", "EstimatorSettings", "JointCalibration", "JointDetection", "ThresholdSpec",
           "calibrate", "detect", "detect_multi", "load_calibration", "parse_threshold", "residual_log"]


__getattr__ = lazy_exports(__name__, {name: f".{module}" for name, module in _EXPORTS.items()})


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


class _Package(types.ModuleType):
    """This package: importing the submodule ``calibrate`` leaves the name to the function ``calibrate``."""

    def __setattr__(self, name: str, value: Any) -> None:
        if not (name in _EXPORTS and isinstance(value, types.ModuleType)):
            super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
