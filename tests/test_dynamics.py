"""Rigid-body dynamics from a robot file's chain (Pinocchio), base parameters, and identify-dynamics.

The robot files are made from the real Panda and UR5 URDFs (tests/data/urdf) by ``robot from-urdf``;
the logs by ``simulate excitation`` (a Fourier excitation, the URDF's inertias, known friction).
"""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin  # the dynamics extra; the test extra installs it
import pytest
from click.testing import CliRunner
from json_schemas import schema_errors

import mrrtool
from mrrtool.cli import cli
from mrrtool.dynamics.base_parameters import base_parameters
from mrrtool.dynamics.excitation import fourier_trajectory
from mrrtool.dynamics.identification import identify_dynamics
from mrrtool.dynamics.rigid_body import RigidBody
from mrrtool.experiments.scenarios import simulate_scenario
from mrrtool.io import write_log
from mrrtool.log import JointLog
from mrrtool.robot import load_robot

URDF = Path(__file__).resolve().parent / "data" / "urdf"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """Robot files (with their chains) of the real Panda and UR5 URDFs, made by the command."""
    folder = tmp_path_factory.mktemp("robots")
    out = {}
    for name, urdf in (("panda", "panda.urdf"), ("ur5", "ur5_robot.urdf")):
        path = folder / f"{name}.toml"
        result = run("robot", "from-urdf", URDF / urdf, "-o", path)
        assert result.exit_code == 0, result.output
        out[name] = path
    return out


@pytest.fixture(scope="module")
def panda(robots):
    return load_robot(str(robots["panda"]))


@pytest.fixture(scope="module")
def panda_log(panda):
    """The target scenario: the Panda, 30 s at 500 Hz, torque noise 0.03 N·m."""
    return simulate_scenario("excitation", robot=panda, duration=30.0, rate=500.0, torque_noise=0.03, seed=3)


def _pinocchio_reference(urdf: Path, chain_joints):
    """Pinocchio's own URDF model, joints outside the chain locked at zero (their links folded in)."""
    model = pin.buildModelFromUrdf(str(urdf))
    locked = [model.getJointId(n) for n in model.names[1:] if n not in chain_joints]
    return pin.buildReducedModel(model, locked, pin.neutral(model)) if locked else model


@pytest.mark.parametrize("name, urdf", [("panda", "panda.urdf"), ("ur5", "ur5_robot.urdf")])
def test_inverse_dynamics_from_the_chain_equals_pinocchios_urdf_model(robots, name, urdf):
    robot = load_robot(str(robots[name]))
    body = RigidBody.of(robot.chain)
    reference = _pinocchio_reference(URDF / urdf, robot.chain.joint_names)
    assert [reference.names[i] for i in range(1, reference.njoints)] == list(robot.chain.joint_names)
    rng = np.random.default_rng(5)
    q, dq, ddq = rng.normal(size=(3, 20, robot.chain.n_joints))
    data = reference.createData()
    expected = np.array([pin.rnea(reference, data, a, b, c) for a, b, c in zip(q, dq, ddq)])
    assert np.abs(expected).max() > 10  # gravity and inertia act: the comparison is not of zeros
    np.testing.assert_allclose(body.inverse_dynamics(q, dq, ddq), expected, atol=1e-9)
    # the regressor is linear in the chain's standard parameters
    Y = body.regressor(q, dq, ddq)
    np.testing.assert_allclose(np.einsum("kij,j->ki", Y, body.parameters()), expected, atol=1e-9)


@pytest.mark.parametrize("name, count", [("panda", 43), ("ur5", 36)])
def test_base_parameters_reproduce_the_torques(robots, name, count):
    body = RigidBody.of(load_robot(str(robots[name])).chain)
    base = base_parameters(body)
    assert base.n == count  # 43 for the Panda as in Gaz et al. (RA-L 2019)
    rng = np.random.default_rng(8)
    q, dq, ddq = rng.normal(size=(3, 30, body.n_joints))
    Y = body.regressor(q, dq, ddq)
    pi = body.parameters()
    np.testing.assert_allclose(Y[:, :, base.independent] @ base.of(pi), Y @ pi, atol=1e-9)
    # a different parameter vector with the same base parameters gives the same torques
    other = pi + np.zeros_like(pi)
    other[base.dependent] += 1.0
    other[base.independent] -= base.K @ np.ones(len(base.dependent))
    np.testing.assert_allclose(Y @ other, Y @ pi, atol=1e-8)


