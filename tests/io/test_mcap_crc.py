"""MCAP chunk CRCs: mrrtool's files store them, every reader path checks them (exit 3 on bit rot)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from log_asserts import assert_same_log
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import StreamReader

from mrrtool import BadInput, read_log, write_log
from mrrtool.cli import cli
from mrrtool.io import mcap_chunks, writers
from mrrtool.io.rosbags_internals import CHUNK_CRC_AT

SAMPLES = Path(__file__).resolve().parents[2] / "mrrtool" / "samples"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A simulated ROS2 MCAP of several uncompressed chunks (rosbags closes a chunk at 1 MiB; in
    a compressed one a flipped bit is a decompression error before the CRC is reached)."""
    path = tmp_path_factory.mktemp("crc") / "x.mcap"
    res = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--duration", "4", "--compression", "none",
                                   "-o", str(path)])
    assert res.exit_code == 0, res.output
    return path


def _chunks(path):
    with open(path, "rb") as fh:
        return [r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Chunk)]


def _data_end(path):
    with open(path, "rb") as fh:
        return next(r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, DataEnd))


def _footer(fh):
    return next(r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Footer))


def _damaged(written, tmp_path):
    """A copy with one bit flipped inside the second chunk's records (not its header)."""
    with open(written, "rb") as fh:
        ci = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    data = bytearray(written.read_bytes())
    data[ci.chunk_start_offset + ci.chunk_length - 500] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    return bad, ci.chunk_start_offset


def test_written_chunks_carry_crcs_that_the_mcap_package_validates(written):
    chunks = _chunks(written)
    assert len(chunks) >= 2 and all(c.uncompressed_crc != 0 for c in chunks)
    with open(written, "rb") as fh:
        n = sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())
    assert n > 0
    with open(written, "rb") as fh:  # the stream reader validates every chunk (and the data section)
        assert sum(1 for _ in StreamReader(fh, validate_crcs=True).records) > n


def test_a_flipped_bit_is_bad_input_naming_file_and_chunk(written, tmp_path):
    bad, offset = _damaged(written, tmp_path)
    with pytest.raises(BadInput, match=rf"bad\.mcap: chunk at byte {offset}: CRC mismatch"):
        read_log(bad)
    res = CliRunner().invoke(cli, ["inspect", str(bad)])
    assert res.exit_code == 3 and "CRC" in res.stderr and f"chunk at byte {offset}" in res.stderr
    assert res.stderr.count("\n") == 1  # one line, no traceback


def test_the_fallback_readers_check_the_crc_too(written, tmp_path, monkeypatch):
    """Without the fast path (the bounded stream reader) and with the mcap stream reader, the same refusal."""
    bad, _ = _damaged(written, tmp_path)

    def no_fast_path(*args, **kwargs):
        raise mcap_chunks.FormatError("fast path off for the test")

    monkeypatch.setattr(mcap_chunks, "mcap_batches", no_fast_path)
    with pytest.raises(BadInput, match=r"bad\.mcap: chunk at byte \d+: CRC mismatch"):
        read_log(bad)
    with pytest.raises(Exception, match="(?i)crc"):
        list(mcap_chunks.stream_batches(bad, "/joint_states"))


def test_storing_crcs_changes_only_the_crc_fields(written, tmp_path, monkeypatch):
    """The same log written without CRCs differs only in them (4 bytes per chunk and the Data
    End record's), and reads the same values."""
    log = read_log(written)
    monkeypatch.setattr(writers, "store_crcs", lambda writer: False)
    plain = write_log(log, tmp_path / "plain.mcap", compression="none")
    a, b = np.frombuffer(written.read_bytes(), np.uint8), np.frombuffer(plain.read_bytes(), np.uint8)
    assert a.size == b.size
    with open(plain, "rb") as fh:
        summary_start = _footer(fh).summary_start
        starts = [c.chunk_start_offset for c in make_reader(fh).get_summary().chunk_indexes]
    fields = [s + CHUNK_CRC_AT for s in starts] + [summary_start - 4]  # Data End: its CRC ends it
    assert set(np.flatnonzero(a != b)) <= {f + k for f in fields for k in range(4)}
    assert all(c.uncompressed_crc == 0 for c in _chunks(plain)) and _data_end(plain).data_section_crc == 0
    assert _data_end(written).data_section_crc != 0
    assert_same_log(read_log(plain), log)


