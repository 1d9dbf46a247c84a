"""CSV readers (``mrrtool.io.csvlog`` through ``read_log``) on generated files.

Canonical CSVs (random joints, signals, base/wrench/truth columns, column order, float text as
``repr``, ``%.17g`` or ``%.17e``, optional ``# mrrtool`` header, optional gzip) must read back bit
for bit; damaged ones (text or empty cells, extra/missing cells, duplicate columns, long lines,
stray bytes, BOM, CRLF, bad headers) must give ``BadInput`` or exactly the rows that were written.
"""

import gzip
import json

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import event, example, given
from hypothesis import strategies as st
from property.budget import examples

from mrrtool import BadInput, read_log
from mrrtool.cli import cli
from mrrtool.log import BASE_FIELDS, JOINT_SIGNALS, MAX_MAGNITUDE, WRENCH_FIELDS

RENDER = {"repr": repr, "17g": lambda x: f"{x:.17g}", "17e": lambda x: f"{x:.17e}"}
joint_names = st.text(st.characters(exclude_categories=("Cs", "Cc"), exclude_characters=',"/'),
                      min_size=1, max_size=8).filter(lambda s: s.strip() == s and s != "truth" and s[0] != "#")
finite = st.floats(allow_nan=False, allow_infinity=False)


def _signal_of(column: str) -> str:
    """The JointLog signal a canonical column belongs to (for its magnitude bound)."""
    group, _, field = column.partition("/")
    return {"base": "base", "wrist": "wrench", "truth": "truth"}.get(group, field)


@st.composite
def canonical_logs(draw):
    """``(columns {name: (N,) float64}, t0_ns or None)``: a canonical CSV's content, time first."""
    n = draw(st.integers(1, 12))
    # times within the reader's range (|t| < 2^63 ns), values within a log's physical bounds
    t = np.array(draw(st.lists(st.floats(-9e9, 9e9), min_size=n, max_size=n, unique=True)), dtype=np.float64)
    t.sort()
    names = draw(st.lists(joint_names, min_size=1, max_size=3, unique=True))
    signals = draw(st.lists(st.sampled_from(JOINT_SIGNALS), min_size=1, max_size=3, unique=True))
    heads = [f"{j}/{s}" for s in signals for j in names]
    if draw(st.booleans()):
        heads += [f"base/{f}" for f in BASE_FIELDS]
    if draw(st.booleans()):
        heads += [f"wrist/{f}" for f in WRENCH_FIELDS]
    heads += [f"truth/{k}" for k in draw(st.lists(st.sampled_from(["door_angle", "load", "x"]), unique=True))]
    heads = draw(st.permutations(heads))
    cols = {"time": t}
    for h in heads:
        bound = MAX_MAGNITUDE[_signal_of(h)]
        cols[h] = np.array(draw(st.lists(st.floats(-bound, bound), min_size=n, max_size=n)), dtype=np.float64)
    t0 = draw(st.one_of(st.none(), st.integers(0, 2**63 - 1)))
    return cols, t0


def csv_lines(cols, t0, render) -> list[str]:
    lines = [] if t0 is None else ["# mrrtool " + json.dumps({"format": "mrrtool-csv/1", "t0_ns": t0})]
    lines.append(",".join(cols))
    block = np.column_stack(list(cols.values()))
    lines += [",".join(render(float(v)) for v in row) for row in block]
    return lines


def write(path, data: bytes, gz: bool):
    path.write_bytes(gzip.compress(data, mtime=0) if gz else data)
    return path


def signal_values(log, column: str):
    """The log's samples of one canonical column, or None if the log lacks it."""
    head, _, tail = column.rpartition("/")
    if head == "truth":
        return log.truth_series.get(tail)
    if head in ("base", "wrist"):
        block = log.base if head == "base" else log.wrench
        return None if block is None else block[:, (BASE_FIELDS if head == "base" else WRENCH_FIELDS).index(tail)]
    block = getattr(log, tail)
    return None if block is None or head not in log.joint_names else block[:, log.joint_names.index(head)]


