"""Scenarios of the built-in integrator (the thesis's bench experiments, simulated): each returns a
JointLog with ground truth.

- ``fault_experiment`` — thesis sec. 5.4: the 2-link MRR tracking q_d = 0.5·Amp(1 − cos(πnt/t_ex)),
  hand torque pulses on link 1, optional actuator fault (Eq. 5.1, 5.4; the ramp as read in docs/design.md,
  Interpretations of the thesis).
- ``friction_sweep`` — constant-velocity runs both ways over speeds spanning the Stribeck and
  viscous regions, at several loads (Fig. 2.4 data, for identification).
- ``passive_test`` — Table 3.1: a slowly increasing external torque turns a passive joint, with
  and without the feed-forward compensation of Eq. (3.7), in both directions.
- ``active_experiment`` — thesis sec. 3.4.2, Figs. 3.4–3.7: the 3-DOF MRR of Table 3.2, every
  joint active under the distributed controller, tracking a reference per joint.

Every log carries truth scalars ``friction`` {joint: {B, Fc, Fs, Ftau, g1, g2}} (the plant's
values), truth series ``tau_act_<joint>`` (torque the actuator delivered, motor side),
``tau_ext_<joint>`` (external torque on the link, N·m) and ``q_link_<joint>`` (true link angle;
the logged ``q`` is the motor encoder reflected through γ), and meta ``scenario``, ``robot``,
``noise``, ``seed``, ``friction_model``, ``controller`` (gains, passive dead bands and the
nominal friction the controller used, so ``replay-controller`` can reproduce τ_cmd).

Each scenario declares its keyword options once, in ``mrrtool.sim.options`` (``*_OPTIONS``:
``shared_options`` and its own; no numpy, so ``--help`` does not load the plant):
``mrrtool simulate SCENARIO`` makes its click options from them and
``mrrtool.experiments.scenarios.simulate_scenario`` checks keywords against them. Each takes
``progress(done, total)`` (control samples, ``plant.simulate``) for a long run's display.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..control import Gains, PassiveParams
from ..errors import InvalidParameter, UsageError
from ..log import MODE_ACTIVE, MODE_PASSIVE, JointLog
from ..robot import FRICTION_KEYS, RobotModel, load_robot
from ..validate import DAY_S, check_finite, check_seed
from .options import ACTIVE_T_EX, AMP_DEG, FAULT_KINDS, N_CYCLES, PASSIVE_HAND_SPEED, T_EX
from .plant import Fault, PlantOptions, SimRun, check_ramp_origin, simulate

RATE_HZ = 1000.0

# thesis sec. 5.4 (AMP_DEG, T_EX, N_CYCLES: ``options``)
PULSES = ((8.0, 1.0, 3.0), (14.0, 1.0, -3.0))  # (start s, length s, torque N·m) on link 1
PULSE_EDGE = 0.1  # s, raised-cosine edges centred on the nominal pulse edges


def _robot(robot, default: str) -> RobotModel:
    """The robot to simulate; its drive values must be filled in (not placeholders)."""
    model = load_robot(robot, default=default) if robot is None or isinstance(robot, str) else robot
    model.require_values("simulation")
    return model


def _joint_name(robot: RobotModel, spec, parameter: str) -> str:
    """A joint given by name or 1-based number; else an InvalidParameter naming ``parameter``
    and the robot's joints."""
    if str(spec) in robot.joint_names:
        return str(spec)
    if str(spec).isdigit() and 1 <= int(spec) <= robot.n_joints:
        return robot.joint_names[int(spec) - 1]
    raise InvalidParameter(parameter, f"{spec}: robot {robot.name} has joints {', '.join(robot.joint_names)}")


def _time(duration: float, rate: float = RATE_HZ) -> np.ndarray:
    check_finite("duration", duration, min=0, max=DAY_S, min_open=True)
    n = int(round(duration * rate)) + 1
    return np.arange(n) / rate


