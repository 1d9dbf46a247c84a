"""Friction identification (mrrtool.friction.identification): recovered parameters against known truth."""


import numpy as np
import pytest
from scipy.signal import lfilter

from mrrtool.errors import MissingSignal, NotConverged, UsageError
from mrrtool.friction.excitation import SweepPlan, sweep_plan, synthetic_sweep, velocity_profile
from mrrtool.friction.fit import SegmentFilter, exp_filter_coefficients
from mrrtool.friction.identification import FrictionFit, identify_friction
from mrrtool.friction.model import stribeck
from mrrtool.log import JointLog
from mrrtool.robot import Friction, load_robot

PARAMS = ("B", "Fc", "Fs", "Ftau", "g1", "g2")
# relative accuracy targets of the identification
TIGHT = {"B": 0.05, "Fc": 0.05, "Fs": 0.05, "Ftau": 0.15, "g1": 0.15, "g2": 0.15}


@pytest.fixture(scope="module")
def robot():
    return load_robot("mrr-2link")


@pytest.fixture(scope="module")
def sweep(robot):
    return synthetic_sweep(robot, seed=11)


def _errors(fit, truth):
    return {j.name: {k: getattr(j.friction, k) / truth[j.name][k] - 1.0 for k in PARAMS} for j in fit.joints}


@pytest.mark.parametrize("method", ["lsq", "filtered"])
def test_static_sweep_recovers_truth_both_methods(robot, sweep, method):
    fit = identify_friction(sweep, robot, method=method)
    assert isinstance(fit, FrictionFit) and fit.method == method
    errors = _errors(fit, sweep.truth["friction"])
    for name, err in errors.items():
        for k, tol in TIGHT.items():
            assert abs(err[k]) < tol, (method, name, k, err[k])
        # the synthetic data are clean enough for much better than the targets
        assert max(abs(err[k]) for k in ("B", "Fc", "Fs")) < 0.01
    for j in fit.joints:
        assert j.fixed == () and j.converged and j.warnings == ()
        assert j.n_samples > 0.9 * sweep.n_samples
        # rms: the lsq residual is the injected noise (tau_cmd 2e-4, tau_s/gamma 2e-4, M ddq)
        assert j.rms < (1e-3 if method == "lsq" else 2e-4)
        for k in PARAMS:
            lo, hi = j.ci95[k]
            assert lo < getattr(j.friction, k) < hi


def test_filtered_small_beta_keeps_enough_rows(robot, sweep):
    """A slow filter (beta = 0.001 1/s) once thinned the rows to every 50000th: an exactly determined
    fit with rms ~0 and wrong parameters. The rows are now kept at least every 10 ms."""
    fit = identify_friction(sweep, robot, method="filtered", beta=0.001)
    for name, err in _errors(fit, sweep.truth["friction"]).items():
        for k in ("B", "Fc", "Fs", "Ftau"):
            assert abs(err[k]) < TIGHT[k], (name, k, err[k])


def test_intervals_match_the_scatter_over_seeds():
    """The 95 % interval half-width / 1.96 is the estimate's real standard deviation (within 2x)."""
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = SweepPlan(speeds=tuple(np.geomspace(0.02, 1.0, 6)), loads=(0.0, 20.0, -30.0, 40.0),
                     run_time=0.4, ramp_time=0.1)
    est, sd = [], []
    for seed in range(6):
        log = synthetic_sweep(robot, plan=plan, seed=seed, velocity_noise=5e-3, torque_cmd_noise=2e-3)
        j = identify_friction(log, robot, method="lsq").joints[0]
        est.append([getattr(j.friction, k) for k in ("B", "Fc", "g1")])
        sd.append([(j.ci95[k][1] - j.ci95[k][0]) / (2 * 1.96) for k in ("B", "Fc", "g1")])
    scatter = np.std(est, axis=0, ddof=1)
    ratio = scatter / np.mean(sd, axis=0)
    assert np.all(ratio > 0.3) and np.all(ratio < 2.0), ratio


def test_lugre_log_fit_completes_and_reports_rms(robot):
    log = synthetic_sweep(robot, seed=2, friction="lugre")
    for method in ("lsq", "filtered"):
        fit = identify_friction(log, robot, method=method)
        for j in fit.joints:
            assert j.converged and np.isfinite(j.rms) and j.rms > 0
            truth = log.truth["friction"][j.name]
            # LuGre steady state is the static curve with g_l = 1 (Eq. (2.16) vs Eq. (2.20)): B, Fc, Fs close
            for k in ("B", "Fc", "Fs"):
                assert getattr(j.friction, k) == pytest.approx(truth[k], rel=0.1), (method, k)
            # no load dependence in the LuGre data: g1 comes out near 0, not near the nominal 4.9
            assert abs(j.friction.g1) < 0.5


