"""``read_log(..., drop_incomplete_joints=True)``: a joint with an absent or non-finite column is
left out with a note; the other joints' samples are read unchanged."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrrtool import read_log
from mrrtool.errors import BadInput

T = np.arange(40) * 0.01
COLS = {"j1/q": np.sin(T), "j1/dq": np.cos(T), "j2/q": 0.3 * T, "j2/dq": np.full(T.size, 0.3)}


def _write(path, cols):
    names = ["time", *cols]
    rows = [",".join(("" if np.isnan(v) else repr(float(v))) for v in row)
            for row in zip(T, *cols.values())]
    path.write_text(",".join(names) + "\n" + "\n".join(rows) + "\n")
    return path


@settings(max_examples=25, deadline=None)
@given(st.sets(st.integers(0, T.size - 1), min_size=1, max_size=10), st.sampled_from(["j1/q", "j1/dq"]))
def test_empty_cells_leave_the_joint_out_and_keep_the_others_exact(tmp_path_factory, rows, column):
    cols = dict(COLS)
    cols[column] = cols[column].copy()
    cols[column][sorted(rows)] = np.nan
    path = _write(tmp_path_factory.mktemp("gap") / "gap.csv", cols)
    with pytest.raises(BadInput, match=rf"signal {column[3:]} has {len(rows)} non-finite samples"):
        read_log(path)  # the default still refuses the log
    log = read_log(path, drop_incomplete_joints=True)
    assert log.joint_names == ("j2",)
    assert np.array_equal(log.q[:, 0], COLS["j2/q"]) and np.array_equal(log.dq[:, 0], COLS["j2/dq"])
    first = min(rows)
    assert (f"joint j1 left out: its {column[3:]} has {len(rows)} empty or non-finite samples of {T.size} "
            f"(first at t={T[first]:.6f} s, sample {first})") in log.meta["alignment"]


def test_absent_column_leaves_the_joint_out_and_the_default_refuses(tmp_path):
    cols = {k: v for k, v in COLS.items() if k != "j1/dq"}
    path = _write(tmp_path / "absent.csv", cols)
    with pytest.raises(BadInput, match=r"joint-name mismatch between signals \(q: \['j1', 'j2'\]; dq: \['j2'\]\)"):
        read_log(path)
    log = read_log(path, drop_incomplete_joints=True)
    assert log.joint_names == ("j2",) and np.array_equal(log.q[:, 0], COLS["j2/q"])
    assert "joint j1 left out: no dq for it (the dq signal has joints ['j2'])" in log.meta["alignment"]


def test_no_complete_joint_leaves_the_usual_error(tmp_path):
    cols = {k: v.copy() for k, v in COLS.items()}
    cols["j1/q"][3] = cols["j2/dq"][5] = np.nan
    with pytest.raises(BadInput, match=r"signal q has 1 non-finite samples"):
        read_log(_write(tmp_path / "both.csv", cols), drop_incomplete_joints=True)