def desired_trajectory(t, amp_deg: float = AMP_DEG, t_ex: float = T_EX, n: int = N_CYCLES):
    """q_d(t) = 0.5·Amp·(1 − cos(π n t / t_ex)) in rad, thesis sec. 5.4; returns q_d, q̇_d, q̈_d."""
    amp = np.deg2rad(amp_deg)
    w = np.pi * n / t_ex
    return 0.5 * amp * (1 - np.cos(w * t)), 0.5 * amp * w * np.sin(w * t), 0.5 * amp * w * w * np.cos(w * t)


def smooth_pulse(t, start: float, length: float, level: float, edge: float = PULSE_EDGE):
    """``level`` between ``start`` and ``start + length`` with raised-cosine edges of ``edge`` s
    centred on the two nominal edges (so the pulse's integral is level·length)."""
    def step(t0):
        x = np.clip((t - (t0 - edge / 2)) / edge, 0.0, 1.0)
        return 0.5 - 0.5 * np.cos(np.pi * x)

    return level * (step(start) - step(start + length))


def _friction_truth(robot: RobotModel) -> dict:
    return {j.name: {k: float(getattr(j.friction, k)) for k in FRICTION_KEYS} for j in robot.joints}


def _friction_truths(robot: RobotModel) -> dict:
    """Truth ``friction`` and, for joints with their own friction for q̇ < 0 (``friction_negative``),
    ``friction_negative`` in the same form."""
    negative = {j.name: {k: float(getattr(j.friction_negative, k)) for k in FRICTION_KEYS}
                for j in robot.joints if j.friction_negative is not None}
    return {"friction": _friction_truth(robot), **({"friction_negative": negative} if negative else {})}


def _controller_meta(robot, gains, passive, nominal, compensation) -> dict:
    nom = robot if nominal is None else nominal.for_joints(robot.joint_names)
    return {
        "law": "distributed (3.11)-(3.35) / passive (3.7)",
        "gains": gains.to_dict(),
        "passive": passive.to_dict(),
        "nominal_friction": _friction_truth(nom),
        "compensation": {j.name: list((compensation or {}).get(j.name, jn.compensation))
                         for j, jn in zip(robot.joints, nom.joints)},
    }


def _to_log(run: SimRun, robot: RobotModel, truth: dict, meta: dict) -> JointLog:
    names = robot.joint_names
    series = {}
    for i, name in enumerate(names):
        series[f"tau_act_{name}"] = run.tau_act[:, i]
        series[f"tau_ext_{name}"] = run.tau_ext[:, i]
        series[f"q_link_{name}"] = run.q_link[:, i]
    return JointLog(
        t=run.t, joint_names=names, q=run.q, dq=run.dq, tau_cmd=run.tau_cmd, tau_s=run.tau_s,
        q_des=run.q_des, mode=run.mode, truth={**truth, **series}, meta=meta,
    )


def _per_joint(robot: RobotModel, name: str, values, default: float, lo: float, hi: float) -> np.ndarray:
    """``values`` (None for ``default``, a number, or one or ``robot.n_joints`` numbers in [lo, hi])
    as one per joint."""
    vals = np.atleast_1d(np.asarray(default if values is None else values, dtype=float))
    if vals.ndim != 1 or vals.size not in (1, robot.n_joints):
        raise InvalidParameter(name, f"{vals.size} values for the {robot.n_joints} joints of robot {robot.name}: "
                                     f"expected 1 or {robot.n_joints}")
    for v in vals:
        check_finite(name, float(v), min=lo, max=hi)
    return np.broadcast_to(vals, (robot.n_joints,))


def _number(x: float) -> int | float:
    """``x`` as an int when it is whole (the meta of the default run records n = 12)."""
    return int(x) if float(x).is_integer() else float(x)


