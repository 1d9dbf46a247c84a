"""Every MCAP mrrtool writes is chunked and zstd-compressed by default, and carries its CRCs
(chunks, data section, summary), read back with Foxglove's ``mcap`` library."""

from __future__ import annotations

import json
import zlib

import pytest
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import StreamReader

from mrrtool import read_log, samples_dir
from mrrtool.cli import cli
from mrrtool.io import writers


def _records(path):
    with open(path, "rb") as fh:
        return list(StreamReader(fh, emit_chunks=True).records)


def check_mcap(path, compression: str) -> int:
    """Assert ``path`` is chunked with ``compression`` and every CRC is stored and right; return
    the number of messages (read with CRC validation)."""
    records = _records(path)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and {c.compression for c in chunks} == {compression}
    assert all(c.uncompressed_crc != 0 for c in chunks)
    footer = next(r for r in records if isinstance(r, Footer))
    data = path.read_bytes()
    footer_at = len(data) - 8 - 29  # the footer record, then the closing magic
    assert footer.summary_start > 0 and footer.summary_crc != 0
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start:footer_at + 1 + 8 + 8 + 8])
    data_end = next(r for r in records if isinstance(r, DataEnd))
    assert data_end.data_section_crc == zlib.crc32(data[:footer.summary_start - 13])
    with open(path, "rb") as fh:  # the seeking reader, validating each chunk's CRC
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and {i.compression for i in summary.chunk_indexes} == {compression}
        return sum(1 for _ in reader.iter_messages())


def _run(*args):
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exit_code == 0, res.output
    return res


@pytest.mark.parametrize("compression", [None, "zstd", "lz4", "none"])
def test_simulate_writes_compressed_mcap_with_crcs(tmp_path, compression):
    out = tmp_path / "sim.mcap"
    _run("simulate", "fault-experiment", "--duration", "1", "-o", out,
         *(("--compression", compression) if compression else ()))
    expected = {None: "zstd", "none": ""}.get(compression, compression)
    assert check_mcap(out, expected) > 0
    log = read_log(out)
    assert log.n_samples == 1001 and log.joint_names == ("j1", "j2")


def test_zstd_default_is_several_times_smaller_than_uncompressed(tmp_path):
    _run("simulate", "fault-experiment", "--duration", "2", "-o", tmp_path / "z.mcap")
    _run("simulate", "fault-experiment", "--duration", "2", "--compression", "none", "-o", tmp_path / "n.mcap")
    z, n = (tmp_path / "z.mcap").stat().st_size, (tmp_path / "n.mcap").stat().st_size
    assert n > 3 * z
    assert read_log(tmp_path / "z.mcap").to_dataframe().equals(read_log(tmp_path / "n.mcap").to_dataframe())


def test_residuals_and_plan_path_and_write_log_write_compressed_mcap(tmp_path):
    samples = samples_dir()
    _run("detect-faults", samples / "formats" / "fault-free-excerpt.csv", "--residuals", tmp_path / "r.mcap")
    assert check_mcap(tmp_path / "r.mcap", "zstd") > 0
    door = tmp_path / "door.json"
    door.write_text(_run("estimate-door", samples / "door-task.csv.gz", "--json").stdout)
    _run("plan-path", door, "--mc-runs", "0", "-o", tmp_path / "p.mcap")
    assert check_mcap(tmp_path / "p.mcap", "zstd") == 2  # the nav_msgs/Path and the summary
    _run("plan-path", door, "--mc-runs", "0", "--compression", "lz4", "-o", tmp_path / "p4.mcap")
    assert check_mcap(tmp_path / "p4.mcap", "lz4") == 2
    import mrrtool

    log = read_log(samples / "formats" / "fault-free-excerpt.csv")
    mrrtool.write_log(log, tmp_path / "w.mcap")
    assert check_mcap(tmp_path / "w.mcap", "zstd") > 0


def test_a_compression_the_output_cannot_hold_is_a_usage_error(tmp_path):
    res = CliRunner().invoke(cli, ["simulate", "fault-experiment", "--duration", "1", "--compression", "lz4",
                                   "-o", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "'lz4' is not available for csv" in res.output
    assert list(tmp_path.iterdir()) == []
    door = tmp_path / "door.json"
    door.write_text(json.dumps({"schema": "mrrtool.door/1"}))
    res = CliRunner().invoke(cli, ["plan-path", str(door), "--compression", "zstd", "-o", str(tmp_path / "p.csv")])
    assert res.exit_code == 2 and "--compression zstd: only an .mcap path has chunk compression" in res.output
    assert writers.DEFAULT_COMPRESSION["ros2-mcap"] == "zstd"


def test_convert_copies_into_lz4_or_default_zstd_chunks_with_crcs(tmp_path):
    src = samples_dir() / "formats" / "fault-free-excerpt.bag"
    _run("convert", src, tmp_path / "z.mcap")
    _run("convert", src, tmp_path / "l.mcap", "--compression", "lz4")
    assert check_mcap(tmp_path / "z.mcap", "zstd") == check_mcap(tmp_path / "l.mcap", "lz4") > 0
    assert read_log(tmp_path / "l.mcap").to_dataframe().equals(read_log(src).to_dataframe())
