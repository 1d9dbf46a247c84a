"""The compiled CSV parser (``csv_kernel``) reads every number exactly as Python's ``float`` of its
text, takes the fields it cannot decide to ``float`` itself, and refuses anything else; the
reader built on it gives the pandas path's values on random tables and on the CSVs in tests/data."""

from __future__ import annotations

import gzip
import math
import struct
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool import BadInput, read_log
from mrrtool.io import csv_kernel
from mrrtool.io.csvlog import KERNEL_BYTES, parse_float_csv

DATA = Path(__file__).resolve().parents[1] / "data"


def _bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def _kernel(fields: list[str], sep: str = ",", ncols: int = 1) -> tuple[int, np.ndarray, np.ndarray]:
    """``fields`` (``ncols`` a line) through ``parse_lines`` alone: (listed or code, values, odd)."""
    text = "".join(sep.join(fields[k:k + ncols]) + "\n" for k in range(0, len(fields), ncols)).encode()
    rows = len(fields) // ncols
    out, odd = np.full(len(fields), np.nan), np.zeros((1024, 4), dtype=np.int64)
    layout = np.array([[0, ncols, k] for k in range(ncols)], dtype=np.int64)
    listed, parsed = csv_kernel.parse_lines(np.frombuffer(text, np.uint8), ncols, ord(sep), out, rows, 0, layout, odd)
    assert listed < 0 or parsed == rows
    return listed, out, odd[:max(listed, 0)]


def _read(fields: list[str]) -> np.ndarray | None:
    """``fields`` as a one-column CSV read by the compiled path (its fallback included)."""
    head = b"a\n"
    body = "".join(f + "\n" for f in fields).encode()
    blocks = parse_float_csv(head + body, len(head), ["a"], [[0]], kernel=True)
    return None if blocks is None else blocks[0][:, 0]


def _assert_exact(fields: list[str], got: np.ndarray) -> None:
    want = [_bits(float(f)) for f in fields]
    assert [_bits(x) for x in got.tolist()] == want, [(f, x, float(f)) for f, x in zip(fields, got.tolist())
                                                      if _bits(x) != _bits(float(f))][:5]


def test_powers_of_five_are_fast_floats_table():
    """Rows 5^-342 (the first), 5^-189 and 5^0 of fast_float's ``power_of_five_128`` table."""
    table = csv_kernel.POWERS_OF_FIVE
    assert table.shape == (651, 2)
    assert [hex(v) for v in table[0]] == ["0xeef453d6923bd65a", "0x113faa2906a13b3f"]
    assert [hex(v) for v in table[342 - 189]] == ["0x8e938662882af53e", "0x547eb47b7282ee9c"]
    assert [hex(v) for v in table[342]] == ["0x8000000000000000", "0x0"]


doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)


@examples(300)
@given(st.lists(doubles, min_size=1, max_size=60))
def test_the_repr_of_any_double_reads_back_bit_for_bit(values):
    fields = [repr(x) for x in values]
    listed, got, _ = _kernel(fields)
    assert listed == 0  # repr never has more than 17 digits
    _assert_exact(fields, got)


