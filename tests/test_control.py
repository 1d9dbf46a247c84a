"""Controllers: passive law (3.7), distributed active law (3.11)-(3.35), gains."""

import numpy as np
import pytest

from mrrtool.control import DistributedController, Gains, controller_arrays, passive_torque, run_controller
from mrrtool.errors import InvalidParameter, UsageError
from mrrtool.log import MODE_ACTIVE, MODE_PASSIVE, MODE_TORQUE
from mrrtool.robot import load_robot


def test_passive_law_directions_and_dead_bands():
    fp, fn, vdb, tdb = 0.285, 0.303, 0.01, 0.1
    assert passive_torque(0.5, 0.0, fp, fn, vdb, tdb) == fp
    assert passive_torque(-0.5, 0.0, fp, fn, vdb, tdb) == -fn
    # below the velocity band: the push direction from the torque sensor (τ_s = −τ_ext)
    assert passive_torque(0.0, -2.0, fp, fn, vdb, tdb) == fp
    assert passive_torque(0.005, 2.0, fp, fn, vdb, tdb) == -fn
    assert passive_torque(0.005, 0.05, fp, fn, vdb, tdb) == 0.0


def _one_step(robot, gains, q, dq, tau_s, qd_hist, mode=MODE_ACTIVE):
    """Run the law over a q_d history at 1 kHz with constant measurements; return τ, u of the last."""
    P, TH, THK = controller_arrays(robot, gains)
    N, n = len(qd_hist), robot.n_joints
    t = np.arange(N) / 1000.0
    rep = lambda x: np.ascontiguousarray(np.repeat(np.atleast_2d(x), N, axis=0), float)
    tau, u, e = run_controller(P, TH, THK, t, rep(np.full(n, mode)), rep(q), rep(dq), rep(tau_s),
                               np.ascontiguousarray(qd_hist, float), rep(np.zeros(n)), rep(np.ones(n)))
    return tau, u, e


def test_active_law_first_sample_is_the_nominal_model():
    """On the first sample (no history: q̇_d = q̈_d = 0, integrals 0) u_1 is Eq. (3.20) evaluated
    by hand: M a + B̂ q̇ + (F̂c + F̂s e^{−F̂τ q̇²}) sign q̇ + u_u + Y u_pv."""
    robot = load_robot("mrr-2link")
    g = Gains()
    j = robot.joint("j1")
    fr = j.friction
    q, dq, ts, qd = 0.01, 0.2, 1.5, 0.0
    tau, u, e = _one_step(robot, g, [q, 0.0], [dq, 0.0], [ts, 0.0], [[qd, 0.0]])
    lam = g.lam
    e1, de = q - qd, dq
    r = de + lam * e1
    a = -2 * lam * de - lam**2 * e1
    ex = np.exp(-fr.Ftau * dq**2)
    gl = 1 + fr.g1 * ts / 101 + fr.g2 * (ts / 101) ** 2
    Y = np.array([dq, gl, ex, -fr.Fs * dq**2 * ex])
    vs = Y * r
    upv = -g.rho_fv * vs / max(np.linalg.norm(vs), g.eps_p)
    uu = -g.rho_fq * np.sign(r) if abs(r) > g.eps_u else -g.rho_fq * r / g.eps_u
    expected = j.M * a + fr.B * dq + (fr.Fc + fr.Fs * ex) + uu + Y @ upv
    assert u[0, 0] == pytest.approx(expected, rel=1e-12)
    assert tau[0, 0] == pytest.approx(ts / 101 + expected, rel=1e-12)  # Eq. (3.11)


def test_adaptive_integral_and_desired_derivatives():
    """With e = 0 and a constant-velocity reference the law must feed forward M q̈_d = 0 and the
    friction of q̇; a ramp in q_d produces q̇_d by backward differences."""
    robot = load_robot("mrr-2link")
    v = 0.1
    N = 50
    qd = np.column_stack([v * np.arange(N) / 1000.0, np.zeros(N)])
    P, TH, THK = controller_arrays(robot, Gains())
    t = np.arange(N) / 1000.0
    q = qd.copy()  # perfect tracking
    dq = np.column_stack([np.full(N, v), np.zeros(N)])
    z = np.zeros((N, 2))
    tau, u, e = run_controller(P, TH, THK, t, np.ones((N, 2)), q, dq, z, qd, z, np.ones((N, 2)))
    fr = robot.joint("j1").friction
    # from sample 2 on: r = 0, a = 0 → u = nominal friction exactly (robust/adaptive terms vanish)
    nominal = fr.B * v + fr.Fc + fr.Fs * np.exp(-fr.Ftau * v * v)
    np.testing.assert_allclose(u[2:, 0], nominal, rtol=1e-9)
    np.testing.assert_allclose(e[:, 0], 0.0, atol=1e-15)


