"""One thin module per subcommand (parse options, call one library function, present).

A module whose name does not start with ``_`` and that defines ``command`` is a subcommand
(``estimate_door.py`` → ``mrrtool estimate-door``). Its one-line summary for ``mrrtool --help``
is in :data:`SUMMARIES`, so that listing the commands imports none of them (tests check that the
table and the modules agree)."""

SUMMARIES = {
    "batch": "Run one analysis on many logs; a JSON line per log.",
    "convert": "Convert a log between CSV, ROS1 .bag, .mcap and .db3.",
    "demo": "Every analysis on the bundled samples, in one report.",
    "detect-faults": "Actuator-fault detection per joint (thesis ch. 5).",
    "estimate-door": "Door radius, knob height and hinge from a trial opening.",
    "evaluate-detector": "Detection rate, delays and false alarms of the detectors.",
    "identify-dynamics": "Base inertial parameters and joint friction of a URDF arm.",
    "identify-friction": "Each joint's friction, Eq. (2.22), from a recorded log.",
    "inspect": "Describe a log: format, time span, topics, signals, gaps.",
    "plan-path": "The base path that pulls the door open (Hermite spline).",
    "profile": "Robot-stack profiles: where a stack publishes each signal.",
    "replay-controller": "Run the distributed controller (Eq. 3.11-3.35) on a log.",
    "report": "Run the analyses asked for; one report with plots.",
    "robot": "Built-in robots and robot files.",
    "schema": "The JSON Schema of each --json output.",
    "simulate": "Synthesize ground-truth logs of the thesis's experiments.",
}
