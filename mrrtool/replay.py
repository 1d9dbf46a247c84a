"""Controller replay over recorded logs (thesis sec. 3.3–3.4: the working-mode controllers).

- ``replay_open_loop``: recompute u_i and τ_i of Eq. (3.11)–(3.35) (and the passive law (3.7))
  sample by sample from the logged q, q̇, τ_s, q_des and mode, with given gains and nominal
  parameters; compare with the logged τ_cmd per joint (RMS, max). A log of our own simulator
  replays to numerical precision because both run the same kernel (``control.controller_step``)
  on the same samples. Gains, dead bands, nominal friction and F_m default to those recorded in
  the log's meta ``controller`` (our simulator writes them), else to ``Gains()`` and the robot's.
  Samples in torque mode (open-loop commands, not reconstructible) are replayed as logged and
  left out of the comparison.
- ``replay_closed_loop``: resimulate; drive the built-in plant (``sim.plant``) with the
  logged q_des and modes and the chosen gains; the external torques of the log's truth
  (``tau_ext_<joint>``) are applied when present. Reports tracking error per joint.
- ``passive_analysis``: Table 3.1 from a passive-test log: per push, the external torque when
  the joint starts to turn, read from the torque sensor (quasi-static: |τ_s| = |τ_ext| while the
  motor sticks), with and without compensation, the ratio b/a and the reduction per direction;
  F_m per direction identified from those breakaways, F_m = (a − b)/γ, with its 95 % interval,
  and the reduction computed from it next to the thesis's Table 3.1.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .control import Gains, PassiveParams, controller_arrays
from .display import Displayed
from .errors import BadInput, InvalidParameter, MissingSignal
from .log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE, JointLog
from .replay_options import PASSIVE_OPTIONS as PASSIVE_OPTIONS  # declared apart: no numpy at --help
from .replay_options import REPLAY_OPTIONS as REPLAY_OPTIONS
from .results import envelope, table
from .robot import Friction, Joint, RobotModel, robot_for_log

SCHEMA = "mrrtool.replay/1"
# Thesis Table 3.1 (base joint of the MRR): external torque (N·m) without (a) and with (b)
# compensation, and the reduction 1 − b/a it reports.
THESIS_TABLE_3_1 = {"positive": {"without": 36.3, "with": 7.6, "reduction": 0.79},
                    "negative": {"without": 36.2, "with": 5.7, "reduction": 0.84}}


@dataclass(frozen=True)
class JointReplay:
    """The replay figures of one joint.

    Attributes
    ----------
    name : str
        Joint name.
    n_compared : int
        Open loop: samples whose command was compared (not in torque mode; 0 without a logged
        τ_cmd). Resimulation: samples in active mode.
    tau_rms_diff, tau_max_diff : float or None
        RMS and max |recomputed − logged τ_cmd|, N·m, motor side (open loop); None when
        resimulating or without a logged τ_cmd.
    tracking_rms_deg, tracking_max_deg : float or None
        RMS and max tracking error q − q_des over the active samples, degrees: the logged run's
        (open loop) or the resimulated run's; None without active samples.
    logged_tracking_rms_deg, logged_tracking_max_deg : float or None
        Resimulation: the logged run's tracking error over the same samples, degrees; None for
        the open-loop replay.
    """

    name: str
    n_compared: int
    tau_rms_diff: float | None
    tau_max_diff: float | None
    tracking_rms_deg: float | None
    tracking_max_deg: float | None
    logged_tracking_rms_deg: float | None = None
    logged_tracking_max_deg: float | None = None

    def to_dict(self) -> dict:
        """The joint's figures as a JSON-ready dict of its fields."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False, repr=False)
class ReplayResult(Displayed):
    """Open-loop or closed-loop replay.

    Arrays (N, n) are kept for plots, not serialised.

    Attributes
    ----------
    kind : str
        ``open-loop`` (:func:`replay_open_loop`) or ``resimulate`` (:func:`replay_closed_loop`).
    robot : str
        Name of the robot replayed.
    joints : tuple of JointReplay
        Per joint figures, in the log's order.
    gains : Gains
        The controller gains used (recorded or default, with the overrides).
    t : (N,) ndarray
        Sample times, s.
    q : (N, n) ndarray
        Joint angles, rad: the logged ones (open loop) or the resimulated ones.
    q_des : (N, n) ndarray
        The logged desired joint angles, rad.
    tau_s : (N, n) ndarray
        Joint torque-sensor readings, N·m, link side: logged (open loop) or resimulated.
    tau_logged : (N, n) ndarray or None
        The logged motor torque command, N·m, motor side; None when the log has none.
    tau_replayed : (N, n) ndarray
        The recomputed (open loop) or resimulated motor torque command, N·m, motor side.
    joint_names : tuple of str
        The joints, in column order.
    notes : tuple of str
        Remarks on the replay (defaults used, truth applied, non-uniform steps).
    inputs : tuple of str
        Input paths recorded in the result.
    settings : dict
        ``overrides`` and, when resimulating, ``friction``, ``noise`` and ``seed``.
    error : (N, n) ndarray
        Tracking error q − q_des, rad (property).
    """

    kind: str  # "open-loop" | "resimulate"
    robot: str
    joints: tuple[JointReplay, ...]
    gains: Gains
    t: np.ndarray
    q: np.ndarray
    q_des: np.ndarray
    tau_s: np.ndarray
    tau_logged: np.ndarray | None
    tau_replayed: np.ndarray
    joint_names: tuple[str, ...]
    notes: tuple[str, ...] = ()
    inputs: tuple = ()
    settings: dict = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        """Tracking error q − q_des, rad."""
        return self.q - self.q_des

    def to_dataframe(self):
        """One row per joint (index: name): compared samples, torque differences, tracking errors."""
        return table(self.to_dict()["joints"])

    def to_dict(self) -> dict:
        """The replay as a JSON-ready document (schema ``mrrtool.replay/1``; arrays left out)."""
        d = envelope(SCHEMA, self.inputs)
        d.update({"kind": self.kind, "robot": self.robot, "gains": self.gains.to_dict(),
                  "settings": self.settings, "joints": [j.to_dict() for j in self.joints],
                  "notes": list(self.notes)})
        return d


