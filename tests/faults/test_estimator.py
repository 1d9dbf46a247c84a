import numpy as np
import pytest

from mrrtool.errors import InvalidParameter
from mrrtool.faults.estimator import (
    EstimatorSettings,
    JointRegression,
    adaptation_time_constant,
    adaptive_law,
    estimate,
    friction_sign,
    joint_regression,
)
from mrrtool.faults.steps import predict_and_adapt


def _pe_regression(n=20000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    Yf = np.column_stack([np.sin(13 * t), np.cos(7 * t), np.sin(29 * t + 1), 0.5 + 0.2 * np.sin(50 * t)])
    Yf += 0.01 * rng.normal(size=Yf.shape)
    theta = np.array([0.3, -0.2, 0.5, 0.1])
    return JointRegression(r=Yf @ theta, Yf=Yf, tau_cmd=np.zeros(n), stuck=np.zeros(n, bool), brk=np.zeros(n)), theta


@pytest.mark.parametrize("adaptation", ["gradient", "normalized"])
def test_adaptive_law_recovers_parameters_under_persistent_excitation(adaptation):
    reg, theta = _pe_regression()
    s = EstimatorSettings(adaptation=adaptation, gamma=(50.0, 50.0, 50.0, 50.0), normalized_rate=5.0)
    est = estimate(reg, np.zeros(4), s, 1e-3, m0=10.0, nominal_theta=np.ones(4))
    np.testing.assert_allclose(est.theta_final, theta, atol=5e-3)
    assert np.abs(est.e[-2000:]).max() < 1e-3 * np.abs(reg.r).max()
    # e[k] uses θ̂[k] (before the update)
    np.testing.assert_allclose(est.e, reg.r - np.einsum("nk,nk->n", reg.Yf, est.theta), atol=1e-15)


def test_sigma_modification_leaks_exactly_beyond_2M0():
    n, dt = 1000, 1e-3
    reg = JointRegression(r=np.zeros(n), Yf=np.zeros((n, 4)), tau_cmd=np.zeros(n), stuck=np.zeros(n, bool), brk=np.zeros(n))
    th0 = np.array([3.0, 0.0, 0.0, 0.0])  # ‖θ̂‖ = 3 > 2·M0 = 2 for all of the run
    s = EstimatorSettings(sigma0=0.1, gamma=(3.5, 2, 2.25, 3))
    est = estimate(reg, th0, s, dt, m0=1.0)
    assert est.theta_final[0] == pytest.approx(3.0 * (1 - dt * 3.5 * 0.1) ** n, rel=1e-12)
    # inside M0 no leakage at all
    est2 = estimate(reg, np.array([0.5, 0, 0, 0]), s, dt, m0=1.0)
    assert est2.theta_final[0] == 0.5


def test_compiled_kernel_equals_python_reference():
    reg, _ = _pe_regression(3000, seed=3)
    law = adaptive_law(EstimatorSettings(adaptation="normalized"), np.ones(4), 1.5, 1e-3)
    out = []
    for fn in (predict_and_adapt, predict_and_adapt.py_func):
        theta = (2.0, 2.0, 2.0, 2.0)
        e = np.empty(3000)
        for k in range(3000):
            e[k], theta = fn(law, theta, reg.r[k], *reg.Yf[k])
        out.append((e, np.array(theta)))
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-12)


def test_nominal_estimator_keeps_theta_and_settings_validate():
    reg, theta = _pe_regression(100)
    est = estimate(reg, theta, EstimatorSettings(estimator="nominal"), 1e-3, 10.0)
    np.testing.assert_allclose(est.e, 0.0, atol=1e-15)
    with pytest.raises(InvalidParameter) as err:
        EstimatorSettings(estimator="magic")
    assert err.value.parameter == "estimator"
    with pytest.raises(InvalidParameter) as err:
        EstimatorSettings(gamma=(1.0, 2.0))
    assert err.value.parameter == "gamma"