def test_excitation_stays_within_the_limits_and_its_torque_is_the_inverse_dynamics(panda, panda_log):
    chain = panda.chain
    q, dq = panda_log.q, panda_log.dq
    for j, joint in enumerate(chain.joints):
        assert joint.lower < q[:, j].min() and q[:, j].max() < joint.upper
        assert np.abs(dq[:, j]).max() <= 0.8 * joint.velocity + 1e-9
        assert np.ptp(q[:, j]) > 0.3  # every joint moves
    rigid = np.column_stack([panda_log.truth[f"tau_rigid_{n}"] for n in chain.joint_names])
    ddq = np.column_stack([panda_log.truth[f"ddq_{n}"] for n in chain.joint_names])
    np.testing.assert_allclose(rigid, RigidBody.of(chain).inverse_dynamics(q, dq, ddq), atol=1e-9)
    noise = panda_log.tau_s - rigid - np.column_stack([panda_log.truth[f"tau_friction_{n}"] for n in chain.joint_names])
    assert noise.std() == pytest.approx(0.03, rel=0.02)
    # q̇ and q̈ are the derivatives of q
    np.testing.assert_allclose(np.gradient(q, panda_log.t, axis=0)[5:-5], dq[5:-5], atol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("inertia", ["identify", "urdf"])
def test_panda_target_friction_within_10_and_20_percent(panda, panda_log, inertia):
    fit = identify_dynamics(panda_log, panda, inertia=inertia)
    truth = panda_log.truth["friction_link"]
    for joint in fit.joints:
        for key in ("Fc_pos", "Fc_neg"):
            assert joint.values[key] == pytest.approx(truth[joint.name][key], rel=0.10), (joint.name, key)
        for key in ("B_pos", "B_neg"):
            assert joint.values[key] == pytest.approx(truth[joint.name][key], rel=0.20), (joint.name, key)
    # the 95 % intervals cover the truth for most parameters (and are not absurdly wide)
    inside = [lo <= truth[j.name][k] <= hi for j in fit.joints for k, (lo, hi) in j.ci95.items()]
    assert sum(inside) >= 0.8 * len(inside)
    assert all(hi - lo < 0.2 * j.values[k] for j in fit.joints for k, (lo, hi) in j.ci95.items())
    # validation on the held-out last 30 %: the noise is all that is left
    assert [v.name for v in fit.validation] == list(panda.chain.joint_names)
    for v in fit.validation:
        assert v.rms == pytest.approx(0.03, rel=0.25), v
    assert min(v.explained_percent for v in fit.validation[:4]) > 99.9
    if inertia == "identify":
        assert fit.base_parameters is not None and len(fit.base_parameters["names"]) == 43
        np.testing.assert_allclose(fit.base_parameters["values"], fit.base_parameters["urdf"], atol=0.05)
        assert fit.consistency.consistent and not fit.warnings
    else:
        assert fit.base_parameters is None and fit.consistency is None


@pytest.mark.slow
def test_thesis_model_recovers_stribeck_friction(panda, panda_log):
    """Eq. (2.22) without load terms, friction only: B, Fc, Fs and Fτ of a Stribeck torque."""
    names = panda.chain.joint_names
    rigid = np.column_stack([panda_log.truth[f"tau_rigid_{n}"] for n in names])
    dq = panda_log.dq
    B, Fc, Fs, Ftau = 0.2, 0.5, 0.3, 100.0
    tau = rigid + B * dq + (Fc + Fs * np.exp(-Ftau * dq * dq)) * np.sign(dq)
    tau += np.random.default_rng(2).normal(0, 0.03, tau.shape)
    log = JointLog(t=panda_log.t, joint_names=names, q=panda_log.q, dq=dq, tau_s=tau)
    fit = identify_dynamics(log, panda, inertia="urdf", friction="thesis", v_min=0.005)
    for joint in fit.joints:
        assert joint.values["Fc"] == pytest.approx(Fc, rel=0.1), joint
        assert joint.values["B"] == pytest.approx(B, rel=0.1), joint
        assert joint.values["Fs"] == pytest.approx(Fs, rel=0.25), joint
        assert 30 <= joint.values["Ftau"] <= 300
        assert joint.values["Fc_pos"] == joint.values["Fc_neg"] == joint.values["Fc"]


def test_sigmoid_model_answers_the_mean_coulomb_level(panda, panda_log):
    fit = identify_dynamics(panda_log, panda, inertia="urdf", friction="sigmoid", sigmoid_velocity=0.01)
    truth = panda_log.truth["friction_link"]
    for joint in fit.joints:
        mean = 0.5 * (truth[joint.name]["Fc_pos"] + truth[joint.name]["Fc_neg"])
        assert joint.values["Fc"] == pytest.approx(mean, rel=0.15), joint
        # the offset takes up half the difference of the two levels
        half = 0.5 * (truth[joint.name]["Fc_pos"] - truth[joint.name]["Fc_neg"])
        assert joint.values["offset"] == pytest.approx(half, rel=0.5, abs=0.01), joint


def test_irregular_time_steps_are_resampled(panda):
    """A log with jittered time stamps (like a real 1 kHz controller's) gives the same friction."""
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.0015, 0.0025, 10000))
    q, dq, ddq, _ = fourier_trajectory(panda.chain, t, 5, 0.1, seed=1)
    body = RigidBody.of(panda.chain)
    tau = body.inverse_dynamics(q, dq, ddq) + 0.5 * np.sign(dq) + 0.1 * dq
    fit = identify_dynamics(JointLog(t=t, joint_names=panda.chain.joint_names, q=q, dq=dq, tau_s=tau), panda,
                            inertia="urdf", holdout=0.0)
    assert fit.filter["resampled"] and fit.validation == ()
    for joint in fit.joints:
        assert joint.values["Fc_pos"] == pytest.approx(0.5, rel=0.05)
        assert joint.values["B_neg"] == pytest.approx(0.1, rel=0.2)


