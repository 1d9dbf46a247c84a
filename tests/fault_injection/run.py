"""Fault injection: damaged inputs and a hostile environment against the mrrtool command line.

Run from the checkout (``python tests/fault_injection/run.py [--quick] [--keep] [-v]``). Every
case builds its input in a temporary folder (from the bundled sample excerpts and a few logs
written here), runs one mrrtool command in a subprocess with a time limit and classifies what
happened:

- pass: the documented exit code and, on a refusal, one ``mrrtool:`` error line;
- exit-70: an internal error; traceback: a Python traceback on stderr;
- silent-wrong: exit 0 where a refusal was expected, or output values that differ from the truth;
- hang: the time limit ran out; changed-input: an input file's bytes changed;
- leftover: a part file (``.NAME.PID-XXXXXXXX.part``) left behind;
- wrong-exit / wrong-message: another exit code, or an error that is not one ``mrrtool:`` line.

The last line is the summary ``cases N, exit-70 A, tracebacks B, silent-wrong C, hangs D,
changed-inputs E, leftovers F``; the exit status is 0 when every case passed, else 1. Cases that
need root (a tiny or read-only tmpfs) or a missing tool are skipped and say so.
"""

from __future__ import annotations

import argparse
import bz2
import dataclasses
import gzip
import hashlib
import json
import os
import resource
import shutil
import signal
import sqlite3
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MRRTOOL = [sys.executable, "-m", "mrrtool"]
KINDS = ("exit-70", "traceback", "silent-wrong", "hang", "changed-input", "leftover", "wrong-exit", "wrong-message")


@dataclasses.dataclass
class Run:
    """What one command did."""

    code: int | None  # None: killed at the time limit
    stdout: bytes
    stderr: str
    seconds: float
    notes: list[str] = dataclasses.field(default_factory=list)  # what the harness saw besides


@dataclasses.dataclass
class Case:
    """One damaged input or hostile condition and the command run on it.

    ``args`` are mrrtool's arguments, run in the case's own folder; ``expect`` the exit codes that
    are right; ``message`` a text the error line must contain; ``check`` looks at the outcome
    beyond the exit code and returns a problem kind (``silent-wrong``...) with a reason, or None;
    ``run`` replaces the plain run (signals, concurrency); ``needs`` names a precondition that,
    when it fails, skips the case.
    """

    name: str
    category: str
    args: list[str] = dataclasses.field(default_factory=list)
    expect: tuple[int, ...] = (3,)
    message: str | None = None
    setup: Callable[[Path], None] | None = None
    check: Callable[[Path, Run], tuple[str, str] | None] | None = None
    run: Callable[[Path, float], Run] | None = None
    stdin: bytes | None = None
    stdout_to: str | None = None
    env: Callable[[Path], dict[str, str]] | None = None
    memory_limit: int | None = None
    quick: bool = False
    one_line: bool = True
    needs: Callable[[], str | None] | None = None


# -- running -----------------------------------------------------------------------------------


def mrrtool(folder: Path, args: list[str], timeout: float, *, stdin: bytes | None = None, stdout_to: str | None = None,
            env: dict[str, str] | None = None, memory_limit: int | None = None) -> Run:
    """Run ``mrrtool ARGS`` in ``folder``; a run past ``timeout`` is killed (code None)."""
    full_env = {**os.environ, **(env or {})}
    full_env.pop("MRRTOOL_DEBUG", None)

    def limit() -> None:
        if memory_limit:
            resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))

    out = open(stdout_to, "wb") if stdout_to else subprocess.PIPE  # closed below
    start = time.monotonic()
    try:
        proc = subprocess.Popen([*MRRTOOL, *args], cwd=folder, stdin=subprocess.PIPE if stdin is not None else
                                subprocess.DEVNULL, stdout=out, stderr=subprocess.PIPE, env=full_env,
                                preexec_fn=limit, start_new_session=True)
        try:
            stdout, stderr = proc.communicate(stdin, timeout=timeout)
            code: int | None = proc.returncode
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
            code = None
    finally:
        if stdout_to:
            out.close()  # type: ignore[union-attr]
    return Run(code, stdout or b"", stderr.decode("utf-8", "replace"), time.monotonic() - start)