def test_thesis_gains_adapt_slowly_on_the_experiment(robot, simlog):
    """Measured: with Γ = diag(3.5, 2, 2.25, 3) and ‖Y_f‖ ~ 0.1 the plain law
    needs far longer than the 30 s run in its slowest directions."""
    log = simlog(None, noise="none")
    jt = robot.joints[0]
    reg = joint_regression(log.dq[:, 0], log.tau_cmd[:, 0], log.tau_s[:, 0], jt, jt.friction, EstimatorSettings(),
                           1e-3, log.t)
    tau = adaptation_time_constant(reg.Yf)
    assert tau[0] > 10.0  # even the fastest direction: > 10 s
    assert tau[-1] > 1e4  # the Fτ direction: practically frozen


def test_exact_nominal_model_gives_tiny_residual(robot, simlog):
    log = simlog(None, noise="none")
    s = EstimatorSettings(estimator="nominal")
    for i, jt in enumerate(robot.joints):
        reg = joint_regression(log.dq[:, i], log.tau_cmd[:, i], log.tau_s[:, i], jt, jt.friction, s, 1e-3, log.t)
        e = reg.r - reg.Yf @ jt.friction.theta
        # against filtered torques of several mN·m: model and plant agree to ~1e-5 N·m
        assert np.abs(e).max() < 3e-5
        assert np.abs(reg.tau_f).max() > 2e-3


def test_stick_aware_sign(robot):
    jt = robot.joints[0]
    dq = np.array([0.1, -0.1, 0.0, 0.0, 0.0])
    tau_cmd = np.array([0.0, 0.0, 0.01, -1.0, 1.0])
    s = friction_sign(dq, tau_cmd, np.zeros(5), jt, jt.friction, 5e-3)
    brk = jt.friction.Fc + jt.friction.Fs
    np.testing.assert_allclose(s, [1.0, -1.0, 0.01 / brk, -1.0, 1.0])
    np.testing.assert_allclose(friction_sign(dq, tau_cmd, np.zeros(5), jt, jt.friction, 0.0), [1, -1, 0, 0, 0])


def test_fused_front_end_equals_the_friction_module(robot, simlog):
    """joint_regression's compiled front end reproduces friction.regressor + filters.lowpass, with
    the command held by the drive over every step in which the joint moved (ZOH), Eq. (5.6)–(5.7)."""
    from scipy.signal import lfilter

    from mrrtool.faults.filters import accel_free_term, coefficients, lowpass
    from mrrtool.friction.model import regressor

    log = simlog(None, noise="realistic")
    jt = robot.joints[1]
    s = EstimatorSettings()
    dq, tc, ts = log.dq[:5000, 1], log.tau_cmd[:5000, 1], log.tau_s[:5000, 1]
    reg = joint_regression(dq, tc, ts, jt, jt.friction, s, 1e-3, log.t[:5000])
    sig = friction_sign(dq, tc, ts, jt, jt.friction, s.stick_velocity)
    Y, phi = regressor(np.maximum(np.abs(dq), 1e-300), ts, jt.friction, jt.gear_ratio)
    Y[:, 0] = dq
    Y[:, 1:] *= sig[:, None]
    u = ts / jt.gear_ratio + phi * sig
    # f * τ_cmd step by step: y[k] = a y[k−1] + (the step's input term); ZOH (the drive's hold) where the
    # joint moved in the step, FOH where it was stuck at both ends (friction balanced the command)
    b0, b1, a = coefficients(1, 10, 1e-3)
    _, b1_held, _ = coefficients(1, 10, 1e-3, hold="zoh")
    moved = ~(reg.stuck[1:] & reg.stuck[:-1])
    assert 50 < (~moved).sum() < moved.sum()  # both kinds of step occur in this log (130 stuck steps)
    step = np.where(moved, b1_held * tc[:-1], b0 * tc[1:] + b1 * tc[:-1])
    cmd_f = np.r_[0.0, lfilter([1.0], [1.0, -a], step)]
    assert np.abs(cmd_f - lowpass(tc, 1, 10, 1e-3)).max() > 1e-6  # the hold matters at this tolerance
    r = cmd_f - lowpass(u, 1, 10, 1e-3) - accel_free_term(dq, jt.M, 1, 10, 1e-3, log.t[:5000])
    np.testing.assert_allclose(reg.r, r, atol=1e-15)
    np.testing.assert_allclose(reg.Yf, lowpass(Y, 1, 10, 1e-3), atol=1e-15)
    np.testing.assert_allclose(reg.tau_f, lowpass(tc, 1, 10, 1e-3), atol=1e-15)