def _stats(x: np.ndarray) -> tuple[float | None, float | None]:
    """RMS and max |x|; (None, None) for no samples."""
    if x.size == 0:
        return None, None
    return float(np.sqrt(np.mean(x * x))), float(np.max(np.abs(x)))


def controller_settings(log: JointLog, robot: RobotModel, overrides: dict | None = None
                        ) -> tuple[Gains, PassiveParams, RobotModel, dict | None]:
    """Gains, passive dead bands, nominal robot and F_m for replaying ``log``.

    Recorded in the log's meta ``controller`` when present, else defaults; ``overrides``
    ({name: value}) on top.

    Parameters
    ----------
    log : JointLog
        The log; only its ``meta["controller"]`` is read.
    robot : RobotModel
        The robot (restricted to the log's joints); its friction is the default nominal one.
    overrides : dict, optional
        Gain overrides (:meth:`Gains.with_overrides`).

    Returns
    -------
    gains : Gains
        The controller gains.
    passive : PassiveParams
        The passive-mode dead bands.
    nominal : RobotModel
        ``robot`` with the recorded nominal friction, if any.
    compensation : dict or None
        Recorded F_m (positive, negative) per joint, N·m, motor side; None: the robot's.

    Raises
    ------
    InvalidParameter
        ``overrides`` names an unknown gain or a value out of range.
    """
    recorded = log.meta.get("controller")
    rec: dict = recorded if isinstance(recorded, dict) else {}
    gains = Gains()
    if isinstance(rec.get("gains"), dict):
        known = {k: v for k, v in rec["gains"].items() if k in {f.name for f in dataclasses.fields(Gains)}}
        gains = dataclasses.replace(gains, **known)
    gains = gains.with_overrides(overrides or {})
    passive = PassiveParams(**rec["passive"]) if isinstance(rec.get("passive"), dict) else PassiveParams()
    nominal = robot
    if isinstance(rec.get("nominal_friction"), dict):
        fr = {k: Friction(**v) for k, v in rec["nominal_friction"].items() if k in robot.joint_names}
        nominal = robot.with_friction(fr)
    comp = None
    if isinstance(rec.get("compensation"), dict):
        comp = {k: tuple(v) for k, v in rec["compensation"].items() if k in robot.joint_names}
    return gains, passive, nominal, comp


