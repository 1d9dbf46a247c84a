"""Errors the system causes (disk full, permission denied, read-only, closed stdout) are exit 74 in
one line naming the path, never an internal error; the destination stays intact."""

import errno
import os
import shlex
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mrrtool.cli import cli
from mrrtool.errors import EnvironmentFailure
from mrrtool.output import atomic_path

SAMPLES = Path(__file__).resolve().parents[1] / "data" / "samples"
LOG = SAMPLES / "fault-ramp.csv.gz"
MRRTOOL = [sys.executable, "-c", "from mrrtool.cli import main; main()"]


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


def mount_tmpfs(folder: Path, options: str) -> None:
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB file system: writing any sample log to it runs out of space (real ENOSPC)."""
    folder = tmp_path / "tiny"
    mount_tmpfs(folder, "size=64k")
    yield folder
    subprocess.run(["umount", "--lazy", str(folder)], check=True)


@pytest.fixture
def read_only_fs(tmp_path):
    """A read-only file system (root ignores permission bits, not this): real EROFS."""
    folder = tmp_path / "ro"
    mount_tmpfs(folder, "size=64k,ro")
    yield folder
    subprocess.run(["umount", "--lazy", str(folder)], check=True)


@pytest.mark.parametrize("ext, reason", [("csv", "No space left on device"), ("csv.gz", "No space left on device"),
                                         ("mcap", "No space left on device"), ("bag", "No space left on device"),
                                         ("db3", "database or disk is full")])
def test_disk_full_is_exit_74_naming_the_output_and_keeps_it(tiny_fs, ext, reason):
    target = tiny_fs / f"run.{ext}"
    target.write_bytes(b"previous result\n")
    result = run("convert", LOG, target)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write {target}: {reason}"
    assert target.read_bytes() == b"previous result\n"
    assert sorted(p.name for p in tiny_fs.iterdir()) == [target.name]  # no part file left


def test_read_only_target_is_refused_and_intact(tmp_path):
    target = tmp_path / "run.csv"
    target.write_bytes(b"keep me\n")
    target.chmod(0o444)
    result = run("convert", LOG, target)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == (f"mrrtool: error: output {target} is read-only; "
                                       "make it writable or choose another path")
    assert target.read_bytes() == b"keep me\n" and stat.S_IMODE(target.stat().st_mode) == 0o444
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_read_only_folder_is_exit_74_naming_it(read_only_fs):
    result = run("convert", LOG, read_only_fs / "run.csv")
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write {read_only_fs / 'run.csv'}: Read-only file system"


def test_permission_denied_on_the_temporary_file_is_exit_74(tmp_path, monkeypatch):
    # root ignores a folder's mode bits, so the refusal a normal user gets is simulated
    def refuse(log, path, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr("mrrtool.io.csvlog.write_csv", refuse)
    result = run("convert", LOG, tmp_path / "run.csv")
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write {tmp_path / 'run.csv'}: Permission denied"
    assert list(tmp_path.iterdir()) == []


def test_an_uncreatable_output_folder_is_exit_74_naming_it(tmp_path):
    (tmp_path / "file").write_text("not a folder")
    result = run("convert", LOG, tmp_path / "file" / "run.csv")
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write in {tmp_path / 'file'}: File exists"


def test_unreadable_input_folder_is_exit_74_naming_it(tmp_path, monkeypatch):
    # a ROS2 bag folder chmod 000: root reads it anyway, so the refusal is simulated where it happens
    bag = tmp_path / "bag"
    bag.mkdir()
    real_stat = os.stat

    def stat_(path, *args, **kwargs):
        if Path(path).parent == bag:
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_stat(path, *args, **kwargs)

    monkeypatch.setattr("os.stat", stat_)
    result = run("inspect", bag)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: {bag / 'metadata.yaml'}: Permission denied"


def test_an_oserror_that_is_not_the_environment_stays_an_internal_error(monkeypatch):
    def broken(*args, **kwargs):
        raise OSError(errno.EINVAL, "Invalid argument")

    monkeypatch.setattr("mrrtool.io.detect_format", broken)
    result = run("inspect", LOG)
    assert result.exit_code == 70, result.output
    assert one_line(result.stderr).startswith("mrrtool: internal error: OSError: [Errno 22] Invalid argument")


@pytest.mark.parametrize("code", [errno.EIO, errno.EDQUOT, errno.EFBIG, errno.ENOSPC])
def test_a_failing_device_inside_a_write_names_the_target(tmp_path, code):
    target = tmp_path / "out.json"
    target.write_text("old")
    with pytest.raises(EnvironmentFailure) as caught, atomic_path(target) as tmp:
        tmp.write_text("partial")
        raise OSError(code, os.strerror(code))
    assert str(caught.value) == f"cannot write {target}: {os.strerror(code)}"
    assert caught.value.exit_code == 74
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_a_programming_error_inside_a_write_is_not_disguised(tmp_path):
    with pytest.raises(FileNotFoundError), atomic_path(tmp_path / "out.json"):
        open(tmp_path / "no" / "such" / "file")
    assert list(tmp_path.iterdir()) == []


def test_full_stdout_is_exit_74_naming_it():
    with open("/dev/full", "w") as full:
        done = subprocess.run([*MRRTOOL, "inspect", str(LOG), "--json"], stdout=full, stderr=subprocess.PIPE,
                              text=True)
    assert done.returncode == 74, done.stderr
    assert one_line(done.stderr) == "mrrtool: error: standard output: No space left on device"


def test_closed_stdout_ends_quietly():
    for args in (["inspect", str(LOG)], ["inspect", str(LOG), "--json"], ["convert", str(LOG), "-"]):
        proc = subprocess.Popen([*MRRTOOL, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        assert proc.stdout is not None and proc.stderr is not None
        proc.stdout.close()  # the reader is gone before anything is written: | head -c 0
        err = proc.stderr.read()
        assert proc.wait() == 0, (args, err)
        assert err == b"", args


def test_closed_stdout_after_the_first_line_ends_quietly():
    command = f"{shlex.join(MRRTOOL)} convert {LOG} - | head -c 10; exit ${{PIPESTATUS[0]}}"
    done = subprocess.run(command, shell=True, executable="/bin/bash", capture_output=True)
    assert done.returncode == 0 and len(done.stdout) == 10 and done.stderr == b""


def make_device(path: Path, minor: int) -> Path:
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    except OSError as err:
        pytest.skip(f"cannot create a device node here: {err}")
    return path


def test_output_to_a_full_device_is_exit_74_and_the_device_stays(tmp_path):
    full = make_device(tmp_path / "full.csv", 7)  # like /dev/full
    result = run("convert", LOG, full)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write {full}: No space left on device"
    assert stat.S_ISCHR(full.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.csv"]


def test_output_to_a_device_writes_into_it_instead_of_replacing_it(tmp_path):
    null = make_device(tmp_path / "null.csv", 3)  # like /dev/null: `-o /dev/null` must not replace it
    result = run("convert", LOG, null)
    assert result.exit_code == 0, result.output
    assert stat.S_ISCHR(null.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null.csv"]
