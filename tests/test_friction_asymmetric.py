"""Direction-dependent friction: the asymmetric model against known truth, the model choice, the
result schema (old files still read), robot-file compensation, and a velocity + friction-torque CSV."""

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool.analyses import for_schema
from mrrtool.cli import cli
from mrrtool.control import passive_torque
from mrrtool.errors import BadInput
from mrrtool.friction.excitation import synthetic_sweep
from mrrtool.friction.identification import ASYMMETRIC_PARAMS, identify_friction
from mrrtool.friction.model import stribeck, stribeck_directional
from mrrtool.io import write_log
from mrrtool.report import friction_summary
from mrrtool.robot import Friction, load_robot, parse_robot, robot_to_toml

# accuracy targets per direction: B and the Coulomb level 5 %, the Stribeck shape Fs, Ftau 15 %
TARGET = {"B": 0.05, "Fc": 0.05, "Fs": 0.15, "Ftau": 0.15}


@pytest.fixture(scope="module")
def robot():
    return load_robot("mrr-2link").for_joints(("j1",))


@pytest.fixture(scope="module")
def truth(robot):
    pos = robot.joint("j1").friction
    neg = dataclasses.replace(pos, B=1.4 * pos.B, Fc=2.0 * pos.Fc, Fs=0.6 * pos.Fs, Ftau=2.0 * pos.Ftau)
    return pos, neg


@pytest.fixture(scope="module")
def noisy_log(robot, truth):
    """A sweep whose negative direction has other friction, with 2.5x the velocity noise and 10x
    the command noise of the default synthetic log (plus the torque sensor's noise and bias)."""
    return synthetic_sweep(robot, seed=1, negative={"j1": truth[1]}, velocity_noise=5e-3, torque_cmd_noise=2e-3)


def _rel_errors(joint_fit, truth):
    return {(k, d): getattr(found, k) / getattr(true, k) - 1.0
            for k in TARGET for d, found, true in zip(("pos", "neg"), joint_fit.directions, truth)}


@pytest.mark.parametrize("method", ["lsq", "filtered"])
def test_asymmetric_fit_meets_the_accuracy_targets_per_direction(robot, truth, noisy_log, method):
    j = identify_friction(noisy_log, robot, method=method, model="asymmetric").joint("j1")
    assert j.model == "asymmetric" and j.converged and j.fixed == ()
    for (k, d), err in _rel_errors(j, truth).items():
        assert abs(err) < TARGET[k], (method, k, d, err)
    # the two directions really differ: the negative Coulomb level is twice the positive one
    assert j.value("Fc_neg") / j.value("Fc_pos") == pytest.approx(2.0, rel=0.05)
    assert j.value("g1") == pytest.approx(truth[0].g1, rel=0.15)


def test_asymmetric_intervals_cover_the_truth(robot, truth, noisy_log):
    j = identify_friction(noisy_log, robot, model="asymmetric").joint("j1")
    for k in ASYMMETRIC_PARAMS:
        true = getattr(truth[1] if k.endswith("_neg") else truth[0], k.split("_")[0])
        lo, hi = j.ci95[k]
        assert lo < true < hi, (k, lo, true, hi)


def test_thesis_model_cannot_represent_it_and_auto_chooses_asymmetric(robot, noisy_log):
    fit = identify_friction(noisy_log, robot, model="auto")
    j = fit.joint("j1")
    assert fit.model == "auto" and j.model == "asymmetric"
    sel = j.selection
    assert sel["chosen"] == "asymmetric"
    assert sel["asymmetric"]["bic"] < sel["thesis"]["bic"]
    assert sel["thesis"]["rms"] > 5 * sel["asymmetric"]["rms"]  # the symmetric fit misses the level step
    assert sel["thesis"]["n_eff"] == sel["asymmetric"]["n_eff"]  # compared on the same sample size
    assert any("model selection" in n for n in j.notes)


def test_auto_keeps_the_thesis_model_on_symmetric_friction(robot):
    """No bias on the torque sensor (a constant offset is a direction-dependent level, see the docs):
    the four extra parameters buy nothing and BIC keeps Eq. (2.22)."""
    unbiased = dataclasses.replace(robot, sensors=dataclasses.replace(robot.sensors, torque_bias=0.0))
    for seed in (4, 5):
        j = identify_friction(synthetic_sweep(unbiased, seed=seed), unbiased, model="auto").joint("j1")
        assert j.model == "thesis" and j.directions is None, j.selection
        assert j.selection["thesis"]["bic"] < j.selection["asymmetric"]["bic"]


