"""Errors the system causes (disk full, permission denied, read-only, closed stdout) are exit 74 in
one line naming the path, never an internal error; the destination stays intact."""

import errno
import os
import re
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

SAMPLES = Path(__file__).resolve().parents[1] / "mrrtool" / "samples"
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


def test_stdout_on_a_disk_that_fills_up_is_exit_74_not_a_truncated_success(tiny_fs):
    """The kernel takes part of a large write, then refuses the rest: Python's own stdout kept
    the rest and dropped it at exit (exit 0, output cut at the disk's size)."""
    with open(tiny_fs / "out.csv", "wb") as out:
        done = subprocess.run([*MRRTOOL, "convert", str(LOG), "-"], stdout=out, stderr=subprocess.PIPE, text=True)
    assert done.returncode == 74, done.stderr
    assert one_line(done.stderr) == "mrrtool: error: standard output: No space left on device"


def test_stdout_written_in_many_small_pieces_is_complete(tmp_path):
    """The checked stdout changes nothing when the disk has room: byte for byte the CSV of a file."""
    with open(tmp_path / "stdout.csv", "wb") as out:
        subprocess.run([*MRRTOOL, "convert", str(LOG), "-"], stdout=out, check=True, stderr=subprocess.PIPE)
    subprocess.run([*MRRTOOL, "convert", str(LOG), str(tmp_path / "file.csv")], check=True, capture_output=True)
    assert (tmp_path / "stdout.csv").read_bytes() == (tmp_path / "file.csv").read_bytes()


@pytest.fixture
def loop(tmp_path):
    os.symlink("b.csv", tmp_path / "a.csv")
    os.symlink("a.csv", tmp_path / "b.csv")
    return tmp_path / "a.csv"


def test_a_symlink_loop_as_input_is_exit_74_naming_it(loop):
    result = run("inspect", loop)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot read {loop}: a symlink loop (Too many levels of " \
                                      "symbolic links)"


def test_a_symlink_loop_as_output_is_exit_74_and_nothing_is_written(loop):
    result = run("convert", LOG, loop)
    assert result.exit_code == 74, result.output
    assert one_line(result.stderr) == f"mrrtool: error: cannot write {loop}: a symlink loop (Too many levels of " \
                                      "symbolic links)"
    assert sorted(p.name for p in loop.parent.iterdir()) == ["a.csv", "b.csv"] and loop.is_symlink()


def test_a_254_byte_output_name_is_written(tmp_path):
    """Valid on the file system; only the part file's affixes made it too long (exit 70)."""
    name = "x" * 249 + ".mcap"
    result = run("convert", LOG, tmp_path / name)
    assert result.exit_code == 0, result.output
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert run("inspect", tmp_path / name).exit_code == 0


def test_the_part_file_of_a_long_name_is_shortened_and_its_stale_parts_removed(tmp_path):
    from mrrtool.output import part_stem

    target = tmp_path / ("y" * 250 + ".csv")
    stem = part_stem(target)
    assert stem != target.name and len(stem.encode()) <= 255 - 35
    assert part_stem(tmp_path / ("y" * 249 + "z.csv")) != stem  # one stem per name
    stale = tmp_path / f".{stem}.999999999-0123abcd.part"  # a PID that does not run
    stale.write_text("left by a killed run")
    with atomic_path(target) as tmp:
        assert len(tmp.name.encode()) <= 255
        tmp.write_text("new\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


def test_an_output_name_too_long_for_the_file_system_is_a_usage_error(tmp_path):
    result = run("convert", LOG, tmp_path / ("y" * 251 + ".mcap"))
    assert result.exit_code == 2, result.output
    assert "the file name is 256 bytes long; the file system allows 255" in one_line(result.stderr)
    assert list(tmp_path.iterdir()) == []


def test_a_csv_whose_sidecar_name_would_be_too_long_is_refused_before_writing(tmp_path):
    result = run("convert", LOG, tmp_path / ("z" * 247 + ".csv"))  # the CSV (251 bytes) fits, NAME.json does not
    assert result.exit_code == 2, result.output
    assert ".csv.json: the file name is 256 bytes long; the file system allows 255" in one_line(result.stderr)
    assert list(tmp_path.iterdir()) == []


def test_running_out_of_memory_is_exit_74_in_one_line(tmp_path):
    import resource

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    done = subprocess.run([*MRRTOOL, "simulate", "fault-experiment", "--duration", "80000", "-o", "big.csv"],
                          cwd=tmp_path, capture_output=True, text=True, preexec_fn=cap, timeout=120)
    assert done.returncode == 74, done.stderr
    line = one_line(done.stderr)
    assert line.startswith("mrrtool: error: mrrtool simulate fault-experiment: out of memory (Unable to allocate")
    assert list(tmp_path.iterdir()) == []


def test_a_report_on_a_full_disk_leaves_no_empty_folder(tiny_fs, tmp_path):
    saved = tmp_path / "inspect.json"
    saved.write_text(run("inspect", SAMPLES / "formats" / "fault-free-excerpt.mcap", "--json").stdout)
    (tiny_fs / "filler").write_bytes(bytes(52000))  # the HTML fits in what is left, not the rest
    out = tiny_fs / "nightly" / "report"
    result = run("report", "--result", saved, "-o", out)
    assert result.exit_code == 74, result.output
    assert re.fullmatch(f"mrrtool: error: cannot write {out}/report\\.(md|json): No space left on device",
                        one_line(result.stderr)), result.stderr
    assert sorted(p.name for p in tiny_fs.iterdir()) == ["filler"]  # nor a half report
