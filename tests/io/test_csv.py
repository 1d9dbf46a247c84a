import gzip
import io
import sys

import numpy as np
import pytest
from log_asserts import assert_same_log

from mrrtool import BadInput, MissingSignal, read_log, write_log


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz"])
def test_canonical_round_trip_is_exact(tmp_path, full_log, name):
    path = write_log(full_log, tmp_path / name)
    back = read_log(path)
    assert_same_log(full_log, back)
    assert back.meta["scenario"] == "unit-test" and back.meta["phases"] == {"estimation": [0.0, 0.1]}
    if name.endswith(".gz"):
        assert gzip.open(path).read(10).startswith(b"time,j1/q,")


def test_reads_from_stdin(tmp_path, full_log, monkeypatch):
    """stdin has no sidecar: the samples read back exactly, start time and scalar truth do not."""
    data = write_log(full_log, tmp_path / "a.csv").read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    back = read_log("-")
    assert_same_log(full_log.replace(t0_ns=0, truth=full_log.truth_series, meta={}), back)


def test_plotjuggler_layout_aligns_series_with_their_own_samples(tmp_path):
    text = (
        "__time,/joint_states/a/position,/joint_states/b/position,/joint_commands/a/effort,/joint_commands/b/effort\n"
        "100.000,1.0,2.0,,\n"
        "100.001,,,0.5,0.6\n"
        "100.002,1.2,2.2,,\n"
        "100.003,,,0.7,0.8\n"
        "100.004,1.4,2.4,,\n"
    )
    path = tmp_path / "pj.csv"
    path.write_text(text)
    log = read_log(path)
    assert log.meta["format"] == "plotjuggler-csv" and log.joint_names == ("a", "b")
    assert log.t0_ns == 100_000_000_000
    np.testing.assert_allclose(log.t, [0.0, 0.002, 0.004], atol=1e-9)
    np.testing.assert_array_equal(log.q, [[1.0, 2.0], [1.2, 2.2], [1.4, 2.4]])
    # commands interpolated onto the joint-state time base, edges held
    np.testing.assert_allclose(log.tau_cmd, [[0.5, 0.6], [0.6, 0.7], [0.7, 0.8]], atol=1e-9)
    assert any("interpolated linearly" in n for n in log.meta["alignment"])


def test_rostopic_echo_csv_of_the_plotjuggler_sample(external):
    log = read_log(external / "plotjuggler-datasamples" / "fake_joints.csv")
    assert log.meta["format"] == "rostopic-csv"
    assert log.n_samples == 2725 and log.joint_names == tuple(f"joint_{k}" for k in range(6))
    assert log.q[0, 0] == pytest.approx(5.08752096556)  # the injected spike at seq 183
    assert log.q[0, 1] == pytest.approx(1.08752096556)
    assert np.count_nonzero(log.q == 10.0) == 1  # the other spike, position3 at seq 1594
    assert log.q[1594 - 183, 3] == 10.0
    assert np.all(log.dq == 0) and np.all(log.tau_s == 0)


def test_plain_csv_lists_columns_and_maps_with_topic_overrides(external):
    path = external / "plotjuggler-datasamples" / "motor_data.csv"
    with pytest.raises(BadInput, match="no recognised signal.*velocity, motor_speed, I_req"):
        read_log(path)
    log = read_log(path, topics={"dq": "velocity", "tau_cmd": "torque"})
    assert log.joint_names == ("j1",) and log.signals == ("dq", "tau_cmd")
    assert log.dq[1, 0] == pytest.approx(0.054) and log.tau_cmd[0, 0] == pytest.approx(0.7)
    assert log.rate_hz == pytest.approx(1000.0, rel=1e-3)
    with pytest.raises(MissingSignal, match="needs tau_s"):
        log.require("tau_s")


def test_turtle_csv_refused_clearly(external):
    with pytest.raises(BadInput, match="turtle.csv: no recognised signal.*/turtle1/cmd_vel/angular/x"):
        read_log(external / "plotjuggler-datasamples" / "turtle.csv")


def _csv(tmp_path, body, name="x.csv"):
    path = tmp_path / name
    path.write_text(body)
    return path


def test_empty_and_header_only_files(tmp_path):
    with pytest.raises(BadInput, match="empty file"):
        read_log(_csv(tmp_path, ""))
    with pytest.raises(BadInput, match="header but no rows"):
        read_log(_csv(tmp_path, "time,j1/q\n"))


def test_non_numeric_cell_names_row_and_column(tmp_path):
    with pytest.raises(BadInput, match=r"column j1/q, row 3: expected a number, found 'abc'"):
        read_log(_csv(tmp_path, "time,j1/q\n0,1\n0.1,abc\n"))


