"""SIGTERM and SIGHUP during a write leave no part file behind and the target intact (exit
128 + signal number); part files of a killed run are removed by the next write there, those of a
running process never."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.output import atomic_path

# the real CLI in a subprocess, its CSV writer held open after writing (a slow disk)
SLOW_WRITE = """
import time
import mrrtool.io.csvlog as csvlog
from mrrtool.cli import main
write_csv = csvlog.write_csv

def slow_write_csv(*args, **kwargs):
    write_csv(*args, **kwargs)
    time.sleep(60)

csvlog.write_csv = slow_write_csv
main()
"""
SIMULATE = ["simulate", "fault-experiment", "--duration", "2"]


def start(args: list[str], cwd: Path, slow: bool = True) -> subprocess.Popen:
    code = SLOW_WRITE if slow else "from mrrtool.cli import main; main()"
    return subprocess.Popen([sys.executable, "-c", code, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def stderr_of(err: str) -> str:
    """stderr without the one-line note of a first-run kernel compile (mrrtool.jit), which a
    child prints when the kernel cache is cold."""
    return "".join(line for line in err.splitlines(keepends=True) if "compiling the numerical kernels" not in line)


def wait_for_part(proc: subprocess.Popen, folder: Path, name: str) -> list[Path]:
    """The part files/folders of ``name`` once the writer has made one (fails if the run ends first)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        parts = [p for p in folder.iterdir() if p.name.lstrip(".").startswith(f"{name}.")]
        if parts:
            return parts
        assert proc.poll() is None, f"the run ended before writing: {proc.communicate()}"
        time.sleep(0.02)
    raise AssertionError("no part file appeared")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_during_a_write_removes_the_part_file_and_keeps_the_target(tmp_path, signum):
    target = tmp_path / "run.csv"
    target.write_bytes(b"previous result\n")
    proc = start([*SIMULATE, "-o", target.name], tmp_path)
    wait_for_part(proc, tmp_path, target.name)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum
    assert stderr_of(err) == f"mrrtool: terminated by {signal.Signals(signum).name}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    assert target.read_bytes() == b"previous result\n"


def test_sigterm_inside_the_rosbag2_writer_leaves_nothing(tmp_path):
    # the real, unpatched CLI: the signal arrives while rosbags writes its bag folder
    proc = start(["simulate", "fault-experiment", "--duration", "10", "-o", "big.mcap"], tmp_path, slow=False)
    wait_for_part(proc, tmp_path, "big.mcap")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, stderr_of(err)) == (143, "mrrtool: terminated by SIGTERM\n")
    assert list(tmp_path.iterdir()) == []


def dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_the_part_file_of_a_killed_run_is_removed_by_the_next_write(tmp_path):
    proc = start([*SIMULATE, "-o", "run.csv"], tmp_path)
    parts = wait_for_part(proc, tmp_path, "run.csv")  # the CSV's and its sidecar's (run.csv.json)
    proc.kill()  # SIGKILL: no clean-up possible
    proc.communicate()
    assert parts and all(p.exists() and p.name.endswith(".part") for p in parts)
    result = CliRunner().invoke(cli, [*SIMULATE, "-o", str(tmp_path / "run.csv")])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]


def test_only_stale_parts_of_the_same_target_are_removed(tmp_path):
    dead, alive = dead_pid(), os.getppid()
    stale_file = tmp_path / f".run.csv.{dead}-abc123.part"
    stale_folder = tmp_path / f".run.csv.{dead}-def456.part"
    stale_bag = tmp_path / f"..run.csv.{dead}-ghi789.part.k2j3h4"  # rosbag2's folder beside a part
    running = tmp_path / f".run.csv.{alive}-abc123.part"  # a concurrent run writing the same file
    other_target = tmp_path / f".run.csv.bak.{dead}-abc123.part"
    not_ours = tmp_path / ".run.csv.backup.part"
    stale_file.write_text("x")
    stale_folder.mkdir()
    (stale_folder / "inner").write_text("x")
    stale_bag.mkdir()
    for kept in (running, other_target, not_ours):
        kept.write_text("x")
    with atomic_path(tmp_path / "run.csv") as tmp:
        assert tmp.name.startswith(f".run.csv.{os.getpid()}-") and tmp.name.endswith(".part")
        tmp.write_text("new\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [running.name, other_target.name, not_ours.name, "run.csv"])


def test_a_forked_worker_dies_of_the_signal_instead_of_unwinding():
    # process-pool workers (batch, demo) inherit the handler: only the CLI process unwinds
    script = """
import os, signal, sys
from mrrtool.cli import _stop_signals_unwind
with _stop_signals_unwind():
    child = os.fork()
    if child == 0:
        os.kill(os.getpid(), signal.SIGTERM)
        os._exit(3)  # not reached: the signal ends the worker
    _, status = os.waitpid(child, 0)
    print(os.WIFSIGNALED(status) and os.WTERMSIG(status))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout, stderr_of(done.stderr)) == (0, f"{int(signal.SIGTERM)}\n", "")


@pytest.mark.parametrize("stuck", [False, True])
def test_sigterm_ends_a_batch_at_once_and_its_workers_with_it(tmp_path, stuck):
    """The pool used to wait for the logs its workers were running (a FIFO with no writer: forever)."""
    samples = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"
    analysis, logs = "detect-faults", [str(samples / "fault-ramp.csv.gz")] * 40  # still running at 4 s, warm kernels or not
    if stuck:
        os.mkfifo(tmp_path / "stuck.mcap")
        analysis, logs = "inspect", [str(tmp_path / "stuck.mcap")] * 2
    proc = subprocess.Popen([sys.executable, "-c", "from mrrtool.cli import main; main()", "batch", analysis,
                             *logs, "-j", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    time.sleep(4.0)
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=10)
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
    assert time.monotonic() - sent < 3.0, err
    assert proc.returncode == 143 and err.strip().endswith("mrrtool: terminated by SIGTERM"), err
    survivors = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert survivors == [], f"workers left running: {survivors}"
