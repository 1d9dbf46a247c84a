"""The door estimation's options and names, apart from its numerics.

``METHODS`` (the circle fits of Eq. (4.6)-(4.8)), ``FIT_CHOICES``, ``DIRECTIONS`` (which way a door
opens, and the sign of the pull along the wrist's fz, sec. 6.1.1) and ``OPTIONS``, the options of
``mrrtool estimate-door`` and ``mrrtool.estimate_door`` (run by ``mrrtool.door_source``). This module
imports no numpy: building the options (``--help``) does not load the fits.
"""

from __future__ import annotations

from ..options import Option

METHODS = ("geometric", "taubin", "hyper", "kasa")
FIT_CHOICES = ("auto", "pose", "position")
#: a door's opening direction → the sign of the wrist force sensor's fz that pulls it that way
DIRECTIONS = {"pull": 1.0, "push": -1.0}

#: the options of ``mrrtool estimate-door`` and ``mrrtool.estimate_door``
OPTIONS = (
    Option("method", "geometric", kind="choice", choices=METHODS,
           help="Circle fit: geometric (orthogonal distance, seeded by hyper), hyper, taubin, or kasa "
                "(the thesis's LLS, Eq. 4.8); the position-only fit, which also seeds the pose-aided one."),
    Option("fit", "auto", kind="choice", choices=FIT_CHOICES,
           help="auto: position and the grasp's yaw together (pose-aided) unless the yaw does not turn "
                "with the door (then the position-only fit, with a warning); pose: pose-aided even then; "
                "position: the position-only fit only."),
    Option("ee_frame", None, kind="text", metavar="TOOL",
           help="Take the grasp point from the /tf chain BASE -> TOOL instead of the arm's kinematics."),
    Option("base_frame", None, kind="text", metavar="BASE",
           help="Base frame of the grasp's tool frame or pose topic.",
           default_text="base_link if recorded, else the root of TOOL's tree; for a pose topic its header frame"),
    Option("ee_topic", None, kind="text", metavar="TOPIC",
           help="Take the grasp pose from a geometry_msgs/PoseStamped, PoseWithCovarianceStamped or "
                "TransformStamped topic, or a nav_msgs/Odometry topic."),
    Option("max_gap", None, min=0, min_open=True, unit="s", metavar="S",
           help="Accept gaps up to this long in the recorded poses or transforms inside the window, s "
                "(listed in the warnings).",
           default_text="none: a gap in the window is refused"),
    Option("window", None, kind="window", metavar="T0:T1", help="Estimation window, s.",
           default_text="the log's 'estimation' phase, else the whole log"),
    Option("max_radius_sigma", 0.01, min=0, max=1e3, min_open=True, unit="m", metavar="M",
           help="Warn (exit 4 in strict mode) when the radius's 1-sigma exceeds this, m."),
    Option("initial_door_angle", 0.0, min=-360, max=360, unit="deg", metavar="DEG",
           help="Door angle at the window's first sample (0 = closed), degrees."),
    Option("force", False, kind="flag",
           help="Answer even when the grasp point's path is not a circular arc (a line, an L-shape, a wandering "
                "path); the result is marked forced."),
)
