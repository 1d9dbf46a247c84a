"""The CSV reader on arbitrary bytes, and the block parse on arbitrary splits.

Any bytes — after a valid header or not, with a byte-order mark, gzip-compressed, from a file or
stdin — give a log or a ``BadInput`` (exit 3 with one line on the command line), never another
exception (exit 70). Rows of doubles written with 17 significant digits read back bit for bit
however the text is cut into reads, read ahead in a thread or not.
"""

import gzip

import numpy as np
from click.testing import CliRunner
from hypothesis import event, example, given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool.cli import cli
from mrrtool.errors import MrrError
from mrrtool.io import read_log
from mrrtool.io.csvlog import BOM, parse_float_csv, read_csv
from mrrtool.io.topics import DEFAULT_TOPICS

HEADERS = [b"", b"time,j1/q,j1/dq\n", b"time,a\n", b"__time,/joint_states/j1/position\n", b"time\tj1/q\n"]
noise = st.binary(max_size=300) | st.lists(st.sampled_from([b"\r", b"\n", b",", b"\xe9", b"1.5", b"nan", b'"', b"\t",
                                                            b"\x00", b"\xef\xbb\xbf", b" "]), max_size=60).map(b"".join)


@st.composite
def files(draw) -> bytes:
    """A header (or none), then noise; a byte-order mark in front, gzip around, or neither."""
    raw = draw(st.sampled_from(HEADERS)) + draw(noise)
    if draw(st.booleans()):
        raw = BOM + raw
    return gzip.compress(raw, mtime=0) if draw(st.booleans()) else raw


def _outcome(read) -> str:
    try:
        read()
    except MrrError as err:
        assert "\n" not in str(err)
        return "refused"
    return "read"


@examples(150)
@given(raw=files())
@example(raw=b"time,j1/q\r,j1/dq\n0,1,2\n")  # a bare CR in the header was an internal error
@example(raw=b"time,a\n0,caf\xe9\n")
def test_any_bytes_read_or_refused_as_bad_input(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("bytes") / "x.csv"
    path.write_bytes(raw)
    if raw:
        event(_outcome(lambda: read_log(path)))
    event(_outcome(lambda: read_csv("-", dict(DEFAULT_TOPICS), data=raw)))


@examples(25)
@given(raw=files())
@example(raw=b"time,j1/q\r,j1/dq\n0,1,2\n")
def test_any_bytes_on_stdin_are_exit_0_or_3_with_one_line(raw):
    result = CliRunner().invoke(cli, ["inspect", "-"], input=raw)
    event(f"exit {result.exit_code}")
    assert result.exit_code in (0, 3), (result.output, result.exception)
    if result.exit_code == 3:
        assert len([line for line in result.output.splitlines() if line.startswith("mrrtool: error")]) == 1


doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)


@examples(60)
@given(rows=st.lists(st.tuples(doubles, doubles, doubles), min_size=1, max_size=80),
       block=st.integers(1, 400), threads=st.integers(1, 2), render=st.sampled_from(["repr", "17g"]))
def test_doubles_read_back_bit_for_bit_however_the_reads_fall(rows, block, threads, render):
    values = np.array(rows, dtype=np.float64)
    text = repr if render == "repr" else (lambda x: f"{x:.17g}")
    head = b"time,j1/q,j2/q\n"
    body = "".join(",".join(text(v) for v in row) + "\n" for row in values.tolist()).encode()
    out = parse_float_csv(head + body, len(head), ["time", "j1/q", "j2/q"], [[0], [1, 2]], threads=threads,
                          min_split=0, step=block)
    assert out is not None
    got = np.column_stack([out[0], out[1]])
    # bit for bit, the sign of a zero included (17g writes -0.0 as "-0", an integer-looking cell)
    np.testing.assert_array_equal(got.view(np.uint64), values.view(np.uint64))