def test_random_bit_patterns_in_every_format_read_back_bit_for_bit():
    """200 000 doubles of every exponent (subnormals too) as repr, %.17g, %.17e and %.15g; three
    columns a line."""
    rng = np.random.default_rng(21)
    values = rng.integers(0, 2**64, size=50_000, dtype=np.uint64).view(np.float64)
    values = values[np.isfinite(values)].tolist()
    fields = [f for x in values for f in (repr(x), f"{x:.17g}", f"{x:.17e}", f"{x:.15g}")]
    fields = fields[: len(fields) // 3 * 3]
    listed, got, _ = _kernel(fields, ncols=3)
    assert listed == 0
    _assert_exact(fields, got)


@st.composite
def decimal_texts(draw) -> str:
    """Decimal numbers as a CSV may hold them: a sign, 0-25 digits (leading zeros too) before and
    after an optional point (``.5``, ``5.``), an optional exponent -350..310 (``e``/``E``, signed)."""
    sign = draw(st.sampled_from(["", "-", "+"]))
    whole = draw(st.text("0123456789", max_size=25))
    point = draw(st.booleans())
    frac = draw(st.text("0123456789", max_size=25)) if point else ""
    if not whole + frac:
        whole = draw(st.text("0123456789", min_size=1, max_size=3))
    exponent = ""
    if draw(st.booleans()):
        value = draw(st.integers(-350, 310))
        exponent = draw(st.sampled_from("eE")) + ("-" if value < 0 else draw(st.sampled_from(["", "+"]))) + str(abs(value))
    return sign + whole + ("." if point else "") + frac + exponent


@examples(500)
@given(st.lists(decimal_texts(), min_size=1, max_size=40))
def test_any_decimal_text_reads_as_pythons_float(fields):
    """Beyond the double range the file is refused (the pandas path decides); else exact, fields
    of more than 19 digits through the fallback."""
    got = _read(fields)
    if any(math.isinf(float(f)) for f in fields):
        assert got is None
    else:
        assert got is not None
        _assert_exact(fields, got)


def _halfway(x: float) -> str:
    """The exact decimal text of the point halfway between ``x`` and the next double up."""
    return str((Decimal(x) + Decimal(math.nextafter(x, math.inf))) / 2)


HARD = [
    "9007199254740993", "9007199254740995", "9007199254740993.0000000000001", "18014398509481986",
    "18014398509481990", "9223372036854775807", "9223372036854775808", "18446744073709551615",
    "1e23", "8.41e21", "4.9406564584124654e-324", "2.4703282292062327e-324", "2.4703282292062328e-324",
    "2.2250738585072011e-308", "2.2250738585072012e-308", "2.2250738585072014e-308",
    "1.7976931348623157e308", "1.7976931348623158e308", "-0", "-0.0", "-0e10", "0e-999999", "-1e-400",
    ".5", "5.", "+.5e1", "1e5", "00000000000000000000000000001.5", "0.000000000000000000000000000001",
    "123456789012345678", "1234567890123456789", "12345678901234567890", "7.2057594037927933e16",
    "1448997445238699", "3.0540412E5", "5e-324", "1e-324", "2e-324", "3e-324",
    "179769313486231570814527423731704356798070567525844996598917476803157260780028538760589558632766"
    "878171540458953514382464234321326889464182768467546703537516986049910576551282076245490090389328"
    "944075868508455133942304583236903222948165808559332123348274797826204144723168738177180919299881"
    "250404026184124858368",
]


def test_halfway_and_boundary_cases_read_as_pythons_float():
    """Ties (2^53 + 1, 0.1 plus half an ulp, halfway between subnormals, integers halfway between
    doubles up to 19 digits) round to even, as ``float`` does; the range's edges and ``-0``."""
    rng = np.random.default_rng(3)
    ties = [_halfway(x) for x in (0.1, 1.0, 1e22, 2.0**-1074, 2.0**-1022, 1e-310, 123.456, 2.0**63)]
    ties += [_halfway(float(x)) for x in rng.integers(2**53, 10**19, size=300, dtype=np.uint64).tolist()]
    ties += [_halfway(float(x)) for x in np.abs(rng.standard_normal(200)) * 10.0 ** rng.integers(-300, 300, 200)]
    fields = HARD + ties + ["-" + f for f in ties]
    got = _read(fields)
    assert got is not None
    _assert_exact(fields, got)
    assert np.signbit(got[HARD.index("-0")]) and np.signbit(got[HARD.index("-1e-400")])


def test_more_than_19_digits_are_listed_and_converted_by_float():
    """The kernel lists the fields it cannot decide (row, column, bytes); the reader converts
    exactly those with ``float``."""
    fields = ["1.5", "0.1000000000000000055511151231257827", "2", "-12345678901234567890123e-3",
              "0.000000000000000000001234567890123456789"]
    listed, out, odd = _kernel(fields)
    assert listed == 2 and odd[:, :2].tolist() == [[1, 0], [3, 0]]
    assert math.isnan(out[1]) and math.isnan(out[3]) and out[4] == float(fields[4])  # 19 digits after its zeros
    _assert_exact(fields, _read(fields))


@pytest.mark.parametrize("field", ["nan", "inf", "-inf", "", " 1", "1 ", '"1"', "1_0", "0x10", "1e", "1e+",
                                   ".", "-", "+-1", "1.5.5", "1e5e5", "1d5", "١", "1e400", "--1"])
def test_anything_else_is_refused(field):
    listed, _, _ = _kernel(["1.5", field, "2.5"], ncols=3)
    assert listed == csv_kernel.REFUSED


def test_blank_lines_bare_returns_and_field_counts_are_refused():
    ok = np.frombuffer(b"1,2\r\n3,4\n5,6", np.uint8)
    out, odd, layout = np.empty(6), np.empty((4, 4), np.int64), np.array([[0, 2, 0], [0, 2, 1]], np.int64)
    assert csv_kernel.parse_lines(ok, 2, ord(","), out, 3, 0, layout, odd) == (0, 3)
    assert out.tolist() == [1, 2, 3, 4, 5, 6]
    for text, code in ((b"1,2\n\n3,4\n", csv_kernel.BLANK), (b"1,2\r3,4\n", csv_kernel.REFUSED),
                       (b"1,2,3\n", csv_kernel.REFUSED), (b"1\n", csv_kernel.REFUSED), (b"1,2\n3,4\n5,6\n7,8\n",
                                                                                      csv_kernel.REFUSED)):
        assert csv_kernel.parse_lines(np.frombuffer(text, np.uint8), 2, ord(","), out, 3, 0, layout, odd)[0] == code


@st.composite
def tables(draw) -> tuple[list[str], list[list[str]]]:
    """A header and rows of numbers written every way a tool may: repr, %.17g (``-0``, integers),
    %.6e, integers, 25 digits."""
    ncols = draw(st.integers(1, 6))
    nrows = draw(st.integers(1, 40))
    style = st.sampled_from([repr, lambda x: f"{x:.17g}", lambda x: f"{x:.6e}", lambda x: str(int(x % 1e6)),
                             lambda x: f"{x:.25f}", lambda x: "-0"])
    rows = [[draw(style)(draw(doubles.filter(lambda x: abs(x) < 1e300))) for _ in range(ncols)]
            for _ in range(nrows)]
    return [f"c{k}" for k in range(ncols)], rows


@examples(150)
@given(tables(), st.sampled_from([",", ";", "\t"]), st.booleans())
def test_the_compiled_path_gives_the_pandas_paths_values_on_random_tables(table, sep, crlf):
    columns, rows = table
    end = "\r\n" if crlf else "\n"
    text = (sep.join(columns) + end + "".join(sep.join(r) + end for r in rows)).encode()
    start = text.index(b"\n") + 1
    groups = [list(range(len(columns)))]
    ours = parse_float_csv(text, start, columns, groups, sep=sep, kernel=True)
    theirs = parse_float_csv(text, start, columns, groups, sep=sep)
    assert ours is not None and theirs is not None
    np.testing.assert_array_equal(ours[0].view(np.uint64), theirs[0].view(np.uint64))
    _assert_exact([f for r in rows for f in r], ours[0].ravel())


@pytest.mark.parametrize("path", sorted(p for p in DATA.rglob("*.csv*") if not p.name.endswith(".json")),
                         ids=lambda p: p.name)
def test_every_csv_in_tests_data_parses_as_on_the_pandas_path(path):
    """Each file's rows through both block parsers: the same values, or both refuse it (empty
    cells of PlotJuggler exports, text)."""
    raw = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
    start = raw.index(b"\n") + 1
    columns = raw[:start].decode().strip().split(",")
    groups = [list(range(len(columns)))]
    ours = parse_float_csv(raw, start, columns, groups, kernel=True)
    theirs = parse_float_csv(raw, start, columns, groups)
    assert (ours is None) == (theirs is None)
    if ours is not None:
        np.testing.assert_array_equal(ours[0].view(np.uint64), theirs[0].view(np.uint64))


def _canonical_text(rows: int, seed: int = 2) -> tuple[bytes, np.ndarray]:
    rng = np.random.default_rng(seed)
    values = rng.standard_normal((rows, 7)) * 10.0 ** rng.integers(-8, 4, size=(rows, 7))
    values[:, 0] = np.arange(rows) / 1000.0
    head = "time,j1/q,j2/q,j1/dq,j2/dq,j1/tau_s,j2/tau_s\n"
    return (head + "".join(",".join(map(repr, r)) + "\n" for r in values.tolist())).encode(), values


START_NUMBA = "from mrrtool.io.csvlog import parse_float_csv; parse_float_csv(b'a\\n1\\n', 2, ['a'], [[0]], kernel=True); "


def _modules_after_reading(path: Path, before: str = "") -> str:
    """In a fresh interpreter, ``before`` then ``read_log(path)``: which of pandas and numba it imported."""
    import subprocess
    import sys

    code = (f"import sys; {before}from mrrtool.io import read_log; read_log({str(path)!r}); "
            "print(*sorted({'pandas', 'numba'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


@pytest.mark.parametrize("gz", [False, True])
def test_a_canonical_csv_is_read_by_the_compiled_path_once_numba_runs(tmp_path, gz):
    """In a process where numba has started, read_log takes the compiled path (pandas not even
    imported), exactly; in a fresh one a file below ``KERNEL_BYTES`` takes the pandas path
    (numba's start-up, about a second, would cost more than the parse saves); a cell the kernel
    refuses deep in the file still gets the general path's error naming it."""
    text, values = _canonical_text(60_000)
    assert 4 << 20 < len(text) < KERNEL_BYTES
    path = tmp_path / ("big.csv.gz" if gz else "big.csv")
    path.write_bytes(gzip.compress(text, compresslevel=1, mtime=0) if gz else text)
    log = read_log(path)
    np.testing.assert_array_equal(log.q.view(np.uint64), values[:, 1:3].view(np.uint64))
    np.testing.assert_array_equal(log.tau_s.view(np.uint64), values[:, 5:7].view(np.uint64))
    assert _modules_after_reading(path, START_NUMBA) == "numba"
    assert _modules_after_reading(path) == "pandas"
    lines = text.split(b"\n")
    lines[50_000] = lines[50_000].replace(b",", b",1_0x", 1)
    path.write_bytes(gzip.compress(b"\n".join(lines), compresslevel=1, mtime=0) if gz else b"\n".join(lines))
    parse_float_csv(b"a\n1\n", 2, ["a"], [[0]], kernel=True)  # numba runs here too
    with pytest.raises(BadInput, match=r"column j1/q, row 50001: expected a number, found '1_0x"):
        read_log(path)


def test_a_cell_the_kernel_refuses_is_read_by_the_pandas_path_as_before(tmp_path, monkeypatch):
    """A number with spaces around it is not the kernel's: the file is read by the pandas block
    path, with its values (the compiled path chosen whatever the size)."""
    from mrrtool.io import csvlog

    text, values = _canonical_text(2_000)
    lines = text.split(b"\n")
    lines[20] = lines[20].replace(b",", b", ", 1)  # j1/q of row 20 has a space before it
    lines[30] = lines[30].replace(b",", b" ,", 2)  # time and j1/q of row 30 one after them
    path = tmp_path / "spaced.csv"
    path.write_bytes(b"\n".join(lines))
    monkeypatch.setattr(csvlog, "KERNEL_BYTES", 0)
    assert csv_kernel.parse_lines(np.frombuffer(lines[20], np.uint8), 7, ord(","), np.empty(7), 1, 0,
                                  np.array([[0, 7, k] for k in range(7)]), np.empty((4, 4), np.int64))[0] < 0
    np.testing.assert_array_equal(read_log(path).q.view(np.uint64), values[:, 1:3].view(np.uint64))


@pytest.mark.parametrize("text", [b"", b"\n", b"1.5", b"1.5\n", b"\n\n1,2\r\n3,4", b"x" * 1000 + b"\n" * 77 + b"y" * 33,
                                  bytes(range(256)) * 9 + b"\n"])
def test_line_ends_are_counted_as_bytes_count_does(text):
    """The compiled count (the kernel path's rows per step) agrees with ``bytes.count`` at every length
    and offset (the vectorized loop's tail too)."""
    for start in range(0, min(len(text), 40)):
        view = np.frombuffer(text, np.uint8)[start:]
        assert csv_kernel.count_lines(view) == text[start:].count(b"\n")
    assert csv_kernel.count_lines(np.frombuffer(text, np.uint8)) == text.count(b"\n")


def test_line_steps_count_the_same_rows_with_the_compiled_count():
    """Steps of whole lines (a small step: many of them, the last without its line end) have the
    same pieces and rows whichever count the kernel path takes."""
    import io

    from mrrtool.io.csv_blocks import line_steps

    text, _ = _canonical_text(3_000)
    body = text[text.index(b"\n") + 1:].rstrip(b"\n")
    steps = {kernel: [(b"".join(pieces), rows) for pieces, rows in line_steps(b"", io.BytesIO(body), "t", 4096,
                                                                               kernel=kernel)]
             for kernel in (False, True)}
    assert steps[True] == steps[False] and len(steps[True]) > 50
    assert sum(rows for _, rows in steps[True]) == 3_000 and b"".join(t for t, _ in steps[True]) == body


def test_eight_digits_at_a_time_stop_at_any_other_byte():
    """A run of digits after the point is read eight bytes at a time: any byte but a digit at any of
    the eight places (the bytes just above ``9`` and beyond 0x7F too) refuses the field, as it does
    one digit at a time."""
    ends = set(b"0123456789,\n\reE")
    for place in range(8):
        for byte in sorted(set(range(256)) - ends):
            digits = bytearray(b"12345678")
            digits[place] = byte
            text = b"1.5,0." + bytes(digits) + b"9,2.5\n"
            listed, _ = csv_kernel.parse_lines(np.frombuffer(text, np.uint8), 3, ord(","), np.empty(3), 1, 0,
                                               np.array([[0, 3, k] for k in range(3)]), np.empty((4, 4), np.int64))
            assert listed == csv_kernel.REFUSED, (place, byte)


def test_digits_are_read_up_to_the_texts_end_not_beyond():
    """A last line without its line end, its digits ending anywhere within eight bytes of the text's
    end, in a buffer that has more digits after it (the rest of a read): only the text's own
    digits count."""
    buffer = np.frombuffer(b"0.1234567890123456789" + b"7" * 16, np.uint8)
    out, odd, layout = np.empty(1), np.empty((4, 4), np.int64), np.array([[0, 1, 0]])
    for end in range(3, 22):
        listed, parsed = csv_kernel.parse_lines(buffer[:end], 1, ord(","), out, 1, 0, layout, odd)
        assert (listed, parsed) == (0, 1) and _bits(out[0]) == _bits(float(buffer[:end].tobytes())), end
