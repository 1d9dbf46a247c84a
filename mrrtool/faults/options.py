"""The fault detector's options, and the settings objects they make.

``DETECT_OPTIONS`` (``mrrtool detect-faults``, ``mrrtool.detect_faults``) and
``CALIBRATE_OPTIONS`` (``detect-faults calibrate``) are the estimator's fields
(:class:`~mrrtool.faults.estimator.EstimatorSettings`), the residual evaluation's
(:class:`~mrrtool.faults.thresholds.ThresholdSpec`) and the few keywords of the runs themselves;
each field declares its default, range and help once (``mrrtool.options``). The tables come from
``settings`` alone: building them (``--help``) imports no compiled kernel; the runners import the
detector when they run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameter
from ..options import Option, field_options
from .settings import DEFAULT_METHOD, EstimatorSettings, ThresholdSpec, parse_threshold

if TYPE_CHECKING:
    from ..log import JointLog
    from ..robot import RobotModel
    from .calibrate import Calibration
    from .detector import Detection
    from .thresholds import JointCalibration

ESTIMATOR_OPTIONS = field_options(EstimatorSettings, ("estimator", "observer_gain", "adaptation", "alpha", "beta",
                                                      "gamma", "sigma0", "m0", "normalized_rate",
                                                      "rls_memory"))
THETA0_PCT = Option("theta0_pct", 0.0, min=0, max=100, unit="%",
                    help="Start θ̂ at nominal·(1 ± PCT/100), signs +,−,+,− for B, Fc, Fs, Fτ (the thesis used 30).")
DETECT_OPTIONS = (
    *ESTIMATOR_OPTIONS,
    THETA0_PCT,
    Option("threshold", DEFAULT_METHOD, kind="text", metavar="METHOD", parse=parse_threshold,
           help="Residual evaluation: glr (the default, best in the detector study: the CUSUM for steps and a GLR "
                "slope-change test for drifts), bound (Eq. 5.19–5.20, App. 2), adaptive (Eq. 5.44, needs "
                "a calibration), sliding (Remark 7), fixed:VALUE (N·m), cusum (two-sided CUSUM on the "
                "normalised innovation). cusum and glr test unitless statistics."),
    Option("calibration", None, kind="file",
           help="thresholds.json from `detect-faults calibrate` (ρc, tc per joint)."),
    *(THRESHOLD_OPTIONS := field_options(ThresholdSpec, ("window", "margin", "eps", "bound_pct", "drift", "h",
                                                         "glr_h"))),
)
CALIBRATE_OPTIONS = (
    *ESTIMATOR_OPTIONS,
    THETA0_PCT,
    dataclasses.replace(field_options(ThresholdSpec, ("margin",))[0], help="ρc = margin · settled max|e| + ε."),
    dataclasses.replace(field_options(ThresholdSpec, ("eps",))[0], help="ε (N·m, filtered)."),
)
#: estimator settings a calibration must share with the detection that reads it
CALIBRATION_SETTINGS = ("estimator", "adaptation", "alpha", "beta", "gamma", "sigma0", "rls_memory")


@dataclass(frozen=True)
class DetectorSetup:
    """What ``DETECT_OPTIONS`` values make: the settings of one detection.

    Attributes
    ----------
    estimator : EstimatorSettings
        Filter, estimator and adaptive law.
    threshold : ThresholdSpec
        The residual evaluation.
    calibration : dict of str to JointCalibration, or None
        ρc, tc per joint from a calibration file.
    theta0_pct : float
        θ̂(0) offset from the nominal values, %.
    notes : tuple of str
        Warnings about the combination (a calibration made with other estimator settings).
    """

    estimator: EstimatorSettings
    threshold: ThresholdSpec
    calibration: dict[str, JointCalibration] | None
    theta0_pct: float
    notes: tuple[str, ...] = ()


def estimator_settings(values: Mapping[str, Any]) -> EstimatorSettings:
    """The :class:`EstimatorSettings` of the estimator options in ``values``."""
    return EstimatorSettings(**{o.name: values[o.name] for o in ESTIMATOR_OPTIONS})


def detector_setup(values: Mapping[str, Any]) -> DetectorSetup:
    """The settings of ``DETECT_OPTIONS`` values (checked by ``options.check_options``).

    Raises
    ------
    InvalidParameter
        ``calibration`` missing for the adaptive threshold.
    BadInput
        An unreadable calibration file.
    """
    from .calibrate import load_calibration

    settings = estimator_settings(values)
    spec = parse_threshold(values["threshold"], **{o.name: values[o.name] for o in THRESHOLD_OPTIONS})
    calibration = None
    notes: tuple[str, ...] = ()
    if values["calibration"]:
        calibration, made_with = load_calibration(values["calibration"])
        mine = settings.to_dict()
        differ = [k for k in CALIBRATION_SETTINGS if k in made_with and made_with[k] != mine[k]]
        if differ:
            notes = (f"{values['calibration']} was made with other estimator settings ({', '.join(differ)}); "
                     "ρc may not fit",)
    if spec.method == "adaptive" and calibration is None:
        raise InvalidParameter("calibration", "the adaptive threshold needs a calibration file (make one with "
                                              "`mrrtool detect-faults calibrate FAULT_FREE_LOG -o thresholds.json`)")
    return DetectorSetup(settings, spec, calibration, values["theta0_pct"], notes)


def run_detection(log: JointLog, robot: RobotModel, *, inputs: tuple = (), history: bool = False,
                  **values: Any) -> Detection:
    """Fault detection with ``DETECT_OPTIONS`` values, Eq. (5.21)-(5.23) (the registry's runner).

    ``history`` keeps each joint's per-sample residual, statistic and threshold (for figures).
    """
    from .detector import detect

    setup = detector_setup(values)
    det = detect(log, robot, estimator=setup.estimator, threshold=setup.threshold, calibration=setup.calibration,
                 theta0_pct=setup.theta0_pct, history=history, inputs=tuple(inputs))
    return dataclasses.replace(det, notes=(*setup.notes, *det.notes)) if setup.notes else det


def run_calibration(log: JointLog, robot: RobotModel, *, inputs: tuple = (), **values: Any) -> Calibration:
    """ρc, tc of Eq. (5.44) per joint with ``CALIBRATE_OPTIONS`` values."""
    from .calibrate import calibrate

    return calibrate(log, robot, estimator=estimator_settings(values), margin=values["margin"], eps=values["eps"],
                     theta0_pct=values["theta0_pct"], inputs=tuple(inputs))
