"""The slope GLR (glr), the generalized-momentum observer (--estimator momentum) and the defaults
on the bundled samples."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import JointLog
from mrrtool.cli import cli
from mrrtool.faults.detector import detect, detect_multi
from mrrtool.faults.estimator import EstimatorSettings
from mrrtool.faults.filters import lowpass
from mrrtool.faults.steps import glr_layout, residual_buffers, slope_glr
from mrrtool.faults.thresholds import ThresholdSpec, parse_threshold, residual_test
from mrrtool.friction.model import stribeck

SAMPLES = Path(__file__).resolve().parents[2] / "mrrtool" / "samples"


def test_slope_glr_is_the_likelihood_ratio_of_a_slope():
    """z = b (i − j + 1) from j: the best candidate is j itself, G = b² D_n / 2 with D_n = Σ m²."""
    test = residual_test(ThresholdSpec(method="glr"), 1e-3, 1.0, 10.0, np.zeros(4), None)
    buf = residual_buffers(test)
    state = (buf.glr, buf.glr_i, buf.glr_bits, glr_layout(test.glr_slots, test.glr_stride, test.glr_delay))
    b, j = 0.01, 400  # j on the candidate grid (every 5 samples)
    stats = [slope_glr(test, *state, k, b * (k - j + 1) if k >= j else 0.0, False) for k in range(800)]
    n = 800 - j
    assert stats[-1] == pytest.approx(b * b * n * (n + 1) * (2 * n + 1) / 6 / 2, rel=1e-12)
    assert max(stats[:j]) == 0.0
    assert slope_glr(test, *state, 800, 1.0, True) == 0.0  # a restart drops every candidate


def test_glr_finds_and_names_a_slow_ramp_that_the_cusum_finds_late_and_neither_it_nor_sliding_names(robot):
    """The slope test is the one for drifts: it finds a slow ramp within 0.4 s and names it a ramp;
    the CUSUM (a step test) finds it more than twice as late, and neither it nor the sliding window
    (which alarms sooner, on |e|) can tell what it is."""
    from mrrtool.experiments.detector_study import draw_runs, simulate_run

    run = draw_runs(27, 1, robot)[26]  # ramp 0.0128 N·m/s on j2 at 22.47 s, 1 s before the run ends
    assert run.fault == "ramp" and run.joint == "j2" and run.ramp_rate == pytest.approx(0.0128, abs=1e-4)
    log = simulate_run(robot, run)
    glr, cusum, sliding = detect_multi(log, robot, tuple(parse_threshold(m) for m in ("glr", "cusum", "sliding")))
    j = glr.joint(run.joint)
    assert j.delay_ms is not None and j.delay_ms < 400 and j.isolation.fault_type == "ramp"  # measured 298 ms
    # cusum: measured 766 ms (it missed the ramp before the front end took the command as held)
    late = cusum.joint(run.joint)
    assert late.delay_ms is None or late.delay_ms > 2 * j.delay_ms
    for other in (late, sliding.joint(run.joint)):
        assert other.isolation is None or other.isolation.fault_type != "ramp"  # measured: unknown (sliding 178 ms)
    assert all(jd.false_alarms == 0 for det in (glr, cusum, sliding) for jd in det.joints)


def _observer_log(robot, zeta_step=0.01, t_fault=2.0, substeps=20):
    """A joint always sliding (q̇ > 0), no load, whose actuator delivers τ_cmd − ζ, ζ a step at t_fault.

    The drive holds each τ_cmd[k] until the next sample, as a real drive and the simulator do: the
    motor M q̈ = τ_cmd[k] − ζ[k] − F(q̇) is integrated over each step (RK4) and q̇ sampled. τ_cmd[k]
    is the torque of q̇ = 0.1 + 0.05 sin 3t at mid-step, so the motion follows that curve closely.
    """
    jt = robot.joints[0]
    dt = 1e-3
    t = np.arange(3001) * dt
    zeta = np.where(t >= t_fault, zeta_step, 0.0)
    mid = t + dt / 2
    tau_cmd = jt.M * 0.15 * np.cos(3 * mid) + stribeck(0.1 + 0.05 * np.sin(3 * mid), 0.0, jt.friction,
                                                       jt.gear_ratio) + zeta
    fr, h = jt.friction, dt / substeps

    def accel(v, held):  # Eq. (2.22) without load, for q̇ > 0
        return (held - fr.B * v - fr.Fc - fr.Fs * math.exp(-fr.Ftau * v * v)) / jt.M

    dq = np.empty(t.size)
    v = dq[0] = 0.1
    for k in range(t.size - 1):
        held = float(tau_cmd[k] - zeta[k])
        for _ in range(substeps):
            k1 = accel(v, held)
            k2 = accel(v + h / 2 * k1, held)
            k3 = accel(v + h / 2 * k2, held)
            v += h / 6 * (k1 + 2 * k2 + 2 * k3 + accel(v + h * k3, held))
        dq[k + 1] = v
    assert dq.min() > 0.04  # sliding throughout
    one = JointLog(t=t, joint_names=("j1",), dq=dq[:, None], tau_cmd=tau_cmd[:, None], tau_s=np.zeros((t.size, 1)))
    return one, t, dq, zeta, jt


def test_momentum_observer_is_the_filtered_fault_torque_and_matches_the_observer_integral(robot):
    log, t, dq, zeta, jt = _observer_log(robot)
    K = 25.0
    det = detect(log, robot.for_joints(("j1",)), estimator=EstimatorSettings(estimator="momentum", observer_gain=K),
                 threshold=parse_threshold("fixed:1e-3"), history=True)
    e = det.joint("j1").e
    # e = K/(s + K) ζ (Eq. 5.14 with f = K e^{−Kt}), unit gain at DC; ζ is held by the drive like τ_cmd
    # (measured: 5e-9 N·m off; 1.2e-4 against ζ taken as linear between samples)
    np.testing.assert_allclose(e[100:], lowpass(zeta, K, K, 1e-3, hold="zoh")[100:], atol=2e-6 * 0.01)
    assert e[-1] == pytest.approx(0.01, rel=1e-3)
    # De Luca & Mattone: r = K [p − p(0) − ∫(τ_cmd − τ_s/γ − F + r) ds], p = M q̇, by forward Euler
    p = jt.M * dq
    u = log.tau_cmd[:, 0] - stribeck(dq, 0.0, jt.friction, jt.gear_ratio)
    r = np.zeros(t.size)
    integral = 0.0
    for k in range(1, t.size):
        integral += 1e-3 * (u[k - 1] + r[k - 1])
        r[k] = K * (p[k] - p[0] - integral)
    np.testing.assert_allclose(-r[100:], e[100:], atol=0.03 * 0.01)  # Euler vs the exact recursion
    assert det.joint("j1").first_alarm_s == pytest.approx(2.0, abs=0.01)


@pytest.mark.parametrize("name,joint,kind", [("fault-free-swinging", "j1", "free-swinging"),
                                             ("fault-ramp", "j2", "ramp"), ("fault-saturated", "j1", "saturated")])
def test_defaults_find_the_fault_in_every_bundled_sample(name, joint, kind):
    r = CliRunner().invoke(cli, ["detect-faults", str(SAMPLES / f"{name}.csv.gz"), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["threshold"]["method"] == "glr" and doc["threshold"]["unit"] == ""
    j = next(x for x in doc["joints"] if x["name"] == joint)
    assert j["alarm"] and j["delay_ms"] <= 20 and j["fault_type"] == kind
    assert j["change_time_s"] == pytest.approx(9.5, abs=0.01)
    assert set(j["isolation"]["evidence"]) == {"free-swinging", "saturated", "ramp"}
    assert j["isolation"]["runner_up"] in {"free-swinging", "saturated", "ramp"} - {kind}
    assert sum(x["false_alarms"] for x in doc["joints"]) == 0


def test_defaults_raise_no_alarm_on_the_fault_free_sample():
    r = CliRunner().invoke(cli, ["detect-faults", str(SAMPLES / "fault-free.csv.gz"), "--fail-on-fault"])
    assert r.exit_code == 0, r.output
    assert "threshold glr (unitless)" in r.stdout


def test_help_lists_the_default_verbs_options():
    r = CliRunner().invoke(cli, ["detect-faults", "--help"])
    assert r.exit_code == 0
    for opt in ("--threshold", "--glr-h", "--estimator", "--observer-gain", "--window", "--json", "--follow"):
        assert opt in r.stdout, opt
    assert "[default: glr]" in r.stdout


def test_study_compares_estimators_and_reports_delay_by_effect(robot):
    from mrrtool.experiments.detector_study import evaluate_detector

    ev = evaluate_detector(3, seed=3, methods=("glr",), duration=12.0,
                           estimators=(EstimatorSettings(estimator="momentum"),))
    assert set(ev.summary) == {"glr", "momentum/glr"}
    for r in ev.runs:
        if r["run"]["fault"] == "ramp":
            assert r["effect"] == pytest.approx(r["run"]["ramp_rate"])
        for lab in ("glr", "momentum/glr"):
            assert r["methods"][lab]["false_alarms"] == 0
    groups = ev.summary["glr"]["delay_by_effect"]
    counted = sum(g["runs"] for rows in groups.values() for g in rows)
    assert counted == sum(1 for r in ev.runs if r["run"]["fault"])
    for rows in groups.values():
        assert all(a["effect_max"] <= b["effect_min"] for a, b in zip(rows, rows[1:]))