def fault_experiment(
    robot=None,
    fault: str | None = None,
    fault_joint: str = "j1",
    fault_time: float = 29.0,
    ramp_rate: float = 1.0,
    torque_max: float | None = None,
    noise: str = "realistic",
    ramp_origin: str = "fault",
    seed: int = 0,
    duration: float = 30.0,
    friction: str = "static",
    pulses: bool = True,
    gains: Gains = Gains(),
    nominal: RobotModel | None = None,
    options: PlantOptions = PlantOptions(),
    progress: Callable[[int, int], None] | None = None,
    amp_deg: float | tuple[float, ...] | None = None,
    cycles: float | tuple[float, ...] | None = None,
) -> JointLog:
    """The thesis's fault-detection experiment, thesis sec. 5.4, on ``mrr-2link`` by default.

    Every joint tracks q_d(t) = 0.5·Amp(1 − cos(πnt/t_ex)) (Amp 10°, t_ex 30 s, n 12; ``amp_deg``
    and ``cycles``, None for those, change Amp and n, for every joint or per joint) with the
    distributed controller at 1 kHz; hand torques +3 N·m (8–9 s) and −3 N·m (14–15 s) act on
    link 1 (smooth edges, ``pulses=False`` removes them). Fault (Eq. 5.1, 5.4; docs/design.md, Interpretations), from the first
    sample at or after ``fault_time`` on ``fault_joint``:

    - ``free-swinging``: τ_act = 0;
    - ``ramp``: τ_act = τ_cmd − ϑ(t − T_f), ϑ = ``ramp_rate`` N·m/s (clipped at the motor's limit);
      ``ramp_origin="start"`` gives the literal Eq. (5.4), τ_act = τ_cmd − ϑ t (t from the start of
      the run: a step of ϑ T_f at T_f), recorded as truth ``ramp_origin``;
    - ``saturated``: τ_act = τ_max·sign(τ_cmd(T_f)), τ_max = ``torque_max`` or the joint's limit.

    ``robot`` is a RobotModel or a built-in name; its friction is the plant's truth (pass
    ``robot.with_friction({...})`` for drift) and, unless ``nominal`` is given, also what the
    controller believes. Returns a JointLog with q, dq, tau_cmd (the controller's τ_i, Eq. (3.11):
    what the drive was told), tau_s, q_des, mode and the truth listed in the module docstring plus
    scalars ``fault_type`` ("none" without fault), ``fault_joint``, ``fault_time``,
    ``ramp_rate``, ``torque_max``.
    """
    robot = _robot(robot, "mrr-2link")
    if fault in (None, "none"):
        fault = None
    elif fault not in FAULT_KINDS:
        raise InvalidParameter("fault", f"{fault!r}: expected one of {', '.join(FAULT_KINDS)}")
    fj = _joint_name(robot, fault_joint, "fault_joint")
    check_seed("seed", seed)
    check_finite("fault_time", fault_time, min=0, max=DAY_S)
    check_finite("ramp_rate", ramp_rate, min=-1e3, max=1e3)
    check_ramp_origin(ramp_origin)
    if torque_max is not None:
        check_finite("torque_max", torque_max, min=0, max=1e4)
    t = _time(duration)
    if fault and not fault_time <= t[-1]:
        # the plant would inject nothing while the truth says "faulty"
        raise InvalidParameter("fault_time", f"{fault_time:g} s is after the end of the run ({t[-1]:g} s): "
                               "the log would carry no fault; use a longer duration or an earlier fault time")
    amps = _per_joint(robot, "amp_deg", amp_deg, AMP_DEG, 0, 180)
    ns = _per_joint(robot, "cycles", cycles, N_CYCLES, 0, 1e4)
    N, n = t.size, robot.n_joints
    qd = np.column_stack([desired_trajectory(t, a, T_EX, c)[0] for a, c in zip(amps, ns)])
    mode = np.full((N, n), MODE_ACTIVE, float)
    tau_ext = np.zeros((N, n))
    if pulses:
        for start, length, level in PULSES:
            tau_ext[:, 0] += smooth_pulse(t, start, length, level)
    tmax = robot.joint(fj).torque_limit if torque_max is None else float(torque_max)
    faults = (Fault(fault, fj, fault_time, ramp_rate, tmax, ramp_origin),) if fault else ()
    passive = PassiveParams()
    run = simulate(robot, t, qd, mode, tau_ext=tau_ext, faults=faults, friction=friction, noise=noise,
                   seed=seed, gains=gains, passive=passive, nominal=nominal, options=options, progress=progress)
    truth = {
        "fault_type": fault or "none",
        "fault_joint": fj if fault else None,
        "fault_time": float(fault_time) if fault else None,
        "ramp_rate": float(ramp_rate) if fault == "ramp" else None,
        # only for the literal reading, so that logs of the default reading stay as they were
        **({"ramp_origin": ramp_origin} if fault == "ramp" and ramp_origin != "fault" else {}),
        "torque_max": tmax if fault == "saturated" else None,
        **_friction_truths(robot),
        "torque_bias": {name: float(b) for name, b in zip(robot.joint_names, run.bias)},
    }
    meta = {
        "scenario": "fault-experiment",
        "robot": robot.name,
        "noise": noise,
        "seed": int(seed),
        "friction_model": friction,
        "trajectory": ({"amp_deg": float(amps[0]), "t_ex": T_EX, "n": _number(ns[0])}
                       if len({*amps}) == len({*ns}) == 1 else
                       {"t_ex": T_EX, "joints": {name: {"amp_deg": float(a), "n": _number(c)}
                                                 for name, a, c in zip(robot.joint_names, amps, ns)}}),
        "pulses": [list(p) for p in PULSES] if pulses else [],
        "controller": _controller_meta(robot, gains, passive, nominal, None),
    }
    return _to_log(run, robot, truth, meta)


