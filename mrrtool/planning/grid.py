"""Two operations on stacks of boolean grids for the safe margin, in plain numpy.

``region_of`` keeps the 4-connected region of each grid that holds a seed cell; ``distance_to_false``
is the exact Euclidean distance transform (each True cell's distance, in cells, to the nearest
False cell of its grid). They give what ``scipy.ndimage.label`` (default cross structure) and
``scipy.ndimage.distance_transform_edt`` give, without importing ``scipy.ndimage`` (about a
quarter of a second, more than ``plan-path`` spends on the whole margin; docs/design.md,
Performance).
"""

from __future__ import annotations

import numpy as np


def _run_ids(mask: np.ndarray) -> np.ndarray:
    """Id of the run of True cells along the last axis that holds each cell (any value on False)."""
    starts = mask.copy()
    starts[..., 1:] &= ~mask[..., :-1]
    return np.cumsum(starts.ravel(), dtype=np.int32).reshape(mask.shape)


def region_of(mask: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The cells of ``mask`` (K, T, N) 4-connected, within their grid k, to a True cell of ``seed``.

    Flood fill by whole runs: a run of True cells (along either grid axis) that touches the
    region joins it entirely; alternating the two axes until nothing changes, so a convex
    region takes two or three passes.
    """
    cells = np.flatnonzero(mask)
    along_n = _run_ids(mask).ravel()[cells]  # each True cell's run along axis 2, and along axis 1
    along_t = _run_ids(np.ascontiguousarray(mask.swapaxes(1, 2))).swapaxes(1, 2).ravel()[cells]
    hit = np.zeros(max(int(along_n.max(initial=0)), int(along_t.max(initial=0))) + 1, dtype=bool)
    region, count = seed.ravel()[cells], -1
    while True:
        for runs in (along_n, along_t):
            hit[:] = False
            hit[runs[region]] = True
            region = hit[runs]
        now = int(region.sum())
        if now == count:
            out = np.zeros(mask.shape, dtype=bool)
            out.ravel()[cells[region]] = True
            return out
        count = now


def distance_to_false(mask: np.ndarray) -> np.ndarray:
    """Euclidean distance (cells, float64) from each True cell of ``mask`` (K, T, N) to the nearest
    False cell of the same grid; 0 on False cells. Exact, as ``distance_transform_edt``.

    Two passes (separable squared distance): along axis 1 the distance f to the nearest False
    cell of the column, then along axis 2 the minimum of f(j')^2 + (j - j')^2 over offsets
    |j - j'| = 1, 2, ..., each row dropped once the offset alone exceeds all its values.
    Squared distances are exact integers, so the square roots are those of
    ``distance_transform_edt``. A grid without a False cell has no finite distance (inf).
    """
    k, t, n = mask.shape
    big = t + n + 1
    idx = np.arange(t, dtype=np.int32)[None, :, None]
    free = ~mask
    before = np.maximum.accumulate(np.where(free, idx, np.int32(-big)), axis=1)
    after = np.minimum.accumulate(np.where(free, idx, np.int32(2 * big))[:, ::-1], axis=1)[:, ::-1]
    f2 = (np.minimum(idx - before, after - idx) ** 2).reshape(-1, n)
    d2 = f2.copy()
    live = np.flatnonzero(mask.reshape(-1, n).any(axis=1))
    rows, f2_rows = d2[live], f2[live]
    for dj in range(1, n):
        step = dj * dj
        deep = rows.max(axis=1) > step
        if not deep.all():  # no farther offset can lower these rows: done
            d2[live[~deep]] = rows[~deep]
            live, rows, f2_rows = live[deep], rows[deep], f2_rows[deep]
        if not live.size:
            break
        np.minimum(rows[:, dj:], f2_rows[:, :-dj] + step, out=rows[:, dj:])
        np.minimum(rows[:, :-dj], f2_rows[:, dj:] + step, out=rows[:, :-dj])
    d2[live] = rows
    out = np.sqrt(d2.reshape(mask.shape).astype(np.float64))
    out[(out >= big) & mask] = np.inf
    return out
