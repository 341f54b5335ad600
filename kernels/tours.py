"""Numba loops behind the initial tours (:mod:`emmd_cli.initial`): farthest-point order, the
nearest-neighbour tour and 2-opt, over points (n, d) in k-d blocks (``perm``, ``starts``: block b
holds perm[starts[b]:starts[b + 1]]).

Blocks that cannot hold a better point are skipped (exact). Squared distances add their terms in
NumPy's pairwise order (:func:`sum_sq`), so results equal those of plain dense NumPy code, ties
included (tests/test_scale_outside.py). Distances ``D``: an (n, n) chord matrix, or (0, 0) for
Euclidean distances computed on the fly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

GROUP = 32  # consecutive blocks per group (farthest-point sampling)
TWO_OPT_MIN_GAIN = 1e-12


@njit(cache=True, nogil=True)
def _boxes(P, perm, starts):
    """Bounding boxes (lo, hi), each (B, d), of the blocks of :func:`_kd_blocks`."""
    nb, d = len(starts) - 1, P.shape[1]
    lo, hi = np.full((nb, d), np.inf), np.full((nb, d), -np.inf)
    for b in range(nb):
        for r in range(starts[b], starts[b + 1]):
            for k in range(d):
                lo[b, k] = min(lo[b, k], P[perm[r], k])
                hi[b, k] = max(hi[b, k], P[perm[r], k])
    return lo, hi


@njit(cache=True, inline="always")
def sum_sq(X, u, Y, v):
    """sum_k (X[u, k] - Y[v, k])^2, added in NumPy's order so that it equals ``np.sum((X[u] - Y[v]) ** 2)``
    (and a row of ``np.sum((X - Y[v]) ** 2, axis=1)``) bit for bit: in turn below 8 terms, else pairwise."""
    d = X.shape[1]
    if d < 8:
        s = 0.0
        for k in range(d):
            e = X[u, k] - Y[v, k]
            s += e * e
        return s
    if d <= 128:
        return _block_sum_sq(X[u], Y[v], 0, d)
    return _halves_sum_sq(X[u], Y[v])


@njit(cache=True, nogil=True)
def _block_sum_sq(x, y, i0, n):
    """NumPy's pairwise sum of (x[i] - y[i])^2 for i0 <= i < i0 + n, 8 <= n <= 128: eight interleaved
    partial sums combined as a tree, then the last n % 8 terms in turn."""
    r0, r1, r2, r3 = _sq(x, y, i0), _sq(x, y, i0 + 1), _sq(x, y, i0 + 2), _sq(x, y, i0 + 3)
    r4, r5, r6, r7 = _sq(x, y, i0 + 4), _sq(x, y, i0 + 5), _sq(x, y, i0 + 6), _sq(x, y, i0 + 7)
    end = i0 + n - n % 8
    for i in range(i0 + 8, end, 8):
        r0, r1, r2, r3 = r0 + _sq(x, y, i), r1 + _sq(x, y, i + 1), r2 + _sq(x, y, i + 2), r3 + _sq(x, y, i + 3)
        r4, r5, r6, r7 = r4 + _sq(x, y, i + 4), r5 + _sq(x, y, i + 5), r6 + _sq(x, y, i + 6), r7 + _sq(x, y, i + 7)
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(end, i0 + n):
        s += _sq(x, y, i)
    return s


@njit(cache=True, nogil=True)
def _halves_sum_sq(x, y):
    """NumPy's sum above 128 terms: that of the first half (rounded down to a multiple of 8) plus that
    of the rest, recursively, down to blocks (:func:`_block_sum_sq`). The recursion is walked with a
    stack, as Numba cannot cache recursive functions (numba issue 6061)."""
    lo, size = np.empty(64, dtype=np.int64), np.empty(64, dtype=np.int64)
    left, has_left = np.empty(64), np.zeros(64, dtype=np.bool_)
    top, lo[0], size[0] = 0, 0, len(x)
    while True:
        if size[top] > 128:  # a new node: its first half next
            lo[top + 1], size[top + 1], has_left[top + 1] = lo[top], _first_half(size[top]), False
            top += 1
            continue
        v = _block_sum_sq(x, y, lo[top], size[top])
        top -= 1
        while top >= 0 and has_left[top]:  # a second half done: the node's sum is done too
            v = left[top] + v
            top -= 1
        if top < 0:
            return v
        h = _first_half(size[top])  # a first half done: then the second
        left[top], has_left[top] = v, True
        lo[top + 1], size[top + 1], has_left[top + 1] = lo[top] + h, size[top] - h, False
        top += 1


@njit(cache=True, nogil=True)
def _first_half(n):
    """Length of the first half where NumPy splits a sum of n > 128 terms."""
    return n // 2 - (n // 2) % 8


@njit(cache=True, nogil=True)
def _sq(x, y, i):
    """(x[i] - y[i])^2."""
    e = x[i] - y[i]
    return e * e


@njit(cache=True, nogil=True)
def _box_distance2(P, u, lo, hi, b, near):
    """Squared distance from point P[u] to box b of (lo, hi) (0 inside); ``near`` (1, d) receives the
    box's point nearest to P[u]. Each term is at most that of any point v in the box, and rounding is
    monotone, so it is at most sum_sq(P, u, P, v)."""
    for k in range(P.shape[1]):
        near[0, k] = min(max(P[u, k], lo[b, k]), hi[b, k])
    return sum_sq(P, u, near, 0)


@njit(cache=True, nogil=True)
def farthest_point_order(P, perm, starts, first, count):
    """Farthest-point order (indices into P) of ``count`` points from ``first``: each next point has the
    largest squared distance to those chosen, the lowest index among ties (as np.argmax).

    Blocks (perm, starts: :func:`_kd_blocks`) and groups of GROUP consecutive blocks keep their largest
    squared distance and its point; one whose bounding box is at least that far from the new point is
    skipped, as no distance in it can drop (exact, see :func:`_box_distance2`).
    """
    nb = len(starts) - 1
    lo, hi = _boxes(P, perm, starts)
    gstarts = np.append(np.arange(0, nb, GROUP), nb)
    glo, ghi = _group_boxes(lo, hi, gstarts)
    dist = np.full(len(P), np.inf)  # by position in perm
    near = np.empty((1, P.shape[1]))
    bmax, gmax = np.full(nb, np.inf), np.full(len(gstarts) - 1, np.inf)
    barg, garg = np.zeros(nb, dtype=np.int64), np.zeros(len(gstarts) - 1, dtype=np.int64)  # points
    order = np.empty(count, dtype=np.int64)
    u = first
    for i in range(count):
        order[i] = u
        best, arg = -1.0, -1
        for g in range(len(gstarts) - 1):
            if _box_distance2(P, u, glo, ghi, g, near) < gmax[g]:
                gmax[g], garg[g] = -1.0, -1
                for b in range(gstarts[g], gstarts[g + 1]):
                    if _box_distance2(P, u, lo, hi, b, near) < bmax[b]:
                        bmax[b], barg[b] = _update_block(P, perm, u, dist, starts[b], starts[b + 1])
                    if bmax[b] > gmax[g] or (bmax[b] == gmax[g] and barg[b] < garg[g]):
                        gmax[g], garg[g] = bmax[b], barg[b]
            if gmax[g] > best or (gmax[g] == best and garg[g] < arg):
                best, arg = gmax[g], garg[g]
        u = arg
    return order


@njit(cache=True, nogil=True)
def _group_boxes(lo, hi, gstarts):
    """Bounding boxes of groups of consecutive boxes (group g: boxes gstarts[g]..gstarts[g + 1] - 1)."""
    ng = len(gstarts) - 1
    glo, ghi = np.empty((ng, lo.shape[1])), np.empty((ng, lo.shape[1]))
    for g in range(ng):
        for k in range(lo.shape[1]):
            glo[g, k] = lo[gstarts[g]:gstarts[g + 1], k].min()
            ghi[g, k] = hi[gstarts[g]:gstarts[g + 1], k].max()
    return glo, ghi


@njit(cache=True, nogil=True)
def _update_block(P, perm, u, dist, r0, r1):
    """dist[r] = min(dist[r], |P[perm[r]] - P[u]|^2) for r0 <= r < r1; return the largest value and
    its point (the first among ties, i.e. the lowest index)."""
    for r in range(r0, r1):
        dist[r] = min(dist[r], sum_sq(P, perm[r], P, u))
    best, row = -1.0, r0
    for r in range(r0, r1):
        if dist[r] > best:
            best, row = dist[r], r
    return best, perm[row]


@njit(cache=True, nogil=True)
def _dist(P, D, u, v):
    """Length of chord u-v: D[u, v] when a matrix is given (D.shape[0] > 0), else |P[u] - P[v]|."""
    if D.shape[0]:
        return D[u, v]
    return np.sqrt(sum_sq(P, u, P, v))


@njit(cache=True, nogil=True)
def nearest_neighbour_tour(P, D, first, perm, starts):
    """Open path from ``first``, always on to the nearest point not yet visited (lowest index among ties).

    Blocks (perm, starts: :func:`_kd_blocks`) are searched from that of the last point outwards; one
    farther than the nearest point found so far is skipped (exact: chords are at least the Euclidean
    distance, see :func:`_box_distance2`).
    """
    n, nb = len(P), len(starts) - 1
    lo, hi = _boxes(P, perm, starts)
    block = np.empty(n, dtype=np.int64)
    for b in range(nb):
        block[perm[starts[b]:starts[b + 1]]] = b
    left = np.ones(n, dtype=np.bool_)
    remaining = starts[1:] - starts[:-1]
    near = np.empty((1, P.shape[1]))
    order = np.empty(n, dtype=np.int64)
    order[0] = first
    left[first] = False
    remaining[block[first]] -= 1
    for s in range(1, n):
        u = order[s - 1]
        best, nxt = np.inf, -1
        for t in range(2 * nb):
            b = block[u] + (t + 1) // 2 if t % 2 else block[u] - t // 2
            if b < 0 or b >= nb or remaining[b] == 0 or np.sqrt(_box_distance2(P, u, lo, hi, b, near)) > best:
                continue
            for r in range(starts[b], starts[b + 1]):
                v = perm[r]
                if left[v]:
                    dv = _dist(P, D, u, v)
                    if dv < best or (dv == best and v < nxt):
                        best, nxt = dv, v
        order[s] = nxt
        left[nxt] = False
        remaining[block[nxt]] -= 1
    return order


@njit(cache=True, nogil=True)
def _distances_from(P, D, u, order, j0, out):
    """out[j] = chord u-order[j] for j >= j0."""
    if D.shape[0]:
        for j in range(j0, len(order)):
            out[j] = D[u, order[j]]
    else:
        for j in range(j0, len(order)):
            out[j] = _dist(P, D, u, order[j])


@njit(cache=True, nogil=True)
def _gain(P, D, order, i, j, dab):
    """Shortening of the open path when order[i..j] is reversed: |a b| + |c e| - |a c| - |b e| for
    a, b, c, e = order[i-1], order[i], order[j], order[j+1] (dab = |a b|; no e when j is the end)."""
    b, c = order[i], order[j]
    dnext = nnext = 0.0
    if j + 1 < len(order):
        dnext = _dist(P, D, c, order[j + 1])
        nnext = _dist(P, D, b, order[j + 1])
    return dab + dnext - _dist(P, D, order[i - 1], c) - nnext


@njit(cache=True, nogil=True)
def _reverse(order, i, j):
    """Reverse order[i..j] in place."""
    while i < j:
        order[i], order[j] = order[j], order[i]
        i += 1
        j -= 1


@njit(cache=True, nogil=True)
def two_opt(P, D, order, passes):
    """2-opt on the open path ``order`` (in place; the first point stays): for each i in turn, the
    reversal of order[i..j] with the largest gain (as :func:`_gain`, same arithmetic) over all j > i
    (the lowest j among ties) is applied if it gains more than TWO_OPT_MIN_GAIN; at most ``passes``
    passes, until one changes nothing. O(n^2) time a pass, O(n) memory."""
    n = len(order)
    edge = np.zeros(n)  # edge[j]: chord order[j]-order[j+1]; edge[n-1] = 0 (the path ends)
    for j in range(n - 1):
        edge[j] = _dist(P, D, order[j], order[j + 1])
    da, db = np.empty(n), np.zeros(n + 1)  # chords from order[i-1], order[i]; db[n] = 0 (no next point)
    for _ in range(passes):
        improved = False
        for i in range(1, n - 1):
            _distances_from(P, D, order[i - 1], order, i + 1, da)
            _distances_from(P, D, order[i], order, i + 2, db)
            dab = edge[i - 1]
            best, bj = -np.inf, -1
            for j in range(i + 1, n):
                g = dab + edge[j] - da[j] - db[j + 1]
                if g > best:
                    best, bj = g, j
            if best > TWO_OPT_MIN_GAIN:
                _reverse(order, i, bj)
                for k in range(i - 1, min(bj + 1, n - 1)):
                    edge[k] = _dist(P, D, order[k], order[k + 1])
                improved = True
        if not improved:
            break


@njit(cache=True, nogil=True)
def two_opt_near(P, D, order, near, passes):
    """:func:`two_opt` with the j of each i limited to reversals that make order[i-1] the neighbour of
    one of its ``near`` points, or order[i] that of one of its own, or that reverse the tail: O(n k) a pass.
    ``near`` (n, k): indices of each point's nearest points."""
    n = len(order)
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    for _ in range(passes):
        improved = False
        for i in range(1, n - 1):
            a, b = order[i - 1], order[i]
            dab = _dist(P, D, a, b)
            best, bj = _gain(P, D, order, i, n - 1, dab), n - 1
            for k in range(near.shape[1]):
                for j in (pos[near[a, k]], pos[near[b, k]] - 1):
                    if i < j < n - 1:
                        g = _gain(P, D, order, i, j, dab)
                        if g > best:
                            best, bj = g, j
            if best > TWO_OPT_MIN_GAIN:
                _reverse(order, i, bj)
                pos[order[i:bj + 1]] = np.arange(i, bj + 1)
                improved = True
        if not improved:
            break