def _log_from_profile(robot, dq, ddq, tau_s, with_tau_s=True, seed=0):
    joint = robot.joints[0]
    rng = np.random.default_rng(seed)
    t = np.arange(dq.size) / 1000.0
    tau = joint.M * ddq + stribeck(dq, tau_s, joint.friction, joint.gear_ratio) + tau_s / joint.gear_ratio
    tau = tau + rng.normal(0, 2e-4, dq.size)
    dq_m = dq + rng.normal(0, 1e-3, dq.size)
    extra = {"tau_s": (tau_s + rng.normal(0, 0.02, dq.size))[:, None]} if with_tau_s else {}
    return JointLog(t=t, joint_names=(joint.name,), dq=dq_m[:, None], tau_cmd=tau[:, None], **extra)


def test_no_tau_s_holds_load_term_and_says_so():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = sweep_plan(robot.joints[0])
    plan = SweepPlan(plan.speeds, (0.0,), 1.0, 0.15)
    _, dq, ddq, tau_s = velocity_profile(plan)
    log = _log_from_profile(robot, dq, ddq, tau_s, with_tau_s=False)
    j = identify_friction(log, robot).joints[0]
    assert set(j.fixed) == {"g1", "g2"} and j.ci95["g1"] is None
    assert any("no tau_s" in w and "g1, g2" in w for w in j.warnings)
    truth = robot.joints[0].friction
    for k in ("B", "Fc", "Fs"):
        assert getattr(j.friction, k) == pytest.approx(getattr(truth, k), rel=0.03)


def test_no_load_variation_holds_g1_g2_and_names_the_range():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = SweepPlan(sweep_plan(robot.joints[0]).speeds, (10.0,), 0.8, 0.15)
    _, dq, ddq, tau_s = velocity_profile(plan)
    j = identify_friction(_log_from_profile(robot, dq, ddq, tau_s), robot).joints[0]
    assert set(j.fixed) == {"g1", "g2"}
    msg = next(w for w in j.warnings if "no load variation" in w)
    assert "N m link side" in msg and "10" in msg
    # with g1, g2 at their (true) nominal values the rest is still right
    assert j.friction.Fc == pytest.approx(0.015, rel=0.03)


def test_no_slow_runs_holds_stribeck_parameters():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = SweepPlan(tuple(np.geomspace(0.4, 1.2, 5)), (0.0, 20.0, -30.0, 40.0), 0.8, 0.02)  # quick reversals
    _, dq, ddq, tau_s = velocity_profile(plan)
    j = identify_friction(_log_from_profile(robot, dq, ddq, tau_s), robot).joints[0]
    assert {"Fs", "Ftau"} <= set(j.fixed)
    msg = next(w for w in j.warnings if "Stribeck velocity" in w)
    assert "Fs, Ftau" in msg and "0.02" in msg and "0.2 rad/s" in msg  # q_s = 0.1: need 0.02-0.2
    assert j.friction.B == pytest.approx(0.12, rel=0.05)


def test_one_direction_only_warns_and_extrapolates():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = sweep_plan(robot.joints[0], run_time=0.6)
    _, dq, ddq, tau_s = velocity_profile(plan)
    j = identify_friction(_log_from_profile(robot, np.abs(dq), np.gradient(np.abs(dq), 1e-3), tau_s),
                          robot).joints[0]
    assert any("no negative-direction motion" in w for w in j.warnings)
    assert j.F_m[1] == pytest.approx(j.F_m[0])


def test_asymmetric_friction_shows_in_offsets_and_compensation():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    log = synthetic_sweep(robot, plan=sweep_plan(robot.joints[0], run_time=0.5), seed=4)
    delta = 0.003  # N m added to the torque whenever the joint moves
    tau = log.tau_cmd + delta * (np.sign(log.dq) != 0)
    j = identify_friction(log.replace(tau_cmd=tau), robot).joints[0]
    # +delta torque adds friction magnitude for dq > 0 and removes it for dq < 0
    assert j.asymmetry[0] == pytest.approx(delta, abs=3e-4)
    assert j.asymmetry[1] == pytest.approx(-delta, abs=3e-4)
    assert j.friction.Fc == pytest.approx(0.015, rel=0.03)  # the symmetric part is unchanged
    assert j.F_m[0] > j.F_m[1]


