"""Sample compression: many weighted samples -> one weighted point per cell of a fine grid.

For M samples far more than a plan needs (a million-point scan), the samples in each cube of
side ``h`` (a length, a fraction of the bandwidth sigma) are replaced by their weighted
centroid carrying their summed weight. The kernel mean embedding moves by at most

    MMD(P, Q) <= bound = sqrt(3) / (2 sigma^2) * sum_i w_i |y_i - c(i)|^2

(P the samples y_i with weights w_i summing to 1, Q the centroids c, c(i) the centroid of
y_i's cell). Proof: phi(y) = k(y, .) for the Gaussian kernel; by Taylor's theorem,
phi(c + d) = phi(c) + Dphi(c) d + R with ||R|| <= 1/2 sup ||D^2 phi [d, d]|| = sqrt(3) |d|^2 /
(2 sigma^2) (the fourth derivative of exp(-r^2 / 2 sigma^2) at 0 is 3 / sigma^4); the
first-order terms of a cell cancel at its weighted centroid; the triangle inequality sums the
cells. So for every trajectory x, |MMD(x, P) - MMD(x, Q)| <= bound: the objective the solver
sees moves by less than that, whatever the path.

O(M log M) time (one sort of the cell keys), O(M) memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_SAMPLES = 50_000      # fewer samples are used as they are
TOLERANCE = 1e-2          # the largest MMD bound accepted (kernel values are at most 1: MMD <= sqrt(2))
CELL_FRACTIONS = (1 / 4, 1 / 8, 1 / 16)  # cell sides tried, in bandwidths, coarsest first
MIN_RATIO = 2.0           # compress only if it cuts the samples by at least this factor


@dataclass(frozen=True)
class Compressed:
    """Centroids ``points`` (K, d) with summed ``weights`` (K,), of ``source`` samples in cubes of side
    ``cell`` (a length); ``bound``: the MMD bound above (kernel bandwidth ``sigma``)."""

    points: np.ndarray
    weights: np.ndarray
    source: int
    cell: float
    sigma: float
    bound: float

    def report(self) -> dict:
        return {"samples": self.source, "cells": len(self.points), "cell_size": self.cell, "mmd_bound": self.bound}


def cell_keys(points: np.ndarray, h: float) -> np.ndarray:
    """One int64 key per point naming its cube of side h (distinct cubes, distinct keys)."""
    ijk = np.floor((points - points.min(axis=0)) / h)
    dims = ijk.max(axis=0) + 1.0
    if np.prod(dims) < 2.0**62:
        strides = np.concatenate([[1.0], np.cumprod(dims[:-1])]).astype(np.int64)
        return ijk.astype(np.int64) @ strides
    return np.unique(ijk, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def compress_at(points: np.ndarray, weights: np.ndarray, sigma: float, h: float) -> Compressed:
    """The weighted centroid of every cube of side h that holds weight, and the bound for it."""
    points = np.asarray(points, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64) / np.sum(weights)
    _, cell = np.unique(cell_keys(points, h), return_inverse=True)
    k = int(cell.max()) + 1
    mass = np.bincount(cell, weights=w, minlength=k)
    centre = np.stack([np.bincount(cell, weights=w * points[:, j], minlength=k) for j in range(points.shape[1])],
                      axis=1) / np.where(mass > 0, mass, 1.0)[:, None]
    spread = float(w @ np.sum((points - centre[cell]) ** 2, axis=1))
    bound = np.sqrt(3.0) / (2.0 * sigma**2) * spread
    keep = mass > 0  # cells of zero-weight samples add nothing
    return Compressed(centre[keep], mass[keep], len(points), float(h), float(sigma), float(bound))


def compress(points: np.ndarray, weights: np.ndarray, sigma: float, tolerance: float = TOLERANCE) -> Compressed | None:
    """The coarsest compression (cells of CELL_FRACTIONS x sigma) whose bound is within ``tolerance`` and
    that keeps at most 1 / MIN_RATIO of the samples; None when there are fewer than MIN_SAMPLES samples or
    no cell size qualifies (the samples are then used as they are)."""
    if len(points) < MIN_SAMPLES:
        return None
    for fraction in CELL_FRACTIONS:
        c = compress_at(points, weights, sigma, fraction * sigma)
        if c.bound <= tolerance:
            return c if len(c.points) * MIN_RATIO <= len(points) else None
    return None