def classify(case: Case, folder: Path, run: Run) -> list[tuple[str, str]]:
    """The problems of one run (empty: it passed)."""
    if run.code is None:
        return [("hang", f"no exit within {run.seconds:.0f} s")]
    problems = []
    if "Traceback (most recent call last)" in run.stderr:
        problems.append(("traceback", "a traceback on stderr"))
    if run.code == 70:
        problems.append(("exit-70", last_line(run.stderr)))
    elif run.code == 0 and 0 not in case.expect:
        problems.append(("silent-wrong", f"exit 0, expected {'/'.join(map(str, case.expect))}"))
    elif run.code not in case.expect:
        problems.append(("wrong-exit", f"exit {run.code}, expected {'/'.join(map(str, case.expect))}: "
                                       f"{last_line(run.stderr)}"))
    elif run.code not in (0, 1, 130, 143, 129) and case.one_line:
        errors = [ln for ln in run.stderr.splitlines() if ln.startswith("mrrtool: error:")]
        stray = [ln for ln in run.stderr.splitlines() if ln.strip() and not ln.startswith("mrrtool")]
        if len(errors) != 1 or stray:
            problems.append(("wrong-message", f"expected one 'mrrtool: error:' line: {run.stderr.strip()[:300]!r}"))
        elif case.message and case.message.lower() not in errors[0].lower():
            problems.append(("wrong-message", f"{errors[0]!r} does not mention {case.message!r}"))
    if case.check is not None and not problems:
        found = case.check(folder, run)
        if found:
            problems.append(found)
    return problems


def last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1][:300] if lines else "(no message)"


def digest_tree(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


def part_files(folder: Path) -> list[str]:
    found = []
    for dirpath, dirnames, filenames in os.walk(folder):
        found += [os.path.join(dirpath, n) for n in [*dirnames, *filenames] if ".part" in n]
    return found


# -- inputs ------------------------------------------------------------------------------------


def excerpt(kind: str) -> Path:
    return ROOT / "mrrtool" / "samples" / "formats" / f"fault-free-excerpt.{kind}"


def copy_excerpt(folder: Path, kind: str, name: str | None = None) -> Path:
    target = folder / (name or f"log.{kind}")
    shutil.copyfile(excerpt(kind), target)
    if kind == "csv":
        shutil.copyfile(excerpt("csv.json"), target.with_name(target.name + ".json"))
    return target


def truncated(kind: str, fraction: float = 0.6) -> Callable[[Path], None]:
    def make(folder: Path) -> None:
        data = excerpt(kind).read_bytes()
        (folder / f"log.{kind}").write_bytes(data[: int(len(data) * fraction)])
    return make


def flipped(kind: str, at: float = 0.5) -> Callable[[Path], None]:
    def make(folder: Path) -> None:
        data = bytearray(excerpt(kind).read_bytes())
        data[int(len(data) * at)] ^= 0xFF
        (folder / f"log.{kind}").write_bytes(bytes(data))
    return make


def csv_text(folder: Path, text: str | bytes, name: str = "log.csv") -> Path:
    path = folder / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def plain_csv(rows: int = 200, step: float = 0.01, back_at: int | None = None) -> str:
    """A canonical one-joint CSV; ``back_at``: the clock steps back one hour at that row."""
    lines = ["time,j1/q,j1/dq,j1/tau_cmd"]
    for k in range(rows):
        t = k * step - (3600.0 if back_at is not None and k >= back_at else 0.0)
        lines.append(f"{t:.3f},{0.001 * k:.6f},0.1,{0.01 * (k % 7):.4f}")
    return "\n".join(lines) + "\n"


JOINT_STATE = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def joint_state_mcap(path: Path, times_ns: list[int], joints_at: Callable[[int], list[str]],
                     value: Callable[[str, int], float]) -> None:
    """A ROS2 MCAP of /joint_states, one chunk: message k names ``joints_at(k)`` with ``value``."""
    from mcap_ros2.writer import Writer

    with open(path, "wb") as fh:
        writer = Writer(fh, chunk_size=1 << 26)
        schema = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        for k, t in enumerate(times_ns):
            names = joints_at(k)
            msg = {"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": ""}, "name": names,
                   "position": [value(n, k) for n in names], "velocity": [0.5] * len(names),
                   "effort": [0.25] * len(names)}
            writer.write_message("/joint_states", schema, msg, log_time=t, publish_time=t)
        writer.finish()


def late_joint(folder: Path) -> None:
    """j2 appears at message 500 of 1000, inside the one chunk."""
    joint_state_mcap(folder / "log.mcap", [k * 10**7 for k in range(1000)],
                     lambda k: ["j1", "j2"] if k >= 500 else ["j1"], late_value)


def late_value(name: str, k: int) -> float:
    return (1.0 + k / 1000.0) if name == "j1" else (-2.0 - k / 1000.0)


def check_late_joint(folder: Path, run: Run) -> tuple[str, str] | None:
    """Every j1/q is the value written; j2/q is empty (NaN) before message 500, then the value."""
    import csv

    if run.code == 3:  # refused for j2's missing first half: right, if that is what it says
        said = last_line(run.stderr)
        return None if "j2" in said and "non-finite" in said else ("silent-wrong", f"refused for another reason: {said}")
    out = folder / "out.csv"
    if not out.exists():
        return ("silent-wrong", "no out.csv written")
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if len(rows) != 1000:
        return ("silent-wrong", f"{len(rows)} rows, 1000 written")
    for k, row in enumerate(rows):
        j1 = float(row["j1/q"])
        j2 = row.get("j2/q", "")
        if abs(j1 - late_value("j1", k)) > 1e-9:
            return ("silent-wrong", f"row {k}: j1/q {j1}, written {late_value('j1', k)}")
        want_nan = k < 500
        got_nan = j2.strip().lower() in ("", "nan")
        if want_nan != got_nan or (not got_nan and abs(float(j2) - late_value("j2", k)) > 1e-9):
            return ("silent-wrong", f"row {k}: j2/q {j2!r}, written {'nothing' if want_nan else late_value('j2', k)}")
    return None


