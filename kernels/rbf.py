"""Euclidean RBF kernel sums of the E-MMD objective, with analytic gradients.

k(a, b) = exp(-|a - b|^2 / (2 sigma^2)); sigma is a length (never squared).

Conventions (float64 throughout):
- positions are 3-vectors; 2-D domains pad with z = 0 (the kernel is unchanged);
- trajectory points ``X`` are (N, 3), row per point;
- samples are given *transposed*, ``Wt`` (3, M), so the inner loops stream
  contiguous coordinate arrays (measured 1.6x faster than rows on this machine);
- weights ``p`` (M,) are non-negative and sum to one.

Every function is parallel over its outer index and uses O(N + M) memory.
Pairs farther apart than ``CUTOFF_SIGMAS`` bandwidths count as exactly zero
(their kernel value is below 2.3e-16, under float64 rounding of sums that hold
the diagonal terms k(x, x) = 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from emmd_cli.kernels.common import CUTOFF_HALF_R2, JIT, box_distance2, rbf_value


@njit(**JIT)
def self_sum_grad(Xt, nblocks, sigma):
    """S = sum_a sum_b k(x_a, x_b) over ordered pairs (diagonal included), and dS/dx.

    Uses the symmetry k(a, b) = k(b, a): only the N(N-1)/2 pairs b > a are
    evaluated. Rows go round-robin to ``nblocks`` tasks, each with a private
    gradient buffer, so threads never write the same memory.
    ``Xt`` is (3, N); returns (S, grad) with grad of shape (N, 3).
    """
    n = Xt.shape[1]
    x0, x1, x2 = Xt[0], Xt[1], Xt[2]
    inv2s2 = 0.5 / (sigma * sigma)
    c = 2.0 / (sigma * sigma)  # (a, b) and (b, a) both count
    partial = np.zeros(nblocks)
    gbuf = np.zeros((nblocks, 3, n))
    for blk in prange(nblocks):
        acc = 0.0
        for a in range(blk, n, nblocks):
            ya0, ya1, ya2 = x0[a], x1[a], x2[a]
            ga0 = 0.0
            ga1 = 0.0
            ga2 = 0.0
            for b in range(a + 1, n):
                d0 = ya0 - x0[b]
                d1 = ya1 - x1[b]
                d2 = ya2 - x2[b]
                kv = rbf_value(d0 * d0 + d1 * d1 + d2 * d2, inv2s2)
                acc += kv
                kc = c * kv
                ga0 += kc * d0
                ga1 += kc * d1
                ga2 += kc * d2
                gbuf[blk, 0, b] += kc * d0
                gbuf[blk, 1, b] += kc * d1
                gbuf[blk, 2, b] += kc * d2
            gbuf[blk, 0, a] -= ga0
            gbuf[blk, 1, a] -= ga1
            gbuf[blk, 2, a] -= ga2
        partial[blk] = acc
    grad = np.zeros((n, 3))
    for blk in range(nblocks):
        for k in range(3):
            for a in range(n):
                grad[a, k] += gbuf[blk, k, a]
    return n + 2.0 * partial.sum(), grad


@njit(**JIT)
def cross_sum_grad(X, Wt, p, blo, bhi, bstart, sigma):
    """C = sum_a sum_j p_j k(x_a, w_j) and dC/dx_a for every trajectory point.

    ``X`` (N, 3); samples ``Wt`` (3, M) in block order with blocks
    ``bstart[i]:bstart[i+1]`` and their bounding boxes ``blo``/``bhi`` (3, B)
    (see :func:`sample_blocks`). A block whose box is farther than
    ``CUTOFF_SIGMAS`` bandwidths from x_a is skipped: each of its terms is below
    2.3e-16 p_j, under float64 rounding, so the sum is exact to rounding.
    O(N M) kernel evaluations at most, parallel over a.
    """
    n = X.shape[0]
    nb = blo.shape[1]
    w0, w1, w2 = Wt[0], Wt[1], Wt[2]
    inv2s2 = 0.5 / (sigma * sigma)
    inv_s2 = 1.0 / (sigma * sigma)
    rows = np.zeros(n)
    grad = np.zeros((n, 3))
    for a in prange(n):
        xa0, xa1, xa2 = X[a, 0], X[a, 1], X[a, 2]
        acc = 0.0
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for b in range(nb):
            if box_distance2(xa0, xa1, xa2, blo, bhi, b) * inv2s2 > CUTOFF_HALF_R2:
                continue
            lo, hi = bstart[b], bstart[b + 1]  # slices: indices from 0, which Numba knows are not negative,
            u0, u1, u2, q = w0[lo:hi], w1[lo:hi], w2[lo:hi], p[lo:hi]  # so no wraparound test: it vectorizes
            for j in range(hi - lo):
                d0 = xa0 - u0[j]
                d1 = xa1 - u1[j]
                d2 = xa2 - u2[j]
                kv = q[j] * rbf_value(d0 * d0 + d1 * d1 + d2 * d2, inv2s2)
                acc += kv
                g0 += kv * d0
                g1 += kv * d1
                g2 += kv * d2
        rows[a] = acc
        grad[a, 0] = -inv_s2 * g0
        grad[a, 1] = -inv_s2 * g1
        grad[a, 2] = -inv_s2 * g2
    return rows.sum(), grad


@njit(**JIT)
def sample_sum(Wt, p, blo, bhi, bstart, sigma):
    """Constant term sum_j sum_j' p_j p_j' k(w_j, w_j'), diagonal included.

    Parallel over samples j; pairs j' > j only (symmetry), block skipping as in
    :func:`cross_sum_grad`. Memory stays O(M).
    """
    m = Wt.shape[1]
    nb = blo.shape[1]
    w0, w1, w2 = Wt[0], Wt[1], Wt[2]
    inv2s2 = 0.5 / (sigma * sigma)
    rows = np.zeros(m)
    for j in prange(m):
        y0, y1, y2 = w0[j], w1[j], w2[j]
        acc = 0.0
        for b in range(nb):
            if bstart[b + 1] <= j + 1:
                continue
            if box_distance2(y0, y1, y2, blo, bhi, b) * inv2s2 > CUTOFF_HALF_R2:
                continue
            lo, hi = max(bstart[b], j + 1), bstart[b + 1]
            u0, u1, u2, q = w0[lo:hi], w1[lo:hi], w2[lo:hi], p[lo:hi]  # see cross_sum_grad
            for i in range(hi - lo):
                d0 = y0 - u0[i]
                d1 = y1 - u1[i]
                d2 = y2 - u2[i]
                acc += q[i] * rbf_value(d0 * d0 + d1 * d1 + d2 * d2, inv2s2)
        rows[j] = p[j] * (p[j] + 2.0 * acc)
    return rows.sum()