def same_bits(a, b, signed_zero: bool = False) -> bool:
    """Bit for bit, except that -0.0 == 0.0 unless ``signed_zero`` (see ``test_negative_zero_...``)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if not signed_zero:
        a, b = a + 0.0, b + 0.0  # -0.0 + 0.0 is 0.0; every other value is unchanged
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def assert_rows_written(log, cols, t0_ns=None):
    """Every value the log holds is the one written for that row and column (bit for bit), and
    its ``t0_ns`` is ``t0_ns`` (None: not checked)."""
    rows = {float(x): i for i, x in enumerate(cols["time"])}
    assert all(float(x) in rows for x in log.t), "a time that was not written"
    idx = np.array([rows[float(x)] for x in log.t])
    assert same_bits(log.t, cols["time"][idx])
    assert t0_ns is None or log.t0_ns == t0_ns
    for column, values in cols.items():
        got = signal_values(log, column) if column != "time" else log.t
        if got is not None:
            assert same_bits(got, values[idx]), f"column {column}"


@examples(60)
@given(doc=canonical_logs(), render=st.sampled_from(sorted(RENDER)), gz=st.booleans(), crlf=st.booleans())
def test_canonical_csv_reads_back_bit_for_bit(tmp_path_factory, doc, render, gz, crlf):
    cols, t0 = doc
    text = ("\r\n" if crlf else "\n").join(csv_lines(cols, t0, RENDER[render])) + "\n"
    path = write(tmp_path_factory.mktemp("csv") / ("log.csv.gz" if gz else "log.csv"), text.encode(), gz)
    log = read_log(path)
    assert log.n_samples == cols["time"].size
    assert_rows_written(log, cols, t0 or 0)
    for column in cols:
        assert column == "time" or signal_values(log, column) is not None, f"column {column} not read"


def assert_bad_input(path, *words):
    with pytest.raises(BadInput) as err:
        read_log(path)
    assert all(w in str(err.value) for w in words), str(err.value)


# ------------------------------------------------------------------------------------------
# damaged files
# ------------------------------------------------------------------------------------------
# one cell, UTF-8 encodable; no NUL (a NUL byte makes the file binary: "unknown format", also exit 3)
cell_chars = st.characters(exclude_categories=("Cs",), exclude_characters=',\n\r"\x00')
text_cells = st.text(cell_chars, max_size=6).map(lambda s: "x" + s)
stray = st.lists(st.sampled_from([c for c in range(256) if not (chr(c).isalnum() or chr(c) in ".+-")]),
                 min_size=1, max_size=4).map(bytes)


@st.composite
def damages(draw, lines: list[str]):
    """``lines`` (optional ``# mrrtool`` line, header, rows) with 1-3 damages, as bytes."""
    lines = list(lines)
    top = 1 if lines[0].startswith("# mrrtool") else 0
    kinds = draw(st.lists(st.sampled_from(DAMAGES), min_size=1, max_size=3))
    for kind in kinds:
        r = draw(st.integers(top + 1, len(lines) - 1))  # a data row
        cells = lines[r].split(",")
        c = draw(st.integers(0, len(cells) - 1))
        if kind in CELL_DAMAGES:
            if kind == "missing":
                cells.pop(c)
            elif kind == "extra":
                cells.append(draw(st.one_of(text_cells, finite.map(repr))))
            else:
                cells[c] = draw(CELL_DAMAGES[kind])
            lines[r] = ",".join(cells)
        elif kind == "bytes":  # stray non-numeric bytes (kept raw by surrogateescape)
            at = draw(st.integers(0, len(lines[r])))
            lines[r] = lines[r][:at] + draw(stray).decode("utf-8", "surrogateescape") + lines[r][at:]
        elif kind == "duplicate":  # a column again, same name, other values
            k = draw(st.integers(0, len(lines[top].split(",")) - 1))
            for i in range(top, len(lines)):
                row = lines[i].split(",")
                lines[i] = ",".join(row + [row[k] if i == top else repr(draw(finite))])
        elif kind == "rename":
            heads = lines[top].split(",")
            heads[draw(st.integers(0, len(heads) - 1))] = draw(st.text(cell_chars, max_size=10))
            lines[top] = ",".join(heads)
        elif kind == "header":
            lines = ["# mrrtool " + json.dumps(draw(header_docs))] + lines[top:]
            top = 1
    data = "\n".join(lines) + "\n"
    if "crlf" in kinds:
        data = data.replace("\n", "\r\n")
    raw = data.encode("utf-8", "surrogateescape")
    return b"\xef\xbb\xbf" + raw if "bom" in kinds else raw


CELL_DAMAGES = {"text": text_cells, "empty": st.just(""), "extra": None, "missing": None,
                "long": st.builds(lambda s, n: s * n, st.sampled_from(["1", "x", " ", "9."]), st.integers(1000, 100_000))}
DAMAGES = (*CELL_DAMAGES, "duplicate", "rename", "bytes", "bom", "crlf", "header")
header_docs = st.recursive(st.none() | st.booleans() | finite | st.integers() | st.text(max_size=5),
                           lambda inner: st.lists(inner, min_size=1, max_size=3)
                           | st.dictionaries(st.sampled_from(["t0_ns", "truth", "meta", "format"]), inner, min_size=1),
                           max_leaves=8)


@st.composite
def damaged_files(draw):
    """``(columns, file bytes)``: a canonical CSV with 1-3 damages."""
    cols, t0 = draw(canonical_logs())
    return cols, draw(damages(csv_lines(cols, t0, RENDER[draw(st.sampled_from(sorted(RENDER)))])))


def read_damaged(tmp_path_factory, raw: bytes, gz: bool):
    """``read_log``'s outcome on the file: the log, or None for ``BadInput`` (anything else propagates)."""
    path = write(tmp_path_factory.mktemp("csv") / ("log.csv.gz" if gz else "log.csv"), raw, gz)
    try:
        log = read_log(path)
    except BadInput:
        event("BadInput")
        return None
    event("read")
    return log


@examples(80)
@given(damaged=damaged_files(), gz=st.booleans())
def test_damaged_csv_is_read_or_bad_input(tmp_path_factory, damaged, gz):
    read_damaged(tmp_path_factory, damaged[1], gz)


# pandas' defaults shift values between columns: a row one cell short is padded at its end (every
# value after the missing cell moves one column left, the padding lands in a column the reader
# ignores), and rows one cell longer than the header make the first column the index
SHORT_ROW = ({"time": np.array([0.0, 1.0]), "j1/q": np.array([1.0, 3.0]), "j2/q": np.array([2.0, 4.0])},
             b"time,j1/q,j2/q,notes\n0.0,2.0,0.0\n1.0,3.0,4.0,0.0\n")
LONG_ROWS = ({"time": np.array([0.0, 1.0]), "j1/q": np.array([1.0, 3.0])}, b"time,j1/q\n0,1,2\n1,3,4\n")


@examples(80)
@given(damaged=damaged_files(), gz=st.booleans())
@example(damaged=SHORT_ROW, gz=False)
@example(damaged=LONG_ROWS, gz=True)
def test_damaged_csv_read_holds_only_written_values(tmp_path_factory, damaged, gz):
    cols, raw = damaged
    log = read_damaged(tmp_path_factory, raw, gz)
    if log is not None:
        assert_rows_written(log, cols)


# the block parse (canonical, all numbers), the general path on a canonical layout (a text column)
# and on a plain one (a topic mapping)
NEGATIVE_ZERO_LAYOUTS = {"canonical": ("time,j1/q", "{i},-0", {}), "text column": ("time,j1/q,note", "{i},-0,x", {}),
                         "plain": ("t,angle", "{i},-0", {"topics": {"j1:q": "angle"}})}


@examples(10, shrink=False)
@given(n=st.integers(1, 6), gz=st.booleans(), layout=st.sampled_from(sorted(NEGATIVE_ZERO_LAYOUTS)),
       step=st.sampled_from(["0.5", "1"]))
@example(n=1, gz=True, layout="plain", step="1")
@example(n=3, gz=False, layout="text column", step="1")
def test_negative_zero_survives_every_csv_path(tmp_path_factory, n, gz, layout, step):
    """``%.17g`` writes -0.0 as ``-0``; pandas reads a column of integer-looking cells as integers
    (+0): such a column with a zero is read again as floats, on every path."""
    header, row, options = NEGATIVE_ZERO_LAYOUTS[layout]
    text = header + "\n" + "".join(row.format(i=repr(i * float(step)) if step != "1" else i) + "\n" for i in range(n))
    log = read_log(write(tmp_path_factory.mktemp("csv") / ("log.csv.gz" if gz else "log.csv"), text.encode(), gz),
                   **options)
    assert same_bits(log.q[:, 0], np.full(n, -0.0), signed_zero=True)


def test_zero_in_an_integer_column_stays_positive_and_exact_next_to_negative_zero(tmp_path):
    """Only a ``-0`` cell is negative: the zeros and integers around it keep their values, on both paths."""
    for header in ("time,j1/q,j2/q", "time,j1/q,j2/q,note"):
        note = ",x" if header.endswith("note") else ""
        rows = [f"0,-0,0{note}", f"1,0,123456{note}", f"2,-0,-5{note}"]
        path = tmp_path / "z.csv"
        path.write_text(header + "\n" + "\n".join(rows) + "\n")
        log = read_log(path)
        assert same_bits(log.q[:, 0], np.array([-0.0, 0.0, -0.0]), signed_zero=True), header
        assert same_bits(log.q[:, 1], np.array([0.0, 123456.0, -5.0]), signed_zero=True), header


@examples(10)
@given(doc=canonical_logs(), data=st.data())
def test_inspect_on_damaged_csv_exits_0_or_3(tmp_path_factory, doc, data):
    raw = data.draw(damages(csv_lines(*doc, repr)))
    path = write(tmp_path_factory.mktemp("csv") / "log.csv", raw, False)
    result = CliRunner().invoke(cli, ["inspect", str(path)])
    event(f"exit {result.exit_code}")
    assert result.exit_code in (0, 3), result.output


# ------------------------------------------------------------------------------------------
# the CSV layouts refused with exit 3
# ------------------------------------------------------------------------------------------
@examples(10)
@given(doc=canonical_logs(), data=st.data())
def test_duplicate_column_is_refused_naming_it(tmp_path_factory, doc, data):
    cols, t0 = doc
    lines = csv_lines(cols, t0, repr)
    top = 0 if t0 is None else 1
    heads = lines[top].split(",")
    k = data.draw(st.integers(1, len(heads) - 1))
    lines[top] += "," + heads[k]
    lines[top + 1:] = [row + "," + row.split(",")[k] for row in lines[top + 1:]]
    path = write(tmp_path_factory.mktemp("csv") / "log.csv", ("\n".join(lines) + "\n").encode(), False)
    with pytest.raises(BadInput, match="duplicate column") as err:
        read_log(path)
    assert repr(heads[k]) in str(err.value)  # named as Python writes it (unprintable characters escaped)


@examples(10)
@given(doc=canonical_logs(), other=st.sampled_from(["t", "timestamp", "__time"]))
def test_second_time_column_is_refused(tmp_path_factory, doc, other):
    cols, t0 = doc
    cols = {**cols, other: cols["time"] + 1.0}
    path = write(tmp_path_factory.mktemp("csv") / "log.csv", ("\n".join(csv_lines(cols, t0, repr)) + "\n").encode(), False)
    assert_bad_input(path, other)


@st.composite
def plotjuggler_csvs(draw):
    """A PlotJuggler export (``__time`` + ``/joint_states/J/position`` series, empty cells where a
    series has no sample) with one text cell in a series: ``(text, row, column)``."""
    n = draw(st.integers(2, 10))
    t = sorted(draw(st.lists(st.floats(0, 1e9), min_size=n, max_size=n, unique=True)))
    names = draw(st.lists(st.sampled_from(["j1", "j2", "elbow"]), min_size=1, max_size=3, unique=True))
    heads = ["__time"] + [f"/joint_states/{j}/position" for j in names]
    rows = [[repr(x)] + [draw(st.sampled_from(["", repr(draw(finite))])) for _ in names] for x in t]
    r, c = draw(st.integers(0, n - 1)), draw(st.integers(1, len(names)))
    rows[r][c] = draw(text_cells)
    return "\n".join([",".join(heads)] + [",".join(row) for row in rows]) + "\n", r + 2, heads[c]


@examples(10)
@given(doc=plotjuggler_csvs())
def test_text_cell_in_plotjuggler_export_is_bad_input(tmp_path_factory, doc):
    text, row, column = doc
    assert_bad_input(write(tmp_path_factory.mktemp("csv") / "pj.csv", text.encode(), False), column)


@examples(10)
@given(n=st.integers(1, 8), data=st.data())
def test_text_stamp_in_rostopic_csv_is_bad_input(tmp_path_factory, n, data):
    rows = [f"{1000 * (i + 1)},{1000 * (i + 1)},j1,{repr(data.draw(finite))}" for i in range(n)]
    r = data.draw(st.integers(0, n - 1))
    cells = rows[r].split(",")
    cells[1] = data.draw(text_cells)
    rows[r] = ",".join(cells)
    text = "%time,field.header.stamp,field.name0,field.position0\n" + "\n".join(rows) + "\n"
    assert_bad_input(write(tmp_path_factory.mktemp("csv") / "rt.csv", text.encode(), False), "field.header.stamp")


@examples(5)
@given(depth=st.integers(5_000, 200_000), bracket=st.sampled_from(["[]", '{"a":}']))
def test_deeply_nested_header_is_bad_input(tmp_path_factory, depth, bracket):
    open_, close = (bracket[0], bracket[1]) if bracket == "[]" else ('{"a":', "}")
    header = '# mrrtool {"meta": ' + open_ * depth + "0" * (bracket != "[]") + close * depth + "}"
    path = write(tmp_path_factory.mktemp("csv") / "log.csv", f"{header}\ntime,j1/q\n0,1\n".encode(), False)
    assert_bad_input(path, "line 1")


@examples(10)
@given(rows=st.integers(8_000, 20_000), data=st.data())
@example(rows=10_000, data=None)
def test_damaged_gzip_stream_is_bad_input(tmp_path_factory, rows, data):
    """A byte flipped in the deflate body or the CRC/length trailer of a ``.csv.gz``."""
    body = b"time,j1/q\n" + b"".join(b"%d,%r\n" % (i, i * 0.5) for i in range(rows))
    packed = bytearray(gzip.compress(body, mtime=0))
    at = len(packed) - 8 if data is None else data.draw(st.integers(len(packed) // 2, len(packed) - 1))
    packed[at] ^= 0xFF if data is None else data.draw(st.integers(1, 255))
    path = write(tmp_path_factory.mktemp("csv") / "log.csv.gz", bytes(packed), False)
    assert_bad_input(path, str(path))


@examples(10)
@given(digits=st.integers(310, 5000), gz=st.booleans())
@example(digits=400, gz=False)
def test_integer_cell_beyond_float_range_is_bad_input(tmp_path_factory, digits, gz):
    text = f"time,j1/q,j2/q\n0,1,\n1,{'9' * digits},2\n"  # the empty cell: the general path
    path = write(tmp_path_factory.mktemp("csv") / ("log.csv.gz" if gz else "log.csv"), text.encode(), gz)
    assert_bad_input(path, str(path))


# ------------------------------------------------------------------------------------------
# robots' exports: any of the four delimiters, told by the header; column patterns; a BOM
# ------------------------------------------------------------------------------------------
SEPARATORS = (",", "\t", ";", " ")
# a name part: no delimiter, quote, brace (placeholders), slash (canonical/PlotJuggler names), digit
# (an index), underscore (the patterns' separator) or anything a header line cannot hold
name_part = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Cf", "Z", "Nd", "No", "Nl"),
                                  exclude_characters=',;"\'/{}#_\\'), min_size=1, max_size=6)
PATTERN_SIGNALS = ("q", "dq", "tau_cmd", "tau_s", "q_des")


@st.composite
def exported_csvs(draw):
    """``(bytes, sep, patterns, {signal: (N, J) values}, times)``: a robot's export of J joints,
    one column per joint and signal named ``<prefix>_<index><suffix>``, extra columns, any order."""
    sep = draw(st.sampled_from(SEPARATORS))
    n_joints, n = draw(st.integers(1, 12)), draw(st.integers(1, 8))
    base = draw(st.sampled_from((0, 1)))
    signals = draw(st.lists(st.sampled_from(PATTERN_SIGNALS), min_size=1, max_size=4, unique=True))
    prefixes = draw(st.lists(name_part, min_size=len(signals), max_size=len(signals), unique=True))
    suffixes = [draw(st.sampled_from(["", "_" + draw(name_part)])) for _ in signals]
    time_name = draw(st.sampled_from(("time", "t", "timestamp", "__time")))
    extras = draw(st.lists(name_part.filter(lambda s: s not in TIME_NAMES), max_size=3, unique=True))
    start = draw(st.floats(-1e5, 1e5))
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=n, max_size=n))
    times = start + np.cumsum([0.0, *steps[1:]])
    columns: dict[str, np.ndarray] = {time_name: times}
    values: dict[str, np.ndarray] = {}
    patterns = []
    for signal, prefix, suffix in zip(signals, prefixes, suffixes):
        block = np.array(draw(st.lists(st.lists(st.floats(-1e6, 1e6), min_size=n_joints, max_size=n_joints),
                                       min_size=n, max_size=n)), dtype=np.float64).reshape(n, n_joints)
        values[signal] = block
        patterns.append(f"{prefix}_{{i}}{suffix}:{signal}")
        for k in range(n_joints):
            columns[f"{prefix}_{k + base}{suffix}"] = block[:, k]
    for name in extras:
        columns[name] = np.array(draw(st.lists(st.floats(-1e6, 1e6), min_size=n, max_size=n)))
    order = draw(st.permutations(list(columns)))
    eol = draw(st.sampled_from(["\n", "\r\n"]))
    lines = [sep.join(order)] + [sep.join(repr(float(columns[c][r])) for c in order) for r in range(n)]
    raw = (eol.join(lines) + eol).encode()
    if draw(st.booleans()):
        raw = b"\xef\xbb\xbf" + raw
    return raw, sep, patterns, values, times