def replay_open_loop(log: JointLog, robot: RobotModel, *, overrides: dict | None = None,
                     inputs: tuple = ()) -> ReplayResult:
    """Recompute τ_i (Eq. 3.11) from the logged signals and compare with the logged τ_cmd.

    Parameters
    ----------
    log : JointLog
        Needs q, dq, tau_s, q_des (and tau_cmd for the comparison); mode defaults to active.
    robot : RobotModel
        Gear ratios, rotor inertias, axes (restricted to the log's joints).
    overrides : dict, optional
        Gain overrides on top of the recorded or default gains, e.g. ``{"lambda": 30}``
        (:meth:`Gains.with_overrides`).
    inputs : tuple
        Input paths recorded in the result's envelope.

    Returns
    -------
    ReplayResult
        ``kind`` "open-loop"; per joint the RMS/max difference between recomputed and logged
        τ_cmd (N·m, motor side; torque-mode samples left out) and the logged tracking error (deg).

    Raises
    ------
    MissingSignal
        q, dq, tau_s or q_des is not in the log.
    InvalidParameter
        ``overrides`` names an unknown gain or a value out of range.
    BadInput
        The log's joints are not in ``robot``, or its drive values are placeholders.

    References
    ----------
    Thesis Eq. (3.11), (3.15)–(3.35) (active mode) and (3.7) (passive mode).

    Examples
    --------
    A log of the built-in simulator replays to its own commands exactly:

    >>> from mrrtool.replay import replay_open_loop
    >>> from mrrtool.robot import load_robot
    >>> from mrrtool.sim.scenarios import fault_experiment
    >>> log = fault_experiment(duration=0.2, noise="none")
    >>> result = replay_open_loop(log, load_robot("mrr-2link"))
    >>> [(j.name, j.n_compared, j.tau_max_diff) for j in result.joints]
    [('j1', 201, 0.0), ('j2', 201, 0.0)]
    >>> replay_open_loop(log, load_robot("mrr-2link"), overrides={"lambda": 60}).gains.lam
    60.0
    """
    log.require("q", "dq", "tau_s", "q_des", what="the open-loop controller replay")
    assert log.q is not None and log.dq is not None and log.tau_s is not None and log.q_des is not None
    robot = robot.for_joints(log.joint_names, log.meta.get("source", "log"))
    robot.require_values("controller replay")
    gains, passive, nominal, comp = controller_settings(log, robot, overrides)
    P, TH, THK = controller_arrays(robot, gains, passive, nominal, comp)
    N, n = log.q.shape
    mode = log.mode if log.mode is not None else np.full((N, n), float(MODE_ACTIVE))
    tau_ff = log.tau_cmd if log.tau_cmd is not None else np.zeros((N, n))
    comp_on = _compensation_on(log, mode)
    from .control_kernels import run_controller  # numba: imported where the kernel runs

    tau, u, e = run_controller(P, TH, THK, log.t, mode, log.q, log.dq, log.tau_s, log.q_des, tau_ff, comp_on)
    notes = []
    joints = []
    track = log.q - log.q_des
    for i, name in enumerate(log.joint_names):
        active = mode[:, i] == MODE_ACTIVE
        tr = _stats(np.rad2deg(track[active, i]))
        diff: tuple[float | None, float | None]
        if log.tau_cmd is None:
            diff = (None, None)
            m = 0
        else:
            keep = mode[:, i] != MODE_TORQUE
            diff = _stats(tau[keep, i] - log.tau_cmd[keep, i])
            m = int(keep.sum())
        joints.append(JointReplay(name, m, diff[0], diff[1], tr[0], tr[1]))
    if log.tau_cmd is None:
        notes.append("the log has no tau_cmd: recomputed commands only, nothing to compare with")
    if not isinstance(log.meta.get("controller"), dict):
        notes.append("no controller settings recorded in the log: default gains and the robot's nominal friction")
    return ReplayResult("open-loop", robot.name, tuple(joints), gains, log.t, log.q, log.q_des, log.tau_s,
                        log.tau_cmd, tau, log.joint_names, tuple(notes), tuple(inputs),
                        {"overrides": dict(overrides or {})})


def _compensation_on(log: JointLog, mode: np.ndarray) -> np.ndarray:
    """Passive compensation on/off per sample.

    From the passive-test phases when recorded (``compensation`` false → off during the phase
    and the rest after it), else on.
    """
    comp = np.ones(mode.shape)
    phases = log.meta.get("phases")
    joint = log.meta.get("passive_joint")
    if isinstance(phases, list) and phases and joint in log.joint_names:
        i = log.joint_names.index(joint)
        starts = [p["t_start"] for p in phases] + [np.inf]
        for p, nxt in zip(phases, starts[1:]):
            m = (log.t >= p["t_start"]) & (log.t < nxt)
            comp[m, i] = 1.0 if p.get("compensation", True) else 0.0
        first = log.t < phases[0]["t_start"]
        comp[first, i] = 1.0 if phases[0].get("compensation", True) else 0.0
    return np.ascontiguousarray(comp)


