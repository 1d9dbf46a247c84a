"""TUM trajectory files (the format of the TUM RGB-D benchmark, read by evo: ``evo_traj tum FILE``).

One pose per line, ``timestamp x y z qx qy qz qw``, separated by single spaces: the timestamp
in seconds, the position in metres, the orientation as a unit quaternion (Hamilton, scalar last);
lines starting with ``#`` are comments. ``tum_pose_text`` writes full poses as recorded (x, y, z
and the quaternion, each float64 as its shortest exact decimal: ``convert`` from a pose topic or
a ``/tf`` chain, ``pose_source.py``); ``tum_text`` a planar pose (x, y, yaw) with z = 0 and the
yaw as a rotation about z (``plan-path``, and ``convert`` from a CSV log). Timestamps are written as exact decimals of the integer
nanoseconds (``t0_ns + t``), so a file read back gives the same ns as were written, and must
strictly increase (evo's ``read_tum_trajectory_file`` sorts nothing; a repeated stamp breaks its
association).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from ..errors import BadInput, InvalidParameter

N_COLUMNS = 8


@dataclass(frozen=True)
class TumTrajectory:
    """Poses read from a TUM file: stamps ``t0_ns + t`` (s from the first), ``xyz`` (N, 3) m,
    ``quat`` (N, 4) ``qx qy qz qw``."""

    t0_ns: int
    t: np.ndarray
    xyz: np.ndarray
    quat: np.ndarray

    @property
    def yaw(self) -> np.ndarray:
        """Heading about z of each pose (rad, in (−π, π])."""
        qx, qy, qz, qw = self.quat.T
        return np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy**2 + qz**2))


def tum_text(t0_ns: int, t: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> str:
    """The TUM lines of a planar pose series (``t`` s from ``t0_ns``; yaw in rad)."""
    ns = int(t0_ns) + np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
    if ns.size and (ns[0] < 0 or np.any(np.diff(ns) <= 0)):
        raise InvalidParameter("t", "TUM stamps must be >= 0 and strictly increasing (at 1 ns resolution)")
    lines = []
    for stamp, xi, yi, psi in zip(ns.tolist(), np.asarray(x).tolist(), np.asarray(y).tolist(),
                                  np.asarray(yaw).tolist()):
        sec, nsec = divmod(stamp, 1_000_000_000)
        lines.append(f"{sec}.{nsec:09d} {xi!r} {yi!r} 0.0 0.0 0.0 {math.sin(psi / 2)!r} {math.cos(psi / 2)!r}")
    return "".join(line + "\n" for line in lines)


def tum_pose_text(t_ns: np.ndarray, xyz: np.ndarray, quat: np.ndarray) -> str:
    """The TUM lines of full poses: stamps ``t_ns`` (N,) absolute ns, ``xyz`` (N, 3), ``quat``
    (N, 4) ``qx qy qz qw``, each value written exactly (``repr`` of the float64)."""
    ns = np.asarray(t_ns, dtype=np.int64)
    if ns.size and (ns[0] < 0 or np.any(np.diff(ns) <= 0)):
        raise InvalidParameter("t_ns", "TUM stamps must be >= 0 and strictly increasing (at 1 ns resolution)")
    rows = np.column_stack([np.asarray(xyz, dtype=np.float64), np.asarray(quat, dtype=np.float64)]).tolist()
    lines = []
    for stamp, row in zip(ns.tolist(), rows):
        sec, nsec = divmod(stamp, 1_000_000_000)
        lines.append(f"{sec}.{nsec:09d} " + " ".join(repr(v) for v in row))
    return "".join(line + "\n" for line in lines)


def read_tum(path: str | Path) -> TumTrajectory:
    """Read a TUM trajectory file; BadInput naming the line for anything evo would not take."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BadInput(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise BadInput(f"{source}: cannot read as a TUM text file: {err}") from None
    stamps: list[int] = []
    rows: list[list[float]] = []
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split()
        if len(fields) != N_COLUMNS:
            raise BadInput(f"{source}: line {k}: {len(fields)} fields, expected {N_COLUMNS} "
                           "(timestamp x y z qx qy qz qw, space-separated)")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise BadInput(f"{source}: line {k}: expected 8 numbers, found {line.strip()[:60]!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise BadInput(f"{source}: line {k}: non-finite value in {line.strip()[:60]!r}")
        try:
            ns = _nanoseconds(fields[0])
        except InvalidOperation:
            raise BadInput(f"{source}: line {k}: timestamp {fields[0]!r} is not a decimal number") from None
        norm = math.sqrt(sum(v * v for v in values[4:]))
        if abs(norm - 1) > 1e-3:
            raise BadInput(f"{source}: line {k}: quaternion norm {norm:.6g}, expected a unit quaternion")
        if stamps and ns <= stamps[-1]:
            raise BadInput(f"{source}: line {k}: timestamp {fields[0]} does not increase (previous "
                           f"{stamps[-1] / 1e9:.9f})")
        stamps.append(ns)
        rows.append(values[1:])
    if not rows:
        raise BadInput(f"{source}: no poses; expected lines 'timestamp x y z qx qy qz qw'")
    block = np.array(rows)
    t0 = stamps[0]
    t = (np.array(stamps, dtype=np.int64) - t0) / 1e9
    return TumTrajectory(t0, t, block[:, :3], block[:, 3:])


def _nanoseconds(stamp: str) -> int:
    """Integer ns of a decimal seconds field, exactly (``Decimal``, not through a float)."""
    return int(Decimal(stamp).scaleb(9).to_integral_value())
