"""Finding a door's opening direction from trial pushes (thesis sec. 6.1.1).

After the latch is released the robot applies a small force at the handle in each candidate
direction; the door yields in its opening direction, so the force there stops building up once
the door moves, while in a blocked direction (into the frame) it keeps rising with the push. The
direction with the least force build-up wins.

A trial is a time segment of the log with its candidate direction: ``pull`` (towards the robot,
the wrist force sensor's fz > 0) or ``push`` (fz < 0). The force along the trial's direction is
the wrist force sensor's fz times +1 (pull) or -1 (push); its build-up is the largest rise over
the trial above its level in the trial's first ``baseline`` seconds (the sensor is tared with
the gripper hanging free, so a standing offset does not count).

Trials come from the log's meta ``direction_trials`` (the door task's simulation writes them
with ``unknown_direction``): a list of {name, direction, t_start, t_end}.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BadInput
from ..log import JointLog
from .options import DIRECTIONS


@dataclass(frozen=True)
class DirectionTrial:
    """One trial push: its candidate direction, span (s) and force build-up along it (N).

    Attributes
    ----------
    name : str
        The trial's name (its direction when the trial has none).
    direction : str
        Candidate direction: ``pull`` (towards the robot, wrist fz > 0) or ``push`` (fz < 0).
    t_start, t_end : float
        The trial's segment of the log, s.
    force_buildup_n : float
        Largest rise of the wrist force along ``direction`` above its level in the trial's first
        ``baseline`` seconds, N (≥ 0).
    """

    name: str
    direction: str
    t_start: float
    t_end: float
    force_buildup_n: float

    def to_dict(self) -> dict:
        """The trial as a JSON-ready dict of its fields."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class OpeningDirection:
    """The direction found (least force build-up) and every trial.

    Attributes
    ----------
    direction : str
        The opening direction, ``pull`` or ``push``: the trial direction with the least force
        build-up.
    trials : tuple of DirectionTrial
        Every trial, in the order given.
    """

    direction: str
    trials: tuple[DirectionTrial, ...]

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict (``direction`` and each trial's fields)."""
        return {"direction": self.direction, "trials": [t.to_dict() for t in self.trials]}


def has_direction_trials(log: JointLog) -> bool:
    """True when the log's meta lists trial pushes (``direction_trials``).

    Parameters
    ----------
    log : JointLog
        The log; only its ``meta`` is read.

    Returns
    -------
    bool
        Whether ``meta["direction_trials"]`` is present and not empty.
    """
    return bool(log.meta.get("direction_trials"))


def opening_direction(log: JointLog, trials: list[dict[str, Any]] | None = None,
                      baseline: float = 0.05) -> OpeningDirection:
    """The opening direction from the trial segments of ``log`` (thesis sec. 6.1.1).

    Parameters
    ----------
    log : JointLog
        Needs the wrist wrench (fz = pull along the approach axis, N).
    trials : list of dict, optional
        {name, direction ("pull" | "push"), t_start, t_end} per trial; default the log's meta
        ``direction_trials``.
    baseline : float
        Seconds at the start of each trial that set its force level, s.

    Returns
    -------
    OpeningDirection
        The direction with the least force build-up, and each trial's build-up (N).

    Raises
    ------
    MissingSignal
        The log has no wrist wrench.
    BadInput
        No trials, a trial with an unknown direction or without samples, or fewer than two
        candidate directions.

    References
    ----------
    Thesis sec. 6.1.1 (door opening method: the opening direction by differential force analysis).

    Examples
    --------
    A pull that yields at 12 N against a push that builds up to 79 N (each above its level in its
    first 50 ms, 1 N and 2 N):

    >>> import numpy as np
    >>> from mrrtool.log import JointLog
    >>> t = np.arange(200) * 0.01
    >>> fz = np.where(t < 1, np.minimum(12.0, 40 * t), -np.minimum(80.0, 80 * (t - 1)))
    >>> wrench = np.zeros((200, 6)); wrench[:, 2] = fz
    >>> log = JointLog(t=t, joint_names=("j1",), q=np.zeros((200, 1)), wrench=wrench)
    >>> found = opening_direction(log, [dict(name="a", direction="pull", t_start=0, t_end=0.99),
    ...                                 dict(name="b", direction="push", t_start=1, t_end=1.99)])
    >>> found.direction, [round(tr.force_buildup_n, 1) for tr in found.trials]
    ('pull', [11.0, 77.2])
    """
    log.require("wrench", what="the opening-direction trials")
    assert log.wrench is not None
    src = log.meta.get("source", "log")
    specs = log.meta.get("direction_trials") if trials is None else trials
    if not specs:
        raise BadInput(f"{src}: no trial pushes (expected meta direction_trials or trials=[...])")
    found = []
    for spec in specs:
        direction = spec.get("direction")
        if direction not in DIRECTIONS:
            raise BadInput(f"{src}: trial {spec.get('name')!r}: direction {direction!r}, expected pull or push")
        t0, t1 = float(spec["t_start"]), float(spec["t_end"])
        m = (log.t >= t0) & (log.t <= t1)
        if not m.any():
            raise BadInput(f"{src}: trial {spec.get('name')!r}: no samples in {t0:.3f}:{t1:.3f} s")
        f = DIRECTIONS[direction] * log.wrench[m, 2]
        level = float(np.median(f[log.t[m] <= t0 + baseline]))
        found.append(DirectionTrial(str(spec.get("name", direction)), direction, t0, t1,
                                    float(max(0.0, f.max() - level))))
    if len({tr.direction for tr in found}) < 2:
        raise BadInput(f"{src}: trials in {len({tr.direction for tr in found})} direction(s); "
                       "the comparison needs pull and push")
    best = min(found, key=lambda tr: tr.force_buildup_n)
    return OpeningDirection(best.direction, tuple(found))
