"""The friction models of mrrtool/friction.py: Eq. (2.22)-(2.23) values, the regressor form
(2.24)-(2.28) and the LuGre model (2.16)."""

import math

import numpy as np
import pytest

from mrrtool.friction.model import LuGre, g_load, regressor, stribeck
from mrrtool.robot import Friction

J2 = Friction(B=0.12, Fc=0.015, Fs=0.0152, Ftau=100.0, g1=4.9, g2=0.6)  # Table 3.2, joint 2
GAMMA = 101.0


def test_stribeck_worked_value():
    # dq = 0.1 rad/s, tau_s = 20.2 N m link side -> tau_s/gamma = 0.2:
    # g_l = 1 + 4.9*0.2 + 0.6*0.04 = 2.004; e^{-100*0.01} = e^-1
    expected = 0.12 * 0.1 + 2.004 * 0.015 + 0.0152 * math.exp(-1.0)
    assert stribeck(0.1, 20.2, J2, GAMMA) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.0476518, abs=1e-6)


def test_stribeck_is_odd_in_velocity_even_in_load_and_zero_at_rest():
    dq = np.array([-0.7, -0.05, 0.05, 0.7])
    for load in (0.0, 15.0, -15.0):
        fr = stribeck(dq, load, J2, GAMMA)
        np.testing.assert_allclose(fr[::-1], -fr, rtol=1e-14)
    np.testing.assert_allclose(stribeck(dq, 12.0, J2, GAMMA), stribeck(dq, -12.0, J2, GAMMA), rtol=1e-14)
    assert stribeck(0.0, 10.0, J2, GAMMA) == 0.0


def test_stribeck_limits_breakaway_and_viscous():
    # just above zero speed: g_l Fc + Fs; at high speed: B dq + g_l Fc
    assert stribeck(1e-9, 0.0, J2, GAMMA) == pytest.approx(J2.Fc + J2.Fs, rel=1e-6)
    assert stribeck(2.0, 0.0, J2, GAMMA) == pytest.approx(0.24 + J2.Fc + J2.Fs * math.exp(-400), rel=1e-12)


def test_g_load_on_reflected_torque():
    # g_l on tau_s/gamma (docs/design.md, Interpretations of the thesis):
    # at tau_s = 20 N m and Table 3.2's g1 ~ 5, g2 ~ 0.7, g_l ~ 2.0 (not ~360)
    assert g_load(20.0, GAMMA, 4.9, 0.6) == pytest.approx(1 + 4.9 * 20 / 101 + 0.6 * (20 / 101) ** 2)
    assert 1.9 < g_load(20.0, GAMMA, 5.1, 0.65) < 2.1
    assert g_load(-20.0, GAMMA, 4.9, 0.6) == g_load(20.0, GAMMA, 4.9, 0.6)
    assert g_load(0.0, GAMMA, 4.9, 0.6) == 1.0


def test_regressor_reproduces_model_at_nominal():
    rng = np.random.default_rng(3)
    dq = rng.uniform(-1.0, 1.0, 500)
    tau_s = rng.uniform(-40.0, 40.0, 500)
    Y, phi = regressor(dq, tau_s, J2, GAMMA)
    assert Y.shape == (500, 4) and phi.shape == (500,)
    np.testing.assert_allclose(Y @ J2.theta + phi * np.sign(dq), stribeck(dq, tau_s, J2, GAMMA),
                               rtol=1e-12, atol=1e-15)


def test_regressor_is_the_first_order_expansion_in_theta():
    # Y theta + Phi sign is linear in theta; its error against Eq. (2.22) is second order in
    # the Ftau, Fs offsets (the exponential is linearised about the nominal values)
    dq = np.linspace(-0.5, 0.5, 201)
    Y, phi = regressor(dq, 5.0, J2, GAMMA)
    errors = []
    for eps in (0.02, 0.01):
        true = Friction(B=J2.B, Fc=J2.Fc, Fs=J2.Fs * (1 + eps), Ftau=J2.Ftau * (1 + eps), g1=J2.g1, g2=J2.g2)
        lin = Y @ true.theta + phi * np.sign(dq)
        errors.append(np.max(np.abs(lin - stribeck(dq, 5.0, true, GAMMA))))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)
    # B and Fc enter linearly: exact for any value
    other = Friction(B=0.3, Fc=0.04, Fs=J2.Fs, Ftau=J2.Ftau, g1=J2.g1, g2=J2.g2)
    np.testing.assert_allclose(Y @ other.theta + phi * np.sign(dq), stribeck(dq, 5.0, other, GAMMA),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("dq", [0.02, 0.1, 0.5, -0.3])
def test_lugre_steady_state_is_the_static_curve(dq):
    model = LuGre(Friction(B=2.0, Fc=3.0, Fs=5.0, Ftau=100.0))  # thesis Fig. 2.5 values
    # exact bristle solution at constant velocity: z -> dq g / (P0 |dq|)
    lam = model.P0 * abs(dq) / model.g(dq)
    z, h = 0.0, 0.05 / lam
    for _ in range(1000):  # 50 time constants of the bristle dynamics
        zss = dq / lam
        z = zss + (z - zss) * math.exp(-lam * h)
    assert model.zdot(z, dq) == pytest.approx(0.0, abs=1e-9)
    static = stribeck(dq, 0.0, model.static, 1.0)
    assert model.force(z, dq) == pytest.approx(static, rel=1e-9)


def test_lugre_shows_hysteresis_on_a_velocity_triangle():
    # Fig. 2.5: friction differs between acceleration and deceleration at the same velocity
    model = LuGre(Friction(B=2.0, Fc=3.0, Fs=5.0, Ftau=100.0))
    h = 1e-5
    t = np.arange(0.0, 0.2, h)
    dq = np.where(t < 0.1, t / 0.1, (0.2 - t) / 0.1) * 0.2
    z = np.zeros_like(t)
    for k in range(1, t.size):  # explicit Euler, fine at h = 1e-5
        z[k] = z[k - 1] + h * model.zdot(z[k - 1], dq[k - 1])
    f = model.force(z, dq)
    up = np.interp(0.05, dq[t < 0.1], f[t < 0.1])
    down = np.interp(0.05, dq[t >= 0.1][::-1], f[t >= 0.1][::-1])
    assert up - down > 0.05
