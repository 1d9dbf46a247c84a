"""Joint velocities and accelerations from a log by a zero-phase low-pass filter.

q̈ is never measured; it comes from q (and q̇ where the log has it) through a 4th-order
Butterworth low-pass run forwards and backwards (``scipy.signal.filtfilt``: zero phase, so the
filtered q̇, q̈ stay aligned with the torque), then central differences (``numpy.gradient``).
The log's q̇ is used when present (filtered the same way, so q̇ and q̈ have one bandwidth);
otherwise q̇ is the derivative of the filtered q.

Cut-off rule (Gautier's: well above the trajectory's bandwidth, well below the noise): f_c = 10 ×
the frequency below which 99 % of the power of the (mean-removed) joint positions lies, the largest
over the joints, within [0.5 Hz, 0.2 × the sample rate]. Positions are the cleanest signal, so
encoder noise does not raise the estimate. The filter's start and end transients are dropped:
``EDGE_PERIODS`` / f_c seconds at each end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput, InvalidParameter

POWER_FRACTION = 0.99
CUTOFF_FACTOR = 10.0
CUTOFF_MIN_HZ = 0.5
CUTOFF_MAX_FRACTION = 0.2  # of the sample rate
EDGE_PERIODS = 2.0
ORDER = 4
UNIFORM_TOLERANCE = 0.01  # relative spread of the time steps below which a log is taken as uniform


@dataclass(frozen=True)
class Derivatives:
    """Filtered joint states on a uniform time base.

    Attributes
    ----------
    t : (N,) ndarray
        Uniform sample times, s.
    q, dq, ddq : (N, n) ndarray
        Filtered positions, velocities, accelerations.
    signals : dict of str to (N, n) ndarray
        The other signals passed in, on ``t`` (linear interpolation when resampled), not filtered.
    cutoff_hz : float
        The filter's cut-off frequency.
    resampled : bool
        Whether the log's time steps were irregular and the samples were interpolated to ``t``.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    signals: dict
    cutoff_hz: float
    resampled: bool


def cutoff_frequency(q: np.ndarray, rate: float) -> float:
    """f_c by the rule of the module docstring, Hz."""
    x = q - q.mean(axis=0)
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(x), 1.0 / rate)
    cumulative = np.cumsum(power, axis=0)
    total = cumulative[-1]
    moving = total > 0
    if not moving.any():
        return CUTOFF_MIN_HZ
    band = max(float(freqs[np.searchsorted(cumulative[:, j], POWER_FRACTION * total[j])])
               for j in np.flatnonzero(moving))
    return float(min(max(CUTOFF_FACTOR * band, CUTOFF_MIN_HZ), CUTOFF_MAX_FRACTION * rate))


def filtered_derivatives(t: np.ndarray, q: np.ndarray, dq: np.ndarray | None, cutoff_hz: float | None = None,
                         signals: dict | None = None, where: str = "log") -> Derivatives:
    """q, q̇, q̈ from a zero-phase low-pass filter (module docstring), ends trimmed.

    Parameters
    ----------
    t : (N,) seconds, increasing.
    q : (N, n) positions; dq : (N, n) velocities or None.
    cutoff_hz : the filter's cut-off; None for the rule.
    signals : other (N, n) signals to carry onto the same samples (e.g. the torque).
    where : names the log in errors.

    Raises
    ------
    BadInput
        Too short a log for the filter.
    InvalidParameter
        ``cutoff_hz`` not below half the sample rate.
    """
    from scipy.signal import butter, filtfilt

    steps = np.diff(t)
    step = float(np.median(steps))
    resampled = bool(np.max(np.abs(steps - step)) > UNIFORM_TOLERANCE * step)
    signals = dict(signals or {})
    if resampled:
        grid = t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step)) + 1)

        def on_grid(x: np.ndarray) -> np.ndarray:
            return np.column_stack([np.interp(grid, t, x[:, j]) for j in range(x.shape[1])])

        q, dq = on_grid(q), None if dq is None else on_grid(dq)
        signals = {k: on_grid(v) for k, v in signals.items()}
        t = grid
    rate = 1.0 / step
    fc = cutoff_frequency(q, rate) if cutoff_hz is None else float(cutoff_hz)
    if fc >= 0.5 * rate:  # only a given cut-off can be (the rule's is at most 0.2 x the rate)
        raise InvalidParameter("cutoff_hz", f"{fc:.4g} Hz is not below half the sample rate of {where}, "
                                            f"{0.5 * rate:.4g} Hz")
    b, a = butter(ORDER, fc / (0.5 * rate))
    edge = int(np.ceil(EDGE_PERIODS / fc * rate))
    if len(t) <= 3 * max(len(a), len(b)) + 2 * edge + 10:
        raise BadInput(f"{where}: {len(t)} samples are too few for a {fc:.3g} Hz low-pass filter "
                       f"(needs more than {3 * max(len(a), len(b)) + 2 * edge + 10})")
    qf = filtfilt(b, a, q, axis=0)
    dqf = np.gradient(qf, step, axis=0) if dq is None else filtfilt(b, a, dq, axis=0)
    ddqf = np.gradient(dqf, step, axis=0)
    keep = slice(edge, len(t) - edge)
    return Derivatives(t[keep], qf[keep], dqf[keep], ddqf[keep], {k: v[keep] for k, v in signals.items()},
                       fc, resampled)
