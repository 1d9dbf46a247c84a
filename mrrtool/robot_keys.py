"""Names of robot-file keys that option tables list too, apart from the robot model (no numpy).

``FRICTION_KEYS``: the parameters of a joint's friction, Eq. (2.22)-(2.23), the keys of its
``[joints.friction]`` table (``mrrtool.robot`` re-exports them).
"""

from __future__ import annotations

FRICTION_KEYS = ("B", "Fc", "Fs", "Ftau", "g1", "g2")