def test_inspect_says_which_integrity_checks_a_format_has(written, tmp_path):
    res = CliRunner().invoke(cli, ["inspect", str(written), "--json"])
    assert json.loads(res.stdout)["integrity"] == "chunk CRCs checked where stored (MCAP)"
    csv = tmp_path / "y.csv"
    csv.write_text("time,j1/q\n0,0\n0.001,0.1\n0.002,0.2\n")
    human = CliRunner().invoke(cli, ["inspect", str(csv)])
    assert "integrity  no checksums (CSV)" in human.stdout


def test_the_json_mcap_reader_checks_crcs(tmp_path):
    """Non-ROS MCAP (JSON messages) from another writer: its chunk CRCs are checked as well."""
    from mcap.writer import CompressionType, Writer

    path = tmp_path / "j.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.NONE)
        w.start(profile="", library="mrrtool-tests")
        ch = w.register_channel(topic="/joint_states", message_encoding="json", schema_id=0)
        for i in range(50):
            w.add_message(ch, log_time=i * 10**6, publish_time=i * 10**6, data=json.dumps(
                {"name": ["a"], "position": [i / 50], "velocity": [], "effort": []}).encode())
        w.finish()
    assert read_log(path).n_samples == 50
    (chunk,) = _chunks(path)
    data = bytearray(path.read_bytes())
    at = data.index(b'"position": [0.5]')
    data[at + 14] = ord("9")  # 0.5 -> 0.9, still valid JSON
    path.write_bytes(bytes(data))
    with pytest.raises(BadInput, match=r"j\.mcap: chunk at byte \d+: CRC mismatch"):
        read_log(path)


def test_planned_paths_written_as_mcap_carry_crcs(tmp_path):
    door = tmp_path / "door.json"
    res = CliRunner().invoke(cli, ["estimate-door", str(SAMPLES / "door-task.csv.gz"), "--json"])
    assert res.exit_code == 0, res.output
    door.write_text(res.stdout)
    out = tmp_path / "path.mcap"
    assert CliRunner().invoke(cli, ["plan-path", str(door), "--mc-runs", "0", "-o", str(out)]).exit_code == 0
    assert all(c.uncompressed_crc != 0 for c in _chunks(out)) and _data_end(out).data_section_crc != 0


@pytest.mark.parametrize(("sample", "integrity"), [
    ("fault-ramp.csv.gz", "gzip CRC checked (CSV)"),
    ("formats/fault-free-excerpt.csv", "no checksums (CSV)"),
    ("formats/fault-free-excerpt.bag", "no checksums (ROS1 bag)"),
    ("formats/fault-free-excerpt.db3", "no checksums (ROS2 sqlite3)"),
    ("formats/fault-free-excerpt.mcap", "chunk CRCs checked where stored (MCAP)"),
])
def test_inspect_integrity_per_format(sample, integrity):
    res = CliRunner().invoke(cli, ["inspect", str(SAMPLES / sample), "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["integrity"] == integrity


def test_integrity_of_a_ros2_folder_follows_its_storage(tmp_path):
    from mrrtool.summary import integrity

    (tmp_path / "bag_0.db3").write_bytes(b"")
    assert integrity("ros2-dir", str(tmp_path)) == "no checksums (ROS2 sqlite3)"
    (tmp_path / "bag_0.mcap").write_bytes(b"")
    assert integrity("ros2-dir", str(tmp_path)) == "chunk CRCs checked where stored (MCAP)"
