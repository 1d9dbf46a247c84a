import numpy as np
import pytest

from mrrtool.errors import BadInput
from mrrtool.faults.filters import accel_free_term, coefficients, lowpass, timing_jitter

AL, BE, H = 1.0, 10.0, 1e-3


def test_foh_is_exact_for_piecewise_linear_input():
    t = np.arange(2001) * H
    x = 1 + 2 * t
    y = lowpass(x, AL, BE, H)
    e = np.exp(-BE * t)
    exact = AL * ((1 - e) / BE + 2 * (t / BE - (1 - e) / BE**2))
    assert y[0] == 0.0
    np.testing.assert_allclose(y, exact, atol=1e-14)


def test_zoh_is_exact_for_held_input():
    # a held step of 1 from t=0: y(t) = α(1 − e^{−βt})/β at the samples
    t = np.arange(500) * H
    y = lowpass(np.ones_like(t), AL, BE, H, hold="zoh")
    np.testing.assert_allclose(y, AL * (1 - np.exp(-BE * t)) / BE, atol=1e-15)


def test_sinusoid_matches_convolution_and_columns_are_independent():
    t = np.arange(3001) * H
    x = np.column_stack([np.sin(3 * t), 2 * np.sin(3 * t)])
    y = lowpass(x, 2.0, BE, H)
    exact = 2.0 * (BE * np.sin(3 * t) - 3 * np.cos(3 * t) + 3 * np.exp(-BE * t)) / (BE**2 + 9)
    np.testing.assert_allclose(y[:, 0], exact, atol=2e-7)
    np.testing.assert_allclose(y[:, 1], 2 * y[:, 0], rtol=1e-12)


def test_acceleration_free_term_equals_filtered_inertia_torque():
    # q̇ = sin 3t + 0.5, q̈ = 3 cos 3t: f*(M q̈) in closed form
    t = np.arange(3001) * H
    M = 1.7e-3
    got = accel_free_term(np.sin(3 * t) + 0.5, M, AL, BE, H)
    exact = M * AL * (BE * 3 * np.cos(3 * t) + 9 * np.sin(3 * t) - 3 * BE * np.exp(-BE * t)) / (BE**2 + 9)
    np.testing.assert_allclose(got, exact, atol=3e-6 * M)


def test_small_step_series_branch_is_continuous():
    a = coefficients(1.0, 1e-3, 0.999, "foh")  # βh just below the series switch
    b = coefficients(1.0, 1e-3, 1.001, "foh")
    assert a[0] == pytest.approx(b[0], rel=1e-2) and a[1] == pytest.approx(b[1], rel=1e-2)
    # the series branch equals the closed form (whose cancellation costs only ~1e-10 at βh = 1e-3)
    beta, dt = 1e-3, 0.999
    ea, bh = np.exp(-beta * dt), beta * dt
    c0 = -np.expm1(-bh) / beta
    c1 = dt * c0 - (1 - ea - bh * ea) / beta**2
    assert a[0] == pytest.approx(c1 / dt, rel=1e-8) and a[1] == pytest.approx(c0 - c1 / dt, rel=1e-8)


def test_bad_filter_arguments_and_jitter():
    with pytest.raises(BadInput):
        coefficients(1.0, -1.0, H)
    with pytest.raises(BadInput):
        coefficients(1.0, 1.0, H, hold="cubic")
    t = np.arange(10) * H
    assert timing_jitter(t) == pytest.approx(0.0, abs=1e-9)
    t2 = t.copy()
    t2[5] += 0.5 * H
    assert timing_jitter(t2) == pytest.approx(0.5, rel=1e-6)


@pytest.mark.parametrize("shape", [(700,), (300, 3), (1,), (0, 2)])
def test_lowpass_is_scipy_lfilter_bit_for_bit(shape):
    """The compiled recursion is lfilter's (direct form II transposed, initial state −b0·x[0] so
    y[0] = 0), operation for operation; also on a strided column view."""
    from scipy.signal import lfilter

    x = np.random.default_rng(3).normal(size=shape)
    b0, b1, a = coefficients(AL, BE, H)
    want = lfilter([b0, b1], [1.0, -a], x, axis=0, zi=-b0 * x[:1])[0] if x.shape[0] else x
    assert np.array_equal(lowpass(x, AL, BE, H), want)
    if x.ndim == 2 and x.shape[0]:
        assert np.array_equal(lowpass(x[:, 1], AL, BE, H), want[:, 1])


def test_a_command_the_drive_holds_over_each_sample_leaves_no_residual():
    """The exact motor M v̇ = τ_cmd[k] − B v on [t_k, t_{k+1}) (a drive that holds each command, as
    a saturated drive chattering between its limits from one sample to the next): the front end's
    innovation, with the true friction, is zero to the discretisation of v. Taking the command as
    linear between samples instead (as before) left ±Δτ_cmd/2 = ±0.3 N·m in the innovation."""
    from mrrtool import load_robot
    from mrrtool.faults.estimator import EstimatorSettings, joint_regression
    from mrrtool.faults.thresholds import innovation
    from mrrtool.robot import Friction

    joint = load_robot("mrr-2link").joints[0]
    fr = Friction(B=0.12, Fc=0.0, Fs=0.0, Ftau=100.0, g1=0.0, g2=0.0)
    n = 3000
    cmd = 0.5 + 0.3 * (-1.0) ** np.arange(n)  # chatter at the sample rate
    cmd[1500:] += 0.2  # and a step
    decay = np.exp(-fr.B * H / joint.M)
    v = np.empty(n)
    v[0] = 4.0
    for k in range(n - 1):  # exact for a held command
        v[k + 1] = cmd[k] / fr.B + (v[k] - cmd[k] / fr.B) * decay
    reg = joint_regression(v, cmd, np.zeros(n), joint, fr, EstimatorSettings(), H)
    e = reg.r - reg.Yf @ fr.theta
    w = innovation(e, H, AL, BE)
    assert np.max(np.abs(w[1:])) < 3e-4  # N·m (FOH on v, whose decay e^{−Bt/M} is not linear); was 0.3
