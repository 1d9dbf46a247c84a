"""The dynamics identification's options and names, apart from its numerics (no numpy, no Pinocchio).

``FRICTION_MODELS`` (the joint friction models of ``friction``), ``SCHEMA`` of the result,
``OPTIONS``, the options of ``identify_dynamics``, and ``EXCITATION_OPTIONS``, those of the
excitation scenario (``excitation``): building them (``--help``) loads neither the fit nor its
optional extra.
"""

from __future__ import annotations

from ..options import Option
from ..sim.options import shared_options

SCHEMA = "mrrtool.dynamics/1"
FRICTION_MODELS = ("asymmetric", "thesis", "sigmoid")
INERTIA = ("identify", "urdf")
TORQUES = ("auto", "tau_s", "tau_cmd")

#: the options of ``identify_dynamics`` (``mrrtool identify-dynamics``, the Python API, ``batch``)
OPTIONS = (
    Option("friction", "asymmetric", kind="choice", choices=FRICTION_MODELS,
           help="asymmetric: Fc, B per direction of motion; thesis: Eq. (2.22) without its load terms (B, Fc, Fs, "
                "Ftau, offset); sigmoid: Fc tanh(dq/v_s) + B dq + offset."),
    Option("inertia", "identify", kind="choice", choices=INERTIA,
           help="identify: fit the base inertial parameters with the friction; urdf: keep the URDF's inertias "
                "(subtract their inverse dynamics) and fit the friction only."),
    Option("holdout", 0.3, min=0, max=0.9,
           help="Fraction of the log, at its end, kept out of the fit to validate it (0: no validation)."),
    Option("torque", "auto", kind="choice", choices=TORQUES,
           help="Measured joint torque: tau_s (link-side sensor), tau_cmd x gear ratio, or auto (tau_s if the "
                "log has it)."),
    Option("cutoff", None, min=0, max=1e4, min_open=True, unit="Hz",
           help="Cut-off of the zero-phase low-pass filter giving dq and ddq, Hz.",
           default_text="10 x the band holding 99 % of the positions' power"),
    Option("v_min", 0.02, min=0, max=100, unit="rad/s",
           help="A joint's samples slower than this are left out of the fit (rad/s or m/s)."),
    Option("sigmoid_velocity", 0.05, min=0, max=100, min_open=True, unit="rad/s",
           help="v_s of the sigmoid model's tanh(dq/v_s)."),
    Option("max_samples", 20000, kind="int", min=100, max=10**7,
           help="Fit on every k-th sample so that at most this many are used."),
)

#: the options of ``excitation`` (``mrrtool simulate excitation``)
EXCITATION_OPTIONS = (
    Option("robot", None, kind="robot", metavar="FILE",
           help="Robot file with a kinematic chain (made from the arm's URDF); its joints' inertials drive the torque."),
    Option("noise", "realistic", kind="choice", choices=("none", "realistic"),
           help="Sensor noise: none, or realistic (Gaussian noise of the torque noise's standard deviation on "
                "the measured torque)."),
    *(o for o in shared_options("", 30.0) if o.name in ("seed", "duration")),
    Option("rate", 500.0, min=1, max=1e5, unit="Hz", help="Sample rate, Hz."),
    Option("torque_noise", 0.03, min=0, max=1e3, unit="N·m",
           help="Standard deviation of the measured torque's noise, N·m (with noise realistic)."),
    Option("harmonics", 5, kind="int", min=1, max=50, help="Harmonics of the Fourier series."),
    Option("base_frequency", 0.1, min=1e-3, max=100, unit="Hz", help="The series' base frequency f_f, Hz."),
)
