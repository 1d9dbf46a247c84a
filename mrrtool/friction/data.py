"""The samples of a friction log the fit can use, and which parameters they excite.

The log goes to a uniform time grid with Savitzky–Golay q̇ and q̈; per joint, samples in the
stiction dead band or at the torque limit are left out and the rest split into runs of one
direction (:func:`select_samples`); :func:`check_excitation` holds at nominal the parameters of
Eq. (2.22)–(2.23) the data cannot determine, with the range of data that would be needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import NotConverged
from ..log import JointLog
from ..robot import Friction, Joint


@dataclass(frozen=True)
class PreparedLog:
    """The log on a uniform time grid, with Savitzky–Golay velocity and acceleration."""

    t: np.ndarray
    h: float
    dq: np.ndarray  # model input q̇
    dq_raw: np.ndarray
    ddq: np.ndarray  # SG q̈ (lsq, plots)
    tau: np.ndarray
    tau_s: np.ndarray | None
    q: np.ndarray | None = None


def prepare_log(log: JointLog, sg_window: float, src: str) -> tuple[PreparedLog, list[str]]:
    """Uniform time grid (resampled if needed) and Savitzky–Golay q̇, q̈ of every joint."""
    from scipy.signal import savgol_filter
    notes = []
    t = log.t
    steps = np.diff(t)
    h = float(np.median(steps))
    signals = {s: getattr(log, s) for s in ("q", "dq", "tau_cmd", "tau_s")}
    if np.max(np.abs(steps - h)) > 0.01 * h:
        tu = t[0] + h * np.arange(int(round((t[-1] - t[0]) / h)) + 1)
        tu = tu[tu <= t[-1] + 1e-12]
        for k, v in signals.items():
            if v is not None:
                signals[k] = np.column_stack([np.interp(tu, t, v[:, j]) for j in range(v.shape[1])])
        notes.append(f"{src}: sample times vary by more than 1 %; resampled to a uniform "
                     f"{1.0 / h:.6g} Hz grid by linear interpolation")
        t = tu
    win = max(5, int(round(sg_window / h)) | 1)
    win = min(win, len(t) if len(t) % 2 else len(t) - 1)
    if signals["dq"] is not None:
        dq_raw = signals["dq"]
        dq = savgol_filter(dq_raw, win, 3, axis=0)
        ddq = savgol_filter(dq_raw, win, 3, deriv=1, delta=h, axis=0)
    else:
        q = signals["q"]
        dq = savgol_filter(q, win, 3, deriv=1, delta=h, axis=0)
        ddq = savgol_filter(q, win, 3, deriv=2, delta=h, axis=0)
        dq_raw = dq
        notes.append(f"{src}: no dq in the log; velocity derived from q by a Savitzky-Golay "
                     f"differentiator ({win} samples)")
    return PreparedLog(t=t, h=h, dq=dq, dq_raw=dq_raw, ddq=ddq, tau=signals["tau_cmd"],
                       tau_s=signals["tau_s"], q=signals["q"]), notes


@dataclass(frozen=True)
class JointData:
    """The samples of one joint that enter the fit (all arrays full length)."""

    where: str
    gamma: float
    dq_model: np.ndarray  # q̇ in the model: raw (filtered) or smoothed (lsq)
    dq_s: np.ndarray  # smoothed q̇
    dq_raw: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    tau_s: np.ndarray  # zeros without a torque sensor
    has_load: bool
    keep: np.ndarray  # fitted samples
    start: np.ndarray  # each sample's run start
    n_runs: int
    v_db: float
    sigma_v: float
    n_sat: int
    q: np.ndarray | None = None  # the joint angle, when logged (for naming what the model misses)

    @property
    def tl(self) -> np.ndarray:
        """The load reflected to the motor side, τ_s/γ (the argument of g_l, Eq. (2.23))."""
        return self.tau_s / self.gamma

    @property
    def n_fit(self) -> int:
        return int(self.keep.sum())


@dataclass
class Excitation:
    """What the data excite: the parameters held at nominal and the a priori report."""

    fixed: set[str]
    report: dict[str, Any]
    warnings: list[str]
    n_need: int  # samples a direction or speed range needs to count
    qs_nom: float  # nominal Stribeck velocity 1/sqrt(Fτ)
    load_max: float  # 95th percentile of |τ_s/γ|
    v_abs: np.ndarray  # |q̇| of the fitted samples


def select_samples(prep: PreparedLog, j: int, joint: Joint, *, method: str, v_min: float,
                   sg_window: float, where: str) -> tuple[JointData, list[str], list[str]]:
    """The moving, unsaturated samples of joint j, split into runs of one direction.

    A dead band of 4 × the velocity noise (at least ``v_min``) leaves stiction out (there the
    friction of Eq. (2.22) is not a function of q̇); samples at the torque limit are left out
    (the delivered torque is not the command). Returns the data, notes and warnings to append
    after the fit's own.
    """
    gamma = joint.gear_ratio
    h = prep.h
    dq_s = prep.dq[:, j]
    tau = prep.tau[:, j]
    has_load = prep.tau_s is not None
    tau_s = prep.tau_s[:, j] if prep.tau_s is not None else np.zeros_like(tau)
    late_warnings: list[str] = []
    notes: list[str] = []

    sigma_v = _noise_sigma(prep.dq_raw[:, j], h)
    v_db = max(v_min, 4.0 * sigma_v)
    moving = np.abs(dq_s) > v_db
    # at the motor torque limit the delivered torque is not the command: leave those samples out
    # (a command far above the limit means the robot file does not describe this drive)
    saturated = np.abs(tau) >= 0.995 * joint.torque_limit
    n_sat = int(np.sum(saturated & moving))
    tau_max = float(np.max(np.abs(tau)))
    if n_sat and tau_max > 1.5 * joint.torque_limit:
        late_warnings.append(
            f"{where}: tau_cmd reaches {tau_max:.3g} N m, far above the robot file's torque limit "
            f"{joint.torque_limit:g} N m: wrong robot file or units? (samples above the limit kept)")
        n_sat = 0
    elif n_sat:
        moving &= ~saturated
        notes.append(f"{where}: {n_sat} moving samples with |tau_cmd| at the torque limit "
                     f"{joint.torque_limit:g} N m left out (delivered torque unknown there)")
    if method == "lsq":
        # the SG window around a stuck sample is contaminated: drop half a window around
        guard = max(1, int(round(0.5 * sg_window / h)))
        stuck = np.convolve((~moving).astype(float), np.ones(2 * guard + 1), mode="same") > 0
        moving &= ~stuck
    sign = np.sign(dq_s)
    keep, start, n_runs = _segments(moving, sign, min_len=max(10, int(round(0.05 / h))))
    n_fit = int(keep.sum())
    if n_fit < 50:
        raise NotConverged(
            f"{where}: only {n_fit} samples move faster than the dead band {v_db:.3g} rad/s "
            f"(max |dq| = {np.max(np.abs(dq_s)):.3g} rad/s); need runs at constant speeds of "
            "0.01-1 rad/s in both directions"
        )
    data = JointData(
        where=where, gamma=gamma, dq_model=(prep.dq_raw if method == "filtered" else prep.dq)[:, j],
        dq_s=dq_s, dq_raw=prep.dq_raw[:, j], ddq=prep.ddq[:, j], tau=tau, tau_s=tau_s,
        has_load=has_load, keep=keep, start=start, n_runs=n_runs, v_db=v_db, sigma_v=sigma_v, n_sat=n_sat,
        q=None if prep.q is None else prep.q[:, j])
    return data, notes, late_warnings


def check_excitation(data: JointData, nominal: Friction, fix_user: tuple[str, ...],
                     asymmetric: bool = False) -> Excitation:
    """A priori excitation check: parameters the data cannot determine are held at nominal.

    No ``tau_s`` or no load variation → g1, g2 of Eq. (2.23); no samples below the nominal
    Stribeck velocity → Fs, Fτ of Eq. (2.22); for the ``asymmetric`` model (per-direction
    parameters ``B_neg`` ...), no motion in one direction → that direction's B, Fc, Fs, Fτ.
    Each with a warning naming the data needed.
    """
    where, gamma, keep, dq_s = data.where, data.gamma, data.keep, data.dq_s
    n_fit = data.n_fit
    fixed = set(fix_user)
    warnings: list[str] = []
    v_abs = np.abs(dq_s[keep])
    n_need = max(50, int(0.005 * n_fit))
    n_pos, n_neg = int(np.sum(dq_s[keep] > 0)), int(np.sum(dq_s[keep] < 0))
    qs_nom = 1.0 / math.sqrt(nominal.Ftau) if nominal.Ftau > 0 else 0.1
    n_low = int(np.sum(v_abs < qs_nom))
    tl_k = np.abs(data.tl[keep])
    lo_l, hi_l = (np.percentile(tl_k, [5, 95]) if data.has_load else (0.0, 0.0))
    g1_ref = max(abs(nominal.g1), 1.0)
    report = {
        "dead_band": data.v_db, "velocity_noise": data.sigma_v, "runs": data.n_runs,
        "speed_range": [float(v_abs.min()), float(v_abs.max())],
        "samples_positive": n_pos, "samples_negative": n_neg,
        "samples_below_stribeck_velocity": n_low, "stribeck_velocity_reference": qs_nom,
        "load_range_link_side": [float(lo_l * gamma), float(hi_l * gamma)] if data.has_load else None,
        "saturated_samples": data.n_sat,
    }
    if min(n_pos, n_neg) < n_need and asymmetric:
        which = "negative" if n_neg < n_need else "positive"
        held = [f"{k}_{which[:3]}" for k in ("B", "Fc", "Fs", "Ftau")]
        warnings.append(
            f"{where}: no {which}-direction motion above the dead band ({min(n_pos, n_neg)} samples): "
            f"{', '.join(held)} are not identifiable and held at nominal; "
            f"need runs with dq {'<' if which == 'negative' else '>'} 0")
        fixed |= set(held)
    elif min(n_pos, n_neg) < n_need:
        which = "negative" if n_neg < n_need else "positive"
        warnings.append(
            f"{where}: no {which}-direction motion above the dead band ({min(n_pos, n_neg)} samples): "
            f"friction is assumed symmetric and F_m for the {which} direction is extrapolated; "
            f"need runs with dq {'<' if which == 'negative' else '>'} 0")
    if not data.has_load:
        if not {"g1", "g2"} <= fixed:
            warnings.append(
                f"{where}: the log has no tau_s (torque sensor): g1, g2 are not identifiable and held "
                f"at nominal (load term off, tau_s taken as 0); Fc is the Coulomb level at the log's "
                f"unknown load")
        fixed |= {"g1", "g2"}
    elif g1_ref * (hi_l - lo_l) < 0.1 and not {"g1", "g2"} <= fixed:
        need = 0.1 * gamma / g1_ref
        warnings.append(
            f"{where}: no load variation (|tau_s| spans {lo_l * gamma:.3g}..{hi_l * gamma:.3g} N m link "
            f"side): g1, g2 are not identifiable and held at nominal; need loads varying over "
            f">= {need:.3g} N m link side (several levels from 0 to ~{3 * need:.3g} N m)")
        fixed |= {"g1", "g2"}
    if n_low < n_need and not {"Fs", "Ftau"} <= fixed:
        warnings.append(
            f"{where}: {n_low} samples below the Stribeck velocity {qs_nom:.3g} rad/s (1/sqrt(Ftau) "
            f"nominal; slowest run {v_abs.min():.3g} rad/s): Fs, Ftau are not identifiable and held at "
            f"nominal; need constant-speed runs between ~{max(0.2 * qs_nom, data.v_db):.3g} and "
            f"{2 * qs_nom:.3g} rad/s")
        fixed |= {"Fs", "Ftau"}
    # (B needs no a priori check: over a narrow speed range the interval check below catches
    # a B confounded with the Stribeck term, and on the thesis trajectory, 0.11 rad/s at most,
    # B is still found to ±2 %.)
    return Excitation(fixed=fixed, report=report, warnings=warnings, n_need=n_need, qs_nom=qs_nom,
                       load_max=float(hi_l), v_abs=v_abs)


def _segments(moving: np.ndarray, sign: np.ndarray, min_len: int):
    """Runs of moving samples of one direction: keep mask, each sample's run start, run count.

    Runs shorter than ``min_len`` are dropped; samples not kept point at themselves.
    """
    n = moving.size
    brk = moving.copy()
    brk[1:] &= ~moving[:-1] | (sign[1:] != sign[:-1])
    run_id = np.cumsum(brk) - 1
    starts = np.flatnonzero(brk)
    start_of = np.arange(n)
    keep = moving.copy()
    if starts.size:
        rid = run_id[moving]
        start_of[moving] = starts[rid]
        lengths = np.bincount(rid, minlength=starts.size)
        keep[moving] = lengths[rid] >= min_len
        n_runs = int(np.sum(lengths >= min_len))
    else:
        n_runs = 0
    start_of[~keep] = np.flatnonzero(~keep)
    return keep, start_of.astype(np.int64), n_runs


def torque_resolution(x: np.ndarray) -> float:
    """Smallest step between distinct values of x (0 when x looks continuous)."""
    u = np.unique(x)
    if u.size < 2:
        return 0.0
    if u.size > 0.2 * x.size:
        return 0.0
    return float(np.min(np.diff(u)))


def _noise_sigma(x: np.ndarray, h: float) -> float:
    """Robust σ of the high-frequency part of x (MAD of second differences / sqrt(6))."""
    d2 = np.diff(x, 2)
    if d2.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))