@pytest.mark.slow
def test_inconsistent_inertia_is_reported(panda, panda_log):
    """Torques of a last link with a negative inertia about its axis: no physical body gives them."""
    body = RigidBody.of(panda.chain)
    pi = body.parameters()
    pi[body.parameter_names.index("panda_link7:Izz")] = -0.05
    q, dq = panda_log.q[:7501], panda_log.dq[:7501]
    ddq = np.column_stack([panda_log.truth[f"ddq_{n}"][:7501] for n in panda.chain.joint_names])
    tau = body.regressor(q, dq, ddq) @ pi + 0.3 * np.sign(dq) + np.random.default_rng(1).normal(0, 0.03, q.shape)
    log = JointLog(t=panda_log.t[:7501], joint_names=panda.chain.joint_names, q=q, dq=dq, tau_s=tau)
    fit = identify_dynamics(log, panda)
    assert not fit.consistency.consistent
    assert "panda_link7:Izz" in fit.consistency.worst
    assert any("physically consistent" in w for w in fit.warnings)
    # the same log with the URDF's own parameters is consistent
    good = log.replace(tau_s=body.regressor(q, dq, ddq) @ body.parameters() + 0.3 * np.sign(dq))
    assert identify_dynamics(good, panda).consistency.consistent


def test_a_link_inertia_pinocchio_refuses_is_bad_input(panda):
    last = panda.chain.joints[-1]
    wrong = dataclasses.replace(last, inertial=dataclasses.replace(last.inertial, inertia=(-0.05, 0, 0, -0.05, 0, -0.05)))
    chain = dataclasses.replace(panda.chain, joints=(*panda.chain.joints[:-1], wrong))
    with pytest.raises(mrrtool.BadInput, match="link panda_link7's inertia"):
        RigidBody.of(chain)