def replay_closed_loop(log: JointLog, robot: RobotModel, *, overrides: dict | None = None,
                       friction: str = "static", noise: str = "realistic", seed: int | None = None,
                       inputs: tuple = ()) -> ReplayResult:
    """Drive the built-in plant with the logged q_des (and modes) under the chosen gains.

    The plant's friction is the log's truth ``friction`` when recorded (a simulated log), else
    ``robot``'s; the controller's nominal values come from the log's meta when recorded (as in
    ``replay_open_loop``). External torques: the log's truth series ``tau_ext_<joint>`` when
    present, else none.

    Parameters
    ----------
    log : JointLog
        Needs q_des (and tau_cmd where a joint is in torque mode); mode defaults to active.
    robot : RobotModel
        The plant (restricted to the log's joints).
    overrides : dict, optional
        Gain overrides, as in :func:`replay_open_loop`.
    friction : {"static", "lugre"}
        The plant's friction model.
    noise : {"none", "realistic"}
        The plant's sensor noise.
    seed : int, optional
        Noise seed; default the log's recorded seed (else 0), so a simulated log with unchanged
        gains resimulates to itself.
    inputs : tuple
        Input paths recorded in the result's envelope.

    Returns
    -------
    ReplayResult
        ``kind`` "resimulate"; per joint the tracking error of the resimulated and the logged run
        (deg, over the active samples).

    Raises
    ------
    MissingSignal
        q_des is not in the log, or torque-mode samples without tau_cmd.
    InvalidParameter, BadInput
        As :func:`replay_open_loop`.

    References
    ----------
    Thesis Eq. (3.11), (3.15)–(3.35); the plant model of sec. 3.2.

    Examples
    --------
    >>> from mrrtool.replay import replay_closed_loop
    >>> from mrrtool.robot import load_robot
    >>> from mrrtool.sim.scenarios import fault_experiment
    >>> log = fault_experiment(duration=0.2, noise="none")
    >>> result = replay_closed_loop(log, load_robot("mrr-2link"), noise="none")
    >>> [(j.name, round(j.tracking_max_deg, 6) == round(j.logged_tracking_max_deg, 6)) for j in result.joints]
    [('j1', True), ('j2', True)]
    """
    from .sim.plant import simulate

    log.require("q_des", what="the closed-loop controller replay")
    assert log.q_des is not None
    robot = robot.for_joints(log.joint_names, log.meta.get("source", "log"))
    robot.require_values("controller replay")
    gains, passive, nominal, comp = controller_settings(log, robot, overrides)
    notes = []
    truth_fr = log.truth.get("friction")
    if isinstance(truth_fr, dict) and all(isinstance(truth_fr.get(n), dict) for n in log.joint_names):
        truth_neg = log.truth.get("friction_negative")
        negative = ({n: Friction(**v) for n, v in truth_neg.items() if n in log.joint_names}
                    if isinstance(truth_neg, dict) and all(isinstance(v, dict) for v in truth_neg.values()) else {})
        robot = robot.with_friction({n: Friction(**truth_fr[n]) for n in log.joint_names}, negative)
        notes.append("plant friction: the log's truth values")
    if seed is None:
        seed = int(log.meta.get("seed", 0)) if str(log.meta.get("seed", "0")).lstrip("-").isdigit() else 0
    N, n = log.q_des.shape
    mode = log.mode if log.mode is not None else np.full((N, n), float(MODE_ACTIVE))
    if np.any(mode == MODE_TORQUE) and log.tau_cmd is None:
        raise MissingSignal(f"{log.meta.get('source', 'log')}: torque-mode samples need the logged tau_cmd to resimulate")
    tau_ff = log.tau_cmd if log.tau_cmd is not None else np.zeros((N, n))
    ext = np.zeros((N, n))
    found = [name for name in log.joint_names if f"tau_ext_{name}" in log.truth]
    for i, name in enumerate(log.joint_names):
        if name in found:
            ext[:, i] = log.truth[f"tau_ext_{name}"]
    if found:
        notes.append(f"external torques from the log's truth applied on {', '.join(found)}")
    steps = np.diff(log.t)
    if steps.size and (steps.max() - steps.min()) > 1e-6 * max(steps.mean(), 1e-12) + 1e-9:
        notes.append("the log's time steps are not uniform: the plant follows them as recorded")
    run = simulate(robot, log.t, log.q_des, mode, tau_ff=tau_ff, compensation_on=_compensation_on(log, mode),
                   tau_ext=ext, friction=friction, noise=noise, seed=seed, gains=gains, passive=passive,
                   nominal=nominal, compensation=comp)
    joints = []
    for i, name in enumerate(log.joint_names):
        active = mode[:, i] == MODE_ACTIVE
        tr = _stats(np.rad2deg(run.q[active, i] - log.q_des[active, i]))
        logged = _stats(np.rad2deg(log.q[active, i] - log.q_des[active, i])) if log.q is not None else (None, None)
        joints.append(JointReplay(name, int(active.sum()), None, None, tr[0], tr[1], logged[0], logged[1]))
    return ReplayResult("resimulate", robot.name, tuple(joints), gains, log.t, run.q, log.q_des, run.tau_s,
                        log.tau_cmd, run.tau_cmd, log.joint_names, tuple(notes), tuple(inputs),
                        {"overrides": dict(overrides or {}), "friction": friction, "noise": noise, "seed": seed})


# --------------------------------------------------------------------------------------
# passive analysis (Table 3.1)