TIME_NAMES = ("time", "__time", "%time", "t", "timestamp")


@examples(60)
@given(doc=exported_csvs(), gz=st.booleans())
def test_export_with_any_delimiter_reads_back_exactly_by_patterns(tmp_path_factory, doc, gz):
    from mrrtool.io.csvlog import sniff_delimiter

    raw, sep, patterns, values, times = doc
    assert sniff_delimiter(raw.removeprefix(b"\xef\xbb\xbf").split(b"\n", 1)[0]) == sep
    path = write(tmp_path_factory.mktemp("export") / ("log.csv.gz" if gz else "log.csv"), raw, gz)
    log = read_log(path, columns=patterns)
    n_joints = next(iter(values.values())).shape[1]
    assert log.joint_names == tuple(f"joint{k}" for k in range(1, n_joints + 1))
    for signal, block in values.items():
        assert same_bits(getattr(log, signal), block), signal
    assert same_bits(log.t, times - times[0])
    assert log.meta.get("reader_notes", []) == ([] if sep == "," else [
        f"columns separated by {dict(zip(SEPARATORS, ('commas', 'tabs', 'semicolons', 'spaces')))[sep]} "
        "(told by the header line)"])
    event(f"sep {sep!r}")


@examples(40)
@given(sep=st.sampled_from(SEPARATORS), names=st.lists(name_part, min_size=1, max_size=12, unique=True),
       quoted=st.lists(st.text(st.sampled_from(',;\t ab'), min_size=1, max_size=4), max_size=3))
def test_sniffer_tells_the_delimiter_from_the_header_and_the_first_row(sep, names, quoted):
    """Names (quoted as Python's csv module quotes them) may hold the other delimiters: the
    first row of numbers tells which one splits the header."""
    import csv
    import io as io_

    from mrrtool.io.csvlog import sniff_delimiter

    buffer = io_.StringIO()
    csv.writer(buffer, delimiter=sep).writerow(["time", *names, *quoted])
    header = buffer.getvalue()
    row = sep.join(repr(k * 0.5) for k in range(len(names) + len(quoted) + 1))
    assert sniff_delimiter(header.encode(), row.encode()) == sep
    if not any(d in name for d in SEPARATORS if d != sep for name in names + quoted):
        assert sniff_delimiter(header) == sep  # one candidate: the header alone tells
    assert next(csv.reader([header.rstrip("\r\n")], delimiter=sep)) == ["time", *names, *quoted]