def test_command_json_and_schema(tmp_path, robots, panda_log):
    path = tmp_path / "excitation.csv"
    write_log(panda_log.window(0, 12.0), path)
    result = run("identify-dynamics", path, "--robot", robots["panda"], "--inertia", "urdf", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["schema"] == "mrrtool.dynamics/1" and doc["inertia"] == "urdf"
    assert [j["name"] for j in doc["joints"]] == [f"panda_joint{i}" for i in range(1, 8)]
    truth = panda_log.truth["friction_link"]
    for j in doc["joints"]:
        assert j["Fc_pos"] == pytest.approx(truth[j["name"]]["Fc_pos"], rel=0.1)
        assert j["ci95"]["Fc_pos"][0] < j["Fc_pos"] < j["ci95"]["Fc_pos"][1]
    assert len(doc["validation"]["joints"]) == 7
    assert schema_errors(doc) == []


def test_api_and_registry(panda, panda_log):
    short = panda_log.window(0, 10.0)
    fit = mrrtool.analyse("identify-dynamics", short, panda, inertia="urdf", holdout=0.2)
    assert type(fit).__name__ == "DynamicsFit" and fit.samples["validation"] > 0
    with pytest.raises(mrrtool.InvalidParameter, match="holdout"):
        mrrtool.analyse("identify-dynamics", short, panda, holdout=2)


# --------------------------------------------------------------------------------------
# refusals


def test_refuses_a_robot_without_a_chain(tmp_path, panda_log):
    path = tmp_path / "log.csv"
    write_log(panda_log.window(0, 2.0), path)
    result = run("identify-dynamics", path, "--robot", "mrr-2link")
    assert result.exit_code == 3
    assert "has no kinematic chain" in result.stderr and result.stderr.count("\n") == 1


def test_refuses_a_log_without_torque(tmp_path, robots, panda_log):
    path = tmp_path / "log.csv"
    write_log(panda_log.window(0, 5.0).replace(tau_s=None), path)
    result = run("identify-dynamics", path, "--robot", robots["panda"])
    assert result.exit_code == 3
    assert "measured joint torque" in result.stderr and "tau_s" in result.stderr


def test_refuses_too_little_excitation_naming_the_joint(tmp_path, robots, panda_log):
    q = panda_log.q.copy()
    q[:, 2] = q[0, 2]  # joint 3 held still
    dq = panda_log.dq.copy()
    dq[:, 2] = 0.0
    path = tmp_path / "log.csv"
    write_log(panda_log.window(0, 10.0).replace(q=q[:5001], dq=dq[:5001]), path)
    result = run("identify-dynamics", path, "--robot", robots["panda"])
    assert result.exit_code == 4, result.output
    assert "panda_joint3" in result.stderr and "panda_joint2" not in result.stderr
    assert "excitation" in result.stderr


def test_missing_pinocchio_is_one_line_naming_the_extra(tmp_path, robots, panda_log):
    """In an interpreter where ``import pinocchio`` fails (as without the extra)."""
    path = tmp_path / "log.csv"
    write_log(panda_log.window(0, 3.0), path)
    code = ("import sys; sys.modules['pinocchio'] = None; from mrrtool.cli import main; "
            f"sys.argv = ['mrrtool', 'identify-dynamics', {str(path)!r}, '--robot', {str(robots['panda'])!r}]; main()")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "mrrtool: error: identify-dynamics needs Pinocchio: pip install 'mrrtool[dynamics]'"]


def test_tau_cmd_times_the_gear_ratio_is_the_measured_torque(panda, panda_log):
    """No torque sensor: the command (motor side) through the robot file's gear ratios."""
    geared = dataclasses.replace(panda, joints=tuple(dataclasses.replace(j, gear_ratio=100.0) for j in panda.joints))
    short = panda_log.window(0, 12.0)
    log = short.replace(tau_s=None, tau_cmd=short.tau_s / 100.0)
    fit = identify_dynamics(log, geared, inertia="urdf")
    assert fit.torque_signal == "tau_cmd*gear_ratio"
    reference = identify_dynamics(short, panda, inertia="urdf")
    for a, b in zip(fit.joints, reference.joints):
        assert a.values["Fc_pos"] == pytest.approx(b.values["Fc_pos"], rel=1e-9)
    with pytest.raises(mrrtool.BadInput, match="no gear ratio for joint panda_joint1"):
        identify_dynamics(log, panda)  # the URDF's robot file leaves gear_ratio to be filled in


def test_cutoff_rule_and_a_cutoff_above_nyquist(panda, panda_log):
    """10 x the 0.5 Hz band of a 0.1 Hz, 5-harmonic excitation; a given cut-off must be below rate/2."""
    short = panda_log.window(0, 10.0)
    fit = identify_dynamics(short, panda, inertia="urdf", holdout=0.0)
    assert fit.filter["cutoff_hz"] == pytest.approx(5.0, rel=0.01) and not fit.filter["resampled"]
    assert fit.samples["t_split"] == pytest.approx(10.0 - 2 / 5.0, abs=0.01)  # the filter's end trimmed
    with pytest.raises(mrrtool.InvalidParameter, match="not below half the sample rate") as err:
        identify_dynamics(short, panda, cutoff=300.0)
    assert err.value.parameter == "cutoff"
