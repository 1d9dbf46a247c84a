"""The sha256 of a log read by a seeking reader (MCAP, ROS1 bag, ``.db3``, rosbag2 folder) is
taken beside the read (``digests.hash_beside``) when the caller asks for it (``digest=True``:
the commands that write a result's JSON), so ``sha256_of`` does not read the file again; without
it no hash is taken during the read, and ``sha256_of`` reads the file when asked.

Whether a digest was remembered from the read shows in a file changed in place behind the
reader's back with its identity kept (same size, same modification time): a remembered digest
is the one of the bytes that were read, a digest taken again that of the new bytes.
"""

from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from mrrtool import JointLog, read_log
from mrrtool.digests import hash_beside, sha256_of
from mrrtool.io import write_log


def wait_for_hashing() -> None:
    for t in threading.enumerate():
        if t.name == "mrrtool-sha256":
            t.join()


def digest_of(path: Path) -> str:
    files = sorted(f for f in path.rglob("*") if f.is_file()) if path.is_dir() else [path]
    return hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()


def change_in_place(path: Path) -> None:
    """Flip the file's last byte, keeping its size and modification time (its identity)."""
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def log_file(tmp_path: Path, ext: str) -> Path:
    n = 200
    t = np.arange(n) * 1e-3
    log = JointLog(t=t, joint_names=("a", "b"), q=np.column_stack([t, -t]), t0_ns=1_700_000_000 * 10**9)
    if ext == "dir":  # a rosbag2 folder: metadata.yaml and its storage file
        from rosbags.rosbag2 import Reader, StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        bare = write_log(log, tmp_path / "bare.mcap")
        folder = tmp_path / "bag"
        with Reader(bare) as r, Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {c.id: w.add_connection(c.topic, c.msgtype, typestore=get_typestore(Stores.ROS2_HUMBLE))
                     for c in r.connections}
            for c, ts, raw in r.messages():
                w.write(conns[c.id], ts, raw)
        return folder
    return write_log(log, tmp_path / f"log.{ext}")


def hashing() -> bool:
    return any(t.name == "mrrtool-sha256" for t in threading.enumerate())


@pytest.mark.parametrize("ext", ["mcap", "bag", "db3", "dir"])
def test_the_digest_of_a_seeking_read_is_taken_beside_it_when_asked_for(tmp_path, ext):
    path = log_file(tmp_path, ext)
    before = digest_of(path)
    assert read_log(path, digest=True).n_samples == 200
    wait_for_hashing()
    changed = next(path.glob("*.mcap")) if path.is_dir() else path
    change_in_place(changed)
    assert sha256_of(path) == before  # hashlib's sha256 of the bytes read, remembered: not read again
    os.utime(changed, ns=(changed.stat().st_atime_ns, changed.stat().st_mtime_ns + 10**9))
    assert sha256_of(path) == digest_of(path) != before  # identity changed: the new bytes


@pytest.mark.parametrize("ext", ["mcap", "bag", "db3", "dir", "json-mcap"])
def test_a_read_without_digest_takes_no_hash(tmp_path, ext):
    if ext == "json-mcap":
        from mcap.writer import Writer

        path = tmp_path / "plain.mcap"
        with open(path, "wb") as fh:
            w = Writer(fh)
            w.start()
            channel = w.register_channel("/joint_states", "json", w.register_schema("js", "jsonschema", b"{}"))
            for i in range(50):
                w.add_message(channel, i * 10**6, b'{"name": ["a"], "position": [%d]}' % i, i * 10**6)
            w.finish()
    else:
        path = log_file(tmp_path, ext)
    wait_for_hashing()
    seen = []
    log = read_log(path, progress=lambda done, total: seen.append(hashing()))
    assert log.n_samples in (50, 200) and not hashing() and not any(seen)
    changed = next(path.glob("*.mcap")) if path.is_dir() else path
    change_in_place(changed)
    assert sha256_of(path) == digest_of(path)  # nothing remembered from the read: the bytes as they are now


def test_a_folder_given_a_new_file_is_hashed_again(tmp_path):
    path = log_file(tmp_path, "dir")
    hash_beside(path)
    assert sha256_of(path) == digest_of(path)
    (path / "notes.txt").write_text("recorded on the rig\n")
    assert sha256_of(path) == digest_of(path)


def test_sha256_of_waits_for_a_digest_being_taken_and_agrees_with_hashlib(tmp_path):
    big = tmp_path / "big.bin"
    big.write_bytes(np.random.default_rng(0).integers(0, 256, 20 << 20, dtype=np.uint8).tobytes())
    hash_beside(big)
    hash_beside(big)  # taken once
    assert sum(t.name == "mrrtool-sha256" for t in threading.enumerate()) <= 1
    assert sha256_of(big) == hashlib.sha256(big.read_bytes()).hexdigest()
    assert sha256_of(tmp_path / "absent.bin") is None


def test_detect_faults_takes_the_digest_beside_the_read_only_for_its_json(tmp_path):
    """``detect-faults LOG`` prints a table: no digest is taken during its read; ``--json`` names
    the log by the sha256 of the bytes it read, taken beside the read."""
    import json

    from click.testing import CliRunner

    from mrrtool.cli import cli

    log = read_log(Path(__file__).resolve().parents[2] / "mrrtool" / "samples" / "fault-ramp.csv.gz")
    short = log.window(t_end=log.t[0] + 3.0)
    table, as_json = (write_log(short, tmp_path / f"{name}.mcap") for name in ("table", "json"))
    assert CliRunner().invoke(cli, ["detect-faults", str(table)]).exit_code in (0, 1)
    wait_for_hashing()
    before = digest_of(table)
    change_in_place(table)
    assert sha256_of(table) == digest_of(table) != before  # nothing remembered from that read
    run = CliRunner().invoke(cli, ["detect-faults", str(as_json), "--json"])
    assert run.exit_code in (0, 1), run.output
    read = digest_of(as_json)
    assert json.loads(run.stdout)["inputs"] == [{"path": str(as_json), "sha256": read}]
    change_in_place(as_json)
    assert sha256_of(as_json) == read  # remembered from the --json read
