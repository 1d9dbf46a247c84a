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


def region_of(mask: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The cells of ``mask`` (K, T, N) 4-connected, within their grid k, to a True cell of ``seed``.

    By runs: the runs of True cells along axis 2 are the nodes; two runs of neighbouring rows
    (axis 1, same grid) touch when the later-starting one's first cell has a True cell of the
    other beside it, so each run's first cell finds its links up and down. The components are
    joined by union-find in rounds (each root hooked under the smallest root it links to, then
    the paths halved until every run points at its root), and the runs whose root holds a seed
    are kept.
    """
    k, t, n = mask.shape
    flat = mask.ravel()
    first = mask.copy()
    first[..., 1:] &= ~mask[..., :-1]
    starts = np.flatnonzero(first)  # each run's first cell, in order
    lengths = np.diff(np.append(np.searchsorted(np.flatnonzero(mask), starts), flat.sum()))
    row = (starts // n) % t
    links = []
    for step, inside in ((-n, row > 0), (n, row < t - 1)):
        near = starts + step
        has = np.flatnonzero(inside)
        has = has[flat[near[has]]]
        links.append((has, np.searchsorted(starts, near[has], side="right") - 1))
    a = np.concatenate([u for u, _ in links])
    b = np.concatenate([v for _, v in links])
    root = np.arange(starts.size)
    while True:
        ra, rb = root[a], root[b]
        apart = ra != rb
        if not apart.any():
            break
        np.minimum.at(root, np.maximum(ra, rb)[apart], np.minimum(ra, rb)[apart])
        while True:
            up = root[root]
            if np.array_equal(up, root):
                break
            root = up
    seeded = np.zeros(starts.size, dtype=bool)
    seed_cells = np.flatnonzero(seed.ravel() & flat)
    seeded[root[np.searchsorted(starts, seed_cells, side="right") - 1]] = True
    out = np.zeros_like(mask)
    out[mask] = np.repeat(seeded[root], lengths)
    return out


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