# --------------------------------------------------------------------------------------
# active-mode experiment (sec. 3.4.2)

#: (amplitude deg, cycles n) per joint of the active-mode references, over ``ACTIVE_T_EX`` s
ACTIVE_REFERENCES = ((30.0, 4), (20.0, 6), (15.0, 8))


def active_experiment(
    robot=None,
    noise: str = "realistic",
    seed: int = 0,
    duration: float = ACTIVE_T_EX,
    friction: str = "static",
    gains: Gains = Gains(),
    options: PlantOptions = PlantOptions(),
    progress: Callable[[int, int], None] | None = None,
) -> JointLog:
    """The active working-mode experiment, thesis sec. 3.4.2 (Figs. 3.4–3.7), on ``mrr-3dof``.

    Every joint is active under the distributed torque-sensing controller, Eq. (3.11)–(3.35), at
    1 kHz, and joint i tracks q_id(t) = 0.5·Amp_i(1 − cos(π n_i t / t_ex)) (``desired_trajectory``)
    with (Amp_i, n_i) from ``ACTIVE_REFERENCES`` (30°, 4), (20°, 6), (15°, 8) and t_ex = 20 s.
    The thesis prints the figures but not the references behind them; these are ours, of the form
    of its sec. 5.4 experiment, a different speed per joint so that the coupling terms of
    (3.24)–(3.33) are exercised (docs/design.md, Departures). No external torque acts; gravity
    loads the two pitch joints. The log's q, q_des, tau_s and tau_cmd are the signals of Figs. 3.4
    (position), 3.5 (q − q_des), 3.6 (torque sensor) and 3.7 (command).

    Truth: ``friction`` (plant values), ``torque_bias`` and the series of the module docstring;
    meta ``trajectory`` {t_ex, joints: {name: {amp_deg, n}}} and ``controller``.
    """
    robot = _robot(robot, "mrr-3dof")
    if robot.n_joints > len(ACTIVE_REFERENCES):
        raise InvalidParameter("robot", f"{robot.name} has {robot.n_joints} joints; the active-mode "
                                        f"experiment has references for at most {len(ACTIVE_REFERENCES)}")
    check_seed("seed", seed)
    t = _time(duration)
    refs = ACTIVE_REFERENCES[:robot.n_joints]
    qd = np.column_stack([desired_trajectory(t, amp, ACTIVE_T_EX, n)[0] for amp, n in refs])
    mode = np.full(qd.shape, MODE_ACTIVE, float)
    passive = PassiveParams()
    run = simulate(robot, t, qd, mode, friction=friction, noise=noise, seed=seed, gains=gains,
                   passive=passive, options=options, progress=progress)
    truth = {"friction": _friction_truth(robot),
             "torque_bias": {name: float(b) for name, b in zip(robot.joint_names, run.bias)}}
    meta = {
        "scenario": "active-experiment", "robot": robot.name, "noise": noise, "seed": int(seed),
        "friction_model": friction,
        "trajectory": {"t_ex": ACTIVE_T_EX,
                       "joints": {name: {"amp_deg": amp, "n": n} for name, (amp, n) in zip(robot.joint_names, refs)}},
        "controller": _controller_meta(robot, gains, passive, None, None),
    }
    return _to_log(run, robot, truth, meta)