def test_passive_compensation_rule():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    log = synthetic_sweep(robot, plan=sweep_plan(robot.joints[0], run_time=0.5), seed=5)
    fit = identify_friction(log, robot, fm_fraction=0.8)
    j = fit.joints[0]
    fr = j.friction
    v = np.linspace(1e-6, 2.0, 200001)
    fr_min = np.min(stribeck(v, 0.0, fr, j.gear_ratio))
    for d in (0, 1):
        assert j.F_m[d] == pytest.approx(0.8 * (fr_min + j.asymmetry[d]), rel=1e-3)
        brk = fr.Fc + fr.Fs + j.asymmetry[d]
        assert j.passive_torque_without[d] == pytest.approx(101 * brk, rel=1e-9)
        assert j.passive_torque_with[d] == pytest.approx(101 * (brk - j.F_m[d]), rel=1e-9)
        # this joint's lowest sliding friction is the breakaway itself: reduction = the fraction
        assert j.reduction[d] == pytest.approx(0.8, abs=0.005)
    assert fit.compensation_map() == {"j1": j.F_m}


def test_passive_compensation_below_the_stribeck_dip():
    import dataclasses

    base = load_robot("mrr-2link").for_joints(("j1",))
    joint = dataclasses.replace(base.joints[0], friction=Friction(B=0.02, Fc=0.015, Fs=0.0152, Ftau=100.0,
                                                                  g1=4.9, g2=0.6))
    robot = dataclasses.replace(base, joints=(joint,))
    log = synthetic_sweep(robot, plan=sweep_plan(joint, run_time=0.5), seed=8)
    j = identify_friction(log, robot, fm_fraction=0.9).joints[0]
    # with little viscous friction, Fr dips below Fc + Fs past the Stribeck velocity: F_m must stay
    # below the dip (min Fr ~ Fc + 0.02*0.19 + Fs e^{-3.6} = 0.0192) or the joint would run away
    v = np.geomspace(1e-6, 2.0, 20001)
    dip = np.min(stribeck(v, 0.0, joint.friction, 101))
    assert dip < 0.7 * (0.015 + 0.0152)
    assert j.F_m[0] == pytest.approx(0.9 * dip, rel=0.02)
    assert j.reduction[0] == pytest.approx(0.9 * dip / (0.015 + 0.0152), rel=0.02)


def test_fit_inertia_recovers_M():
    robot = load_robot("mrr-2link").for_joints(("j1",))
    plan = sweep_plan(robot.joints[0], run_time=0.3, ramp_time=0.05)  # sharp ramps: large q''
    log = synthetic_sweep(robot, plan=plan, seed=6)
    for method in ("lsq", "filtered"):
        j = identify_friction(log, robot, method=method, fit_inertia=True).joints[0]
        assert j.M_fitted and j.M == pytest.approx(robot.joints[0].M, rel=0.05)
        assert j.ci95["M"][0] < j.M < j.ci95["M"][1]


def test_dq_derived_from_q_when_absent(robot, sweep):
    log = sweep.replace(dq=None).window(0.0, 45.0)
    fit = identify_friction(log, robot, method="lsq", joints=["j2"])
    assert [j.name for j in fit.joints] == ["j2"]
    assert any("derived from q" in n for n in fit.notes)
    assert fit.joints[0].friction.Fc == pytest.approx(0.0124, rel=0.05)


def test_exp_filter_is_exact_for_piecewise_linear_input():
    alpha, beta, h = 2.0, 10.0, 1e-3
    t = np.arange(0, 1.0, h)
    coef = exp_filter_coefficients(alpha, beta, h)
    y = SegmentFilter(np.zeros(t.size, dtype=np.int64), coef)(t)
    # f * t = alpha/beta (t - (1 - e^{-beta t})/beta)
    np.testing.assert_allclose(y, alpha / beta * (t - (1 - np.exp(-beta * t)) / beta), atol=1e-13)


def test_segment_filter_restarts_like_separate_filters():
    rng = np.random.default_rng(0)
    x = rng.normal(size=300)
    start = np.where(np.arange(300) < 120, 0, 120)
    coef = exp_filter_coefficients(1.0, 10.0, 1e-3)
    y = SegmentFilter(start, coef)(x)
    a, b0, b1 = coef
    ref = np.zeros(300)  # the recursion y[k+1] = a y[k] + b0 x[k+1] + b1 x[k], y = 0 at each start
    for k in range(1, 300):
        ref[k] = 0.0 if k == 120 else a * ref[k - 1] + b0 * x[k] + b1 * x[k - 1]
    np.testing.assert_allclose(y, ref, atol=1e-14)
    # and the first run is what a plain lfilter gives, less its initial response to x[0]
    plain = lfilter([b0, b1], [1, -a], x[:120])
    np.testing.assert_allclose(y[:120], plain - a ** np.arange(120) * plain[0], atol=1e-14)
    assert y[0] == 0 and y[120] == 0