def test_asymmetric_compensation_uses_each_direction(robot, truth, noisy_log):
    j = identify_friction(noisy_log, robot, model="asymmetric").joint("j1")
    assert j.asymmetry == (0.0, 0.0)  # no offset next to per-direction Coulomb levels
    for fm, brk, fr in zip(j.F_m, j.breakaway, truth):
        v = np.geomspace(1e-6, 2.0, 20001)
        lowest = float(np.min(stribeck(v, 0.0, fr, 1.0)))  # lowest sliding friction at zero load
        assert fm == pytest.approx(0.9 * lowest, rel=0.02)
        assert brk == pytest.approx(fr.Fc + fr.Fs, rel=0.03)
    assert j.F_m[1] > 1.2 * j.F_m[0]


def test_missing_direction_is_held_and_said(robot, truth):
    """A joint that only ever turns forwards: the symmetric sweep with its backward runs mirrored
    (q̇ → |q̇|, τ → −τ, τ_s → −τ_s: Eq. (3.1) still holds for symmetric friction, g_l is even)."""
    log = synthetic_sweep(robot, seed=2)
    s = np.where(log.dq < 0, -1.0, 1.0)
    forward = log.replace(dq=np.abs(log.dq), tau_cmd=log.tau_cmd * s, tau_s=log.tau_s * s,
                          q=np.cumsum(np.abs(log.dq), axis=0) * 1e-3)
    j = identify_friction(forward, robot, model="asymmetric").joint("j1")
    assert {"B_neg", "Fc_neg", "Fs_neg", "Ftau_neg"} <= set(j.fixed)
    assert j.ci95["Fc_neg"] is None and j.value("Fc_neg") == robot.joint("j1").friction.Fc
    assert j.value("Fc_pos") == pytest.approx(truth[0].Fc, rel=0.05)
    assert any("no negative-direction motion" in w and "held at nominal" in w for w in j.warnings)
    # held at the robot file's own negative-direction friction when it has one
    own = dataclasses.replace(robot, joints=(dataclasses.replace(robot.joint("j1"), friction_negative=truth[1]),))
    j = identify_friction(forward, own, model="asymmetric").joint("j1")
    assert j.value("Fc_neg") == j.nominal_value("Fc_neg") == truth[1].Fc
    assert j.to_dict()["nominal"]["Ftau_neg"] == truth[1].Ftau


def test_plot_band_and_binned_curve(robot, truth, noisy_log):
    from mrrtool.plots.friction import plot_friction

    fit = identify_friction(noisy_log, robot, model="asymmetric")
    b = fit.joint("j1").binned
    assert np.all(np.isfinite(b.band95)) and np.all(b.band95 >= 0)
    moving = np.abs(b.model_velocity) > 0.05
    assert np.max(b.band95[moving]) < 0.1 * truth[0].Fc  # a tight band on a good log
    # the binned means follow the true curve of their own direction
    true = stribeck_directional(b.velocity, 0.0, *truth, 1.0)
    assert np.median(np.abs(b.mean - true)) < 0.02 * truth[0].Fc
    fig = plot_friction(fit)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("positive" in s for s in labels) and any("negative" in s for s in labels)
    assert any("95 %" in s for s in labels) and any("binned" in s for s in labels)


def test_json_schema_and_old_results_still_read(robot, noisy_log):
    doc = identify_friction(noisy_log, robot, model="asymmetric").to_dict()
    assert doc["schema"] == "mrrtool.friction/2" and doc["model"] == "asymmetric"
    (j,) = doc["joints"]
    for k in ASYMMETRIC_PARAMS:
        assert isinstance(j[k], float) and len(j["ci95"][k]) == 2
    assert "Fc" not in j and j["model"] == "asymmetric"
    json.dumps(doc)  # serialisable
    status, finding, figs = friction_summary(doc)
    assert "Fc_pos" in figs[0][0] and f"{j['Fc_neg']:.4g}"[:4] in figs[0][1]
    # a version-1 file (written before the asymmetric model) is still summarised
    old = {"schema": "mrrtool.friction/1", "method": "lsq",
           "joints": [{"name": "j1", "B": 0.12, "Fc": 0.015, "Fs": 0.0152, "rms": 1e-3, "warnings": []}]}
    assert for_schema(old["schema"]).name == "identify-friction"
    status, finding, figs = friction_summary(old)
    assert status == "ok" and figs[0] == ("j1 B, Fc, Fs", "0.12, 0.015, 0.0152")


