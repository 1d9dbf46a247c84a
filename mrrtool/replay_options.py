"""The options of the controller replays, apart from them (no numpy).

``REPLAY_OPTIONS``: ``mrrtool.replay.replay_controller`` (the distributed controller, Eq.
(3.11)-(3.35), open loop or resimulated); ``PASSIVE_OPTIONS``: ``mrrtool.replay.passive_test``
(Table 3.1). Building them (``--help``) does not load the replays.
"""

from __future__ import annotations

from .options import Option
from .validate import CONTROL_GAIN_MAX, SEED_MAX

REPLAY_OPTIONS = (
    Option("gains", (), kind="assignment", multiple=True, min=0, max=CONTROL_GAIN_MAX, flag="set", metavar="NAME=VALUE",
           help="Gain override (repeatable): lambda, k1, k2, k3, rho_fq, eps_u, rho_fv, eps_p, rho_jd, eps_d, "
                "rho_v, eps_v, sign_band, load_term."),
    Option("resimulate", False, kind="flag", help="Closed loop: drive the built-in plant with the logged q_des."),
    Option("friction", "static", kind="choice", choices=("static", "lugre"), help="resimulate: plant friction model."),
    Option("noise", "realistic", kind="choice", choices=("none", "realistic"), help="resimulate: sensor noise."),
    Option("seed", None, kind="int", min=0, max=SEED_MAX, help="resimulate: random seed.",
           default_text="the log's recorded seed, else 0"),
)
PASSIVE_OPTIONS = (
    Option("joint", None, kind="text", metavar="J", help="The passive joint.", default_text="from the log"),
    Option("motion_threshold", 5e-5, min=0, max=1, min_open=True, unit="rad",
           help="Encoder motion (rad) that counts as 'the joint turned'."),
)