def clock_back_mcap(folder: Path) -> None:
    """Log times (and stamps) step back one hour at message 100 of 200."""
    times = [k * 10**7 + (3600 * 10**9 if k < 100 else 0) + 10**12 for k in range(200)]
    joint_state_mcap(folder / "log.mcap", times, lambda k: ["j1", "j2"], lambda n, k: 0.001 * k)


def mcap_records(data: bytes) -> list[tuple[int, bytes]]:
    """(opcode, content) of every record of an MCAP file."""
    pos, out = 8, []
    while pos + 9 <= len(data) - 8:
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        out.append((op, data[pos + 9: pos + 9 + length]))
        pos += 9 + length
    return out


def record(op: int, content: bytes) -> bytes:
    return bytes([op]) + struct.pack("<Q", len(content)) + content


def bomb_mcap(inflate_to: int) -> Callable[[Path], None]:
    """The excerpt's first chunk re-compressed (zstd) with ``inflate_to`` zero bytes after its
    records, its declared uncompressed size unchanged; no summary (readers scan)."""
    def make(folder: Path) -> None:
        import zstandard

        src = excerpt("mcap").read_bytes()
        out = bytearray(src[:8])
        done = False
        for op, content in mcap_records(src):
            if op == 0x06 and not done:  # Chunk
                start, end, size, _crc = struct.unpack_from("<QQQI", content)
                name_len = struct.unpack_from("<I", content, 28)[0]
                compression = content[32:32 + name_len].decode()
                rec_len = struct.unpack_from("<Q", content, 32 + name_len)[0]
                body = content[40 + name_len: 40 + name_len + rec_len]
                plain = zstandard.ZstdDecompressor().decompress(body, max_output_size=size) if compression == "zstd" \
                    else body
                packer = zstandard.ZstdCompressor(level=3).compressobj()
                packed = [packer.compress(plain)]
                zeros = bytes(1 << 20)
                for _ in range(inflate_to >> 20):
                    packed.append(packer.compress(zeros))
                packed.append(packer.flush())
                blob = b"".join(packed)
                head = struct.pack("<QQQI", start, end, size, 0) + struct.pack("<I", 4) + b"zstd"
                out += record(0x06, head + struct.pack("<Q", len(blob)) + blob)
                done = True
            elif op in (0x01, 0x03, 0x04):  # Header, Schema, Channel
                out += record(op, content)
        out += record(0x0F, struct.pack("<I", 0))  # DataEnd
        out += record(0x02, struct.pack("<QQI", 0, 0, 0))  # Footer: no summary
        out += src[:8]
        (folder / "log.mcap").write_bytes(bytes(out))
    return make


def bz2_bag_bomb(folder: Path) -> None:
    """A ROS1 bag whose one bz2 chunk declares 4096 bytes and inflates to 1 GiB of zeros."""
    packer = bz2.BZ2Compressor(9)
    zeros = bytes(1 << 20)
    blob = b"".join([*(packer.compress(zeros) for _ in range(1024)), packer.flush()])

    def header(fields: dict[str, bytes]) -> bytes:
        body = b"".join(struct.pack("<I", len(k) + 1 + len(v)) + k.encode() + b"=" + v for k, v in fields.items())
        return struct.pack("<I", len(body)) + body

    chunk = header({"op": b"\x05", "compression": b"bz2", "size": struct.pack("<I", 4096)}) + \
        struct.pack("<I", len(blob)) + blob
    first = 13 + 4096 + 8
    bag_header = header({"op": b"\x03", "index_pos": struct.pack("<Q", first + len(chunk)),
                         "conn_count": struct.pack("<I", 0), "chunk_count": struct.pack("<I", 1)})
    padding = 4096 - len(bag_header) - 4
    data = b"#ROSBAG V2.0\n" + bag_header + struct.pack("<I", padding) + b" " * padding + chunk
    (folder / "log.bag").write_bytes(data)


def db3_orphans(folder: Path) -> None:
    """Ten messages whose topic_id names no topic."""
    target = folder / "log.db3"
    shutil.copyfile(excerpt("db3"), target)
    with sqlite3.connect(target) as db:
        db.execute("UPDATE messages SET topic_id = 999 WHERE id IN (SELECT id FROM messages ORDER BY id LIMIT 10)")


def check_orphans_named(folder: Path, run: Run) -> tuple[str, str] | None:
    if run.code == 0 and "topic_id" not in run.stderr and "999" not in run.stderr:
        return ("silent-wrong", "10 messages of an unknown topic_id dropped without a word")
    return None


