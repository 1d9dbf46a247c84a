"""Distributed actuator-fault detection of MRR joint modules (thesis ch. 5).

Pipeline per joint (only that joint's τ_cmd, τ_s, q̇ — the distributed property):

- ``filters``    f(t) = α e^{−βt} as exact discretisations (lfilter), the q̈-free term (Eq. 5.10–5.12)
- ``estimator``  r, Y_f, e = r − Y_f θ̂ (Eq. 5.14, 5.21; centralized Eq. 5.15), adaptive law with
                 switching σ-modification (Eq. 5.22–5.23) or a normalised-gradient variant; the
                 generalized-momentum observer (De Luca & Mattone 2003) as ``momentum``
- ``thresholds`` bound (Eq. 5.19–5.20, App. 2 Eq. 2.9), adaptive (Eq. 5.44), sliding (Remark 7),
                 fixed, CUSUM on the normalised innovation, and glr (the CUSUM beside a GLR
                 slope-change test for drifts, Basseville & Nikiforov; the default)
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

from .calibrate import Calibration, calibrate, load_calibration
from .detector import Detection, JointDetection, detect, detect_multi, residual_log
from .estimator import EstimatorSettings
from .thresholds import JointCalibration, ThresholdSpec, parse_threshold

__all__ = ["Calibration", "Detection", "EstimatorSettings", "JointCalibration", "JointDetection", "ThresholdSpec",
           "calibrate", "detect", "detect_multi", "load_calibration", "parse_threshold", "residual_log"]
