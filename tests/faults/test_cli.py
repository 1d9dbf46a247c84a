import json

import numpy as np
import pytest
from click.testing import CliRunner

from mrrtool import read_log, write_log
from mrrtool.cli import cli


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    from .conftest import sim

    d = tmp_path_factory.mktemp("faults")
    ff = d / "fault_free.csv"
    write_log(sim(None, noise="realistic", seed=5, duration=12.0), ff)
    ramp = d / "ramp.mcap"
    write_log(sim("ramp", "j2", noise="realistic", seed=6, duration=11.2, fault_time=11.0), ramp)
    return d, ff, ramp


def run(args, input=None):
    r = CliRunner().invoke(cli, args, input=input)
    return r


def test_detect_json_and_fail_on_fault(logs):
    d, ff, ramp = logs
    r = run(["detect-faults", str(ramp), "--json", "--window", "3"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["schema"] == "mrrtool.detection/1"
    j2 = next(j for j in doc["joints"] if j["name"] == "j2")
    assert j2["alarm"] and j2["truth_fault_s"] == pytest.approx(11.0) and j2["delay_ms"] <= 40
    assert j2["fault_type"] == "ramp" and j2["false_alarms"] == 0
    assert run(["detect-faults", str(ramp), "--fail-on-fault", "--window", "3"]).exit_code == 1
    r = run(["detect-faults", str(ff), "--fail-on-fault", "--window", "3"])
    assert r.exit_code == 0 and "j1" in r.stdout


def test_calibrate_then_adaptive(logs, tmp_path):
    d, ff, ramp = logs
    cal = tmp_path / "thresholds.json"
    r = run(["detect-faults", "calibrate", str(ff), "-o", str(cal)])
    assert r.exit_code == 0, r.output
    doc = json.loads(cal.read_text())
    assert doc["schema"] == "mrrtool.fault-calibration/1"
    assert set(doc["joints"]) == {"j1", "j2"} and all(v["rho_c"] > 0 for v in doc["joints"].values())
    r = run(["detect-faults", str(ramp), "--threshold", "adaptive", "--calibration", str(cal), "--json"])
    assert r.exit_code == 0, r.output
    j2 = next(j for j in json.loads(r.stdout)["joints"] if j["name"] == "j2")
    assert j2["alarm"] and j2["delay_ms"] < 60
    # adaptive without a calibration is a usage error
    assert run(["detect-faults", str(ramp), "--threshold", "adaptive"]).exit_code == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    assert run(["detect-faults", str(ramp), "--threshold", "adaptive", "--calibration", str(bad)]).exit_code == 3


def test_residuals_and_plot(logs, tmp_path):
    d, ff, ramp = logs
    out = tmp_path / "res.csv"
    png = tmp_path / "det.png"
    r = run(["detect-faults", str(ramp), "--residuals", str(out), "--plot", str(png), "--window", "3"])
    assert r.exit_code == 0, r.output
    assert "derived/e_j1" in out.read_text().splitlines()[0].split(",")  # named for what it is
    res = read_log(out)
    assert not res.truth_series  # a residual is not ground truth
    for name in ("e_j1", "threshold_j2", "alarm_j2", "tau_f_j2", "tau_hat_f_j2"):
        assert name in res.derived
    assert res.derived["alarm_j2"][-1] in (0.0, 1.0) and res.derived["alarm_j2"].max() == 1.0
    np.testing.assert_allclose(res.derived["tau_f_j2"] - res.derived["tau_hat_f_j2"], res.derived["e_j2"],
                               atol=1e-12)
    assert png.stat().st_size > 10_000


def test_follow_prints_json_lines(logs):
    d, ff, ramp = logs
    log = read_log(ramp)
    # canonical CSV text, as a logger would stream it
    lines = ["time," + ",".join(f"{n}/{s}" for n in log.joint_names for s in ("dq", "tau_cmd", "tau_s"))]
    for k in range(log.n_samples):
        lines.append(",".join([repr(float(log.t[k]))] + [repr(float(getattr(log, s)[k, i])) for i in range(2)
                                                         for s in ("dq", "tau_cmd", "tau_s")]))
    r = run(["detect-faults", "-", "--follow", "--window", "3"], input="\n".join(lines) + "\n")
    assert r.exit_code == 0, r.output
    events = [json.loads(x) for x in r.stdout.splitlines()]
    alarms = [e for e in events if e["event"] == "alarm"]
    assert alarms and alarms[0]["joint"] == "j2" and 11.0 <= alarms[0]["t"] <= 11.05
    assert any(e["event"] == "isolation" and e["fault_type"] == "ramp" for e in events)


def test_usage_errors(logs):
    d, ff, ramp = logs
    assert run(["detect-faults", str(ramp), "--threshold", "median"]).exit_code == 2
    assert run(["detect-faults", str(ramp), "--gamma", "1,2"]).exit_code == 2
    assert run(["detect-faults", str(d / "missing.csv")]).exit_code in (2, 3)
    r = run(["detect-faults", "--help"])
    assert r.exit_code == 0 and "calibrate" in r.output


def test_evaluate_detector_tiny(tmp_path):
    out = tmp_path / "study.json"
    r = run(["evaluate-detector", "--runs", "2", "--seed", "3", "--method", "sliding", "--method", "cusum",
             "--json", "-o", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["schema"] == "mrrtool.detector-evaluation/1"
    assert set(doc["methods"]) == {"sliding", "cusum"}
    m = doc["methods"]["sliding"]
    assert m["fault_free_hours"] > 0 and m["false_alarms_per_hour"] is not None
    full = json.loads(out.read_text())
    assert len(full["runs"]) == 2


def test_missing_signal_is_bad_input(tmp_path):
    from mrrtool import JointLog

    t = np.arange(100) * 1e-3
    p = tmp_path / "q_only.csv"
    write_log(JointLog(t=t, joint_names=("j1", "j2"), q=np.zeros((100, 2))), p)
    r = run(["detect-faults", str(p)])
    assert r.exit_code == 3
    assert "tau_cmd" in r.stderr and "tau_s" in r.stderr


def test_follow_bad_input_is_one_line_error(tmp_path):
    assert run(["detect-faults", str(tmp_path / "missing.csv"), "--follow"]).exit_code == 3
    head = "time,j1/dq,j1/tau_cmd,j1/tau_s\n0,0,0,0\n"
    r = run(["detect-faults", "-", "--follow", "--on-bad-row", "stop"], input=head + "0.001,0,nan,0\n0.002,0,0,0\n")
    assert r.exit_code == 3 and "line 3" in r.stderr and "non-finite" in r.stderr
    r = run(["detect-faults", "-", "--follow", "--on-bad-row", "stop"], input=head + "0.001,0,0,0\n0.001,0,0,0\n")
    assert r.exit_code == 3 and "does not increase" in r.stderr


def test_evaluate_detector_rejects_bad_drift():
    for drift in ("nan", "1", "-0.1"):
        assert run(["evaluate-detector", "--runs", "1", "--drift", drift]).exit_code == 2


def test_follow_refuses_batch_only_outputs(tmp_path):
    r = run(["detect-faults", "-", "--follow", "--plot", str(tmp_path / "f.png")], input="")
    assert r.exit_code == 2 and not (tmp_path / "f.png").exists()


# the command in this interpreter, then which CSV parser read its log
CSV_PARSER_PROBE = """
import sys
from mrrtool.cli import cli
try:
    cli.main(["detect-faults", sys.argv[1], "--json"])
except SystemExit as end:
    print(end.code, "mrrtool.io.csv_kernel" in sys.modules, file=sys.stderr)
"""


def test_detect_faults_starts_numba_before_its_read_so_a_csv_takes_the_compiled_parser(tmp_path):
    """Its kernels run after the read anyway, so detect-faults starts numba first (``jit.start``)
    and a CSV of any size is parsed by the compiled parser (``io.csv_kernel``); a plain read in a
    fresh process of the same small file keeps pandas' parser (numba's start would cost more)."""
    import subprocess
    import sys

    from mrrtool import samples_dir

    sample = str(samples_dir() / "fault-ramp.csv.gz")
    ran = subprocess.run([sys.executable, "-c", CSV_PARSER_PROBE, sample], capture_output=True, text=True,
                         timeout=300)
    assert ran.stderr.strip().splitlines()[-1] == "0 True", ran.stderr
    assert json.loads(ran.stdout)["any_alarm"] is True  # the sample's ramp
    plain = subprocess.run([sys.executable, "-c", "import sys; from mrrtool import read_log; read_log(sys.argv[1]); "
                            "print('mrrtool.io.csv_kernel' in sys.modules)", sample],
                           capture_output=True, text=True, timeout=300)
    assert plain.stdout.strip() == "False", plain.stderr
