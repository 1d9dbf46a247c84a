"""``detect-faults FILE --follow`` follows a growing file like ``tail -F`` (docs/cli.md).

The rows come from the built-in simulator (a free-swinging fault on j2 at 1.5 s), so the alarms
are real; the follower runs as a separate process while the test writes the file.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import InvalidParameter
from mrrtool.follow import FollowMonitor
from mrrtool.robot import load_robot

FAULT_T = 1.5
DETECT = ["--threshold", "sliding", "--window", "0.5"]  # the sliding window must fill before the fault


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    """(head, before, after): the simulated CSV's header line, the fault-free rows
    before 1.4 s, the rest (with the fault)."""
    out = tmp_path_factory.mktemp("follow") / "sim.csv"
    r = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--fault", "free-swinging", "--fault-joint", "j2",
                                 "--fault-time", str(FAULT_T), "--duration", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    lines = out.read_text().splitlines(keepends=True)
    assert lines[0].startswith("time,")
    body = lines[1:]
    k = next(i for i, line in enumerate(body) if float(line.split(",")[0]) >= FAULT_T - 0.1)
    return lines[0], body[:k], body[k:]


def follower(*args, stdin=subprocess.DEVNULL):
    return subprocess.Popen([sys.executable, "-c", "from mrrtool.cli import main; main()", "detect-faults", *args],
                            stdin=stdin, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_caught_up(proc, path: Path, timeout=30.0):
    """Until the follower has read ``path`` to its current end (its file offset in /proc) or has exited."""
    if not Path(f"/proc/{proc.pid}/fdinfo").is_dir():
        time.sleep(3.0)
        return
    size, target = path.stat().st_size, str(path.resolve())
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        for fd in Path(f"/proc/{proc.pid}/fd").iterdir():
            try:
                if os.readlink(fd) == target:
                    pos = int(Path(f"/proc/{proc.pid}/fdinfo/{fd.name}").read_text().split()[1])
                    if pos >= size:
                        return
            except OSError:  # the descriptor closed meanwhile
                pass
        time.sleep(0.02)


def events(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines()]


def assert_fault_found(evs: list[dict]):
    alarms = [e for e in evs if e["event"] == "alarm"]
    assert alarms and alarms[0]["joint"] == "j2" and FAULT_T <= alarms[0]["t"] <= FAULT_T + 0.05
    assert any(e["event"] == "isolation" and e["fault_type"] == "free-swinging" for e in evs)


def append(path: Path, text: str):
    with open(path, "a") as f:
        f.write(text)


def test_fault_written_later_is_reported(rows, tmp_path):
    """The fault arrives a second after the follower has read the fault-free rows, its first row
    in two writes (a partial line); the follower ends 2 s after the last row."""
    head, before, after = rows
    log = tmp_path / "live.csv"
    log.write_text(head + "".join(before))
    proc = follower(str(log), "--follow", "--idle-timeout", "2", "--fail-on-fault", *DETECT)
    wait_caught_up(proc, log)
    time.sleep(0.8)
    assert proc.poll() is None, "the follower stopped at the end of the fault-free rows"
    first = after[0]
    append(log, first[:10])
    time.sleep(0.3)
    append(log, first[10:] + "".join(after[1:]))
    written = time.monotonic()
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert time.monotonic() - written >= 2.0
    assert_fault_found(events(out))
    assert "bad row" not in err  # the partial line was parsed once complete
    summary = err.strip().splitlines()[-1]
    assert summary.startswith(f"mrrtool: {log}: {len(before) + len(after)} rows")
    assert "alarms: j2 at 1.5" in summary


def test_sigterm_ends_with_the_summary(rows, tmp_path):
    head, before, after = rows
    log = tmp_path / "live.csv"
    log.write_text(head + "".join(before + after))
    proc = follower(str(log), "--follow", "--fail-on-fault", *DETECT)
    wait_caught_up(proc, log)
    first = ""
    while '"isolation"' not in first:  # the alarm and its isolation: analysed (the kernels compiled meanwhile)
        line = proc.stdout.readline()
        assert line, proc.communicate()
        first += line
    time.sleep(0.3)
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert_fault_found(events(first + out))
    assert "alarms: j2 at 1.5" in err.strip().splitlines()[-1]


BAD_ROWS = {"text cell": lambda cells: cells[:3] + ["abc"] + cells[4:],
            "wrong column count": lambda cells: cells[:-1],
            "non-finite": lambda cells: cells[:2] + ["inf"] + cells[3:],
            "beyond the physical bound": lambda cells: cells[:2] + ["1e308"] + cells[3:],
            "time does not increase": lambda cells: ["0.0"] + cells[1:]}


def with_bad_rows(rows, tmp_path):
    """The log with a burst of bad rows at 1 s, one of each kind; their first line number."""
    head, before, after = rows
    k = len(before) - 400
    template = before[k].rstrip("\n").split(",")
    bad = [",".join(make(template)) + "\n" for make in BAD_ROWS.values()]
    log = tmp_path / "bad.csv"
    log.write_text(head + "".join(before[:k] + bad + before[k:] + after))
    return log, head.count("\n") + k + 1


def test_bad_rows_are_skipped_and_counted(rows, tmp_path):
    log, line = with_bad_rows(rows, tmp_path)
    r = CliRunner().invoke(cli, ["detect-faults", str(log), "--follow", "--idle-timeout", "0.3", *DETECT])
    assert r.exit_code == 0, r.stderr
    assert_fault_found(events(r.stdout))
    warnings = [x for x in r.stderr.splitlines() if "warning" in x]
    assert len(warnings) == 1  # one warning a second: the burst's other rows are only counted
    assert f"{log}: line {line}: column j1/tau_cmd: expected a number, found 'abc'" in warnings[0]
    assert r.stderr.strip().splitlines()[-1].endswith("; 5 bad rows skipped")


def test_bad_row_stop_is_the_old_behaviour(rows, tmp_path):
    log, line = with_bad_rows(rows, tmp_path)
    r = CliRunner().invoke(cli, ["detect-faults", str(log), "--follow", "--on-bad-row", "stop", *DETECT])
    assert r.exit_code == 3
    assert r.stderr.strip() == f"mrrtool: error: {log}: line {line}: column j1/tau_cmd: expected a number, found 'abc'"
    assert not [e for e in events(r.stdout) if e["event"] == "alarm"]


@pytest.mark.parametrize("how", ["truncated", "replaced"])
def test_truncated_or_replaced_file_is_read_again(rows, tmp_path, how):
    """Like ``tail -F``: reported on stderr, then the new file is read from its start by a fresh
    detector (its time starts again at 0)."""
    head, before, after = rows
    log = tmp_path / "live.csv"
    log.write_text(head + "".join(before))
    proc = follower(str(log), "--follow", "--idle-timeout", "2", *DETECT)
    wait_caught_up(proc, log)
    if how == "truncated":
        log.write_text("")
    else:
        new = tmp_path / "new.csv"
        new.write_text(head + "".join(before + after))
        os.replace(new, log)
    notice = ""
    while f"was {how}" not in notice:
        notice = proc.stderr.readline()
        assert notice, "the follower ended without reporting the change"
    assert notice == f"mrrtool: warning: {log} was {how}; reading it again from its start with a fresh detector\n"
    if how == "truncated":
        log.write_text(head + "".join(before + after))
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert_fault_found(events(out))
    assert "bad row" not in err
    assert err.strip().splitlines()[-1].endswith("; read again from the start 1 time")


def test_pipe_ends_at_eof(rows):
    head, before, after = rows
    proc = follower("-", "--follow", *DETECT, stdin=subprocess.PIPE)
    out, err = proc.communicate(head + "".join(before + after), timeout=300)
    assert proc.returncode == 0, err
    assert_fault_found(events(out))


def test_idle_timeout_ends_a_silent_pipe(rows):
    head, before, _ = rows
    proc = follower("-", "--follow", "--idle-timeout", "0.5", stdin=subprocess.PIPE)
    assert proc.stdin is not None
    proc.stdin.write(head + "".join(before[:10]))
    proc.stdin.flush()  # and keep the pipe open
    try:
        out, err = proc.communicate(timeout=300)
    finally:
        proc.stdin.close()
    assert proc.returncode == 0 and out == ""
    assert err.strip().splitlines()[-1] == "mrrtool: -: 10 rows; alarms: none"


@pytest.mark.parametrize("value", ["inf", "nan", "0", "-1"])
def test_idle_timeout_must_be_finite_and_positive(value):
    r = CliRunner().invoke(cli, ["detect-faults", "-", "--follow", "--idle-timeout", value], input="")
    assert r.exit_code == 2 and "Invalid value for '--idle-timeout'" in r.stderr


def test_library_rejects_a_non_finite_idle_timeout():
    with pytest.raises(InvalidParameter) as exc:
        FollowMonitor("-", load_robot("mrr-2link"), idle_timeout=math.inf)
    assert exc.value.parameter == "idle_timeout"


def test_follow_options_need_follow(rows, tmp_path):
    r = CliRunner().invoke(cli, ["detect-faults", str(tmp_path / "x.csv"), "--idle-timeout", "1"])
    assert r.exit_code == 2 and "--follow" in r.stderr


def test_header_with_duplicate_columns_is_bad_input(tmp_path):
    log = tmp_path / "dup.csv"
    log.write_text("time,j1/dq,j1/tau_cmd,j1/tau_s,j1/dq\n0,0,0,0,0\n")
    r = CliRunner().invoke(cli, ["detect-faults", str(log), "--follow", "--idle-timeout", "0.1"])
    assert r.exit_code == 3
    assert r.stderr.strip() == f"mrrtool: error: {log}: line 1: column j1/dq appears twice in the header"