def gz_csv(folder: Path, cut: float | None = None) -> Path:
    data = gzip.compress(excerpt("csv").read_bytes())
    path = folder / "log.csv.gz"
    path.write_bytes(data[: int(len(data) * cut)] if cut else data)
    return path


# -- robot files and URDFs ---------------------------------------------------------------------


def urdf(joints: list[tuple[str, str, str]], extra: str = "", prolog: str = "") -> str:
    links = sorted({x for _, p, c in joints for x in (p, c)})
    body = "".join(f'<link name="{n}"/>' for n in links)
    body += "".join(f'<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
                    '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
                    for n, p, c in joints)
    return f'<?xml version="1.0"?>{prolog}<robot name="r">{body}{extra}</robot>\n'


def write(name: str, text: str | bytes) -> Callable[[Path], None]:
    def make(folder: Path) -> None:
        (folder / name).write_bytes(text.encode() if isinstance(text, str) else text)
    return make


def latin1_robot(folder: Path) -> None:
    shown = subprocess.run([*MRRTOOL, "robot", "show", "mrr-2link"], capture_output=True, check=True).stdout
    (folder / "robot.toml").write_bytes(shown.replace(b"description = \"", b"description = \"caf\xe9 ", 1))


# -- environment ------------------------------------------------------------------------------


def is_root() -> str | None:
    return None if os.geteuid() == 0 and shutil.which("mount") else "needs root (mount a tmpfs)"


def mount_tmpfs(folder: Path, options: str) -> None:
    folder.mkdir(exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], check=True, capture_output=True)


def unmount(folder: Path) -> None:
    subprocess.run(["umount", "--lazy", str(folder)], capture_output=True)


def on_tmpfs(options: str, args: list[str], fill: int = 0, **kw) -> Callable[[Path, float], Run]:
    """Run with ``tiny/`` a tmpfs (``fill`` bytes already used)."""
    def go(folder: Path, timeout: float) -> Run:
        tiny = folder / "tiny"
        mount_tmpfs(tiny, options)
        try:
            if fill:
                (tiny / "fill").write_bytes(bytes(fill))
            run = mrrtool(folder, args, timeout, **{k: v.format(tiny=tiny) if isinstance(v, str) else v
                                                    for k, v in kw.items()})
            leftovers = part_files(tiny)
            if leftovers:
                run.notes.append(f"leftover {leftovers}")
            if list(tiny.glob("report*")):
                run.notes.append(f"left {[p.name for p in tiny.iterdir()]}")
            return run
        finally:
            unmount(tiny)
    return go


def check_no_empty_report(folder: Path, run: Run) -> tuple[str, str] | None:
    left = [n for n in run.notes if n.startswith("left ")]
    return ("leftover", f"the report folder is left after the failure: {left[0]}") if left else None


def check_parts(folder: Path, run: Run) -> tuple[str, str] | None:
    left = [n for n in run.notes if n.startswith("leftover ")]
    return ("leftover", left[0]) if left else None


def symlink_loop(folder: Path) -> None:
    os.symlink("loop-b.csv", folder / "loop-a.csv")
    os.symlink("loop-a.csv", folder / "loop-b.csv")
    copy_excerpt(folder, "mcap")


def fifo_with(source: Path | None, name: str = "pipe.csv") -> Callable[[Path], None]:
    """A FIFO at ``name``; with ``source`` a thread writes it once a reader opens it."""
    def make(folder: Path) -> None:
        fifo = folder / name
        os.mkfifo(fifo)
        if source is not None:
            def feed() -> None:
                try:
                    with open(fifo, "wb") as fh:  # blocks until the reader opens it
                        fh.write(source.read_bytes())
                except OSError:
                    pass
            threading.Thread(target=feed, daemon=True).start()
    return make