# --------------------------------------------------------------------------------------
# friction sweep

SWEEP_TIMING = {"load_ramp": 0.4, "accel": 0.2, "hold": 0.6, "rest": 0.1}  # s
SWEEP_LOAD_FRACTIONS = (0.0, 0.2, 0.4, 0.53)  # of γ·torque_limit, link side; 0.53 excites g2 (Eq. 2.23)
SWEEP_N_SPEEDS = 12


def gravity_bound(robot: RobotModel, joint: str) -> float:
    """Largest |G_i| (N·m, link side) of ``joint`` over its own angle, the others at 0 (the sweep
    turns one joint ±1 rad about the home pose; 0 for a robot without gravity)."""
    from .plant import static_torques

    if not np.any(np.asarray(robot.gravity)):
        return 0.0
    i = robot.joint_names.index(joint)
    qs = np.zeros((73, robot.n_joints))
    qs[:, i] = np.linspace(-np.pi, np.pi, 73)
    return float(max(abs(static_torques(robot, q)[i]) for q in qs))


def sweep_speeds(robot: RobotModel, joint: str, loads, n: int = SWEEP_N_SPEEDS) -> np.ndarray:
    """Default sweep speeds of one joint (rad/s): geometric from 0.1·q̇_s (q̇_s = 1/√Fτ, deep in
    the Stribeck region) up to the speed whose steady torque at the largest load (plus the largest
    gravity torque, ``gravity_bound``) stays below 80 % of the motor limit
    (B v + g_l Fc + Fs + load/γ ≤ 0.8 τ_max), at most the velocity limit."""
    j = robot.joint(joint)
    fr = j.friction
    qs = 1.0 / np.sqrt(fr.Ftau) if fr.Ftau > 0 else 0.1
    lmax = (max(abs(float(x)) for x in loads) + gravity_bound(robot, j.name)) / j.gear_ratio
    gl = 1 + fr.g1 * lmax + fr.g2 * lmax * lmax
    room = 0.8 * j.torque_limit - lmax - gl * fr.Fc - fr.Fs
    vmax = min(j.velocity_limit, room / fr.B if fr.B > 0 else j.velocity_limit)
    if not vmax > 0.1 * qs * 1.5:
        raise InvalidParameter("loads", f"friction sweep of {robot.name}/{joint}: the largest load "
                               f"{lmax * j.gear_ratio:.3g} N·m leaves no torque for motion within the limit "
                               f"{j.torque_limit} N·m; use smaller loads")
    return np.geomspace(0.1 * qs, vmax, n)


def _velocity_segment(tt, v, accel, hold):
    """Velocity of one run: raised-cosine acceleration, hold, deceleration (starting at tt=0)."""
    up = np.clip(tt / accel, 0, 1)
    down = np.clip((tt - accel - hold) / accel, 0, 1)
    return v * ((0.5 - 0.5 * np.cos(np.pi * up)) - (0.5 - 0.5 * np.cos(np.pi * down)))