def test_filtered_identity_removes_the_acceleration():
    # f*(M q'') = alpha M q' - beta f*(M q') - alpha e^{-beta t} M q'(0)  (Eq. (5.6)-(5.13))
    alpha, beta, h = 1.0, 10.0, 1e-3
    t = np.arange(0, 2.0, h)
    dq = 0.3 + np.sin(3 * t)
    ddq = 3 * np.cos(3 * t)
    filt = SegmentFilter(np.zeros(t.size, dtype=np.int64), exp_filter_coefficients(alpha, beta, h))
    lhs = filt(ddq)
    rhs = alpha * dq - beta * filt(dq) - alpha * np.exp(-beta * t) * dq[0]
    np.testing.assert_allclose(lhs, rhs, atol=1e-5)


def test_missing_signals_and_bad_options(robot, sweep):
    with pytest.raises(MissingSignal, match="tau_cmd"):
        identify_friction(sweep.replace(tau_cmd=None), robot)
    with pytest.raises(MissingSignal, match="dq or q"):
        identify_friction(sweep.replace(dq=None, q=None), robot)
    with pytest.raises(UsageError):
        identify_friction(sweep, robot, method="magic")
    with pytest.raises(UsageError):
        identify_friction(sweep, robot, fix=["Fx"])


def test_standing_still_is_not_converged(robot):
    t = np.arange(2000) / 1000.0
    z = np.zeros((2000, 2))
    log = JointLog(t=t, joint_names=("j1", "j2"), dq=z + 1e-5, tau_cmd=z + 0.01, tau_s=z)
    with pytest.raises(NotConverged, match="dead band"):
        identify_friction(log, robot)


def test_to_dict_schema(robot, sweep):
    fit = identify_friction(sweep.window(0, 40.0), robot, joints=["j1"])
    d = fit.to_dict()
    assert d["schema"] == "mrrtool.friction/2" and d["method"] == "lsq"
    (j,) = d["joints"]
    for key in ("name", *PARAMS, "ci95", "rms", "F_m", "warnings", "passive", "fixed"):
        assert key in j
    assert len(j["F_m"]) == 2 and set(j["ci95"]) == set(PARAMS)
    assert j["passive"]["reduction"][0] == pytest.approx(fit.joints[0].reduction[0])


def test_plot_has_data_model_and_labels(robot, sweep):
    from mrrtool.plots.friction import plot_friction

    fit = identify_friction(sweep.window(0, 30.0), robot)
    fig = plot_friction(fit)
    axes = fig.get_axes()
    assert len(axes) == 2
    ax = axes[0]
    assert "velocity" in ax.get_xlabel() and "friction" in ax.get_ylabel()
    labels = [line.get_label() for line in ax.get_lines()]
    assert any(lbl.startswith("Eq. (2.22)") for lbl in labels)
    model = next(line for line in ax.get_lines() if line.get_label().startswith("Eq. (2.22)"))
    x, y = model.get_data()
    j = fit.joints[0]
    np.testing.assert_allclose(y, stribeck(x, 0.0, j.friction, j.gear_ratio), atol=1e-12)
    assert any("data" in t.get_text() for t in ax.get_legend().get_texts())


# --------------------------------------------------------------------------------------
# on logs of the built-in simulator (closed loop, flexible joint, coupling, sensors)

SIM_LOADS = [0.0, 6.0, 12.0, 16.0]  # link side N m; see the report: the default sweep's 0/6/12
# leaves g2 at the edge of the 15 % target


@pytest.fixture(scope="module")
def sim_sweep():
    scenarios = pytest.importorskip("mrrtool.sim.scenarios")
    if not hasattr(scenarios, "friction_sweep"):
        pytest.skip("simulator has no friction_sweep yet")
    return scenarios.friction_sweep(loads=SIM_LOADS, duration=50.0, noise="realistic", seed=3)


