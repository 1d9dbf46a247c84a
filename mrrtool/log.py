"""JointLog: the one in-memory log type every analysis reads (docs/design.md, "Core types").

Signals are time-first ``(N, J)`` float64 arrays in SI units: ``q``, ``dq`` (rad, rad/s,
link side), ``tau_cmd`` (motor torque command, N·m, motor side), ``tau_s`` (joint torque
sensor, N·m, link side), ``q_des`` (rad), ``mode`` (see ``MODE_*``). Any may be absent (None).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .display import Displayed
from .errors import BadInput, MissingSignal

JOINT_SIGNALS = ("q", "dq", "tau_cmd", "tau_s", "q_des", "mode")
#: what a topic mapping (``topics=``, a robot file's ``[topics]``) can name
TOPIC_SIGNALS = ("q", "dq", "tau_s", "tau_cmd", "q_des", "mode", "base", "wrench", "truth", "derived", "meta")
#: the groups of named time series besides the joint signals, with what their series are (CSV
#: columns ``GROUP/NAME``, one JointState topic per group in a bag)
SERIES_GROUPS = {"truth": "ground truth of a simulated log",
                 "derived": "series an analysis computed from the log (a detector's residuals...)"}
BASE_FIELDS = ("x", "y", "yaw")
WRENCH_FIELDS = ("fx", "fy", "fz", "tx", "ty", "tz")

# Largest magnitude a sample may have, per signal (SI units; series groups by group). Far beyond
# any robot, yet small enough that the analyses' squares and products (regressors, covariances)
# stay finite: a 1e308 cell is refused here instead of overflowing inside a least-squares fit.
MAX_MAGNITUDE = {"q": 1e6, "q_des": 1e6, "dq": 1e6, "tau_cmd": 1e9, "tau_s": 1e9, "mode": 1e6,
                 "base": 1e9, "wrench": 1e9, "truth": 1e9, "derived": 1e9}

MODE_PASSIVE = 0  # free, friction compensated, Eq. (3.7)
MODE_ACTIVE = 1  # position control, Eq. (3.11)
MODE_TORQUE = 2  # open-loop torque (e.g. J2 during door estimation)
MODE_NAMES = {MODE_PASSIVE: "passive", MODE_ACTIVE: "active", MODE_TORQUE: "torque"}


@dataclass(frozen=True, eq=False, repr=False)
class JointLog(Displayed):
    """A recorded (or simulated) run of one robot, on one time base.

    The arrays are copied, checked and made read-only on construction (a caller's arrays are
    never aliased or frozen); use :meth:`replace`, :meth:`window` or :meth:`select` for a changed
    log. Readers whose arrays are freshly allocated hand them over with :meth:`adopt` instead.

    Parameters
    ----------
    t : (N,) float64
        Seconds from ``t0_ns``; strictly increasing.
    joint_names : tuple of str
        J joint names, unique.
    q, dq, tau_cmd, tau_s, q_des, mode : (N, J) float64 or None
        Per-joint signals (units in the module docstring); None when not recorded.
    base : (N, 3) float64 or None
        [x, y, yaw] of the mobile base (m, m, rad).
    wrench : (N, 6) float64 or None
        [fx fy fz tx ty tz] at the wrist (N, N·m).
    truth : dict
        Ground truth; (N,) float arrays are time series, anything else a JSON value.
    derived : dict of str to (N,) float64
        Series an analysis computed from a log (not measured, not ground truth).
    meta : dict
        Provenance (source file, format, topics used, alignment notes, phases...).
    t0_ns : int
        Absolute start time, ns since the Unix epoch (or robot time when not known).

    Attributes
    ----------
    t : (N,) float64
        Sample times, s from ``t0_ns``, strictly increasing (read-only).
    joint_names : tuple of str
        The J joint names, in column order of the per-joint signals.
    q : (N, J) float64 or None
        Joint angles, rad, link side.
    dq : (N, J) float64 or None
        Joint velocities, rad/s, link side.
    tau_cmd : (N, J) float64 or None
        Motor torque command, N·m, motor side.
    tau_s : (N, J) float64 or None
        Joint torque-sensor reading, N·m, link side.
    q_des : (N, J) float64 or None
        Desired joint angles of the position controller, rad.
    mode : (N, J) float64 or None
        Working mode per sample: ``MODE_PASSIVE`` (0), ``MODE_ACTIVE`` (1) or ``MODE_TORQUE`` (2).
    base : (N, 3) float64 or None
        Mobile-base pose [x, y, yaw], m, m, rad.
    wrench : (N, 6) float64 or None
        Wrist force/torque [fx, fy, fz, tx, ty, tz], N and N·m.
    truth : dict
        Ground truth (simulated logs): (N,) read-only float64 time series and JSON values.
    derived : dict of str to ndarray
        Computed series, (N,) read-only float64 (``detect-faults --residuals`` writes a log of them).
    meta : dict
        Provenance: ``source``, format, topics used, alignment notes, ``phases``...
    t0_ns : int
        Absolute start time, ns since the Unix epoch (or robot time when not known).
    n_samples : int
        N, the number of samples (property).
    n_joints : int
        J, the number of joints (property).
    duration : float
        ``t[-1] - t[0]``, s (property).
    rate_hz : float
        Median sample rate, Hz; 0 for a single sample (property).
    signals : tuple of str
        Names of the per-joint signals present, in ``JOINT_SIGNALS`` order (property).
    truth_series : dict of str to ndarray
        The time series of ``truth`` (property).
    truth_values : dict
        The non-series entries of ``truth`` (property).

    Raises
    ------
    BadInput
        Empty, non-finite or non-increasing time; duplicate joint names; a signal of the wrong
        shape, with non-finite samples or with samples beyond ``MAX_MAGNITUDE``.

    Examples
    --------
    >>> import numpy as np
    >>> from mrrtool import JointLog
    >>> t = np.arange(5) / 100.0
    >>> log = JointLog(t=t, joint_names=("j1", "j2"), q=np.zeros((5, 2)), dq=np.ones((5, 2)))
    >>> log.n_samples, log.n_joints, log.signals, round(log.rate_hz, 6)
    (5, 2, ('q', 'dq'), 100.0)
    >>> log.window(0.01, 0.03).t
    array([0.01, 0.02, 0.03])
    >>> log.require("q", "tau_s", what="friction identification")
    Traceback (most recent call last):
    ...
    mrrtool.errors.MissingSignal: log: friction identification needs tau_s but the log has only [q, dq]
    """

    t: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray | None = None
    dq: np.ndarray | None = None
    tau_cmd: np.ndarray | None = None
    tau_s: np.ndarray | None = None
    q_des: np.ndarray | None = None
    mode: np.ndarray | None = None
    base: np.ndarray | None = None
    wrench: np.ndarray | None = None
    truth: dict[str, Any] = field(default_factory=dict)
    derived: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    t0_ns: int = 0

    def __post_init__(self) -> None:
        self._check_and_freeze(copy=True)

    @classmethod
    def adopt(cls, **fields: Any) -> JointLog:
        """A log that keeps the given arrays instead of copying them.

        Same arguments and checks as the constructor. For readers handing over freshly allocated
        arrays nobody else writes to: float64 C-contiguous arrays are kept and made read-only; any
        other array (another dtype, a strided view) is copied as by the constructor.

        Parameters
        ----------
        **fields
            The constructor's fields by name (``t`` and ``joint_names`` required).

        Returns
        -------
        JointLog
            The validated log, holding the given arrays where it could.

        Raises
        ------
        BadInput
            As the constructor.
        """
        unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise TypeError(f"JointLog.adopt() got unexpected fields {unknown}")
        log = cls.__new__(cls)
        for f in dataclasses.fields(cls):
            if f.name in fields:
                value = fields[f.name]
            elif f.default_factory is not dataclasses.MISSING:
                value = f.default_factory()
            elif f.default is not dataclasses.MISSING:
                value = f.default
            else:
                raise TypeError(f"JointLog.adopt() missing required field {f.name!r}")
            object.__setattr__(log, f.name, value)
        log._check_and_freeze(copy=False)
        return log

    def _check_and_freeze(self, copy: bool) -> None:
        """Validate every field and make the arrays read-only float64 (copies with ``copy``)."""
        set_ = object.__setattr__
        t = _float64(self.t, copy)
        if t.ndim != 1 or t.size == 0:
            raise BadInput(f"log time must be a non-empty 1-D array, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise BadInput(f"log time has {int(np.sum(~np.isfinite(t)))} non-finite values")
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            raise BadInput(
                f"log time is not strictly increasing: sample {k + 1} at t={t[k + 1]:.6f} s "
                f"follows t={t[k]:.6f} s ({int(np.sum(steps <= 0))} such samples); "
                "read_log(..., sort=True) repairs this"
            )
        t.setflags(write=False)
        set_(self, "t", t)
        names = tuple(str(n) for n in self.joint_names)
        if len(set(names)) != len(names):
            raise BadInput(f"duplicate joint names: {list(names)}")
        set_(self, "joint_names", names)
        n, j = t.size, len(names)
        for name in JOINT_SIGNALS:
            set_(self, name, _checked(name, getattr(self, name), (n, j), t, names, copy))
        set_(self, "base", _checked("base", self.base, (n, 3), t, BASE_FIELDS, copy))
        set_(self, "wrench", _checked("wrench", self.wrench, (n, 6), t, WRENCH_FIELDS, copy))
        truth = {}
        for key, value in self.truth.items():
            if isinstance(value, np.ndarray) and value.ndim == 1 and value.size == n:
                value = _validated(f"truth/{key}", value[:, None], (n, 1), t, ("",), copy)[:, 0]
            truth[str(key)] = value
        set_(self, "truth", truth)
        set_(self, "derived", {str(key): _validated(f"derived/{key}", _series(key, value, n), (n, 1), t, ("",), copy)[:, 0]
                               for key, value in self.derived.items()})
        set_(self, "meta", dict(self.meta))
        set_(self, "t0_ns", int(self.t0_ns))

    # -- shape -----------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def rate_hz(self) -> float:
        """Median sample rate."""
        return float(1.0 / np.median(np.diff(self.t))) if self.t.size > 1 else 0.0

    @property
    def signals(self) -> tuple[str, ...]:
        """Names of the per-joint signals present."""
        return tuple(s for s in JOINT_SIGNALS if getattr(self, s) is not None)

    @property
    def truth_series(self) -> dict[str, np.ndarray]:
        """The ground-truth time series (the (N,) arrays of ``truth``)."""
        return {k: v for k, v in self.truth.items() if isinstance(v, np.ndarray)}

    @property
    def truth_values(self) -> dict[str, Any]:
        """The ground-truth values that are not time series (fault type, fault time, ...)."""
        return {k: v for k, v in self.truth.items() if not isinstance(v, np.ndarray)}

    def columns(self) -> dict[str, np.ndarray]:
        """Every sample series under its canonical CSV name.

        The names are ``time``, ``J/SIGNAL`` per joint, ``base/x``..., ``wrist/fx``...,
        ``truth/NAME``, ``derived/NAME``: the layout ``write_log`` gives a CSV.
        """
        cols: dict[str, np.ndarray] = {"time": self.t}
        for j, name in enumerate(self.joint_names):
            for signal in JOINT_SIGNALS:
                value = getattr(self, signal)
                if value is not None:
                    cols[f"{name}/{signal}"] = value[:, j]
        for attr, prefix, fields in (("base", "base", BASE_FIELDS), ("wrench", "wrist", WRENCH_FIELDS)):
            value = getattr(self, attr)
            if value is not None:
                cols.update({f"{prefix}/{f}": value[:, k] for k, f in enumerate(fields)})
        for group, series in self.series_groups().items():
            cols.update({f"{group}/{k}": v for k, v in series.items()})
        return cols

    def series_groups(self) -> dict[str, dict[str, np.ndarray]]:
        """The named time series of each of ``SERIES_GROUPS``: ``truth_series`` and ``derived``."""
        return {"truth": self.truth_series, "derived": self.derived}

    def to_dataframe(self):
        """A pandas DataFrame of ``columns()``, indexed by ``time`` (s from ``t0_ns``).

        Its ``attrs`` hold ``t0_ns``, the scalar truth (``truth_values``) and ``meta``.
        """
        import pandas as pd

        cols = self.columns()
        frame = pd.DataFrame(cols).set_index("time")
        frame.attrs.update(t0_ns=self.t0_ns, truth=self.truth_values, meta=self.meta)
        return frame

    # -- access ----------------------------------------------------------------------
    def require(self, *signals: str, what: str = "this analysis") -> None:
        """Raise MissingSignal naming every absent signal and the ones that are present.

        Parameters
        ----------
        *signals : str
            Field names the caller needs (``"q"``, ``"tau_s"``, ``"wrench"``...).
        what : str
            The analysis that needs them, for the message.

        Raises
        ------
        MissingSignal
            Some of ``signals`` are None; its ``signals`` names them.
        """
        missing = [s for s in signals if getattr(self, s) is None]
        if missing:
            src = self.meta.get("source", "log")
            have = ", ".join(self.signals) or "none"
            topics = self.meta.get("topics_present")
            hint = f"; topics present: {', '.join(topics)}" if topics else ""
            raise MissingSignal(
                f"{src}: {what} needs {', '.join(missing)} but the log has only [{have}]{hint}",
                signals=tuple(missing),
            )

    def joint_index(self, joint: str | int) -> int:
        """Index of a joint given by name or 1-based number.

        Parameters
        ----------
        joint : str or int
            A joint name of ``joint_names``, or its number 1..J (also as a string, ``"2"``).

        Returns
        -------
        int
            The 0-based column of the joint.

        Raises
        ------
        BadInput
            No such joint in the log.
        """
        if isinstance(joint, str) and joint in self.joint_names:
            return self.joint_names.index(joint)
        try:
            k = int(joint)
        except (TypeError, ValueError):
            k = 0
        if 1 <= k <= self.n_joints:
            return k - 1
        raise BadInput(f"no joint {joint!r} in the log; joints are {list(self.joint_names)}")

    def replace(self, **changes: Any) -> JointLog:
        """A new log with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Fields and their new values, as the constructor takes them.

        Returns
        -------
        JointLog
            The changed copy; this log is unchanged.

        Raises
        ------
        BadInput
            The changed log fails the constructor's checks.
        """
        return dataclasses.replace(self, **changes)

    def window(self, t_start: float | None = None, t_end: float | None = None) -> JointLog:
        """The samples with t_start <= t <= t_end (time base kept, not shifted).

        Parameters
        ----------
        t_start, t_end : float, optional
            Bounds of the window, s on the log's time base (inclusive); None: no bound.

        Returns
        -------
        JointLog
            The samples in the window, with every signal and truth series cut alike.

        Raises
        ------
        BadInput
            The window holds no sample.
        """
        lo = -np.inf if t_start is None else t_start
        hi = np.inf if t_end is None else t_end
        keep = (self.t >= lo) & (self.t <= hi)
        if not np.any(keep):
            raise BadInput(
                f"window {t_start}:{t_end} s holds no samples; the log spans "
                f"{self.t[0]:.3f}..{self.t[-1]:.3f} s"
            )
        return self.select(keep)

    def select(self, index: np.ndarray) -> JointLog:
        """A new log with the samples picked by a boolean mask or index array.

        Parameters
        ----------
        index : ndarray or slice
            A boolean (N,) mask, an increasing integer index array or a slice.

        Returns
        -------
        JointLog
            The picked samples of every signal and truth series; ``meta`` and ``t0_ns`` kept.

        Raises
        ------
        BadInput
            The picked times are empty or not strictly increasing.
        """
        changes: dict[str, Any] = {"t": self.t[index]}
        for name in (*JOINT_SIGNALS, "base", "wrench"):
            value = getattr(self, name)
            if value is not None:
                changes[name] = value[index]
        changes["truth"] = {
            k: (v[index] if isinstance(v, np.ndarray) else v) for k, v in self.truth.items()
        }
        changes["derived"] = {k: v[index] for k, v in self.derived.items()}
        if not isinstance(index, np.ndarray):  # a slice: views of this log's arrays, copied
            return self.replace(**changes)
        # a mask or index array: numpy made fresh copies, which the new log keeps
        kept = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in changes}
        return JointLog.adopt(**kept, **changes)


def _series(key: str, value: Any, n: int) -> np.ndarray:
    """A ``derived`` series as an (N, 1) column; BadInput naming it when it is not N numbers."""
    array = np.asarray(value)
    if array.shape != (n,) or not np.issubdtype(array.dtype, np.number):
        raise BadInput(f"derived/{key}: expected {n} numbers (one per sample), got an array of shape "
                       f"{array.shape} and type {array.dtype}")
    return array[:, None]


def _float64(value: Any, copy: bool) -> np.ndarray:
    """``value`` as a C-contiguous float64 array.

    A copy, or with ``copy=False`` the array itself when it already is one.
    """
    return np.array(value, dtype=np.float64, copy=True) if copy else np.ascontiguousarray(value, dtype=np.float64)


def _checked(name: str, value: Any, shape: tuple[int, int], t: np.ndarray,
             columns: tuple[str, ...], copy: bool) -> np.ndarray | None:
    """``value`` validated by :func:`_validated`, or None when absent."""
    return None if value is None else _validated(name, value, shape, t, columns, copy)


def _validated(name: str, value: Any, shape: tuple[int, int], t: np.ndarray,
               columns: tuple[str, ...], copy: bool) -> np.ndarray:
    """``value`` as read-only float64 (a copy with ``copy``, see ``_float64``).

    BadInput for a wrong shape, non-finite samples or samples beyond ``MAX_MAGNITUDE``.
    """
    arr = _float64(value, copy)
    if arr.shape != shape:
        raise BadInput(f"signal {name}: expected shape {shape}, got {arr.shape}")
    bound = MAX_MAGNITUDE[name.split("/")[0]]
    if arr.size and -bound <= arr.min() and arr.max() <= bound:  # two reductions; NaN fails them
        arr.setflags(write=False)
        return arr
    finite = np.isfinite(arr)
    if not finite.all():
        raise BadInput(f"signal {name} has {int((~finite).sum())} non-finite samples "
                       f"(first: {_where(~finite, name, t, columns)})")
    huge = (arr > bound) | (arr < -bound)  # no temporary float copy of a large signal
    if huge.any():
        raise BadInput(f"signal {name} has {int(huge.sum())} samples beyond |{name}| <= {bound:g} "
                       f"(first: {_where(huge, name, t, columns)}, value {float(arr[huge][0])!r})")
    arr.setflags(write=False)
    return arr


def _where(bad: np.ndarray, name: str, t: np.ndarray, columns: tuple[str, ...]) -> str:
    """``"q[j1] at t=0.100000 s, sample 100"``: the first True of ``bad`` (N, K)."""
    rows, cols = np.nonzero(bad)
    col = columns[cols[0]] if cols[0] < len(columns) else cols[0]
    where = f"{name}[{col}]" if col != "" else name
    return f"{where} at t={t[rows[0]]:.6f} s, sample {int(rows[0])}"