def friction_sweep(
    robot=None,
    joints=None,
    speeds=None,
    loads=None,
    noise: str = "realistic",
    seed: int = 0,
    friction: str = "static",
    duration: float | None = None,
    gains: Gains = Gains(),
    options: PlantOptions = PlantOptions(),
    progress: Callable[[int, int], None] | None = None,
) -> JointLog:
    """Constant-velocity runs in both directions over a speed range, at several loads.

    The swept ``joints`` (default all) move together, each with its own speed list (same length),
    the others hold their position; every joint is in active mode (distributed controller).
    For each load level (external torque on the link, N·m, applied at rest with a 0.4 s ramp)
    and each speed: accelerate (0.2 s), hold the speed 0.6 s, decelerate (0.2 s), rest 0.1 s,
    then the same backwards. ``duration`` (s) rescales every segment so the log lasts about that
    long (default: the natural length, ≈ 108 s for 12 speeds × 4 loads).

    Parameters
    ----------
    speeds : rad/s, the same for every swept joint (default ``sweep_speeds`` per joint: 12
        values from 0.1/√Fτ to the torque-limited maximum).
    loads : link-side N·m, the same for every swept joint (default ``SWEEP_LOAD_FRACTIONS``:
        0, 0.2, 0.4, 0.53 × γ·τ_max).

    Truth: ``friction`` (plant values); meta ``segments``: list of constant-velocity holds
    {t_start, t_end, direction (+1/−1), speed {joint: rad/s}, load {joint: N·m}}.
    """
    robot = _robot(robot, "mrr-2link")
    if isinstance(joints, str):
        joints = [joints]
    # each joint once: a repeated joint would add its velocity profile twice
    sweep = tuple(dict.fromkeys(_joint_name(robot, j, "joints") for j in (joints or robot.joint_names)))
    n = robot.n_joints
    idx = [robot.joint_names.index(j) for j in sweep]
    load_tab = {}
    speed_tab = {}
    for j in sweep:
        jt = robot.joint(j)
        if loads is not None:
            lv = [float(x) for x in loads]
        else:
            lv = [round(f * jt.gear_ratio * jt.torque_limit, 9) for f in SWEEP_LOAD_FRACTIONS]
        load_tab[j] = lv
        speed_tab[j] = np.asarray(speeds, float) if speeds is not None else sweep_speeds(robot, j, lv)
    n_loads = len(next(iter(load_tab.values())))
    n_speeds = len(next(iter(speed_tab.values())))
    if n_loads == 0 or n_speeds == 0 or any(np.any(np.asarray(s) <= 0) for s in speed_tab.values()):
        raise UsageError("friction sweep: need at least one load and one positive speed")
    tm = dict(SWEEP_TIMING)
    natural = n_loads * (tm["load_ramp"] + tm["rest"] + n_speeds * 2 * (2 * tm["accel"] + tm["hold"] + tm["rest"]))
    if duration is not None:
        scale = float(duration) / natural
        tm = {k: v * scale for k, v in tm.items()}
    total = natural if duration is None else float(duration)
    check_seed("seed", seed)
    t = _time(total)
    N = t.size
    vel = np.zeros((N, n))
    tau_ext = np.zeros((N, n))
    segments = []
    t_cur = 0.0
    prev_load = np.zeros(n)
    run_len = 2 * tm["accel"] + tm["hold"]
    for li in range(n_loads):
        new_load = prev_load.copy()
        for j, i in zip(sweep, idx):
            new_load[i] = load_tab[j][li]
        ramp = np.clip((t - t_cur) / tm["load_ramp"], 0, 1)
        ramp = 0.5 - 0.5 * np.cos(np.pi * ramp)
        seg = t >= t_cur
        tau_ext[seg] = prev_load + (new_load - prev_load) * ramp[seg, None]
        prev_load = new_load
        t_cur += tm["load_ramp"] + tm["rest"]
        for si in range(n_speeds):
            for direction in (1.0, -1.0):
                tt = t - t_cur
                m = (tt >= 0) & (tt <= run_len)
                for j, i in zip(sweep, idx):
                    vel[m, i] += direction * _velocity_segment(tt[m], speed_tab[j][si], tm["accel"], tm["hold"])
                segments.append({
                    "t_start": round(t_cur + tm["accel"], 9), "t_end": round(t_cur + tm["accel"] + tm["hold"], 9),
                    "direction": int(direction),
                    "speed": {j: float(speed_tab[j][si]) for j in sweep},
                    "load": {j: float(load_tab[j][li]) for j in sweep},
                })
                t_cur += run_len + tm["rest"]
    dt = np.diff(t, prepend=t[0])
    qd = np.cumsum(0.5 * (vel + np.vstack([vel[:1], vel[:-1]])) * dt[:, None], axis=0)
    mode = np.full((N, n), MODE_ACTIVE, float)
    passive = PassiveParams()
    run = simulate(robot, t, qd, mode, tau_ext=tau_ext, friction=friction, noise=noise, seed=seed,
                   gains=gains, passive=passive, options=options, progress=progress)
    truth = {**_friction_truths(robot),
             "torque_bias": {name: float(b) for name, b in zip(robot.joint_names, run.bias)}}
    meta = {
        "scenario": "friction-sweep", "robot": robot.name, "noise": noise, "seed": int(seed),
        "friction_model": friction, "swept_joints": list(sweep), "segments": segments,
        "controller": _controller_meta(robot, gains, passive, None, None),
    }
    return _to_log(run, robot, truth, meta)