def test_coupling_terms_use_home_alignment():
    import dataclasses

    robot = load_robot("mrr-3dof")
    P, TH, THK = controller_arrays(robot)
    # j1 vertical, j2 and j3 pitch about y: z2.z1 = 0, z3.z2 = 1, z3.(z1 x z2) = y.(z x y) = 0
    assert TH[1, 0] == pytest.approx(0.0) and TH[2, 1] == pytest.approx(1.0)
    assert THK[2, 0, 1] == pytest.approx(0.0)
    # axes z, x, y: z3.(z1 x z2) = y.(z x x) = 1
    j = robot.joints
    skew = dataclasses.replace(robot, joints=(j[0], dataclasses.replace(j[1], axis=(1.0, 0.0, 0.0)), j[2]))
    P, TH, THK = controller_arrays(skew)
    assert THK[2, 0, 1] == pytest.approx(1.0) and THK[2, 1, 0] == pytest.approx(-1.0)


def test_modes_passive_and_torque():
    robot = load_robot("mrr-2link")
    ctl = DistributedController(robot)
    tau = ctl.step(0.0, [0, 0], [0.5, 0], [0, 0], [0, 0], mode=[MODE_PASSIVE, MODE_TORQUE], tau_ff=[0, 0.07])
    assert tau[0] == pytest.approx(robot.joint("j1").compensation[0])
    assert tau[1] == 0.07
    tau = ctl.step(0.001, [0, 0], [-0.5, 0], [0, 0], [0, 0], mode=[MODE_PASSIVE, MODE_PASSIVE],
                   compensation=[0.0, 1.0])
    assert tau[0] == 0.0 and tau[1] == 0.0


def test_a_mode_that_is_no_mode_is_refused_naming_the_parameter():
    ctl = DistributedController(load_robot("mrr-2link"))
    with pytest.raises(InvalidParameter, match=r"mode: expected 0 \(passive\), 1 \(active\) or 2 \(torque\) per "
                                               r"joint, got \[0.5, 1.0\]"):
        ctl.step(0.0, [0, 0], [0, 0], [0, 0], [0, 0], mode=[0.5, 1])


def test_gain_overrides():
    g = Gains().with_overrides({"lambda": 12, "k1": 0.5})
    assert g.lam == 12 and g.k1 == 0.5 and g.rho_fq == Gains().rho_fq
    with pytest.raises(UsageError, match="unknown gain"):
        Gains().with_overrides({"kp": 1})
    with pytest.raises(UsageError, match="eps_u=0: expected a finite number > 0"):
        Gains().with_overrides({"eps_u": 0})
    with pytest.raises(UsageError, match="k1=-1: expected a finite number >= 0"):
        Gains().with_overrides({"k1": -1})


def test_distributed_controller_holds_gravity_robot():
    """The law on the 3-DOF robot with gravity (τ_s carries it): hold a pose in the plant."""
    from mrrtool.sim.plant import simulate

    robot = load_robot("mrr-3dof")
    t = np.arange(1501) / 1000.0
    qd = np.column_stack([0.2 * np.sin(2 * t), 0.3 + 0.1 * (1 - np.cos(2 * t)), -0.3 + 0.1 * np.sin(3 * t)])
    run = simulate(robot, t, qd, np.ones((t.size, 3)), noise="realistic")
    err = np.rad2deg(np.abs(run.q - qd)).max(axis=0)
    assert np.all(err < 0.5), err


def test_trend_sign_is_what_keeps_tracking_with_quantised_velocity():
    """The documented departure: with the literal sign(q̇) of a quantised, differentiated encoder
    velocity the error at velocity reversals exceeds 0.5°; with the trend sign it stays tiny."""
    from mrrtool.sim.scenarios import fault_experiment

    literal = fault_experiment(duration=6.0, gains=Gains(sign_band=0.0))
    trend = fault_experiment(duration=6.0)
    err = lambda log: np.rad2deg(np.abs(log.q - log.q_des)).max()
    assert err(literal) > 0.5
    assert err(trend) < 0.05


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 1e308, -1.0])
def test_gain_overrides_refuse_non_finite_and_out_of_range_values(value):
    with pytest.raises(InvalidParameter, match=r"^overrides: lambda=.*: expected a finite number > 0 and <= 1e\+12") as err:
        Gains().with_overrides({"lambda": value})
    assert err.value.parameter == "overrides"
    assert Gains().with_overrides({"lambda": 12}).lam == 12.0