@dataclass(frozen=True)
class Push:
    """One push on the passive joint and the torque it took to turn the joint.

    Attributes
    ----------
    name : str
        The push's name (the recorded phase's, else ``push-K``).
    direction : int
        +1 or -1: the direction the push turns the joint.
    compensation : bool
        Whether the passive compensation F_m was on during the push.
    t_start, t_end : float
        The push's span, s.
    moved : bool
        Whether the encoder moved ``motion_threshold`` in the push direction.
    t_move : float or None
        When it did, s; None if it never moved.
    torque : float
        External torque at motion onset (the largest |τ_s − rest level| before it), or the
        largest reached if the joint never moved, N·m, link side.
    truth_torque : float or None
        The largest |τ_ext| of the log's truth before onset, N·m, link side (simulated logs).
    torque_u : float or None
        Standard uncertainty of ``torque`` (sensor noise and sampling), N·m; None if it never
        moved.
    """

    name: str
    direction: int
    compensation: bool
    t_start: float
    t_end: float
    moved: bool
    t_move: float | None
    torque: float  # N·m, link side: torque at motion onset (or the largest reached if it never moved)
    truth_torque: float | None = None
    torque_u: float | None = None  # N·m, standard uncertainty of ``torque`` (sensor noise, sampling)

    def to_dict(self) -> dict:
        """The push as a JSON-ready dict of its fields."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False, repr=False)
class PassiveResult(Displayed):
    """Result of :func:`passive_analysis`: Table 3.1 of a passive-test log.

    Attributes
    ----------
    joint : str
        The passive joint.
    pushes : tuple of Push
        Every push with samples, in the order of the phases (recorded or detected).
    table : dict
        Per direction (``positive``, ``negative``): ``without`` (a) and ``with`` (b) the torque
        to turn the joint, N·m, link side (None if it did not turn, then ``*_max_reached`` holds
        the largest torque reached), ``ratio`` b/a and ``reduction`` 1 − b/a.
    truth : dict
        The log's truth ``breakaway_predicted``, ``compensation`` and ``friction``, where
        present.
    t : (N,) ndarray
        Sample times, s.
    tau_s : (N,) ndarray
        The joint's torque-sensor reading, N·m, link side.
    q : (N,) ndarray
        The joint's angle, rad.
    inputs : tuple of str
        Input paths recorded in the result.
    notes : tuple of str
        Remarks (pushes detected rather than recorded, an assumed gear ratio, a joint that did
        not turn).
    identified : dict
        F_m per direction identified from a and b, with 95 % intervals
        (:func:`identify_compensation`).
    """

    joint: str
    pushes: tuple[Push, ...]
    table: dict  # {direction: {without, with, ratio, reduction}}
    truth: dict
    t: np.ndarray
    tau_s: np.ndarray
    q: np.ndarray
    inputs: tuple = ()
    notes: tuple[str, ...] = ()
    identified: dict = field(default_factory=dict)  # see identify_compensation

    def to_dict(self) -> dict:
        """The analysis as a JSON-ready document (schema ``mrrtool.replay/1``, ``kind`` "passive")."""
        d = envelope(SCHEMA, self.inputs)
        d.update({"kind": "passive", "joint": self.joint, "table": self.table,
                  "pushes": [p.to_dict() for p in self.pushes], "truth": self.truth, "notes": list(self.notes),
                  "identified": self.identified})
        return d


def passive_analysis(log: JointLog, *, joint: str | None = None, motion_threshold: float = 5e-5,
                     robot: RobotModel | None = None, inputs: tuple = ()) -> PassiveResult:
    """External torque needed to turn a passive joint, per direction, without/with compensation.

    Pushes come from the log's meta ``phases`` (our passive-test scenario) or, without them, are
    found as the runs of at least 0.2 s where |τ_s − rest level| exceeds max(0.2 N·m, 10 % of its
    largest value);
    compensation is then "on" when τ_cmd is non-zero during the push. The joint has started to turn
    when the encoder angle has moved ``motion_threshold`` rad (5e-5 rad ≈ 13 counts at γ = 101)
    in the push direction; the torque needed is the largest |τ_s − rest level| before that.
    F_m per direction is then identified from those torques (:func:`identify_compensation`).

    Parameters
    ----------
    log : JointLog
        Needs q and tau_s; a passive-test log of the simulator also carries the phases and truth.
    joint : str, optional
        The passive joint (name or 1-based number); default the log's ``passive_joint``, else the
        one joint in passive mode throughout.
    motion_threshold : float
        Encoder motion (rad) that counts as "the joint turned".
    robot : RobotModel, optional
        Gives the joint's gear ratio γ (for F_m on the motor side); default the robot the log
        records, else ``mrr-2link`` (:func:`mrrtool.robot.robot_for_log`). Its F_m is not used.
    inputs : tuple
        Input paths recorded in the result's envelope.

    Returns
    -------
    PassiveResult
        The pushes and, per direction, the torque without (a) and with (b) compensation (N·m,
        link side), the ratio b/a and the reduction 1 − b/a; ``identified``: F_m per direction
        from a and b, with 95 % intervals (:func:`identify_compensation`).

    Raises
    ------
    MissingSignal
        q or tau_s is not in the log.
    InvalidParameter
        ``joint`` is not given and the log does not tell which joint was passive.
    BadInput
        No push found in the torque sensor, or no such joint.

    References
    ----------
    Thesis sec. 3.3 (passive working mode), Eq. (3.7), Table 3.1.

    Examples
    --------
    The built-in passive test on ``mobile-mrr`` (Table 3.1: 36.3 N·m, reduced by ~79 % / ~84 %):

    >>> from mrrtool.replay import passive_analysis
    >>> from mrrtool.sim.scenarios import passive_test
    >>> result = passive_analysis(passive_test(noise="none"))
    >>> result.joint, {d: (round(row["without"], 1), round(row["reduction"], 2)) for d, row in result.table.items()}
    ('j1', {'positive': (36.5, 0.79), 'negative': (36.5, 0.84)})
    >>> {d: round(result.identified[d]["F_m"], 3) for d in ("positive", "negative")}
    {'positive': 0.285, 'negative': 0.303}
    """
    log.require("q", "tau_s", what="the passive analysis")
    assert log.q is not None and log.tau_s is not None
    name = joint or log.meta.get("passive_joint")
    if name is None:
        if log.mode is not None:
            passive = [n for k, n in enumerate(log.joint_names) if np.all(log.mode[:, k] == MODE_PASSIVE)]
            name = passive[0] if passive else None
        if name is None:
            raise InvalidParameter("joint", "cannot tell which joint was passive (the log records none and no "
                                            "joint is passive throughout); name it")
    i = log.joint_index(name)
    name = log.joint_names[i]
    ts, q = log.tau_s[:, i], log.q[:, i]
    phases = log.meta.get("phases") if log.meta.get("passive_joint") == name else None
    notes = []
    if not phases:
        phases = _detect_pushes(log, i, ts)
        notes.append(f"no recorded phases: {len(phases)} push(es) detected from the torque sensor")
    if not phases:
        raise BadInput(f"{log.meta.get('source', 'log')}: joint {name}: no push found in tau_s "
                       "(expected runs of external torque on a passive joint)")
    pushes: list[Push] = []
    for p in phases:
        m = (log.t >= p["t_start"]) & (log.t < p["t_end"])
        if not m.any():
            continue
        before = (log.t >= p["t_start"] - 0.3) & (log.t < p["t_start"])
        rest = float(np.median(ts[before])) if before.any() else 0.0
        d = int(p["direction"])
        load = -(ts[m] - rest) * d  # push torque in its direction (τ_s = −τ_ext)
        moved_mask = (q[m] - q[m][0]) * d > motion_threshold
        moved = bool(moved_mask.any())
        k = int(np.argmax(moved_mask)) if moved else int(m.sum())
        torque = float(np.max(load[: max(k, 1)]))
        torque_u = _onset_uncertainty(ts[before], log.t[m][:k], load[:k]) if moved else None
        t_move = float(log.t[m][k]) if moved else None
        truth_t = None
        key = f"tau_ext_{name}"
        if key in log.truth and moved:
            truth_t = float(np.max(np.abs(log.truth[key][m][: max(k, 1)])))
        pushes.append(Push(p.get("name", f"push-{len(pushes) + 1}"), d, bool(p.get("compensation", False)),
                           float(p["t_start"]), float(p["t_end"]), moved, t_move, torque, truth_t, torque_u))
    table = {}
    for dname, d in (("positive", 1), ("negative", -1)):
        row = {}
        for key, flag in (("without", False), ("with", True)):
            cand = [p for p in pushes if p.direction == d and p.compensation == flag]
            if cand:
                p = cand[0]
                row[key] = p.torque if p.moved else None
                row[f"{key}_max_reached"] = None if p.moved else p.torque
        a, b = row.get("without"), row.get("with")
        row["ratio"] = b / a if a and b is not None else None
        row["reduction"] = 1 - b / a if a and b is not None else None
        table[dname] = row
        for key in ("without", "with"):
            if f"{key}_max_reached" in row and row[key] is None and row[f"{key}_max_reached"] is not None:
                notes.append(f"{dname} push {key} compensation: the joint did not turn up to "
                             f"{row[f'{key}_max_reached']:.3g} N·m")
    truth = {k: log.truth[k] for k in ("breakaway_predicted", "compensation", "friction") if k in log.truth}
    assumed = robot is None and log.meta.get("robot") is None
    robot = robot_for_log(log, robot)
    jt = robot.joint(name) if name in robot.joint_names else None
    if jt is not None and assumed:
        notes.append(f"F_m with the gear ratio {jt.gear_ratio:g} of robot {robot.name} (the log names none; "
                     "name the robot)")
    if jt is None:
        notes.append(f"robot {robot.name} has no joint {name}: compensation identified link side only "
                     "(no gear ratio); name the robot")
    identified = identify_compensation(pushes, jt, _set_compensation(log, name))
    return PassiveResult(name, tuple(pushes), table, truth, log.t, ts, q, tuple(inputs), tuple(notes), identified)


def _onset_uncertainty(rest: np.ndarray, t: np.ndarray, load: np.ndarray) -> float:
    """Standard uncertainty (N·m) of a breakaway torque read at motion onset.

    The torque sensor's noise (std over the rest before the push) and the sampling, the torque
    rising by rate·Δt between samples (uniform, variance (rate·Δt)²/12; rate over the last
    50 ms).
    """
    noise = float(np.std(rest)) if rest.size > 1 else 0.0
    if t.size < 2:
        return noise
    w = t >= t[-1] - 0.05
    rate = float(np.polyfit(t[w], load[w], 1)[0]) if w.sum() > 1 else 0.0
    step = abs(rate) * float(np.median(np.diff(t)))
    return float(np.hypot(noise, step / np.sqrt(12.0)))


def _set_compensation(log: JointLog, name: str) -> tuple[list[float] | None, str | None]:
    """The F_m [positive, negative] the log's controller ran with, as the log records it."""
    rec = log.meta.get("controller")
    comp = rec.get("compensation") if isinstance(rec, dict) else None
    if isinstance(comp, dict) and name in comp:
        return [float(v) for v in comp[name]], "the log's controller settings"
    return None, None