# --------------------------------------------------------------------------------------
# passive test (Table 3.1)

PASSIVE_REST = 1.0  # s between pushes
PASSIVE_FOLLOW = 1.5  # s of pushing after the predicted breakaway


def breakaway_torque(joint, compensation: float = 0.0) -> float | None:
    """Link-side external torque (N·m) that starts a passive joint moving, static model (2.22):
    the smallest T ≥ 0 with T/γ + F_m = g_l(T/γ) Fc + Fs (g_l on τ_s/γ, docs/design.md Interpretations of the thesis; a static
    push gives |τ_s| = T). None when friction grows faster than the load (no breakaway)."""
    fr, gam = joint.friction, joint.gear_ratio
    # g2 Fc x² + (g1 Fc − 1) x + (Fc + Fs − F_m) = 0, x = T/γ
    a, b, c = fr.g2 * fr.Fc, fr.g1 * fr.Fc - 1.0, fr.Fc + fr.Fs - compensation
    if c <= 0:
        return 0.0
    if abs(a) < 1e-15:
        return gam * c / -b if b < 0 else None
    disc = b * b - 4 * a * c
    if disc < 0:
        return None
    x = (-b - np.sqrt(disc)) / (2 * a)
    return float(gam * x) if x >= 0 else None


def passive_test(
    robot="mobile-mrr",
    joint: str = "j1",
    noise: str = "realistic",
    seed: int = 0,
    duration: float | None = None,
    friction: str = "static",
    hand_speed: float = PASSIVE_HAND_SPEED,
    options: PlantOptions = PlantOptions(),
    progress: Callable[[int, int], None] | None = None,
) -> JointLog:
    """Table 3.1: external torque needed to turn a passive joint, with and without compensation.

    ``joint`` is in passive mode (Eq. 3.7) throughout; the other joints hold their pose (active).
    Four pushes, each followed by a rest: without compensation positive, negative, then with
    compensation (F_m per direction, ``Joint.compensation``) positive, negative. A push is a
    compliant hand (``PlantOptions.hand_stiffness`` 200 N·m/rad, damping 10 N·m·s/rad) whose
    target moves away from the link at ``hand_speed`` (0.04 rad/s → the torque rises at
    ≈8 N·m/s while the joint sticks); after breakaway the joint follows the hand and the torque
    falls to the sliding level, as with a person turning the joint. Each push lasts until
    ``PASSIVE_FOLLOW`` s after the predicted breakaway (``breakaway_torque``), or until the
    torque reaches 3·γ(Fc + Fs) when the model predicts none. ``duration`` rescales the pushes.

    While the joint sticks τ_s = −τ_ext (quasi-static), so the log alone gives the torque needed
    (``replay.passive_analysis``). Truth: ``friction``, ``compensation`` {joint: [F_m+, F_m−]},
    ``breakaway_predicted`` {direction: {without, with}} (N·m or None), series tau_ext_<joint>.
    Meta ``phases``: [{name, t_start, t_end, direction, compensation}], ``passive_joint``.
    """
    robot = _robot(robot, "mobile-mrr")
    jn = _joint_name(robot, joint, "joint")
    jt = robot.joint(jn)
    i = robot.joint_names.index(jn)
    n = robot.n_joints
    comp = jt.compensation
    check_seed("seed", seed)
    rate = options.hand_stiffness * check_finite("hand_speed", hand_speed, min=0, max=10, min_open=True)
    cap = 3.0 * jt.gear_ratio * (jt.friction.Fc + jt.friction.Fs)
    plan = []
    predicted: dict[str, dict] = {"positive": {}, "negative": {}}
    for use_comp in (False, True):
        for direction, dname, fm in ((1.0, "positive", comp[0]), (-1.0, "negative", comp[1])):
            tb = breakaway_torque(jt, fm if use_comp else 0.0)
            predicted[dname]["with" if use_comp else "without"] = tb
            length = (tb / rate + PASSIVE_FOLLOW) if tb is not None and tb < cap else cap / rate
            plan.append((("with" if use_comp else "without") + "-" + dname, direction, use_comp, length))
    natural = sum(p[3] + PASSIVE_REST for p in plan) + PASSIVE_REST
    scale = 1.0 if duration is None else float(duration) / natural
    t = _time(natural * scale)
    N = t.size
    q0 = np.zeros(n)
    from .plant import static_torques  # local: only this scenario needs it

    hold = q0 + static_torques(robot, q0) / options.stiffness  # motor angles at rest
    qd = np.repeat(hold[None, :], N, axis=0)
    mode = np.full((N, n), MODE_ACTIVE, float)
    mode[:, i] = MODE_PASSIVE
    comp_on = np.ones((N, n))
    hand_on = np.zeros((N, n))
    q_hand = np.zeros((N, n))
    phases = []
    t_cur = PASSIVE_REST * scale
    for name, direction, use_comp, length in plan:
        t_a, t_b = round(t_cur, 9), round(t_cur + length * scale, 9)
        t_c = round(t_b + PASSIVE_REST * scale, 9)
        m = (t >= t_a) & (t < t_b)
        hand_on[m, i] = 1.0
        q_hand[m, i] = direction * hand_speed / scale * (t[m] - t_a)
        comp_on[(t >= t_a) & (t < t_c), i] = 1.0 if use_comp else 0.0
        phases.append({"name": name, "t_start": t_a, "t_end": t_b, "direction": int(direction),
                       "compensation": bool(use_comp)})
        t_cur = t_c
    comp_on[t < phases[0]["t_start"], i] = 1.0 if phases[0]["compensation"] else 0.0
    comp_on[t >= t_cur, i] = 1.0 if phases[-1]["compensation"] else 0.0
    passive = PassiveParams()
    run = simulate(robot, t, qd, mode, compensation_on=comp_on, hand_on=hand_on, q_hand=q_hand,
                   friction=friction, noise=noise, seed=seed, passive=passive, q0=q0, options=options,
                   progress=progress)
    truth = {
        **_friction_truths(robot),
        "compensation": {jn: [float(comp[0]), float(comp[1])]},
        "breakaway_predicted": predicted,
        "torque_bias": {name: float(b) for name, b in zip(robot.joint_names, run.bias)},
    }
    notes = [f"{robot.name}/{jn}: Eq. (2.22) predicts no breakaway ({d}, {w} compensation): the load-dependent "
             f"Coulomb term rises faster than the push (g1·Fc = {jt.friction.g1 * jt.friction.Fc:.2f} per unit of "
             f"tau_s/gamma); pushed up to {cap:.3g} N·m; check the robot file's g1, g2"
             for d, v in predicted.items() for w, tb in v.items() if tb is None]
    meta = {
        "scenario": "passive-test", "robot": robot.name, "noise": noise, "seed": int(seed),
        "friction_model": friction, "passive_joint": jn, "phases": phases, "notes": notes,
        "hand": {"stiffness": options.hand_stiffness, "damping": options.hand_damping, "speed": hand_speed},
        "controller": _controller_meta(robot, Gains(), passive, None, None),
    }
    return _to_log(run, robot, truth, meta)
