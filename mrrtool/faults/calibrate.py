"""Measure ρc and tc of the adaptive dead zone, Eq. (5.44), on a fault-free run.

Per joint, on the residual e of the same estimator settings the detection will use:

- L = max |e| over the second half of the run (the settled level);
- tc = the last time before that at which |e| exceeded L (0 if never): the convergence time;
- ρc = margin · L + ε (margin 1.5 by default: the thesis gives no number; a fault-free run never
  shows the true supremum, Remark 7; docs/design.md, Interpretations of the thesis);
- scale = robust σ of the CUSUM innovation w after tc (floor for the CUSUM normaliser).

The file (``mrrtool.fault-calibration/1``) records the estimator settings; using it with other
settings draws a warning.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BadInput
from ..log import JointLog
from ..results import envelope
from ..robot import RobotModel
from ..validate import GAIN_MAX, check_finite
from .detector import detect
from .estimator import EstimatorSettings
from .thresholds import JointCalibration, ThresholdSpec, innovation

SCHEMA = "mrrtool.fault-calibration/1"


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: ρc, tc and the CUSUM scale of every joint (Eq. (5.44)).

    Attributes
    ----------
    joints : dict of str to JointCalibration
        Per joint name: ρc (N·m, filtered residual, motor side), tc (s) and the CUSUM scale
        (N·m, unfiltered) measured on the fault-free log.
    estimator : EstimatorSettings
        The estimator settings the residual was computed with (the detection should use them).
    margin : float
        The factor of ρc = margin · L + ε, L the settled max |e|.
    inputs : tuple of str
        Input paths recorded in the result.
    notes : tuple of str
        Remarks on the run, e.g. that the log's truth names a fault.
    """

    joints: dict[str, JointCalibration]
    estimator: EstimatorSettings
    margin: float
    inputs: tuple = ()
    notes: tuple = ()

    def to_dict(self) -> dict:
        """The calibration as a JSON-ready document (schema ``mrrtool.fault-calibration/1``)."""
        d = envelope(SCHEMA, list(self.inputs))
        d.update(estimator=self.estimator.to_dict(), margin=self.margin,
                 joints={k: v.to_dict() for k, v in self.joints.items()}, notes=list(self.notes))
        return d


