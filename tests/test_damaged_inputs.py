"""Damaged and hostile CSV / .csv.gz inputs: each is bad input (exit 3, one line naming the file and
the row, column or limit), never an internal error, a silent choice or a raw numpy warning."""

import gzip
import io
import json
import re
import subprocess
import sys
import warnings
import zlib

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrrtool import BadInput, JointLog, read_log, write_log
from mrrtool.cli import cli
from mrrtool.io.csvlog import MAX_LINE_BYTES
from mrrtool.log import MAX_MAGNITUDE


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _one_line_error(result, name: str) -> str:
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 3, (result.exit_code, result.output)
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in result.output
    return lines[0]


@pytest.fixture
def gz_log(tmp_path):
    t = np.arange(20_000) / 1000.0
    log = JointLog(t=t, joint_names=("j1", "j2"), q=np.column_stack([np.sin(t), np.cos(t)]))
    return write_log(log, tmp_path / "log.csv.gz").read_bytes()


def _flip(data: bytes, start: int, n: int) -> bytes:
    b = bytearray(data)
    for i in range(start, start + n):
        b[i] ^= 0xFF
    return bytes(b)


DAMAGE = {
    "truncated": lambda d: d[: len(d) // 2],
    "bad deflate block": lambda d: _flip(d, 10, 1),  # BTYPE 11: invalid block type
    "flipped middle": lambda d: _flip(d, len(d) // 2, 64),
    "crc trailer": lambda d: _flip(d, len(d) - 8, 1),
    "length trailer": lambda d: _flip(d, len(d) - 2, 1),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_damaged_gzip_is_bad_input_naming_the_file(tmp_path, gz_log, damage):
    path = tmp_path / "damaged.csv.gz"
    path.write_bytes(DAMAGE[damage](gz_log))
    for command in ("inspect", "detect-faults"):
        _one_line_error(run(command, path), "damaged.csv.gz")
    with pytest.raises(BadInput, match="damaged.csv.gz"):
        read_log(path)


def test_gzip_on_stdin_is_read(gz_log, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(gz_log)))
    log = read_log("-")
    assert log.n_samples == 20_000 and log.q[1000, 0] == np.sin(1.0)


# -- decompressed size: a bomb is refused within one line's memory; rows stream into arrays --
_MEASURE = """
import resource, sys
import mrrtool.io.csvlog
from mrrtool import BadInput, read_log
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    result = f"{read_log(sys.argv[1]).n_samples} samples"
except BadInput as err:
    result = f"BadInput: {err}"
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024)
print(result)
"""


def _peak_growth_mb(path) -> tuple[float, str]:
    """Peak RSS growth (MB) of reading ``path`` in a fresh interpreter, and what it gave."""
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(path)], capture_output=True, text=True,
                         check=True, cwd=path.parent, timeout=300).stdout.splitlines()  # a hang fails
    return float(out[0]), out[1]


def _gzip_stream(path, header: bytes, block: bytes, repeat: int) -> None:
    z = zlib.compressobj(1, zlib.DEFLATED, 31)
    with open(path, "wb") as fh:
        fh.write(z.compress(header))
        for _ in range(repeat):
            fh.write(z.compress(block))
        fh.write(z.flush())


@pytest.mark.parametrize("what", ["zeros without newline", "long repeated line", "long header"])
def test_decompression_bomb_refused_with_small_memory(tmp_path, what):
    path = tmp_path / "bomb.csv.gz"
    if what == "zeros without newline":  # 200 MB of '0' after a header
        _gzip_stream(path, b"time,j1/q\n", b"0" * (1 << 20), 200)
    elif what == "long repeated line":  # 2 MiB rows, 100 of them
        _gzip_stream(path, b"time,j1/q\n", b"0," * (1 << 20) + b"\n", 100)
    else:
        _gzip_stream(path, b"time," + b"j1/q," * (1 << 18), b"\n0,0\n", 1)
    assert path.stat().st_size < 2_000_000
    growth, result = _peak_growth_mb(path)
    assert result.startswith("BadInput: ") and "bomb.csv.gz" in result
    assert f"longer than {MAX_LINE_BYTES} bytes" in result
    assert growth < 30, growth  # the old reader grew by > 200 MB on the first case


def test_compressed_csv_is_parsed_in_chunks_into_arrays(tmp_path):
    n = 2_000_000
    path = tmp_path / "big.csv.gz"
    with gzip.open(path, "wb", compresslevel=1) as fh:
        fh.write(b"time,j1/q\n" + b"".join(b"%d.0,0\n" % i for i in range(n)))
    growth, result = _peak_growth_mb(path)
    assert result == f"{n} samples"
    arrays_mb = 2 * n * 8 / 2**20  # t and q as float64
    assert growth < 3 * arrays_mb, growth  # the old reader: 3.7x (all the text tokenised at once)