def identify_compensation(pushes: list[Push] | tuple[Push, ...], joint: Joint | None,
                          set_value: tuple[list[float] | None, str | None] = (None, None)) -> dict:
    """F_m per direction from the breakaway torques without (a) and with (b) compensation.

    A push turns the joint once its torque T (link side, x = T/γ) meets the static friction,
    x + F_m = g_l(x) Fc + Fs (Eq. (2.22), (3.7)): without compensation at a, with the
    feed-forward F_m at b, so F_m = (a − b)/γ − Fc (g_l(a) − g_l(b)). With the thesis's
    passive-mode assumption (payload dependency neglected, Eq. (3.6)) g_l = 1 and
    F_m = (a − b)/γ; the load term is kept when the joint's g1, g2 are not zero and then uses the
    robot's Fc, g1, g2 (identify them with ``identify-friction``) — never its F_m. a's and b's
    common reading bias (the torque still rising until the encoder shows motion) cancels in the
    difference. The reduction 1 − b/a = (a − b)/a is computed from the identified values.
    95 % intervals: ±1.96 standard uncertainties propagated from the pushes' ``torque_u``
    (sensor noise and sampling). The F_m the log's controller ran with is reported next to it
    (``F_m_set``), and the thesis's Table 3.1.

    Parameters
    ----------
    pushes : sequence of Push
        The pushes; the first of each direction without and with compensation are used.
    joint : Joint or None
        Gives γ and, per direction, Fc, g1, g2 (``Joint.directions``); None: link side only.
    set_value : (list of 2 float or None, str or None)
        The F_m [positive, negative] the log's controller ran with (N·m, motor side) and where
        that came from; (None, None) when not recorded.

    Returns
    -------
    dict
        ``gear_ratio``, ``method``, ``set_source`` and per direction ``positive``/``negative``:
        ``F_m`` and ``F_m_ci95`` (N·m motor side; None without the joint),
        ``breakaway_friction`` (a/γ, the identified g_l Fc + Fs), ``compensation_link`` and
        ``compensation_link_ci95`` (a − b, N·m link side), ``reduction`` and
        ``reduction_ci95``, ``F_m_set``, ``thesis_without``, ``thesis_with``, ``thesis_reduction``.
        The identified values are None when either push is missing or did not turn.
    """
    from .friction.model import g_load

    values, source = set_value
    loaded = joint is not None and (joint.friction.g1 != 0 or joint.friction.g2 != 0)
    out: dict = {"gear_ratio": None if joint is None else joint.gear_ratio,
                 "method": "F_m = (a - b)/gamma - Fc (g_l(a) - g_l(b)), Eq. (2.22), (3.7), robot's Fc, g1, g2"
                 if loaded else "F_m = (a - b)/gamma, Eq. (3.6)-(3.7)", "set_source": source}
    frictions = (None, None) if joint is None else joint.directions
    for k, (dname, d) in enumerate((("positive", 1), ("negative", -1))):
        thesis = THESIS_TABLE_3_1[dname]
        row: dict = dict.fromkeys(("F_m", "F_m_ci95", "breakaway_friction", "compensation_link",
                                   "compensation_link_ci95", "reduction", "reduction_ci95"))
        row.update({"F_m_set": values[k] if values else None, "thesis_without": thesis["without"],
                    "thesis_with": thesis["with"], "thesis_reduction": thesis["reduction"]})
        pa = next((p for p in pushes if p.direction == d and not p.compensation), None)
        pb = next((p for p in pushes if p.direction == d and p.compensation), None)
        if pa is not None and pb is not None and pa.moved and pb.moved and pa.torque > 0:
            a, b = pa.torque, pb.torque
            ua, ub = pa.torque_u or 0.0, pb.torque_u or 0.0
            c, uc = a - b, float(np.hypot(ua, ub))
            r, ur = c / a, float(np.hypot(ub / a, b * ua / a ** 2))
            row.update({"compensation_link": c, "compensation_link_ci95": [c - 1.96 * uc, c + 1.96 * uc],
                        "reduction": r, "reduction_ci95": [r - 1.96 * ur, r + 1.96 * ur]})
            fr = frictions[k]
            if joint is not None and fr is not None:
                gam = joint.gear_ratio
                fm = c / gam - fr.Fc * float(g_load(a, gam, fr.g1, fr.g2) - g_load(b, gam, fr.g1, fr.g2))
                # dF_m/da, dF_m/db: (1 − Fc g_l'(a)) / γ and −(1 − Fc g_l'(b)) / γ
                sa, sb = ((1 - fr.Fc * (fr.g1 + 2 * fr.g2 * x / gam)) / gam for x in (a, b))
                um = float(np.hypot(sa * ua, sb * ub))
                row.update({"F_m": fm, "F_m_ci95": [fm - 1.96 * um, fm + 1.96 * um],
                            "breakaway_friction": a / gam})
        out[dname] = row
    return out


