"""A uniform grid over moving points (the trajectory), rebuilt at every evaluation in O(N log N).

Cells are cubes of side ``h`` (a length, at least the kernel cut-off radius), so every pair
closer than h lies in the same or in neighbouring cells (the 3 x 3 x 3 block around a point's
cell). Points are sorted by cell, x fastest, so the three cells of a row along x are one
contiguous slice of the sorted arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

CELLS_PER_POINT = 8  # the grid never has more than 8 N cells (else h grows; pruning falls, sums stay exact)


class Grid(NamedTuple):
    """order: permutation sorting the points by cell; cell: (3, N) int64 cell coordinates in sorted
    order; starts: (C + 1,) first sorted index of each cell; dims: (3,) cells per axis; h: cell side."""

    order: np.ndarray
    cell: np.ndarray
    starts: np.ndarray
    dims: np.ndarray
    h: float


def neighbour_counts(g: Grid) -> np.ndarray:
    """(N,) for each point in sorted order, the number of points in its cell and the 26 around it: the
    pairs its row of the self term visits (its work)."""
    nx, ny, nz = (int(v) for v in g.dims)
    counts = np.diff(g.starts).reshape(nz, ny, nx)
    padded = np.pad(counts, 1)
    around = sum(padded[k:k + nz, j:j + ny, i:i + nx] for k in range(3) for j in range(3) for i in range(3))
    return around[g.cell[2], g.cell[1], g.cell[0]]


def grid(X3: np.ndarray, h: float) -> Grid:
    """Sort N points (N, 3) into cubes of side >= h (h grows by factors of 2 if there would be more
    than CELLS_PER_POINT x N cells)."""
    lo = X3.min(axis=0)
    span = X3.max(axis=0) - lo
    if not np.all(np.isfinite(span)):  # no cell side would ever fit (the loop below would not end)
        raise FloatingPointError("the points are not all finite")
    cap = max(CELLS_PER_POINT * len(X3), 1)
    while True:
        fdims = np.floor(span / h) + 1.0
        if np.prod(fdims) <= cap:  # in floats: a tiny h would overflow integers
            break
        h *= 2.0
    dims = fdims.astype(np.int64)
    ijk = np.minimum(((X3 - lo) / h).astype(np.int64), dims - 1)
    key = ijk[:, 0] + dims[0] * (ijk[:, 1] + dims[1] * ijk[:, 2])
    order = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=int(np.prod(dims)))
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Grid(order, np.ascontiguousarray(ijk[order].T), starts, dims, float(h))
