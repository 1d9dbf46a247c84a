"""Distributed (Eq. 5.21) vs centralized (Eq. 5.15) detection of j2 (thesis sec. 5.3).

When j1's sensor fails or is missing the distributed detector of j2 must not change by a bit (by
construction: it reads nothing of j1; the tests guard that property), the centralized one reads
j1's q, q̇ for δ_f and so changes, or cannot run. On a rig where δ_f is measurable
(``tests/data/robots/mrr-2link-coupled.toml``, j1 moving fast) the centralized residual must be
the distributed one less the coupling the plant applied."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog, load_robot, read_log, write_log
from mrrtool.cli import cli
from mrrtool.errors import MissingSignal
from mrrtool.faults.detector import detect, detect_multi
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.filters import lowpass
from mrrtool.faults.thresholds import parse_threshold
from mrrtool.sim.scenarios import fault_experiment
from mrrtool.sim.sensor_faults import encoder_failure

from .conftest import sim

T_FAIL = 9.5
SPECS = (parse_threshold("glr"), parse_threshold("sliding", window=3.0))
DISTRIBUTED, CENTRALIZED = EstimatorSettings(), EstimatorSettings(estimator="centralized")


@pytest.fixture(scope="module")
def run():
    """Saturated fault on j2 at 11 s, realistic noise."""
    return sim("saturated", "j2", noise="realistic", seed=3, duration=12.0, fault_time=11.0)


@pytest.mark.parametrize("kind", ["frozen", "slip"])
def test_distributed_j2_is_bit_for_bit_unchanged_when_j1_encoder_fails(run, robot, kind):
    failed = encoder_failure(run, robot, "j1", kind, T_FAIL)
    for healthy, broken in zip(detect_multi(run, robot, SPECS, estimator=DISTRIBUTED, history=True),
                               detect_multi(failed, robot, SPECS, estimator=DISTRIBUTED, history=True)):
        a, b = healthy.joint("j2"), broken.joint("j2")
        for field in ("e", "stat", "threshold", "alarm", "theta_final"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
        assert a.delay_ms == b.delay_ms is not None and a.false_alarms == b.false_alarms == 0
        # the failure did reach the detector's input: j1's own residual moved
        assert not np.array_equal(healthy.joint("j1").e, broken.joint("j1").e)


def test_centralized_j2_residual_moves_by_the_coupling_of_a_slip_and_false_alarms(run, robot):
    failed = encoder_failure(run, robot, "j1", "slip", T_FAIL)
    healthy = detect_multi(run, robot, SPECS, estimator=CENTRALIZED, history=True)
    broken = detect_multi(failed, robot, SPECS, estimator=CENTRALIZED, history=True)
    diff = np.abs(broken[0].joint("j2").e - healthy[0].joint("j2").e)
    # δ_f of Eq. (5.15) for parallel axes: I_m2 f * q̈_1 = I_m2 (α q̇_1 − β f * q̇_1 − ...); the slip
    # of one motor revolution (2π/γ link side) puts a·Δq/h on q̇_1 in the first sample, a the drive's
    # velocity-filter coefficient: the residual jumps by α I_m2 a Δq/h there
    j2, h = robot.joint("j2"), 1e-3
    a = 1 - np.exp(-2 * np.pi * robot.sensors.velocity_filter_hz * h)
    expected = 1.0 * j2.rotor_inertia * a * (2 * np.pi / robot.joint("j1").gear_ratio) / h
    assert diff.max() == pytest.approx(expected, rel=0.02)
    assert run.t[np.argmax(diff)] == pytest.approx(T_FAIL, abs=1e-9)
    assert np.all(diff[run.t < T_FAIL] == 0)
    for before, after in zip(healthy, broken):
        assert before.joint("j2").false_alarms == 0
        assert after.joint("j2").false_alarms >= 1  # an alarm on a healthy joint, caused by j1's encoder


def test_centralized_j2_residual_follows_a_frozen_j1_encoder(run, robot):
    failed = encoder_failure(run, robot, "j1", "frozen", T_FAIL)
    healthy = detect(run, robot, estimator=CENTRALIZED, history=True).joint("j2").e
    broken = detect(failed, robot, estimator=CENTRALIZED, history=True).joint("j2").e
    # q̇_1 falls from its value to 0 (through the drive's filter): f * (I_m2 Δq̈_1) peaks near α I_m2 |q̇_1|
    k = int(np.searchsorted(run.t, T_FAIL))
    expected = 1.0 * robot.joint("j2").rotor_inertia * abs(run.dq[k - 1, 0])
    assert np.max(np.abs(broken - healthy)) == pytest.approx(expected, rel=0.15)
    assert np.all(broken[:k] == healthy[:k])


def test_centralized_refuses_a_log_without_the_lower_joint(run, robot):
    only_j2 = JointLog(t=run.t, joint_names=("j2",), q=run.q[:, 1:], dq=run.dq[:, 1:], tau_cmd=run.tau_cmd[:, 1:],
                       tau_s=run.tau_s[:, 1:], meta={"source": "run.csv"})
    with pytest.raises(MissingSignal, match=r"^run.csv: the centralized estimator needs q and dq of j1 "
                                            r"\(below j2 in robot mrr-2link\)"):
        detect(only_j2, robot, estimator=CENTRALIZED, history=True)
    alone = detect(only_j2, robot, history=True).joint("j2").e  # the distributed one needs nothing from j1
    assert np.array_equal(alone, detect(run, robot, history=True).joint("j2").e)


@pytest.fixture(scope="module")
def csv_logs(tmp_path_factory):
    """The run as CSV, and copies whose j1 q, q̇ columns are removed or empty for 0.5 s."""
    import pandas as pd

    from mrrtool.io.csvlog import csv_stamp, sidecar_path

    d = tmp_path_factory.mktemp("central")
    log = sim("saturated", "j2", noise="realistic", seed=3, duration=12.0, fault_time=11.0)
    paths = {}
    for name in ("healthy", "absent", "gap"):
        path = d / f"{name}.csv"
        write_log(log, path)
        if name == "healthy":
            paths[name] = path
            continue
        table = pd.read_csv(path)
        if name == "absent":
            table = table.drop(columns=["j1/q", "j1/dq"])
        else:
            table.loc[(table["time"] >= T_FAIL) & (table["time"] < T_FAIL + 0.5), ["j1/q", "j1/dq"]] = np.nan
        table.to_csv(path, index=False)
        side = sidecar_path(str(path))  # the sidecar made to describe the edited CSV
        header = json.loads(side.read_text())
        data = path.read_bytes()
        header.update(columns=list(table.columns), **csv_stamp(len(data), hashlib.sha256(data).hexdigest()))
        side.write_text(json.dumps(header))
        paths[name] = path
    return paths


def _cli(*args):
    return CliRunner().invoke(cli, ["detect-faults", *map(str, args)])


@pytest.mark.parametrize(("name", "note"), [
    ("absent", "joint j1 left out: no q for it (the q signal has joints ['j2'])"),
    ("gap", "joint j1 left out: its q has 500 empty or non-finite samples of 12001 (first at t=9.500000 s, sample 9500)"),
])
def test_cli_missing_lower_joint_signal(csv_logs, name, note):
    healthy = _cli(csv_logs["healthy"], "--json")
    assert healthy.exit_code == 0, healthy.output
    r = _cli(csv_logs[name], "--json")
    assert r.exit_code == 0, r.output
    assert f"{csv_logs[name]}: {note}" in r.stderr
    j2 = [j for j in json.loads(r.stdout)["joints"] if j["name"] == "j2"]
    j2_healthy = [j for j in json.loads(healthy.stdout)["joints"] if j["name"] == "j2"]
    assert j2 == j2_healthy and j2[0]["delay_ms"] is not None and j2[0]["false_alarms"] == 0
    c = _cli(csv_logs[name], "--estimator", "centralized")
    assert c.exit_code == 3
    err = c.stderr.strip().splitlines()[-1]
    assert err.startswith(f"mrrtool: error: {csv_logs[name]}: the centralized estimator needs q and dq of j1 "), err


# ------------------------------------------------------------------------------------------------
# a rig where δ_f is measurable: Table 5.1's arm with a 10x rotor on j2, j1 tracking 45° with n = 30

COUPLED = Path(__file__).resolve().parents[1] / "data" / "robots" / "mrr-2link-coupled.toml"
FAST_J1 = {"amp_deg": (45.0, 10.0), "cycles": (30.0, 12.0)}


def _residuals(robot, log):
    return tuple(detect(log, robot, estimator=est, history=True).joint("j2").e for est in (DISTRIBUTED, CENTRALIZED))


def test_centralized_subtracts_the_plants_coupling_on_the_coupled_rig():
    robot = load_robot(COUPLED)
    log = fault_experiment(robot, duration=4.0, pulses=False, seed=0, **FAST_J1)
    e_d, e_c = _residuals(robot, log)
    # the coupling the plant applied, δ_2 = I_m2 q̈_1 (Eq. 3.5, parallel axes) from the true link
    # angle, through the detector's filter f = α e^{−βt}
    h = log.t[1] - log.t[0]
    qdd1 = np.gradient(np.gradient(log.truth_series["q_link_j1"], h), h)
    delta_f = lowpass(robot.joint("j2").rotor_inertia * qdd1, CENTRALIZED.alpha, CENTRALIZED.beta, h)
    settled = log.t >= 1.0
    peak = np.max(np.abs(delta_f[settled]))
    assert peak == pytest.approx(6.2e-5, rel=0.05)  # 10 I_m2 * 3.9 rad/s² peak q̈_1 * DC gain α/β
    # the centralized residual is the distributed one less δ_f (measured: within 3 % of its peak)
    assert np.max(np.abs((e_d - e_c) - delta_f)[settled]) < 0.05 * peak
    rms_d, rms_c = (float(np.sqrt(np.mean(e[settled] ** 2))) for e in (e_d, e_c))
    assert rms_d / rms_c > 2.0  # measured 2.5: δ_f dominates the distributed residual here


def test_on_the_table_51_rig_the_coupling_is_too_small_to_matter():
    robot = load_robot("mrr-2link")
    log = fault_experiment(robot, duration=4.0, pulses=False, seed=0)
    e_d, e_c = _residuals(robot, log)
    settled = log.t >= 1.0
    rms_d, rms_c = (float(np.sqrt(np.mean(e[settled] ** 2))) for e in (e_d, e_c))
    assert rms_d / rms_c == pytest.approx(1.0, abs=0.05)
    assert np.max(np.abs(e_d - e_c)[settled]) < 0.1 * rms_d


def test_simulate_per_joint_reference(tmp_path):
    out = tmp_path / "fast.csv"
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--robot", str(COUPLED), "--amp-deg", "45,10",
                                 "--cycles", "30,12", "--duration", "1", "--noise", "none", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    for j, (amp, n) in enumerate(zip(FAST_J1["amp_deg"], FAST_J1["cycles"])):
        expected = 0.5 * np.deg2rad(amp) * (1 - np.cos(np.pi * n * log.t / 30.0))
        np.testing.assert_allclose(log.q_des[:, j], expected, rtol=0, atol=1e-12)
    assert log.meta["trajectory"] == {"t_ex": 30.0, "joints": {"j1": {"amp_deg": 45.0, "n": 30},
                                                               "j2": {"amp_deg": 10.0, "n": 12}}}
    bad = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--amp-deg", "1,2,3", "--duration", "1",
                                   "-o", str(tmp_path / "bad.csv")])
    assert bad.exit_code == 2
    assert "'--amp-deg': 3 values for the 2 joints of robot mrr-2link: expected 1 or 2" in bad.output
    assert not (tmp_path / "bad.csv").exists()
