"""A gzip-compressed CSV being written is followed, decompressed as it grows."""

from __future__ import annotations

import gzip

import numpy as np

from mrrtool.io.follow import Header, Rows, follow_rows

from .conftest import until_idle


def test_growing_gzip_csv(tmp_path):
    path = tmp_path / "live.csv.gz"
    rows = [f"{k * 0.001:.3f},{k},{2 * k},{3 * k}" for k in range(3000)]
    raw = open(path, "wb")
    gz = gzip.GzipFile(fileobj=raw, mode="wb")
    gz.write(("time,j1/dq,j1/tau_cmd,j1/tau_s\n" + "\n".join(rows[:1000]) + "\n").encode())
    gz.flush()  # a sync flush: what is written so far decompresses
    raw.flush()
    it = follow_rows(str(path), poll_s=0.01)
    first = until_idle(it)
    assert first[0] == Header(("j1",))
    gz.write(("\n".join(rows[1000:]) + "\n").encode())
    gz.close()
    raw.close()
    got = first[1:] + until_idle(it)
    blocks = [b for b in got if isinstance(b, Rows)]
    assert len(blocks) == len(got)
    t = np.concatenate([b.t for b in blocks])
    np.testing.assert_array_equal(t, [float(r.split(",")[0]) for r in rows])
    np.testing.assert_array_equal(np.concatenate([b.tau_s[:, 0] for b in blocks]), 3.0 * np.arange(3000))
