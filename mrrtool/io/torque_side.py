"""Torques a profile records on the other side of the gear (or in another unit) than a JointLog
keeps them: ``tau_cmd`` motor side, ``tau_s`` link side, N·m (log.py).

Through a reducer of ratio γ a link-side torque τ_l is τ_l / γ on the motor side, the
γ⁻¹ τ_s term of Eq. (3.1) (losses in the gear are friction, which the analyses model). A
torque is converted only when the robot gives γ for every joint of its stream; otherwise it is
left as recorded and a warning says so.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..profiles import LOG_SIDE, Profile
from ..robot import RobotModel
from .align import RawLog


def to_log_side(raw: RawLog, profile: Profile, robot: RobotModel | None) -> RawLog:
    """``raw`` with the profile's torque streams on the JointLog's side of the gear, in N·m.

    Each conversion is stated in ``meta["reader_notes"]`` and ``meta["torque_conversion"]``;
    one that needs a gear ratio the robot does not give is noted in ``meta["skipped"]``.
    """
    streams, notes, skipped = dict(raw.streams), [], list(raw.meta.get("skipped", []))
    done = {}
    for signal, torque in profile.conversions().items():
        st = streams.get(signal)
        if st is None:
            continue
        scale = np.full(len(st.names), torque.to_newton_metre)
        how = f"{torque.unit} to N.m" if torque.to_newton_metre != 1.0 else ""
        if torque.side != LOG_SIDE[signal]:
            known = set(robot.joint_names) if robot is not None else set()
            missing = [n for n in st.names if n not in known]
            if missing:
                skipped.append(f"{signal}: {st.topic} is {torque.side}-side torque (profile {profile.name}) and stays "
                               f"so: no robot gives the gear ratio of {', '.join(missing)}")
                continue
            assert robot is not None
            gears = np.array([robot.joint(n).gear_ratio for n in st.names])
            scale = scale / gears if torque.side == "link" else scale * gears
            ratios = ", ".join(f"{n} {g:g}" for n, g in zip(st.names, gears))
            verb = "divided by" if torque.side == "link" else "multiplied by"
            how = (f"{how}, " if how else "") + (f"{torque.side}-side torque {verb} the gear ratio of robot "
                                                 f"{robot.name} ({ratios}) to the {LOG_SIDE[signal]} side")
        streams[signal] = dataclasses.replace(st, values=st.values * scale)
        notes.append(f"{signal}: {st.topic} (profile {profile.name}): {how}")
        done[signal] = {"from": torque.side, "unit": torque.unit, "to": LOG_SIDE[signal], "scale": scale.tolist()}
    meta = {**raw.meta, "skipped": skipped, "torque_conversion": done}
    if notes:
        meta["reader_notes"] = [*raw.meta.get("reader_notes", []), *notes]
    return dataclasses.replace(raw, streams=streams, meta=meta)