def _run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _franka_like_csv(path):
    """Velocity and friction torque only, three speed levels per direction; Coulomb +0.17 N m
    one way and -0.5 N m the other (the case Eq. (2.22) cannot represent)."""
    rng = np.random.default_rng(0)
    pos, neg = Friction(B=0.06, Fc=0.17, Fs=0.0, Ftau=100.0), Friction(B=0.09, Fc=0.5, Fs=0.0, Ftau=100.0)
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(300) / 300)
    parts, prev = [], 0.0
    for v in (0.2, -0.2, 0.5, -0.5, 1.0, -1.0):
        parts += [prev + (v - prev) * ramp, np.full(3000, v)]
        prev = v
    dq = np.concatenate(parts)
    t = 1e-3 * np.arange(dq.size)
    torque = stribeck_directional(dq, 0.0, pos, neg, 1.0) + rng.normal(0.0, 0.01, dq.size)
    rows = np.column_stack([t, np.cumsum(dq) * 1e-3, dq + rng.normal(0.0, 0.002, dq.size), torque])
    np.savetxt(path, rows, delimiter=",", header="time,angle,velocity,friction", comments="", fmt="%.6f")
    return pos, neg


def test_velocity_and_friction_torque_csv(tmp_path):
    path = tmp_path / "joint.csv"
    pos, neg = _franka_like_csv(path)
    mapping = ("--topic", "dq=velocity", "--topic", "tau_cmd=friction", "--topic", "q=angle")
    thesis = _run("identify-friction", path, *mapping, "--json")
    assert thesis.exit_code == 0, thesis.stderr
    (tj,) = json.loads(thesis.stdout)["joints"]
    lo, hi = tj["ci95"]["Fc"]
    assert lo < 0 < hi  # the symmetric model's Coulomb level is not even signed
    result = _run("identify-friction", path, *mapping, "--model", "auto", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    (j,) = doc["joints"]
    assert j["model"] == "asymmetric" and j["selection"]["chosen"] == "asymmetric"
    for key, true in (("Fc_pos", pos.Fc), ("Fc_neg", neg.Fc)):
        assert j[key] == pytest.approx(true, rel=0.1)
        assert j["ci95"][key][0] < true < j["ci95"][key][1]
    # what the columns cannot give is held and said: no torque sensor, so no load term
    assert {"g1", "g2"} <= set(j["fixed"]) and "no tau_s" in " ".join(j["warnings"])
    assert "no tau_s" in result.stderr
    table = _run("identify-friction", path, *mapping, "--model", "auto")
    assert table.exit_code == 0, table.stderr
    assert "BIC" in table.stdout and "<- chosen" in table.stdout and "Fc_neg" in table.stdout


def test_write_robot_carries_the_per_direction_compensation(tmp_path, robot, truth, noisy_log):
    path, given, out = tmp_path / "sweep.csv", tmp_path / "one-joint.toml", tmp_path / "mine.toml"
    write_log(noisy_log, path)
    given.write_text(robot_to_toml(robot))
    result = _run("identify-friction", path, "--robot", given, "--model", "asymmetric", "--json",
                  "--write-robot", out)
    assert result.exit_code == 0, result.stderr
    (j,) = json.loads(result.stdout)["joints"]
    written = parse_robot(out.read_text()).joint("j1")
    assert written.compensation == pytest.approx(tuple(j["F_m"]), rel=1e-9)
    assert written.compensation[1] > 1.2 * written.compensation[0]
    # each direction's friction goes to the robot file: [joints.friction] and [joints.friction_negative]
    for k in ("B", "Fc", "Fs", "Ftau"):
        assert getattr(written.friction, k) == pytest.approx(j[f"{k}_pos"], rel=1e-12)
        assert getattr(written.friction_negative, k) == pytest.approx(j[f"{k}_neg"], rel=1e-12)
    assert written.friction_negative.g1 == written.friction.g1 == pytest.approx(j["g1"], rel=1e-12)
    # the passive-mode law of the controller and simulator feeds each direction its own F_m
    fm_pos, fm_neg = written.compensation
    assert passive_torque(0.05, 0.0, fm_pos, fm_neg, 0.01, 0.1) == pytest.approx(fm_pos)
    assert passive_torque(-0.05, 0.0, fm_pos, fm_neg, 0.01, 0.1) == pytest.approx(-fm_neg)


def test_bad_model_is_a_usage_error(tmp_path):
    path = tmp_path / "joint.csv"
    _franka_like_csv(path)
    result = _run("identify-friction", path, "--topic", "dq=velocity", "--topic", "tau_cmd=friction",
                  "--model", "symmetric")
    assert result.exit_code == 2 and "--model" in result.stderr


def test_robot_file_friction_negative_round_trip_and_thresholds(robot, truth):
    pos, neg = truth
    joint = dataclasses.replace(robot.joint("j1"), friction_negative=neg)
    model = dataclasses.replace(robot, joints=(joint,))
    text = robot_to_toml(model)
    assert "[joints.friction_negative]" in text
    again = parse_robot(text)
    assert again.joint("j1").friction_negative == neg and robot_to_toml(again) == text
    # default F_m and the passive threshold per direction, each from its own breakaway
    fm = again.joint("j1").compensation
    assert fm == pytest.approx((0.8 * (pos.Fc + pos.Fs), 0.8 * (neg.Fc + neg.Fs)))
    thr = again.joint("j1").passive_threshold
    assert thr == pytest.approx(tuple(joint.gear_ratio * 0.2 * (f.Fc + f.Fs) for f in (pos, neg)))
    # a symmetric robot file is written as before, without the table
    assert "friction_negative]" not in robot_to_toml(robot)
    # the load factors are shared: the negative table takes only B, Fc, Fs, Ftau
    bad = text.replace("[joints.friction_negative]\n", "[joints.friction_negative]\ng1 = 1.0\n")
    with pytest.raises(BadInput, match="friction_negative.*g1"):
        parse_robot(bad)


def test_simulated_asymmetric_joint_is_identified(robot, truth):
    """The joint-module simulator with a [joints.friction_negative] joint, end to end."""
    from mrrtool.sim.scenarios import friction_sweep

    model = dataclasses.replace(robot, joints=(dataclasses.replace(robot.joint("j1"), friction_negative=truth[1]),))
    log = friction_sweep(robot=model, duration=30.0, seed=3)
    assert log.truth["friction_negative"]["j1"]["Fc"] == truth[1].Fc
    j = identify_friction(log, model, model="auto").joint("j1")
    assert j.model == "asymmetric"
    for (k, d), err in _rel_errors(j, truth).items():
        assert abs(err) < TARGET[k], (k, d, err)


@pytest.mark.parametrize("dq", [0.2, -0.2])
def test_active_law_nominal_term_uses_the_direction_of_motion(dq):
    """First sample of Eq. (3.20) (no history) by hand, with each direction's nominal friction."""
    from mrrtool.control import Gains, controller_arrays, run_controller

    base = load_robot("mrr-2link")
    pos = base.joint("j1").friction
    neg = dataclasses.replace(pos, B=0.2, Fc=0.04, Fs=0.005, Ftau=300.0)
    robot = dataclasses.replace(base, joints=(dataclasses.replace(base.joints[0], friction_negative=neg),
                                              base.joints[1]))
    g = Gains()
    P, TH, THK = controller_arrays(robot, g)
    one = lambda x: np.ascontiguousarray([x], float)
    q, ts = 0.01, 1.5
    tau, u, e = run_controller(P, TH, THK, np.zeros(1), one([1.0, 1.0]), one([q, 0.0]), one([dq, 0.0]),
                               one([ts, 0.0]), one([0.0, 0.0]), one([0.0, 0.0]), one([1.0, 1.0]))
    fr, s = (pos, 1.0) if dq > 0 else (neg, -1.0)
    r, a = dq + g.lam * q, -2 * g.lam * dq - g.lam**2 * q
    ex = np.exp(-fr.Ftau * dq**2)
    gl = 1 + pos.g1 * ts / 101 + pos.g2 * (ts / 101) ** 2
    Y = np.array([dq, gl * s, ex * s, -fr.Fs * dq**2 * ex * s])
    vs = Y * r
    upv = -g.rho_fv * vs / max(np.linalg.norm(vs), g.eps_p)
    uu = -g.rho_fq * np.sign(r) if abs(r) > g.eps_u else -g.rho_fq * r / g.eps_u
    expected = base.joint("j1").M * a + fr.B * dq + (fr.Fc + fr.Fs * ex) * s + uu + Y @ upv
    assert u[0, 0] == pytest.approx(expected, rel=1e-12)


def test_door_plant_joint_friction_per_direction(truth):
    """The door plant's joints (link side, γ Fr) take each direction's own friction too."""
    from mrrtool.sim import door_plant

    joint = dataclasses.replace(load_robot("mobile-mrr").joints[0], friction_negative=truth[1])
    joint = dataclasses.replace(joint, friction=dataclasses.replace(truth[0], g1=joint.friction.g1,
                                                                     g2=joint.friction.g2))
    row, gam = door_plant.joint_row(joint), joint.gear_ratio
    v = np.array([0.3, 0.05, -0.05, -0.3])
    expected = gam * stribeck_directional(v, 2.0, joint.friction, joint.directions[1], gam)
    np.testing.assert_allclose(door_plant.link_friction(v, 2.0, row, smooth=1e-9), expected, rtol=1e-12)
    fr, brk_pos, brk_neg = door_plant._fric(-0.05, 2.0, row)
    assert fr == pytest.approx(expected[2], rel=1e-12)
    gl = 1 + joint.friction.g1 * 2.0 / gam + joint.friction.g2 * (2.0 / gam) ** 2
    assert brk_pos == pytest.approx(gam * (gl * truth[0].Fc + truth[0].Fs), rel=1e-12)
    assert brk_neg == pytest.approx(gam * (gl * truth[1].Fc + truth[1].Fs), rel=1e-12)