def _detect_pushes(log: JointLog, i: int, ts: np.ndarray) -> list[dict]:
    """Runs of external torque on joint ``i`` (torque sensor ``ts``) as phases.

    Each phase is {name, t_start, t_end, direction, compensation}.
    """
    rest = float(np.median(ts))
    dev = ts - rest
    thr = max(0.2, 0.1 * float(np.max(np.abs(dev))))
    on = np.abs(dev) > thr
    edges = np.flatnonzero(np.diff(on.astype(int)))
    starts = list(edges[~on[edges]] + 1) if edges.size else []
    if on[0]:
        starts = [0] + starts
    phases: list[dict] = []
    for s in starts:
        off = np.flatnonzero(~on[s:])
        e = s + (int(off[0]) if off.size else int(on.size - s))
        if log.t[e - 1] - log.t[s] < 0.2:  # release transients, not pushes
            continue
        # extend back to where the torque began to rise (5 % of the threshold)
        b = s
        while b > 0 and abs(dev[b - 1]) > 0.05 * thr:
            b -= 1
        d = -int(np.sign(np.median(dev[s:e])))
        comp = bool(log.tau_cmd is not None and np.any(np.abs(log.tau_cmd[s:e, i]) > 0))
        phases.append({"name": f"push-{len(phases) + 1}", "t_start": float(log.t[b]), "t_end": float(log.t[e - 1]),
                       "direction": d, "compensation": comp})
    return phases