def calibrate(log: JointLog, robot: RobotModel, *, estimator: EstimatorSettings | None = None,
              margin: float = 1.5, eps: float = 5e-5, theta0_pct: float = 0.0, inputs: tuple = ()) -> Calibration:
    """Measure ρc, tc of the adaptive dead zone (and the CUSUM scale) per joint on a fault-free log.

    Parameters
    ----------
    log : JointLog
        A fault-free run of the robot (at least 1 s) with ``dq``, ``tau_cmd``, ``tau_s``.
    robot : RobotModel
        The nominal model the detection will use.
    estimator : EstimatorSettings, optional
        The estimator settings of the later detection (default the thesis's).
    margin : float
        ρc = margin · (max |e| over the second half of the run) + ``eps``.
    eps : float
        ε of Eq. (5.44), N·m (filtered).
    theta0_pct : float
        θ̂(0) = nominal · (1 ± theta0_pct/100), as in ``detect``.
    inputs : tuple of str
        Input paths recorded in the result.

    Returns
    -------
    Calibration
        ρc, tc and scale per joint (``to_dict``: schema ``mrrtool.fault-calibration/1``).

    Raises
    ------
    BadInput
        The log is shorter than 1 s (or ``detect`` rejects it).
    MissingSignal
        The log lacks ``dq``, ``tau_cmd`` or ``tau_s`` (or ``q`` for the centralized estimator).
    InvalidParameter
        ``margin``, ``eps`` or ``theta0_pct`` not finite or out of range.

    References
    ----------
    Eq. (5.44) and Remark 7 (thesis sec. 5.4).

    Examples
    --------
    A joint at constant speed whose command is its nominal friction plus 0.1 mN·m of noise:

    >>> import numpy as np
    >>> from mrrtool import JointLog, load_robot
    >>> from mrrtool.faults.calibrate import calibrate
    >>> from mrrtool.friction.model import stribeck
    >>> robot = load_robot("mrr-2link").for_joints(("j1",))
    >>> t = np.arange(2001) * 1e-3
    >>> dq = np.full((t.size, 1), 0.1)
    >>> noise = np.random.default_rng(0).normal(0.0, 1e-4, dq.shape)
    >>> tau_cmd = stribeck(dq, 0.0, robot.joints[0].friction, robot.joints[0].gear_ratio) + noise
    >>> log = JointLog(t=t, joint_names=("j1",), dq=dq, tau_cmd=tau_cmd, tau_s=np.zeros_like(dq))
    >>> cal = calibrate(log, robot)
    >>> round(cal.joints["j1"].rho_c, 6), cal.joints["j1"].t_c
    (5.3e-05, 0.997)
    """
    check_finite("margin", margin, min=0, max=GAIN_MAX)
    check_finite("eps", eps, min=0, max=GAIN_MAX)
    check_finite("theta0_pct", theta0_pct, min=0, max=100)
    estimator = estimator or EstimatorSettings()
    if log.duration < 1.0:
        raise BadInput(f"{log.meta.get('source', 'log')}: calibration needs at least 1 s of fault-free data, "
                       f"found {log.duration:.3f} s")
    tv = log.truth_values
    notes = []
    if tv.get("fault_type") not in (None, "", "none"):
        notes.append(f"the log's truth says it has a {tv['fault_type']} fault at {tv.get('fault_time')} s; "
                     "calibrating on it anyway")
    det = detect(log, robot, estimator=estimator, threshold=ThresholdSpec(method="fixed", value=np.inf),
                 theta0_pct=theta0_pct, isolate_faults=False, history=True)
    t = det.t - det.t[0]
    half = t >= t[-1] / 2
    dt = float(np.median(np.diff(det.t)))
    out = {}
    for j in det.joints:
        ae = np.abs(j.e)
        level = float(ae[half].max())
        above = np.flatnonzero(ae > level)
        tc = float(t[above[-1]]) if above.size else 0.0
        w = innovation(j.e, dt, *estimator.filter_gains)[t > tc]
        scale = float(1.4826 * np.median(np.abs(w - np.median(w)))) if w.size > 10 else None
        out[j.name] = JointCalibration(rho_c=margin * level + eps, t_c=tc, scale=scale)
    return Calibration(joints=out, estimator=estimator, margin=margin, inputs=tuple(inputs), notes=tuple(notes))


def load_calibration(path: str | Path) -> tuple[dict[str, JointCalibration], dict]:
    """Read a calibration file → ({joint: JointCalibration}, estimator settings it was made with).

    Parameters
    ----------
    path : str or Path
        A JSON file written from :meth:`Calibration.to_dict` (``mrrtool detect-faults calibrate``).

    Returns
    -------
    joints : dict of str to JointCalibration
        ρc, tc and scale per joint name.
    estimator : dict
        The estimator settings recorded in the file (``EstimatorSettings.to_dict``), {} if none.

    Raises
    ------
    BadInput
        The file cannot be read, is not JSON, has another schema, or a joint lacks numbers
        ``rho_c`` and ``t_c``.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except OSError as err:
        raise BadInput(f"{p}: cannot read calibration file: {err.strerror}") from None
    except json.JSONDecodeError as err:
        raise BadInput(f"{p}: not JSON ({err.msg} at line {err.lineno}); expected a file written by "
                       "`mrrtool detect-faults calibrate`") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA or not isinstance(doc.get("joints"), dict):
        raise BadInput(f"{p}: expected schema {SCHEMA} with a 'joints' table, found "
                       f"{doc.get('schema') if isinstance(doc, dict) else type(doc).__name__}")
    joints = {}
    for name, v in doc["joints"].items():
        try:
            joints[name] = JointCalibration(rho_c=float(v["rho_c"]), t_c=float(v["t_c"]),
                                            scale=None if v.get("scale") is None else float(v["scale"]))
        except (KeyError, TypeError, ValueError):
            raise BadInput(f"{p}: joints.{name} needs numbers rho_c and t_c, found {v!r}") from None
    return joints, doc.get("estimator", {})