# -- CSV layouts: text cells, headers, duplicate and second time columns ------------------------
def _csv(tmp_path, text: str, name: str = "x.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_text_cell_in_a_plotjuggler_series_names_row_and_column(tmp_path):
    path = _csv(tmp_path, "__time,/joint_states/a/position\n100.0,1.0\n100.001,abc\n100.002,1.2\n")
    with pytest.raises(BadInput, match=r"x.csv: column /joint_states/a/position, row 3: expected a number, found 'abc'"):
        read_log(path)


ROSTOPIC = "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.name0,field.position0\n"


def test_text_cell_in_a_rostopic_stamp_column_names_row_and_column(tmp_path):
    path = _csv(tmp_path, ROSTOPIC + "1000,0,1000,,j1,0.5\n2000,1,late,,j1,0.6\n")
    with pytest.raises(BadInput, match=r"x.csv: column field.header.stamp, row 3: expected a number, found 'late'"):
        read_log(path)


def test_empty_rostopic_time_cell_names_row_and_column(tmp_path):
    path = _csv(tmp_path, ROSTOPIC + "1000,0,0,,j1,0.5\n,1,0,,j1,0.6\n")
    with pytest.raises(BadInput, match=r"column %time, row 3: expected integer nanoseconds .* found an empty cell"):
        read_log(path)


def test_rostopic_echo_keeps_nanosecond_stamps_and_joint_names(tmp_path):
    path = _csv(tmp_path, ROSTOPIC + "1700000000000000001,0,1700000000000000003,,7,0.5\n"
                "1700000000000000002,1,1700000000000000004,,7,0.6\n")
    log = read_log(path)
    assert log.t0_ns == 1_700_000_000_000_000_003 and log.joint_names == ("7",)
    np.testing.assert_array_equal(log.t, [0.0, 1e-9])


@pytest.mark.parametrize("header, message", [
    ('{"meta": {"a": ' + "[" * 10_000 + "]" * 10_000 + "}}", "nested deeper than 32 levels"),
    ('{"truth": ' + '{"a": ' * 40 + "1" + "}" * 41, "nested deeper than 32 levels"),
    ('{"t0_ns": "abc"}', "t0_ns must be an integer"),
    ('{"meta": [1, 2]}', "meta must be a JSON object"),
    ("[1, 2]", "must be a JSON object, found list"),
    ('{"meta": {"alignment": 5, "skipped": "x"}}', "meta sets alignment, skipped, which the reader fills in"),
])
def test_bad_mrrtool_header_is_bad_input_naming_line_1(tmp_path, header, message):
    path = _csv(tmp_path, f"# mrrtool {header}\ntime,j1/q\n0,1\n0.1,2\n")
    with pytest.raises(BadInput, match=f"x.csv: line 1: .*{message}"):
        read_log(path)
    _one_line_error(run("inspect", path), "x.csv")


@pytest.mark.parametrize("name", ["x.csv", "x.csv.gz"])
def test_duplicate_column_refused_not_dropped(tmp_path, name):
    path = tmp_path / name
    text = b"time,j1/q,j1/dq,j1/q\n0,1,0,5\n0.1,2,0,6\n"
    path.write_bytes(gzip.compress(text) if name.endswith(".gz") else text)
    with pytest.raises(BadInput, match=rf"{name}: line 1: duplicate column 'j1/q' \(columns 2 and 4\)"):
        read_log(path)


def test_second_time_column_refused(tmp_path):
    path = _csv(tmp_path, "time,t,j1/q\n0,5,1\n0.1,5.1,2\n")
    with pytest.raises(BadInput, match=r"x.csv: more than one time column \(time, t\)"):
        read_log(path)


def test_header_written_by_us_still_reads(tmp_path):
    log = JointLog(t=np.arange(3) / 10, joint_names=("j1",), q=np.ones((3, 1)),
                   meta={"segments": [{"speed": {"j1": [0.1, 0.2]}}]}, t0_ns=5)
    back = read_log(write_log(log, tmp_path / "a.csv.gz"))
    assert back.meta["segments"] == [{"speed": {"j1": [0.1, 0.2]}}] and back.t0_ns == 5
    assert gzip.open(tmp_path / "a.csv.gz").readline() == b"time,j1/q\n"
    assert json.loads((tmp_path / "a.csv.gz.json").read_text())["t0_ns"] == 5


# -- values that would overflow inside an analysis ----------------------------------------------
@pytest.mark.parametrize("signal", ["q", "dq", "tau_cmd", "tau_s", "q_des"])
def test_joint_log_refuses_magnitudes_beyond_the_physical_bound(signal):
    t = np.arange(4) / 100
    values = np.zeros((4, 2))
    values[2, 1] = 1e308
    message = (f"signal {signal} has 1 samples beyond |{signal}| <= {MAX_MAGNITUDE[signal]:g} "
               f"(first: {signal}[b] at t=0.020000 s, sample 2, value 1e+308)")
    with pytest.raises(BadInput, match=re.escape(message)):
        JointLog(t=t, joint_names=("a", "b"), **{signal: values})
    values[2, 1] = MAX_MAGNITUDE[signal]
    assert getattr(JointLog(t=t, joint_names=("a", "b"), **{signal: values}), signal)[2, 1] == values[2, 1]


@pytest.mark.parametrize("command, sample, column", [
    ("identify-friction", "friction-sweep.csv.gz", "j1/dq"),
    ("detect-faults", "fault-free.csv.gz", "j2/tau_s"),
    ("replay-controller", "fault-free.csv.gz", "j1/q"),
    ("estimate-door", "door-task.csv.gz", "j2/tau_s"),
])
def test_a_1e308_cell_is_refused_before_any_analysis(tmp_path, command, sample, column):
    from pathlib import Path

    lines = gzip.open(Path(__file__).resolve().parents[1] / "mrrtool" / "samples" / sample, "rt").read().split("\n")
    k = lines[0].split(",").index(column)  # header first; the metadata is in the sidecar
    row = lines[99].split(",")
    row[k] = "1e308"
    lines[99] = ",".join(row)
    path = _csv(tmp_path, "\n".join(lines), "huge.csv")
    message = _one_line_error(run(command, path), "huge.csv")
    signal, joint = column.split("/")[1], column.split("/")[0]
    assert f"signal {signal} has 1 samples beyond" in message and f"{signal}[{joint}]" in message
    assert "sample 98" in message and "Warning" not in message


@pytest.mark.parametrize("text, message", [
    ("time,j1/q\n0,1\n0.1,2,3\n", r"x.csv: row 3: 3 fields, expected 2 as in the header"),
    ("time,j1/q\n0,1\n0.1,2,3,4\n", r"x.csv: row 3: 4 fields, expected 2 as in the header"),
    ("time,j1/q\n0,1,3,4\n0.1,2\n", r"x.csv: row 2: 4 fields, expected 2 as in the header"),
    ("time,j1/q,j2/q\n0,1,2\n0.1,2\n", r"x.csv: row 3: 2 fields, expected 3 as in the header"),
    ('time,j1/q,note\n0,1,"a, b"\n0.1,2,3,4\n', r"x.csv: row 3: more fields than the header's 3 columns"),
    ("time,j1/q\n0,1\n,2\n", r"x.csv: column time, row 3: expected a time in seconds .* found an empty cell"),
    ("__time,/joint_states/a/position\n-1e308,1\n1,2\n", r"column __time, row 2: .* found -1e\+308"),
    ("t,other\ninf,1\ninf,2\n", r"column t, row 2: expected a time in seconds .* found inf"),
    ('# mrrtool {"t0_ns": 5}\n\n0,1\n', r"x.csv: line 2: empty; expected the CSV header"),
])
def test_row_and_time_problems_name_the_row(tmp_path, text, message):
    with pytest.raises(BadInput, match=message):
        read_log(_csv(tmp_path, text), topics={"q": "other"})


COLUMNS = ["time", "__time", "%time", "t", "j1/q", "j1/dq", "j2/q", "j1/mode", "base/x", "truth/a",
           "/joint_states/a/position", "/joint_states/a/effort", "field.header.stamp", "field.name0",
           "field.position0", "other", ""]
CELLS = ["0", "1", "-1", "0.5", "1e308", "nan", "inf", "", "abc", "1e-320", "100.001",
         "1700000000000000000", "True", '"x"']


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(columns=st.lists(st.sampled_from(COLUMNS), min_size=1, max_size=5),
       rows=st.lists(st.lists(st.sampled_from(CELLS), max_size=6), max_size=5),
       header=st.sampled_from(["", '# mrrtool {"t0_ns": 5}\n', '# mrrtool {"meta": {"a": [1]}}\n']),
       compress=st.booleans())
def test_generated_csv_layouts_read_or_are_bad_input(tmp_path, columns, rows, header, compress):
    text = (header + ",".join(columns) + "\n" + "".join(",".join(r) + "\n" for r in rows)).encode()
    path = tmp_path / ("g.csv.gz" if compress else "g.csv")
    path.write_bytes(gzip.compress(text) if compress else text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no raw numpy / pandas warning either
        try:
            log = read_log(path)
        except BadInput as err:
            assert str(err).startswith(str(path)) and "\n" not in str(err)
        else:
            assert log.n_samples >= 1 and np.isfinite(log.t).all()