def replay_controller(log: JointLog, robot: RobotModel, *, gains: tuple[tuple[str, float], ...] = (),
                      resimulate: bool = False, friction: str = "static", noise: str = "realistic",
                      seed: int | None = None, inputs: tuple = ()) -> ReplayResult:
    """The controller, Eq. (3.11)-(3.35), over a log with ``REPLAY_OPTIONS`` values.

    Open loop (recompute the command from the logged signals), or with ``resimulate`` closed loop
    on the built-in plant; ``gains`` (name, value) pairs override the robot file's controller gains.

    Parameters
    ----------
    log : JointLog
        As :func:`replay_open_loop` (or :func:`replay_closed_loop` with ``resimulate``).
    robot : RobotModel
        The robot (restricted to the log's joints).
    gains : tuple of (str, float)
        Gain overrides, e.g. ``(("lambda", 30.0),)``.
    resimulate : bool
        Resimulate on the built-in plant instead of recomputing the commands open loop.
    friction : {"static", "lugre"}
        ``resimulate``: the plant's friction model.
    noise : {"none", "realistic"}
        ``resimulate``: the plant's sensor noise.
    seed : int, optional
        ``resimulate``: noise seed; default the log's recorded seed, else 0.
    inputs : tuple of str
        Input paths recorded in the result's envelope.

    Returns
    -------
    ReplayResult
        ``kind`` "open-loop" or "resimulate".

    Raises
    ------
    MissingSignal, InvalidParameter, BadInput
        As :func:`replay_open_loop` / :func:`replay_closed_loop`.
    """
    overrides = dict(gains) or None
    if resimulate:
        return replay_closed_loop(log, robot, overrides=overrides, friction=friction, noise=noise, seed=seed,
                                  inputs=tuple(inputs))
    return replay_open_loop(log, robot, overrides=overrides, inputs=tuple(inputs))


def passive_test(log: JointLog, robot: RobotModel, *, joint: str | None = None, motion_threshold: float = 5e-5,
                 inputs: tuple = ()) -> PassiveResult:
    """The passive-mode compensation test, Table 3.1, with ``PASSIVE_OPTIONS`` values.

    The robot gives only the gear ratio and, for a load-dependent joint, Fc, g1, g2 for
    identifying F_m (:func:`passive_analysis`).

    Parameters
    ----------
    log : JointLog
        Needs q and tau_s (a passive-test log).
    robot : RobotModel
        Gives the joint's gear ratio γ (and Fc, g1, g2 when g1, g2 are not zero).
    joint : str, optional
        The passive joint (name or 1-based number); default the one the log names.
    motion_threshold : float
        Encoder motion (rad) that counts as "the joint turned".
    inputs : tuple of str
        Input paths recorded in the result's envelope.

    Returns
    -------
    PassiveResult
        Table 3.1 of the log, as :func:`passive_analysis` gives it.

    Raises
    ------
    MissingSignal, InvalidParameter, BadInput
        As :func:`passive_analysis`.
    """
    return passive_analysis(log, joint=joint, motion_threshold=motion_threshold, robot=robot, inputs=tuple(inputs))