def test_decreasing_and_duplicate_timestamps_refused_or_sorted(tmp_path):
    path = _csv(tmp_path, "time,j1/q\n0.0,0\n0.2,2\n0.1,1\n0.1,1\n0.3,3\n")
    with pytest.raises(BadInput, match=r"timestamps .*first at sample 2, t=0.100000 s after t=0.200000 s.*sort=True"):
        read_log(path)
    log = read_log(path, sort=True)
    np.testing.assert_array_equal(log.t, [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(log.q[:, 0], [0, 1, 2, 3])
    assert "dropped 1 duplicate" in " ".join(log.meta["alignment"])


def test_nan_samples_reported_with_count_and_where(tmp_path):
    path = _csv(tmp_path, "time,j1/q,j2/q\n0,1,1\n0.1,nan,1\n0.2,1,inf\n")
    with pytest.raises(BadInput, match=r"x.csv: signal q has 2 non-finite samples \(first: q\[j1\] at t=0.100000 s"):
        read_log(path)


def test_joint_name_mismatch_between_signals(tmp_path):
    path = _csv(tmp_path, "time,j1/q,j2/q,j1/tau_cmd,j3/tau_cmd\n0,1,1,0,0\n0.1,1,1,0,0\n")
    with pytest.raises(BadInput, match=r"joint-name mismatch between signals \(q: \['j1', 'j2'\]; tau_cmd: \['j1', 'j3'\]\)"):
        read_log(path)


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(BadInput, match="no such file"):
        read_log(tmp_path / "nope.bag")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01\x02garbage")
    with pytest.raises(BadInput, match="unknown format"):
        read_log(junk)


def test_gzip_output_is_byte_identical_for_equal_logs(tmp_path, full_log):
    a = write_log(full_log, tmp_path / "a.csv.gz").read_bytes()
    b = write_log(full_log, tmp_path / "b.csv.gz").read_bytes()
    assert a == b  # no file name or time stamp in the gzip header: samples are reproducible


def test_canonical_columns_in_any_order_assemble_each_signal_exactly(tmp_path):
    """Signals interleaved and in a foreign order: each signal's joints are gathered by name, the
    dq joints follow q's order, base fields come out as x, y, yaw; values bit-exact."""
    rng = np.random.default_rng(11)
    n = 400
    cols = ["time", "j2/q", "j1/q", "base/yaw", "j1/dq", "base/x", "truth/a", "j2/dq", "base/y"]
    data = rng.normal(size=(n, len(cols))) * 10.0 ** rng.integers(-20, 4, size=(n, len(cols)))
    data[:, 0] = np.arange(n) * 0.01
    text = ",".join(cols) + "\n" + "".join(",".join(map(repr, row)) + "\n" for row in data.tolist())
    path = tmp_path / "mixed.csv"
    path.write_text(text)
    log = read_log(path)
    at = {c: data[:, k] for k, c in enumerate(cols)}
    assert log.joint_names == ("j2", "j1")
    np.testing.assert_array_equal(log.q, np.column_stack([at["j2/q"], at["j1/q"]]))
    np.testing.assert_array_equal(log.dq, np.column_stack([at["j2/dq"], at["j1/dq"]]))
    np.testing.assert_array_equal(log.base, np.column_stack([at["base/x"], at["base/y"], at["base/yaw"]]))
    np.testing.assert_array_equal(log.truth["a"], at["truth/a"])
    np.testing.assert_array_equal(log.t, at["time"])
    path.write_text(text.replace("," + repr(float(data[7, 4])) + ",", ",,"))  # an empty cell: the general reader names it
    with pytest.raises(BadInput, match=r"dq has 1 non-finite samples \(first: dq\[j1\] at t=0.070000 s, sample 7\)"):
        read_log(path)


@pytest.mark.parametrize("eol, last_eol", [("\n", "\n"), ("\r\n", "\r\n"), ("\n", "")])
@pytest.mark.parametrize("at", [0, 5000, 9999])  # the first row, past the first 64 KB read, the last row
def test_one_negative_zero_among_integer_cells_keeps_its_sign_on_the_general_path(tmp_path, eol, last_eol, at):
    """A plain CSV (the general path) of integer cells: a single ``-0`` anywhere (a CRLF line end
    after it, or the end of the file without a line end) is read as -0.0, every other zero as +0.0."""
    q = (np.arange(10_000) % 7).astype(float)  # integers, zeros among them
    cells = [repr(int(v)) for v in q]
    cells[at] = "-0"
    q[at] = -0.0
    rows = [f"{i},{c}" for i, c in enumerate(cells)]
    path = tmp_path / "plain.csv"
    path.write_text("t,angle" + eol + eol.join(rows) + last_eol, newline="")
    log = read_log(path, topics={"j1:q": "angle"})
    np.testing.assert_array_equal(np.signbit(log.q[:, 0]), np.signbit(q))
    np.testing.assert_array_equal(log.q[:, 0], q)
