import numpy as np
import pytest

from mrrtool.errors import UsageError
from mrrtool.faults.filters import lowpass
from mrrtool.faults.thresholds import (
    JointCalibration,
    ThresholdSpec,
    alarm_episodes,
    evaluate,
    innovation,
    parse_threshold,
)

DT = 1e-3


def test_parse_threshold():
    assert parse_threshold("fixed:2e-4").value == 2e-4
    assert parse_threshold("cusum").method == "cusum"
    assert parse_threshold("fixed:1").label == "fixed:1"
    for bad in ("fixed:abc", "fixed:-1", "median"):
        with pytest.raises(UsageError):
            parse_threshold(bad)


def test_bound_is_appendix2_eq_2_9():
    rng = np.random.default_rng(1)
    Yf = rng.normal(size=(50, 4))
    nominal = np.array([0.12, 0.015, 0.0152, 100.0])
    theta = nominal * 1.1
    e = rng.normal(size=50)
    spec = ThresholdSpec(method="bound", bound_pct=50, eps=0.0)
    stat, rho = evaluate(spec, np.arange(50) * DT, e, DT, Yf, np.tile(theta, (50, 1)), nominal)
    width = np.maximum(np.abs(0.5 * nominal - theta), np.abs(1.5 * nominal - theta))  # = 0.6·nominal
    np.testing.assert_allclose(rho, np.abs(Yf) @ width)
    np.testing.assert_allclose(width, 0.6 * nominal)
    np.testing.assert_allclose(stat, np.abs(e))


def test_adaptive_dead_zone_eq_5_44():
    t = np.arange(100) * DT
    e = np.linspace(-1, 1, 100)
    spec = ThresholdSpec(method="adaptive", eps=0.01)
    _, thr = evaluate(spec, t, e, DT, calibration=JointCalibration(rho_c=0.5, t_c=0.05))
    np.testing.assert_allclose(thr[t <= 0.05], np.abs(e[t <= 0.05]) + 0.01)
    assert np.all(thr[t > 0.05] == 0.5)
    with pytest.raises(UsageError):
        evaluate(spec, t, e, DT)


def test_sliding_window_is_trailing_max_with_guard():
    rng = np.random.default_rng(2)
    ae = np.abs(rng.normal(size=3000))
    spec = ThresholdSpec(method="sliding", window=0.5, guard=0.1, margin=2.0, eps=0.0)
    _, thr = evaluate(spec, np.arange(3000) * DT, ae, DT)
    w, g = 501, 100
    for k in (w + g, 1000, 2999):
        assert thr[k] == pytest.approx(2.0 * ae[k - g - w + 1: k - g + 1].max())
    np.testing.assert_allclose(thr[: w + g], ae[: w + g])  # not yet settled: |e| + ε, no alarm


def test_innovation_undoes_the_filter():
    rng = np.random.default_rng(3)
    u = np.cumsum(rng.normal(size=2000)) * 1e-3  # smooth-ish input
    e = lowpass(u, 1.0, 10.0, DT)
    w = innovation(e, DT, 1.0, 10.0)
    np.testing.assert_allclose(w[1:], 0.5 * (u[1:] + u[:-1]), atol=2e-4 * np.abs(u).max())


def test_cusum_detects_a_step_fast_and_is_quiet_on_noise():
    rng = np.random.default_rng(4)
    n = 20000
    u = 1e-3 * rng.normal(size=n)
    u_fault = u.copy()
    u_fault[15000:] += 5e-3  # a step of 5 σ in the unfiltered residual
    spec = ThresholdSpec(method="cusum")
    t = np.arange(n) * DT
    stat0, h = evaluate(spec, t, lowpass(u, 1.0, 10.0, DT), DT)
    assert stat0.max() < h[0]
    stat1, h = evaluate(spec, t, lowpass(u_fault, 1.0, 10.0, DT), DT)
    k = int(np.argmax(stat1 > h))
    assert 15000 <= k <= 15010


def test_alarm_episodes():
    a = np.array([0, 1, 1, 0, 0, 1, 0, 1], bool)
    np.testing.assert_array_equal(alarm_episodes(a), [1, 5, 7])
