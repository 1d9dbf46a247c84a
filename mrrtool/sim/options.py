"""The scenarios' options, apart from the plant: building them (``--help``) imports no numpy.

``shared_options`` (what every scenario takes: robot, noise, seed, duration) and each scenario's
table (``mrrtool.sim.scenarios``: ``fault_experiment``, thesis sec. 5.4; ``active_experiment``,
sec. 3.4.2; ``friction_sweep``; ``passive_test``, Table 3.1), with the constants of their
defaults.
"""

from __future__ import annotations

from ..options import Option
from ..validate import DAY_S, SEED_MAX

# thesis sec. 5.4: q_d = 0.5·Amp·(1 − cos(π n t / t_ex)), Amp in degrees
AMP_DEG = 10.0
T_EX = 30.0
N_CYCLES = 12
FAULT_KINDS = ("free-swinging", "ramp", "saturated")
RAMP_ORIGINS = ("fault", "start")  # the ramp's t from T_f (our reading) or from t = 0 (Eq. 5.4 as printed)
ACTIVE_T_EX = 20.0  # s: the active-mode references' t_ex (sec. 3.4.2)
PASSIVE_HAND_SPEED = 0.04  # rad/s: the hand's target moves at this speed (torque rate K_h·v_h)


def shared_options(robot: str, duration: float | None) -> tuple[Option, ...]:
    """The options every scenario has, with its default ``robot`` and ``duration`` (s; None:
    the scenario's natural length)."""
    return (
        Option("robot", robot, kind="robot", metavar="NAME|FILE", help="Built-in robot or robot TOML."),
        Option("noise", "realistic", kind="choice", choices=("none", "realistic"),
               help="Sensor noise: none, or realistic (encoder quantisation, torque-sensor noise and bias "
                    "from the robot's [sensors])."),
        Option("seed", 0, kind="int", min=0, max=SEED_MAX, help="Seed of the random generator."),
        Option("duration", duration, min=0, max=DAY_S, min_open=True, unit="s", help="Simulated time, s."),
    )


FRICTION_OPTION = Option("friction", "static", kind="choice", choices=("static", "lugre"),
                         help="Plant friction: static Eq. (2.22) or LuGre Eq. (2.16).")


FAULT_EXPERIMENT_OPTIONS = (
    *shared_options("mrr-2link", T_EX),
    Option("fault", "none", kind="choice", choices=("none", *FAULT_KINDS),
           help="Actuator fault injected at the fault time (Eq. 5.1, 5.4)."),
    Option("fault_joint", "j1", kind="text", metavar="J", help="Faulty joint (name or 1-based number)."),
    Option("fault_time", 29.0, min=0, max=DAY_S, unit="s", help="Fault time T_f, s."),
    Option("ramp_rate", 1.0, min=-1e3, max=1e3, unit="N·m/s",
           help="Ramp fault: tau_act = tau_cmd - rate*(t - T_f), N·m/s (docs/design.md, Interpretations of the "
                "thesis)."),
    Option("ramp_origin", "fault", kind="choice", choices=RAMP_ORIGINS,
           help="Ramp fault: 'fault' counts t from T_f; 'start' reads Eq. (5.4) literally, "
                "tau_act = tau_cmd - rate*t from the start of the run (a rate*T_f step at T_f)."),
    Option("torque_max", None, min=0, max=1e4, unit="N·m", help="Saturated fault level, N·m motor side.",
           default_text="the joint's torque_limit"),
    FRICTION_OPTION,
    Option("no_pulses", False, kind="flag", help="Leave out the hand torque pulses on link 1."),
    Option("amp_deg", None, kind="floats", min=0, max=180, unit="deg", metavar="AMP[,AMP...]",
           help="Reference amplitude Amp, deg: one value for every joint, or one per joint.",
           default_text=f"{AMP_DEG:g}, the thesis's"),
    Option("cycles", None, kind="floats", min=0, max=1e4, metavar="N[,N...]",
           help="Reference constant n (n/2 periods in t_ex = 30 s): one value for every joint, or one per joint.",
           default_text=f"{N_CYCLES}, the thesis's"),
)


ACTIVE_EXPERIMENT_OPTIONS = (*shared_options("mrr-3dof", ACTIVE_T_EX), FRICTION_OPTION)


FRICTION_SWEEP_OPTIONS = (
    *shared_options("mrr-2link", None),
    Option("joints", (), kind="text", multiple=True, flag="joint", metavar="J", help="Joint to sweep (repeatable).",
           default_text="all"),
    Option("speeds", None, kind="floats", min=0, max=1e3, min_open=True, unit="rad/s", metavar="V1,V2,...",
           help="Speeds, rad/s.", default_text="12 from 0.1/sqrt(Ftau) to the torque-limited maximum"),
    Option("loads", None, kind="floats", min=-1e4, max=1e4, unit="N·m", metavar="L1,L2,...",
           help="External link torques, N·m.", default_text="0, 0.2, 0.4, 0.53 x gear_ratio x torque_limit"),
    FRICTION_OPTION,
)


PASSIVE_TEST_OPTIONS = (
    *shared_options("mobile-mrr", None),
    Option("joint", "j1", kind="text", metavar="J", help="The passive joint."),
    FRICTION_OPTION,
    Option("hand_speed", PASSIVE_HAND_SPEED, min=0, max=10, min_open=True, unit="rad/s",
           help="Speed of the pushing hand's target, rad/s (torque rises at 200 N·m/rad x this)."),
)
