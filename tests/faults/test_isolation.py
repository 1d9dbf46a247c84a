import numpy as np
import pytest

from mrrtool.faults.filters import lowpass
from mrrtool.faults.isolation import isolate

DT = 1e-3


def _case(kind, n=4000, kf=3500):
    t = np.arange(n) * DT
    tau_cmd = 0.03 + 0.01 * np.sin(2 * t)
    zeta = np.zeros(n)
    if kind == "free-swinging":
        zeta[kf:] = tau_cmd[kf:]
    elif kind == "saturated":
        zeta[kf:] = tau_cmd[kf:] - 0.3
    else:
        zeta[kf:] = 1.0 * (t[kf:] - t[kf])
    rng = np.random.default_rng(0)
    e = lowpass(zeta, 1.0, 10.0, DT) + 1e-6 * rng.normal(size=n) + 2e-5 * np.sin(3 * t)
    return t, e, tau_cmd, kf


@pytest.mark.parametrize("kind", ["free-swinging", "saturated", "ramp"])
def test_each_hypothesis_is_recognised_with_its_onset(kind):
    t, e, tau_cmd, kf = _case(kind)
    k_alarm = kf + 6
    iso = isolate(t, e, tau_cmd, k_alarm, 0.3, 1.0, 10.0, DT)
    assert iso.fault_type == kind
    assert iso.confidence > 0.9
    assert iso.onset_s == pytest.approx(t[kf], abs=1.5e-3)
    if kind == "ramp":
        assert iso.ramp_rate == pytest.approx(1.0, rel=0.05)
    assert iso.runner_up in {"free-swinging", "saturated", "ramp"} - {kind}
    ev = iso.evidence
    assert sum(v["weight"] for v in ev.values()) == pytest.approx(1.0)
    assert min(ev, key=lambda h: ev[h]["bic"]) == kind
    assert ev[kind]["onset_s"] == pytest.approx(t[kf], abs=1.5e-3)


def test_no_fault_shape_is_unknown():
    n = 4000
    t = np.arange(n) * DT
    rng = np.random.default_rng(1)
    e = 1e-4 * rng.normal(size=n)  # an alarm on pure noise
    iso = isolate(t, e, 0.03 * np.ones(n), 3500, 0.3, 1.0, 10.0, DT)
    assert iso.fault_type == "unknown"


def test_change_search_follows_how_the_statistic_rose():
    from mrrtool.faults.detector import change_search

    t = np.arange(2000) * DT
    assert change_search(t, 1000, 999) == pytest.approx(0.06)  # a leap: quiet until just before
    creep = np.clip((t - 1.0) / 0.2, 0.0, None) ** 3  # a slope GLR ~ n³: alarm at 1.2 s
    k = int(np.argmax(creep > 1.0))
    quiet = int(np.flatnonzero(creep[:k] <= 0.2)[-1])
    assert change_search(t, k, quiet) == pytest.approx(3 * (t[k] - t[quiet]))
    assert 3 * (t[k] - t[quiet]) > t[k] - 1.0  # reaches back past the true change
    assert change_search(t, 1500, -1) == 0.5  # never quiet: the longest span


def test_isolating_on_its_span_alone_gives_the_same_result():
    from mrrtool.faults.isolation import span

    n, k = 8000, 5000
    t = np.arange(n) * DT
    rng = np.random.default_rng(7)
    tau = 0.05 + 0.01 * np.sin(2 * np.pi * 0.7 * t)
    zeta = np.where(t >= t[4990], tau, 0.0)  # free-swinging at 4.99 s
    e = lowpass(zeta, 1.0, 10.0, DT) + 2e-5 * rng.normal(size=n)
    Yf = rng.normal(size=(n, 4)) * 1e-3
    stuck = np.zeros(n, dtype=bool)
    brk = np.full(n, 0.03)
    full = isolate(t, e, tau, k, 0.3, 1.0, 10.0, DT, stuck=stuck, Yf=Yf, brk=brk)
    lo, hi = span(k, n, DT)
    assert (lo, hi) == (k - 2550, k + 51)  # 2 s history, 0.5 s search, 50 ms before, 50 ms after
    part = isolate(t[lo:hi], e[lo:hi], tau[lo:hi], k - lo, 0.3, 1.0, 10.0, DT, stuck=stuck[lo:hi], Yf=Yf[lo:hi],
                   brk=brk[lo:hi])
    assert full.fault_type == "free-swinging"
    assert part.to_dict() == full.to_dict()