@pytest.mark.parametrize("method", ["lsq", "filtered"])
def test_simulated_static_sweep_meets_the_accuracy_targets(sim_sweep, method):
    robot = load_robot("mrr-2link")
    fit = identify_friction(sim_sweep, robot, method=method)
    errors = _errors(fit, sim_sweep.truth["friction"])
    for name, err in errors.items():
        for k, tol in TIGHT.items():
            assert abs(err[k]) < tol, (method, name, k, err[k])
    for j in fit.joints:
        assert j.fixed == () and j.converged


def test_simulated_lugre_sweep_fit_completes_and_reports_rms():
    scenarios = pytest.importorskip("mrrtool.sim.scenarios")
    if not hasattr(scenarios, "friction_sweep"):
        pytest.skip("simulator has no friction_sweep yet")
    log = scenarios.friction_sweep(loads=SIM_LOADS, duration=30.0, friction="lugre", seed=1)
    robot = load_robot("mrr-2link")
    for method in ("lsq", "filtered"):
        fit = identify_friction(log, robot, method=method)
        d = fit.to_dict()
        for j, jd in zip(fit.joints, d["joints"]):
            assert j.converged and 0 < jd["rms"] < 0.01
            # the static part of LuGre (B, Fc + Fs) is still found to within a few per cent
            truth = log.truth["friction"][j.name]
            assert j.friction.B == pytest.approx(truth["B"], rel=0.1)
            assert j.friction.Fc + j.friction.Fs == pytest.approx(truth["Fc"] + truth["Fs"], rel=0.1)


def test_joint_without_motion_is_skipped_unless_asked_for(robot, sweep):
    still = sweep.dq.copy()
    still[:, 1] = 1e-5
    log = sweep.window(0, 30.0).replace(dq=still[: sweep.window(0, 30.0).n_samples])
    fit = identify_friction(log, robot)
    assert [j.name for j in fit.joints] == ["j1"]
    assert len(fit.skipped) == 1 and "j2" in fit.skipped[0] and "skipped" in fit.warnings[-1]
    assert fit.to_dict()["skipped"] == list(fit.skipped)
    with pytest.raises(NotConverged, match="j2"):
        identify_friction(log, robot, joints=["j2"])


def test_simulated_fault_experiment_trajectory():
    """The thesis's own trajectory (sec. 3.6): slow sinusoids, small loads. B, Fc, Fs come out;
    the load factors cannot be signed from 3 N m pulses and are held at nominal, with a warning."""
    scenarios = pytest.importorskip("mrrtool.sim.scenarios")
    log = scenarios.fault_experiment(seed=2)
    robot = load_robot("mrr-2link")
    for method in ("lsq", "filtered"):
        fit = identify_friction(log, robot, method=method)
        for j in fit.joints:
            truth = log.truth["friction"][j.name]
            for k in ("B", "Fc", "Fs"):
                assert getattr(j.friction, k) == pytest.approx(truth[k], rel=0.05), (method, j.name, k)
            assert "g2" in j.fixed
        j2 = fit.joint("j2")
        assert any("no load variation" in w for w in j2.warnings)  # only link 1 is pushed


def test_samples_at_the_torque_limit_are_left_out():
    import dataclasses

    base = load_robot("mrr-2link").for_joints(("j1",))
    log = synthetic_sweep(base, plan=sweep_plan(base.joints[0], run_time=0.5), seed=9)
    limit = 0.9 * float(np.max(np.abs(log.tau_cmd)))
    robot = dataclasses.replace(base, joints=(dataclasses.replace(base.joints[0], torque_limit=limit),))
    # the drive delivered at most `limit`, but the log records a larger command there
    tau = np.where(np.abs(log.tau_cmd) >= limit, 1.3 * log.tau_cmd, log.tau_cmd)
    bad = log.replace(tau_cmd=tau)
    j = identify_friction(bad, robot).joints[0]
    assert j.excitation["saturated_samples"] > 100
    assert any("torque limit" in n for n in j.notes)
    for k in ("B", "Fc", "Fs"):
        assert getattr(j.friction, k) == pytest.approx(getattr(base.joints[0].friction, k), rel=0.02)
    # with a robot file that does not know the limit, the same log is fitted badly
    loose = dataclasses.replace(base, joints=(dataclasses.replace(base.joints[0], torque_limit=10.0),))
    try:
        naive = identify_friction(bad, loose, joints=["j1"]).joints[0]
    except NotConverged:
        return  # the inconsistent samples drive Fc -> 0, g1, g2 -> infinity: no fit at all
    assert abs(naive.friction.B / 0.12 - 1) > 0.05 or abs(naive.friction.Fc / 0.015 - 1) > 0.05