def stalled_fifo(folder: Path) -> None:
    """``pipe.mcap``: a FIFO whose writer sends half the excerpt, then stalls for a minute."""
    fifo = folder / "pipe.mcap"
    os.mkfifo(fifo)
    data = excerpt("mcap").read_bytes()

    def feed() -> None:
        try:
            with open(fifo, "wb") as fh:
                fh.write(data[: len(data) // 2])
                fh.flush()
                time.sleep(60)
        except OSError:
            pass
    threading.Thread(target=feed, daemon=True).start()


def check_same_as_file(args_for_file: list[str]) -> Callable[[Path, Run], tuple[str, str] | None]:
    """The run's stdout equals that of the same command on the regular file."""
    def check(folder: Path, run: Run) -> tuple[str, str] | None:
        ref = mrrtool(folder, args_for_file, 120)
        if ref.stdout != run.stdout:
            return ("silent-wrong", f"{len(run.stdout)} bytes on stdout, the file gives {len(ref.stdout)}")
        return None
    return check


def fifo_in_batch(folder: Path, timeout: float) -> Run:
    os.mkfifo(folder / "stuck.mcap")
    copy_excerpt(folder, "mcap")
    run = mrrtool(folder, ["batch", "inspect", "log.mcap", "stuck.mcap", "--timeout", "3", "-j", "1"], timeout)
    lines = [json.loads(ln) for ln in run.stdout.decode().splitlines() if ln.strip()]
    codes = [ln.get("exit_code") for ln in lines]
    if run.code is not None and codes != [0, 74]:
        run.stderr += f"\n(records' exit codes {codes}, expected [0, 74])"
        run.code = -1
    return run


def _as_a_terminals_job() -> None:
    """In the child before it runs: SIGINT as a terminal's foreground job has it, caught by Python.
    A script's background job (``cmd &`` without job control, nohup) starts with SIGINT ignored,
    which a child keeps; Ctrl-C would then never reach the command under test."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def signalled(args: list[str], signum: int, after: float, prepare: Callable[[Path], None] | None = None,
              limit_s: float = 10.0) -> Callable[[Path, float], Run]:
    """Send ``signum`` ``after`` s into the run; the run must end within ``limit_s`` s of it."""
    def go(folder: Path, timeout: float) -> Run:
        if prepare:
            prepare(folder)
        proc = subprocess.Popen([*MRRTOOL, *args], cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True, preexec_fn=_as_a_terminals_job)
        time.sleep(after)
        sent = time.monotonic()
        proc.send_signal(signum)
        try:
            stdout, stderr = proc.communicate(timeout=limit_s)
            code: int | None = proc.returncode
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
            code = None
        return Run(code, stdout, stderr.decode("utf-8", "replace"), time.monotonic() - sent)
    return go


def concurrent_writers(rounds: int) -> Callable[[Path, float], Run]:
    """Two converts write one out.csv at once; the CSV and its sidecar must come from one run
    (or the sidecar's mismatch be said when the CSV is read)."""
    def go(folder: Path, timeout: float) -> Run:
        ramp = ROOT / "mrrtool" / "samples" / "fault-ramp.csv.gz"
        copy_excerpt(folder, "mcap")
        shutil.copyfile(ramp, folder / "ramp.csv.gz")
        shutil.copyfile(ramp.with_name(ramp.name + ".json"), folder / "ramp.csv.gz.json")
        notes = []
        for k in range(rounds):
            procs = [subprocess.Popen([*MRRTOOL, "convert", src, "out.csv"], cwd=folder, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE) for src in ("log.mcap", "ramp.csv.gz")]
            for proc in procs:
                try:
                    proc.communicate(timeout=timeout)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    return Run(None, b"", "a writer did not finish", timeout)
            rows = (folder / "out.csv").read_text().count("\n") - 1
            side = json.loads((folder / "out.csv.json").read_text())
            csv_is_ramp = rows > 1000
            side_is_ramp = '"fault_type": "ramp"' in json.dumps(side)
            if csv_is_ramp != side_is_ramp:
                read = mrrtool(folder, ["inspect", "out.csv"], timeout)
                if "warning" not in read.stderr.lower():
                    notes.append(f"round {k}: CSV of {'ramp' if csv_is_ramp else 'excerpt'}, sidecar of the other, "
                                 "read without a warning")
        return Run(0, b"", "", 0.0, notes=notes)
    return go


def check_concurrent(folder: Path, run: Run) -> tuple[str, str] | None:
    return ("silent-wrong", f"{run.notes[0]} ({len(run.notes)} rounds)") if run.notes else None


def follow_truncation(folder: Path, timeout: float) -> Run:
    """A followed CSV is rewritten with a longer run between two polls: the new run is read from
    its start (its sample count in the summary), not from the old offset."""
    log = folder / "live.csv"
    head = "time,j1/q,j1/dq,j1/tau_cmd,j1/tau_s\n"
    log.write_text(head + "".join(f"{k * 0.01:.2f},0,0.1,0.01,0.01\n" for k in range(300)))
    proc = subprocess.Popen([*MRRTOOL, "detect-faults", "live.csv", "--follow", "--idle-timeout", "6", "--robot",
                             "mrr-2link"], cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    time.sleep(4.0)
    new = head + "".join(f"{k * 0.01:.2f},0.5,0.1,0.01,0.01\n" for k in range(900))  # another run: other bytes
    with open(log, "r+") as fh:  # truncate and regrow past the old offset at once
        fh.truncate(0)
        fh.write(new)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
        code: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        code = None
    return Run(code, stdout, stderr.decode("utf-8", "replace"), 0.0)


def check_follow(folder: Path, run: Run) -> tuple[str, str] | None:
    text = run.stderr.lower()
    if not any(word in text for word in ("new recording", "truncat", "replaced", "from its start", "restart")):
        return ("silent-wrong", f"the rewritten file was not noticed: {last_line(run.stderr)}")
    return None


def check_clean_stderr(folder: Path, run: Run) -> tuple[str, str] | None:
    stray = [ln for ln in run.stderr.splitlines() if ln.strip() and not ln.startswith("mrrtool")]
    return ("wrong-message", f"lines without the mrrtool: prefix: {stray[:2]}") if stray else None


def check_no_dash_files(folder: Path, run: Run) -> tuple[str, str] | None:
    made = [p.name for p in folder.iterdir() if p.name in ("-", "-.json")]
    return ("silent-wrong", f"wrote files named {made}") if made else None


def truncated_jsonl(folder: Path) -> None:
    copy_excerpt(folder, "mcap")
    done = subprocess.run([*MRRTOOL, "batch", "inspect", "log.mcap", "log.mcap", "-j", "1"], cwd=folder,
                          capture_output=True, check=False)
    lines = done.stdout.decode().splitlines()
    (folder / "n.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2] + "\n")


def check_jsonl_warning(folder: Path, run: Run) -> tuple[str, str] | None:
    if "line 2" not in run.stderr:
        return ("wrong-message", f"no warning naming line 2: {last_line(run.stderr)}")
    return None


def check_long_name(name: str) -> Callable[[Path, Run], tuple[str, str] | None]:
    def check(folder: Path, run: Run) -> tuple[str, str] | None:
        if not (folder / name).is_file():
            return ("silent-wrong", "exit 0 but the output is not there")
        return None
    return check


# -- the cases ---------------------------------------------------------------------------------


def cases() -> list[Case]:
    c = []
    # damaged containers
    for kind in ("mcap", "bag", "db3"):
        c.append(Case(f"truncated {kind}", "containers", ["convert", f"log.{kind}", "out.csv"], (3,),
                      setup=truncated(kind), quick=kind == "mcap"))
        c.append(Case(f"flipped byte {kind}", "containers", ["convert", f"log.{kind}", "out.csv"], (0, 3),
                      setup=flipped(kind), quick=kind == "mcap"))
    c.append(Case("truncated csv.gz", "containers", ["inspect", "log.csv.gz"], (3,),
                  setup=lambda f: gz_csv(f, 0.5) and None, quick=True))
    c.append(Case("joint appears inside a chunk", "containers", ["convert", "log.mcap", "out.csv"], (0, 3),
                  setup=late_joint, check=check_late_joint, quick=True))
    c.append(Case("clock steps back 1 h (mcap)", "containers", ["convert", "log.mcap", "out.csv"], (3,),
                  setup=clock_back_mcap, quick=True))
    c.append(Case("db3 rows of no topic", "containers", ["convert", "log.db3", "out.csv"], (0, 3),
                  setup=db3_orphans, check=check_orphans_named))
    c.append(Case("zstd chunk control (no bomb)", "containers", ["inspect", "log.mcap"], (0,), setup=bomb_mcap(0)))
    c.append(Case("zstd chunk inflating past its size", "containers", ["inspect", "log.mcap"], (3,),
                  setup=bomb_mcap(1 << 30), memory_limit=3 << 30))
    c.append(Case("bz2 bag bomb", "containers", ["inspect", "log.bag"], (3,), setup=bz2_bag_bomb,
                  memory_limit=3 << 30))
    # odd CSV
    c.append(Case("bare CR in the header", "csv", ["inspect", "log.csv"], (3,),
                  setup=lambda f: csv_text(f, "time,j1/q\r,j1/dq\n0,0,0\n0.01,0,0\n") and None, quick=True))
    c.append(Case("UTF-8 BOM", "csv", ["inspect", "log.csv"], (0,),
                  setup=lambda f: csv_text(f, "\ufeff" + plain_csv()) and None, quick=True))
    c.append(Case("Latin-1 byte in a row", "csv", ["inspect", "log.csv"], (3,), message="line",
                  setup=lambda f: csv_text(f, plain_csv().encode().replace(b"0.1,", b"0.1\xe9,", 1)[:]) and None,
                  quick=True))
    c.append(Case("NaN and inf values", "csv", ["inspect", "log.csv"], (0, 3),
                  setup=lambda f: csv_text(f, plain_csv().replace("0.1,", "nan,", 3).replace(",0.0000", ",inf", 2))
                  and None))
    c.append(Case("duplicate columns", "csv", ["inspect", "log.csv"], (3,),
                  setup=lambda f: csv_text(f, "time,j1/q,j1/q\n0,0,0\n0.01,0,0\n") and None, quick=True))
    c.append(Case("clock steps back 1 h (csv)", "csv", ["convert", "log.csv", "out.mcap"], (3,),
                  setup=lambda f: csv_text(f, plain_csv(back_at=100)) and None))
    c.append(Case("random bytes on stdin", "csv", ["inspect", "-"], (3,), stdin=bytes(range(256)) * 16 + b"\r\x00",
                  quick=True))
    c.append(Case("sidecar naming an unknown robot", "csv", ["detect-faults", "log.csv"], (3,),
                  setup=lambda f: (copy_excerpt(f, "csv"), write("log.csv.json", (f / "log.csv.json").read_text()
                                   .replace("{", '{"robot": "no-such-robot", ', 1))(f)) and None))
    # robot files and URDFs
    c.append(Case("non-UTF-8 robot TOML", "robot", ["robot", "show", "robot.toml"], (3,), setup=latin1_robot,
                  quick=True))
    c.append(Case("URDF joint cycle", "robot", ["robot", "from-urdf", "r.urdf"], (3,),
                  setup=write("r.urdf", urdf([("a", "l0", "l1"), ("b", "l1", "l2"), ("c", "l2", "l1")])), quick=True))
    c.append(Case("URDF self-loop", "robot", ["robot", "from-urdf", "r.urdf"], (3,),
                  setup=write("r.urdf", urdf([("a", "l0", "l1"), ("b", "l1", "l1")]))))
    c.append(Case("URDF link with two parents", "robot", ["robot", "from-urdf", "r.urdf"], (3,),
                  setup=write("r.urdf", urdf([("a", "l0", "l2"), ("b", "l1", "l2")]))))
    c.append(Case("URDF external entity", "robot", ["robot", "from-urdf", "r.urdf"], (3,), message="entit",
                  setup=write("r.urdf", urdf([("a", "l0", "l1")], extra="&ext;",
                                             prolog='<!DOCTYPE robot [<!ENTITY ext SYSTEM "file:///etc/passwd">]>'))))
    # full disk, read-only, stdout
    c.append(Case("stdout is /dev/full", "environment", ["inspect", "log.mcap", "--json"], (74,),
                  message="standard output", setup=lambda f: copy_excerpt(f, "mcap") and None, stdout_to="/dev/full",
                  quick=True))
    c.append(Case("output is /dev/full", "environment", ["convert", "log.mcap", "/dev/full", "--format", "csv"],
                  (74,), setup=lambda f: copy_excerpt(f, "mcap") and None, quick=True))
    c.append(Case("stdout on a disk that fills up", "environment", [], (74,), message="standard output",
                  setup=lambda f: copy_excerpt(f, "mcap") and None, needs=is_root,
                  run=on_tmpfs("size=64k", ["convert", "log.mcap", "-"], fill=49152, stdout_to="{tiny}/out.csv"),
                  check=check_parts))
    for ext in ("csv", "mcap", "bag", "db3"):
        c.append(Case(f"full disk writing .{ext}", "environment", [], (74,), message="full" if ext == "db3" else "space",
                      setup=lambda f: copy_excerpt(f, "mcap") and None, needs=is_root,
                      run=on_tmpfs("size=64k", ["convert", "log.mcap", f"tiny/out.{ext}"], fill=49152),
                      check=check_parts,
                      quick=ext == "mcap"))
    c.append(Case("read-only folder", "environment", [], (74,), setup=lambda f: copy_excerpt(f, "mcap") and None,
                  needs=is_root, run=on_tmpfs("size=64k,ro", ["convert", "log.mcap", "tiny/out.csv"]), quick=True))
    c.append(Case("report on a full disk", "environment", [], (74,),
                  setup=lambda f: copy_excerpt(f, "mcap") and None, needs=is_root,
                  run=on_tmpfs("size=64k", ["report", "--faults", "log.mcap", "-o", "tiny/report"], fill=16384),
                  check=check_no_empty_report))
    c.append(Case("symlink loop as input", "environment", ["inspect", "loop-a.csv"], (74,), message="loop",
                  setup=symlink_loop, quick=True))
    c.append(Case("symlink loop as output", "environment", ["convert", "log.mcap", "loop-a.csv"], (74,), message="loop",
                  setup=symlink_loop, quick=True))
    long = "x" * 249 + ".mcap"  # 254 bytes: a valid name
    c.append(Case("254-byte output name", "environment", ["convert", "log.mcap", long], (0,),
                  setup=lambda f: copy_excerpt(f, "mcap") and None, check=check_long_name(long), quick=True))
    c.append(Case("256-byte output name", "environment", ["convert", "log.mcap", "y" * 251 + ".mcap"], (2,),
                  setup=lambda f: copy_excerpt(f, "mcap") and None, quick=True))
    c.append(Case("memory cap (ulimit -v 1 GiB)", "environment",
                  ["simulate", "fault-experiment", "--duration", "80000", "-o", "big.csv"], (74,), message="memory",
                  memory_limit=1 << 30))
    # FIFOs and batch
    c.append(Case("FIFO as input", "fifo", ["convert", "pipe.mcap", "-"], (0,),
                  setup=lambda f: (copy_excerpt(f, "mcap"), fifo_with(f / "log.mcap", "pipe.mcap")(f)) and None,
                  check=check_same_as_file(["convert", "log.mcap", "-"]), quick=True))
    c.append(Case("FIFO without a writer in a batch (--timeout 3)", "fifo", [], (74,), run=fifo_in_batch, quick=True,
                  one_line=False))
    # signals and races
    for signum, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        c.append(Case(f"{signal.Signals(signum).name} while reading a stalled FIFO", "signals", [], (code,),
                      run=signalled(["convert", "pipe.mcap", "big.mcap"], signum, 3.0, prepare=stalled_fifo),
                      check=check_no_output("big.mcap"), quick=True))
    c.append(Case("SIGTERM mid-simulation", "signals", [], (143,),
                  run=signalled(["simulate", "fault-experiment", "--duration", "600", "-o", "big.mcap"], signal.SIGTERM,
                                3.0, limit_s=30.0), check=check_no_output("big.mcap")))
    c.append(Case("SIGTERM to a batch acts within 5 s", "signals", [], (143,),
                  run=signalled(["batch", "detect-faults", *["log.mcap"] * 200, "-j", "2"], signal.SIGTERM, 4.0,
                                prepare=lambda f: copy_excerpt(f, "mcap") and None, limit_s=5.0)))
    c.append(Case("two writers of one CSV", "races", [], (0,), run=concurrent_writers(12), check=check_concurrent))
    c.append(Case("--follow: truncated and regrown between polls", "follow", [], (0,), run=follow_truncation,
                  check=check_follow))
    # minor
    c.append(Case("unwritable HOME with --plot", "minor", ["detect-faults", "log.mcap", "--plot", "fig.png"], (0,),
                  check=check_clean_stderr, setup=lambda f: (copy_excerpt(f, "mcap"), (f / "home").write_text(""))
                  and None, env=lambda f: {"HOME": str(f / "home"), "MPLCONFIGDIR": "", "XDG_CONFIG_HOME": "",
                                           "XDG_CACHE_HOME": ""}))
    c.append(Case("--residuals -", "minor", ["detect-faults", "log.mcap", "--residuals", "-"], (2,),
                  setup=lambda f: copy_excerpt(f, "mcap") and None, check=check_no_dash_files, quick=True))
    c.append(Case("report --result with a truncated JSONL line", "minor",
                  ["report", "--result", "n.jsonl", "-o", "rep"], (0,), setup=truncated_jsonl,
                  check=check_jsonl_warning))
    return c


def check_no_output(name: str) -> Callable[[Path, Run], tuple[str, str] | None]:
    def check(folder: Path, run: Run) -> tuple[str, str] | None:
        return ("leftover", f"{name} exists after the signal") if (folder / name).exists() else None
    return check


# -- main --------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="only the fast subset")
    parser.add_argument("--timeout", type=float, default=90.0, help="seconds per case before it counts as a hang")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder")
    parser.add_argument("-k", dest="only", default=None, help="only cases whose name contains this text")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every case, not only failures")
    opts = parser.parse_args(argv)
    chosen = [c for c in cases() if (c.quick or not opts.quick) and (opts.only is None or opts.only in c.name)]
    base = Path(tempfile.mkdtemp(prefix="mrrtool-faults-"))
    counts = dict.fromkeys(KINDS, 0)
    tried = skipped = 0
    try:
        for n, case in enumerate(chosen):
            reason = case.needs() if case.needs else None
            if reason:
                skipped += 1
                print(f"skip  {case.category}: {case.name} ({reason})")
                continue
            folder = base / f"{n:02d}"
            folder.mkdir()
            try:
                if case.setup:
                    case.setup(folder)
            except Exception as err:  # the harness failed to build the input: say so, do not count
                skipped += 1
                print(f"skip  {case.category}: {case.name} (cannot build the input: {type(err).__name__}: {err})")
                continue
            before = digest_tree(folder)
            run = case.run(folder, opts.timeout) if case.run else mrrtool(
                folder, case.args, opts.timeout, stdin=case.stdin, stdout_to=case.stdout_to,
                env=case.env(folder) if case.env else None,
                memory_limit=case.memory_limit)
            tried += 1
            problems = classify(case, folder, run)
            after = digest_tree(folder)
            changed = [p for p, h in before.items() if after.get(p) not in (h, None) and not p.startswith("out")]
            if changed:
                problems.append(("changed-input", f"{changed}"))
            leftovers = part_files(folder)
            if leftovers:
                problems.append(("leftover", f"{[os.path.relpath(p, folder) for p in leftovers]}"))
            for kind, _ in problems:
                counts[kind] += 1
            if problems or opts.verbose:
                state = "FAIL" if problems else "ok"
                detail = "; ".join(f"{k}: {why}" for k, why in problems) or f"exit {run.code}"
                print(f"{state:5s} {case.category}: {case.name}: {detail}")
            sys.stdout.flush()
    finally:
        if opts.keep:
            print(f"inputs and outputs kept in {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    other = counts["wrong-exit"] + counts["wrong-message"]
    if skipped or other:
        print(f"skipped {skipped}, other failures (wrong exit code or message) {other}")
    print(f"cases {tried}, exit-70 {counts['exit-70']}, tracebacks {counts['traceback']}, silent-wrong "
          f"{counts['silent-wrong']}, hangs {counts['hang']}, changed-inputs {counts['changed-input']}, "
          f"leftovers {counts['leftover']}")
    return 0 if not any(counts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
