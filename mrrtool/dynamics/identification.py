"""Friction under rigid-body dynamics: base inertial and joint friction parameters from one log.

For a serial arm with a kinematic chain (a robot file made from a URDF) and a log with q (q̇)
and a measured joint torque, the torque of every joint at every sample is linear in the
parameters (Khalil & Dombre 2002, ch. 12; Swevers et al. 1997; Gaz et al., RA-L 2019)::

    τ_k = Y_b(q_k, q̇_k, q̈_k) β + F(q̇_k) φ + e_k

with Y_b the joint-torque regressor (Pinocchio's ``computeJointTorqueRegressor``) on the base
parameters β (:mod:`mrrtool.dynamics.base_parameters`) and F the friction columns of each joint
(:mod:`mrrtool.dynamics.friction`; the thesis's joint model Eq. (2.22) without its load terms is
one of them). q̈ (and q̇ when the log has none) come from a zero-phase low-pass filter
(:mod:`mrrtool.dynamics.derivatives`). ``inertia="urdf"`` keeps the URDF's inertial parameters
instead: τ − RNEA(q, q̇, q̈) = F(q̇) φ, friction only.

Estimator: weighted least squares in two steps (Gautier): ordinary least squares, then every
joint's rows weighted by the inverse of its residual standard deviation, as the joints' torque
ranges and noise differ. A joint's samples slower than ``v_min`` are left out of the fit (near
q̇ = 0 friction is not a function of q̇ and the filtered q̇ may have the wrong sign); they are kept
in the validation. The last ``holdout`` fraction of the log is not used for the fit and validates
it: per joint the rms of the torque prediction error and the % of the torque's variance explained.
With ``max_samples`` fit samples or more the fit uses every k-th one (the filtered signals are
band-limited far below the sample rate, so little is lost).

95 % intervals: 1.96 × the standard deviations of the larger, per parameter, of the classical
covariance s²(AᵀA)⁻¹ and a sandwich covariance whose middle is the batch-means covariance of the
score over time blocks (all joints of a block together) longer than the residuals' correlation
time: the residuals are coloured (filtering, model error), so the classical one alone is too narrow.

Excitation: parameters the log does not excite make the (column-scaled) design ill-conditioned;
above ``COND_MAX`` the fit refuses (NotConverged) naming the joints of the least-determined
parameters; a joint that does not move both ways faster than ``v_min`` for at least
``MIN_DIRECTION_SAMPLES`` samples is refused by name before that.

Physical consistency (``inertia="identify"``): :mod:`mrrtool.dynamics.consistency` checks the
standard parameters nearest to the URDF's that reproduce β; violations are warnings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import BadInput, InvalidParameter, MissingSignal, NotConverged
from ..log import JointLog
from ..results import envelope, table
from ..robot import RobotModel
from . import friction as fr
from .base_parameters import BaseParameters, base_parameters
from .consistency import Consistency, consistent_body
from .derivatives import filtered_derivatives
from .options import OPTIONS as OPTIONS  # declared apart from the fit: no numpy at --help
from .options import SCHEMA
from .rigid_body import RigidBody, pinocchio

COND_MAX = 1e6  # condition number of the column-scaled weighted design above which the fit refuses
MIN_DIRECTION_SAMPLES = 50  # samples a joint needs moving each way (faster than v_min)
WIDE_INTERVAL = 0.5  # warn when a friction parameter's 95 % half-width exceeds this fraction of it
Z95 = 1.959963984540054
WHAT = "identify-dynamics"

# --------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class JointDynamics:
    """One joint's identified friction, link side.

    Attributes
    ----------
    name : str
    values : dict of str to float
        ``Fc_pos``, ``Fc_neg``, ``B_pos``, ``B_neg`` (magnitudes; τ_f = Fc_pos + B_pos q̇ for
        q̇ > 0, −Fc_neg + B_neg q̇ for q̇ < 0) and the model's own parameters (``Fc``, ``B``,
        ``Fs``, ``Ftau``, ``offset``).
    ci95 : dict of str to (float, float) or None
        95 % interval of each value; None for ``Ftau`` (chosen from a grid).
    n_samples : int
        The joint's samples used in the fit.
    rms_fit : float
        Rms of the joint's torque residual on the fit samples, N·m.
    """

    name: str
    values: dict
    ci95: dict
    n_samples: int
    rms_fit: float

    def to_dict(self) -> dict:
        """JSON form."""
        return {"name": self.name, **self.values, "n_samples": self.n_samples, "rms_fit": self.rms_fit,
                "ci95": {k: None if v is None else list(v) for k, v in self.ci95.items()}}


@dataclass(frozen=True)
class JointValidation:
    """One joint's torque prediction on the held-out samples.

    Attributes
    ----------
    name : str
    rms : float
        Rms of measured − predicted torque, N·m.
    explained_percent : float
        100 (1 − Σ error² / Σ (τ − mean τ)²).
    torque_rms : float
        Rms of the measured torque about its mean, N·m (what there was to explain).
    """

    name: str
    rms: float
    explained_percent: float
    torque_rms: float

    def to_dict(self) -> dict:
        """JSON form."""
        return {"name": self.name, "rms": self.rms, "explained_percent": self.explained_percent,
                "torque_rms": self.torque_rms}


@dataclass(frozen=True)
class DynamicsFit:
    """The result of :func:`identify_dynamics` (schema ``mrrtool.dynamics/1``).

    Attributes
    ----------
    robot : str
    chain : dict
        ``base``, ``tip``, ``urdf_sha256`` of the robot's chain.
    friction_model, inertia, torque_signal : str
    filter : dict
        ``cutoff_hz``, ``order``, ``rate_hz``, ``resampled``.
    joints : tuple of JointDynamics
    base_parameters : dict or None
        ``names``, ``values``, ``ci95``, ``urdf`` (β of the URDF's inertials); None for ``inertia="urdf"``.
    consistency : Consistency or None
        The physically consistent body nearest to β and the URDF; None for ``inertia="urdf"``.
    condition_number : float
        Of the column-scaled weighted design.
    validation : tuple of JointValidation
        Empty when ``holdout`` is 0.
    samples : dict
        ``fit``, ``validation``, ``step`` (decimation), ``t_split`` (s from the log's start).
    warnings, notes : tuple of str
    inputs : tuple of str
    """

    robot: str
    chain: dict
    friction_model: str
    inertia: str
    torque_signal: str
    filter: dict
    joints: tuple[JointDynamics, ...]
    base_parameters: dict | None
    consistency: Consistency | None
    condition_number: float
    validation: tuple[JointValidation, ...]
    samples: dict
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    inputs: tuple[str, ...] = field(default=())

    def joint(self, name: str) -> JointDynamics:
        """The joint called ``name``."""
        return next(j for j in self.joints if j.name == name)

    def to_dict(self) -> dict:
        """JSON form, schema ``mrrtool.dynamics/1`` (docs/cli.md)."""
        return {
            **envelope(SCHEMA, self.inputs),
            "robot": self.robot, "chain": self.chain, "friction_model": self.friction_model,
            "inertia": self.inertia, "torque_signal": self.torque_signal, "filter": self.filter,
            "samples": self.samples, "condition_number": self.condition_number,
            "joints": [j.to_dict() for j in self.joints],
            "base_parameters": self.base_parameters,
            "consistency": None if self.consistency is None else self.consistency.to_dict(),
            "validation": None if not self.validation else {
                "t_start": self.samples["t_split"], "joints": [v.to_dict() for v in self.validation]},
            "warnings": list(self.warnings), "notes": list(self.notes),
        }

    def to_dataframe(self):
        """One row per joint: the friction values, ``ci95.*`` and the validation (pandas)."""
        rows = [j.to_dict() for j in self.joints]
        for row, v in zip(rows, self.validation):
            row["validation"] = v.to_dict()
        return table(rows)


# --------------------------------------------------------------------------------------
# the fit


@dataclass(frozen=True)
class _Samples:
    """The filtered log on the fit or validation samples, chain order."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray

    def take(self, index) -> _Samples:
        return _Samples(self.t[index], self.q[index], self.dq[index], self.ddq[index], self.tau[index])


def identify_dynamics(log: JointLog, robot: RobotModel, *, inputs: tuple = (), friction: str = "asymmetric",
                      inertia: str = "identify", holdout: float = 0.3, torque: str = "auto",
                      cutoff: float | None = None, v_min: float = 0.02, sigmoid_velocity: float = 0.05,
                      max_samples: int = 20000) -> DynamicsFit:
    """Identify the base inertial parameters and each joint's friction of a chain robot from ``log``.

    Parameters
    ----------
    log : JointLog
        Needs q (q̇ optional) and a measured torque (``tau_s``, or ``tau_cmd`` with the robot's gear
        ratios) of every joint of the robot's chain.
    robot : RobotModel
        With a kinematic chain (``RobotModel.chain``: a robot file made from a URDF).
    inputs : the log's paths, for the result's provenance.
    friction, inertia, holdout, torque, cutoff, v_min, sigmoid_velocity, max_samples
        ``OPTIONS`` (module docstring).

    Returns
    -------
    DynamicsFit

    Raises
    ------
    BadInput
        The robot has no chain, the log lacks one of its joints or a torque (MissingSignal).
    NotConverged
        The log does not excite the parameters (named joints).
    UsageError
        Pinocchio is not installed.
    """
    where = log.meta.get("source", "log")
    pinocchio(WHAT)
    chain = getattr(robot, "chain", None)
    if chain is None:
        raise BadInput(f"robot {robot.name} has no kinematic chain: {WHAT} needs the arm's joint origins, axes "
                       "and link inertias, which a robot file made from the arm's URDF carries")
    names = chain.joint_names
    missing = [n for n in names if n not in log.joint_names]
    if missing:
        raise BadInput(f"{where}: the log has no joint {', '.join(map(repr, missing))} of robot {robot.name}'s chain "
                       f"(log joints {list(log.joint_names)})")
    columns = [log.joint_names.index(n) for n in names]
    log.require("q", what=WHAT)
    tau, torque_signal = _torque(log, robot, names, columns, torque, where)
    assert log.q is not None
    dq = None if log.dq is None else log.dq[:, columns]
    try:
        d = filtered_derivatives(log.t, log.q[:, columns], dq, cutoff, {"tau": tau}, where)
    except InvalidParameter as err:
        raise InvalidParameter("cutoff", err.problem) from None
    every = _Samples(d.t, d.q, d.dq, d.ddq, d.signals["tau"])
    n_all = len(every.t)
    n_fit = n_all if holdout == 0 else int(round((1 - holdout) * n_all))
    if holdout > 0 and n_all - n_fit < 10:
        raise BadInput(f"{where}: {n_all - n_fit} samples left for validation; the log is too short for holdout={holdout}")
    step = max(1, math.ceil(n_fit / max_samples))
    fit_samples = every.take(slice(0, n_fit, step))
    body = RigidBody.of(chain, WHAT)
    notes = [f"q'' (and q') from a 4th-order zero-phase Butterworth low-pass at {d.cutoff_hz:.3g} Hz"
             + (" after resampling the irregular time steps onto a uniform grid" if d.resampled else "")]
    if step > 1:
        notes.append(f"fit on every {step}th sample ({len(fit_samples.t)} samples)")
    base = base_parameters(body) if inertia == "identify" else None
    fit = _fit(body, base, fit_samples, friction, v_min, sigmoid_velocity, names, where)
    warnings = list(fit.warnings)
    checks = None
    base_dict = None
    if base is not None:
        beta = fit.theta[: base.n]
        beta_ci = fit.half[: base.n]
        prior = body.parameters()
        links = tuple(j.child or j.name for j in chain.joints)
        checks = consistent_body(base.projection(len(prior)), beta, beta_ci, prior, links, base.names)
        if not checks.consistent:
            warnings.append(f"no physically consistent body reproduces the identified base parameters within their "
                            f"95 % intervals (worst {checks.worst[0]}: {checks.worst_sigma:.3g} half-widths off; "
                            f"{len(checks.worst)} outside): the model or the data are at fault")
        base_dict = {"names": list(base.names), "values": beta.tolist(),
                     "ci95": [[float(b - h), float(b + h)] for b, h in zip(beta, beta_ci)],
                     "urdf": base.of(prior).tolist()}
    validation = () if n_fit >= n_all else _validate(body, base, fit, every.take(slice(n_fit, None)), friction,
                                                     sigmoid_velocity, names)
    rate = 1.0 / float(np.median(np.diff(d.t)))
    return DynamicsFit(
        robot=robot.name, chain={"base": chain.base, "tip": chain.tip, "urdf_sha256": chain.urdf_sha256},
        friction_model=friction, inertia=inertia, torque_signal=torque_signal,
        filter={"kind": "butterworth zero-phase (filtfilt)", "order": 4, "cutoff_hz": d.cutoff_hz,
                "rate_hz": rate, "resampled": d.resampled},
        joints=fit.joints, base_parameters=base_dict, consistency=checks, condition_number=fit.cond,
        validation=validation,
        samples={"fit": len(fit_samples.t), "validation": n_all - n_fit, "step": step,
                 "t_split": float(every.t[min(n_fit, n_all - 1)] - log.t[0])},
        warnings=tuple(warnings), notes=tuple(notes), inputs=tuple(str(p) for p in inputs))


def _torque(log: JointLog, robot: RobotModel, names, columns, torque: str, where: str) -> tuple[np.ndarray, str]:
    """The measured link-side joint torque in chain order, and what it is."""
    if torque == "tau_s" or (torque == "auto" and log.tau_s is not None):
        log.require("tau_s", what=WHAT)
        assert log.tau_s is not None
        return log.tau_s[:, columns], "tau_s"
    if log.tau_cmd is None:
        raise MissingSignal(f"{where}: {WHAT} needs a measured joint torque, tau_s (link side) or tau_cmd (with the "
                            f"robot's gear ratios), but the log has only [{', '.join(log.signals) or 'none'}]",
                            signals=("tau_s",) if torque == "auto" else ("tau_cmd",))
    ratios = np.array([robot.joint(n).gear_ratio if n in robot.joint_names else math.nan for n in names])
    if not np.all(np.isfinite(ratios)):
        bad = [n for n, r in zip(names, ratios) if not np.isfinite(r)]
        raise BadInput(f"robot {robot.name}: no gear ratio for joint {', '.join(bad)}; tau_cmd (motor side) needs it "
                       "to give the link-side torque")
    return log.tau_cmd[:, columns] * ratios, "tau_cmd*gear_ratio"


@dataclass(frozen=True)
class _Fit:
    theta: np.ndarray
    half: np.ndarray
    ftau: np.ndarray
    joints: tuple[JointDynamics, ...]
    cond: float
    warnings: tuple[str, ...]


def _design(body: RigidBody, base: BaseParameters | None, s: _Samples, model: str, sigmoid_velocity: float,
            ftau: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """(N, n, p) design, (N, n) target and the owner joint of each column (``-1`` for none)."""
    n = body.n_joints
    k = len(fr.PARAMETERS[model])
    blocks, owners = [], []
    if base is None:
        target = s.tau - body.inverse_dynamics(s.q, s.dq, s.ddq)
    else:
        Y = body.regressor(s.q, s.dq, s.ddq)[:, :, base.independent]
        blocks.append(Y)
        owners += [int(i) // 10 for i in base.independent]
        target = s.tau
    F = np.zeros((len(s.t), n, n * k))
    for j in range(n):
        F[:, j, j * k:(j + 1) * k] = fr.columns(model, s.dq[:, j], sigmoid_velocity, float(ftau[j]))
    owners += [j for j in range(n) for _ in range(k)]
    return np.concatenate([*blocks, F], axis=2), target, owners


def _fit(body: RigidBody, base: BaseParameters | None, s: _Samples, model: str, v_min: float,
         sigmoid_velocity: float, names: tuple[str, ...], where: str) -> _Fit:
    n = body.n_joints
    moving = np.abs(s.dq) > v_min
    _check_directions(s.dq, moving, v_min, names, where)
    ftau = np.full(n, 100.0)
    A, y, owners = _design(body, base, s, model, sigmoid_velocity, ftau)
    rows = moving.reshape(-1)
    A2, y2 = A.reshape(-1, A.shape[2])[rows], y.reshape(-1)[rows]
    joint_of_row = np.tile(np.arange(n), len(s.t))[rows]
    time_of_row = np.repeat(np.arange(len(s.t)), n)[rows]
    if A2.shape[0] < 2 * A2.shape[1]:
        raise NotConverged(f"{where}: {A2.shape[0]} torque samples of moving joints for {A2.shape[1]} parameters; "
                           f"{WHAT} needs a longer log")
    theta, w = _wls(A2, y2, joint_of_row, n)
    if model == "thesis":
        theta, w, ftau, A2 = _stribeck(body, base, s, sigmoid_velocity, rows, y2, joint_of_row, A2, w, ftau)
    Aw = A2 * w[joint_of_row, None]
    cond = _check_excitation(Aw, owners, names, where)
    residual = y2 - A2 @ theta
    cov = _covariance(Aw, residual * w[joint_of_row], time_of_row)
    half = Z95 * np.sqrt(np.maximum(np.diag(cov), 0.0))
    k = len(fr.PARAMETERS[model])
    offset = 0 if base is None else base.n
    joints, warnings = [], []
    for j, name in enumerate(names):
        sl = slice(offset + j * k, offset + (j + 1) * k)
        own = dict(zip(fr.PARAMETERS[model], theta[sl].tolist()))
        own_ci = {p: (v - h, v + h) for (p, v), h in zip(own.items(), half[sl].tolist())}
        values = {**fr.directional(model, own), **own}
        ci: dict[str, tuple[float, float] | None] = {**fr.directional(model, own_ci), **own_ci}
        if model == "thesis":
            values["Ftau"] = float(ftau[j])
            ci["Ftau"] = None
        mine = joint_of_row == j
        rms = float(np.sqrt(np.mean(residual[mine] ** 2)))
        joints.append(JointDynamics(name, values, ci, int(mine.sum()), rms))
        for p, (lo, hi) in own_ci.items():
            v = own[p]
            if p != "offset" and v < 0:
                warnings.append(f"joint {name}: {p} = {v:.4g} is negative (not a friction); the model does not fit "
                                "this joint's torque")
            elif p != "offset" and (hi - lo) / 2 > WIDE_INTERVAL * abs(v):
                warnings.append(f"joint {name}: {p} = {v:.4g} is poorly determined (95 % interval [{lo:.4g}, {hi:.4g}])")
    return _Fit(theta, half, ftau, tuple(joints), cond, tuple(dict.fromkeys(warnings)))


def _wls(A: np.ndarray, y: np.ndarray, joint_of_row: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Two-step weighted least squares: the solution and each joint's weight (1/σ_j)."""
    theta = _lstsq(A, y)
    r = y - A @ theta
    sigma = np.array([np.sqrt(np.mean(r[joint_of_row == j] ** 2)) if np.any(joint_of_row == j) else 1.0
                      for j in range(n)])
    w = 1.0 / np.maximum(sigma, 1e-12 * max(float(sigma.max()), 1e-300))
    return _lstsq(A * w[joint_of_row, None], y * w[joint_of_row]), w


def _lstsq(A: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares by the normal equations of the column-scaled design.

    The columns' units differ by orders of magnitude; scaled, the Gram matrix is well conditioned
    wherever the fit is accepted (``COND_MAX``).
    """
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    As = A / scale
    return np.linalg.lstsq(As.T @ As, As.T @ y, rcond=None)[0] / scale


def _stribeck(body, base, s, sigmoid_velocity, rows, y2, joint_of_row, A2, w, ftau):
    """Fτ per joint from ``fr.STRIBECK_GRID`` by coordinate descent on the weighted residual (thesis model).

    Only joint j's Fs column changes with its Fτ, so each candidate updates one row and column of
    the weighted normal equations.
    """
    k = len(fr.PARAMETERS["thesis"])
    first = (0 if base is None else base.n) + 2  # the Fs column of joint j is first + j k
    dq_rows = s.dq.reshape(-1)[rows]
    sign = np.sign(dq_rows)
    wr = w[joint_of_row]
    Aw, yw = A2 * wr[:, None], y2 * wr
    G, g = Aw.T @ Aw, Aw.T @ yw
    for _ in range(fr.STRIBECK_SWEEPS):
        for j in range(body.n_joints):
            mine = joint_of_row == j
            c = first + j * k
            best = (math.inf, ftau[j])
            v2, signed, A_mine, y_mine = dq_rows[mine] ** 2, sign[mine] * wr[mine], Aw[mine], yw[mine]
            for candidate in fr.STRIBECK_GRID:
                column = np.exp(-candidate * v2) * signed
                G[:, c] = G[c, :] = column @ A_mine
                G[c, c] = column @ column
                g[c] = column @ y_mine
                d = np.sqrt(np.diag(G))
                d[d == 0] = 1.0
                theta = np.linalg.lstsq(G / np.outer(d, d), g / d, rcond=None)[0] / d
                cost = float(theta @ G @ theta - 2 * theta @ g)
                if cost < best[0]:
                    best = (cost, candidate)
            ftau[j] = best[1]
            A2[:, c] = np.where(mine, np.exp(-ftau[j] * dq_rows ** 2) * sign, 0.0)
            Aw[:, c] = A2[:, c] * wr
            G[:, c] = G[c, :] = Aw.T @ Aw[:, c]
            g[c] = Aw[:, c] @ yw
    theta, w = _wls(A2, y2, joint_of_row, body.n_joints)
    return theta, w, ftau, A2


def _check_directions(dq: np.ndarray, moving: np.ndarray, v_min: float, names, where: str) -> None:
    """Refuse joints that do not move both ways faster than ``v_min`` often enough."""
    short = []
    for j, name in enumerate(names):
        for direction, label in ((1, "positive"), (-1, "negative")):
            count = int(np.sum(moving[:, j] & (np.sign(dq[:, j]) == direction)))
            if count < MIN_DIRECTION_SAMPLES:
                short.append(f"{name} ({count} samples {label})")
    if short:
        raise NotConverged(f"{where}: too little excitation: joints {', '.join(short)} move faster than "
                           f"{v_min:g} rad/s in fewer than {MIN_DIRECTION_SAMPLES} samples; {WHAT} needs every "
                           "joint of the chain moving both ways (an exciting trajectory)")


def _check_excitation(Aw: np.ndarray, owners: list[int], names, where: str) -> float:
    """The condition number of the column-scaled design; NotConverged above ``COND_MAX`` naming the joints."""
    scale = np.linalg.norm(Aw, axis=0)
    if np.any(scale == 0):
        dead = sorted({names[owners[i]] for i in np.flatnonzero(scale == 0) if owners[i] >= 0})
        raise NotConverged(f"{where}: too little excitation: parameters of joints {', '.join(dead)} do not act on "
                           "any torque of the log")
    As = Aw / scale
    eigenvalues, vectors = np.linalg.eigh(As.T @ As)  # ascending; singular values squared
    eigenvalues = np.maximum(eigenvalues, 0.0)
    cond = float(np.sqrt(eigenvalues[-1] / eigenvalues[0])) if eigenvalues[0] > 0 else math.inf
    if cond > COND_MAX:
        weak = vectors[:, np.sqrt(eigenvalues) < np.sqrt(eigenvalues[-1]) / COND_MAX]
        involved = np.flatnonzero(np.max(np.abs(weak), axis=1) > 0.3)
        joints = sorted({names[owners[i]] for i in involved if owners[i] >= 0}, key=list(names).index)
        raise NotConverged(f"{where}: too little excitation: condition number {cond:.3g} of the scaled regressor "
                           f"(above {COND_MAX:.0e}); the least determined parameters belong to joints "
                           f"{', '.join(joints)}: {WHAT} needs a trajectory exciting them (e.g. a Fourier excitation)")
    return cond


def _covariance(Aw: np.ndarray, rw: np.ndarray, time_of_row: np.ndarray) -> np.ndarray:
    """max(classical, batch-means sandwich) per parameter (module docstring), correlations of the sandwich."""
    m, p = Aw.shape
    Ainv = np.linalg.pinv(Aw.T @ Aw)
    dof = max(m - p, 1)
    classical = float(rw @ rw) / dof * Ainv
    block = _block_samples(rw, time_of_row)
    groups = time_of_row // block
    n_blocks = int(groups[-1]) + 1
    if n_blocks < 2 * p:
        return classical * block
    starts = np.flatnonzero(np.diff(groups, prepend=-1))  # rows are in time order: blocks are contiguous
    score = np.add.reduceat(Aw * rw[:, None], starts, axis=0)
    sandwich = Ainv @ (score.T @ score) @ Ainv * (m / dof)
    d = np.sqrt(np.maximum(np.diag(sandwich), 1e-300))
    scale = np.sqrt(np.maximum(np.diag(classical), np.diag(sandwich))) / d
    return sandwich * np.outer(scale, scale)


def _block_samples(rw: np.ndarray, time_of_row: np.ndarray) -> int:
    """10 × the lag (samples) where the residual's autocorrelation first drops below 1/e, in [20, N/20]."""
    n_time = int(time_of_row[-1]) + 1
    series = np.bincount(time_of_row, weights=rw, minlength=n_time)  # a sample's joints summed: one series in time
    x = series - series.mean()
    size = 1 << int(np.ceil(np.log2(2 * len(x))))
    spectrum = np.fft.rfft(x, size)
    acf = np.fft.irfft(spectrum * np.conj(spectrum), size)[: len(x)]
    if acf[0] <= 0:
        return 1
    below = np.flatnonzero(acf / acf[0] < math.exp(-1.0))
    lag = int(below[0]) if below.size else len(x)
    return int(min(max(20, 10 * lag), max(n_time // 20, 1)))


def _validate(body, base, fit: _Fit, s: _Samples, model: str, sigmoid_velocity: float, names) -> tuple[JointValidation, ...]:
    """Torque prediction on the held-out samples (all of them, slow ones too)."""
    A, y, _ = _design(body, base, s, model, sigmoid_velocity, fit.ftau)
    error = y - A @ fit.theta
    out = []
    for j, name in enumerate(names):
        spread = float(np.sum((s.tau[:, j] - s.tau[:, j].mean()) ** 2))
        sse = float(np.sum(error[:, j] ** 2))
        out.append(JointValidation(name, float(np.sqrt(sse / len(error))),
                                   100.0 * (1.0 - sse / spread) if spread > 0 else math.nan,
                                   float(np.sqrt(spread / len(error)))))
    return tuple(out)
