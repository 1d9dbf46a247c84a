"""Door estimation from a recording: the grasp point's arc from the arm's joints or from its poses.

The registry's ``estimate-door`` runner (``reads="source"``): it reads what its options ask for,
the joint log (the arc by the arm's forward kinematics -- the thesis arm's Eq. (4.3)-(4.5), or a
robot file's ``[chain]`` -- and the opening direction from trial pushes, sec. 6.1.1) or the grasp
poses of a /tf chain or a pose topic (any arm), and fits the door, Eq. (4.6)-(4.9)
(docs/design.md, "Door estimation from recorded poses", "Door estimation through a kinematic
chain").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from .door import DoorEstimate, estimate_door, estimate_door_from_poses, has_direction_trials, opening_direction
from .door.estimation import PoseDoorEstimate
from .door.options import OPTIONS as OPTIONS  # declared apart from the fits: no numpy at --help
from .errors import InvalidParameter
from .log import JointLog
from .robot import RobotModel


def estimate_door_from_source(source: str | JointLog, robot: RobotModel, *, read: Callable[..., JointLog] | None = None,
                              topics: dict | None = None, inputs: tuple = (), ee_frame: str | None = None,
                              base_frame: str | None = None, ee_topic: str | None = None,
                              max_gap: float | None = None, initial_door_angle: float = 0.0,
                              **fit: Any) -> DoorEstimate:
    """The door from ``source`` with ``OPTIONS`` values.

    Parameters
    ----------
    source : str or JointLog
        A recording's path, or a log already read (then only the arm's kinematics can give the arc).
    robot : RobotModel
        The door robot: link lengths and mount for the kinematics, {O} and theta2d for planning.
    read : callable, optional
        ``read(path, robot)`` → JointLog: how the joint log is read (a command adds its notes and
        progress bar); default :func:`mrrtool.io.read_log`.
    topics : dict, optional
        Signal → topic mapping, for the time origin of a pose track.
    inputs : tuple of str
        Paths recorded in the result's envelope.
    ee_frame, base_frame, ee_topic : str, optional
        Where the grasp pose comes from: the /tf chain ``base_frame`` → ``ee_frame``, or the pose
        topic ``ee_topic`` (in ``base_frame`` when given). Heights and the hinge are then in that
        frame (``PoseDoorEstimate``).
    max_gap : float, optional
        Longest gap (s) in the recorded poses inside the window that is accepted (noted in the
        warnings); None: a gap there is refused.
    initial_door_angle : float
        Door angle at the window's first sample, degrees.
    **fit
        ``method``, ``fit``, ``window``, ``max_radius_sigma`` of :func:`~mrrtool.door.estimate_door`.

    Returns
    -------
    DoorEstimate
        With ``opening_direction`` when the log holds trial pushes before the estimation; a
        ``PoseDoorEstimate`` from recorded poses.

    Raises
    ------
    InvalidParameter
        Both ``ee_frame`` and ``ee_topic``; ``base_frame`` or ``max_gap`` without either; poses
        asked of a JointLog.
    """
    if ee_frame and ee_topic:
        raise InvalidParameter("ee_topic", "give ee_frame (a /tf frame) or ee_topic (a pose topic), not both")
    if base_frame and not (ee_frame or ee_topic):
        raise InvalidParameter("base_frame", "needs ee_frame (a /tf frame) or ee_topic (a pose topic)")
    if max_gap is not None and not (ee_frame or ee_topic):
        raise InvalidParameter("max_gap", "applies to recorded poses: needs ee_frame (a /tf frame) or ee_topic "
                                          "(a pose topic)")
    angle = math.radians(initial_door_angle)
    if ee_frame or ee_topic:
        if isinstance(source, JointLog):
            raise InvalidParameter("ee_frame" if ee_frame else "ee_topic",
                                   "needs the recording's file (its /tf or pose topic), not a JointLog")
        from .io.poses import read_grasp_track

        track, t0_ns, meta, notes = read_grasp_track(source, frame=ee_frame, base_frame=base_frame, topic=ee_topic,
                                                     robot=robot, topics=topics, window=fit.get("window"),
                                                     max_gap=max_gap)
        where = f"/tf {track.parent} -> {track.child}" if ee_frame else f"{ee_topic} in {track.parent}"
        est = estimate_door_from_poses(track.times(t0_ns), track.position, track.rotation, robot, meta=meta,
                                       pose_source=where, initial_door_angle=angle, **fit, inputs=tuple(inputs))
        return PoseDoorEstimate.in_base_frame(est, robot, notes)
    if isinstance(source, JointLog):
        log = source
    elif read is None:
        from .io import read_log

        log = read_log(source, robot=robot, topics=topics)
    else:
        log = read(source, robot)
    if not has_direction_trials(log):
        return estimate_door(log, robot, initial_door_angle=angle, **fit, inputs=tuple(inputs))
    direction = opening_direction(log)  # from the trial pushes before the estimation (sec. 6.1.1)
    est = estimate_door(log, robot, initial_door_angle=angle, opens=direction.direction, **fit, inputs=tuple(inputs))
    return dataclasses.replace(est, opening_direction=direction)
