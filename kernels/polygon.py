"""Signed distances to keep-out zones and their gradients: to a simple polygon (2-D), and to the nearest of
many axis-aligned boxes (2-D or 3-D), one pass over the edges or boxes per point.

:func:`polygon_signed`:

For each point p and polygon vertices v_0..v_{m-1} (closed: edge j runs from v_j to v_{j+1 mod m}): the
distance to the nearest edge (the first such edge among ties, as NumPy's argmin), the unit gradient
(p - q) / |p - q| from the nearest point q (zero when p lies on the boundary), and the even-odd rule for
inside (a crossing when (y_j > y) != (y_{j+1} > y) and x < the edge's x at y); inside is negative.

Not ``fastmath``: the inside test compares coordinates with the edge's crossing point, and a reassociated
product could put a point on the other side of an edge it lies on; the arithmetic is kept in the order of
:func:`emmd_cli.geometry.zones._polygon_signed_chunk`'s NumPy code, so both give the same answers.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True, nogil=True)
def polygon_signed(P, poly):
    """Signed distance (n,) of the points P (n, 2) to the polygon ``poly`` (m, 2) and its gradient (n, 2)."""
    n, m = P.shape[0], poly.shape[0]
    dist = np.empty(n)
    grad = np.empty((n, 2))
    for i in prange(n):
        x, y = P[i, 0], P[i, 1]
        best, gx, gy = np.inf, 0.0, 0.0
        crossings = 0
        for j in range(m):
            k = j + 1 if j + 1 < m else 0
            ax, ay = poly[j, 0], poly[j, 1]
            ex, ey = poly[k, 0] - ax, poly[k, 1] - ay
            rx, ry = x - ax, y - ay
            t = (rx * ex + ry * ey) / (ex * ex + ey * ey)
            t = min(max(t, 0.0), 1.0)
            dx, dy = rx - t * ex, ry - t * ey
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, gx, gy = d2, dx, dy
            by = poly[k, 1]
            if (ay > y) != (by > y):
                xc = ax + (y - ay) * (poly[k, 0] - ax) / (by - ay)
                if x < xc:
                    crossings += 1
        d = np.sqrt(best)
        sign = -1.0 if crossings % 2 == 1 else 1.0
        scale = sign / d if d > 0 else 0.0
        dist[i] = sign * d
        grad[i, 0] = gx * scale
        grad[i, 1] = gy * scale
    return dist, grad


@njit(parallel=True, cache=True, nogil=True)
def boxes_signed(P, lo, hi):
    """The least signed distance (n,) of the points P (n, d) to the boxes [lo_k, hi_k] (K, d), and its gradient
    (n, d): the box formula of :class:`emmd_cli.geometry.zones.Box` for each box (outside: the length of the
    positive parts of |x - c| - h; inside: their largest, along that axis), the first box among ties."""
    n, d = P.shape
    K = lo.shape[0]
    dist = np.empty(n)
    grad = np.zeros((n, d))
    for i in prange(n):
        q = np.empty(d)  # per point: the threads share nothing
        best, arg = np.inf, 0
        for k in range(K):
            out = 0.0
            for a in range(d):
                q[a] = abs(P[i, a] - 0.5 * (lo[k, a] + hi[k, a])) - 0.5 * (hi[k, a] - lo[k, a])
                if q[a] > 0:
                    out += q[a] * q[a]
            if out > 0:
                value = np.sqrt(out)
            else:
                value = q[0]
                for a in range(1, d):
                    value = max(value, q[a])
            if value < best:
                best, arg = value, k
        dist[i] = best
        out, top, axis = 0.0, -np.inf, 0
        for a in range(d):
            c = 0.5 * (lo[arg, a] + hi[arg, a])
            q[a] = abs(P[i, a] - c) - 0.5 * (hi[arg, a] - lo[arg, a])
            if q[a] > 0:
                out += q[a] * q[a]
            if q[a] > top:
                top, axis = q[a], a
        for a in range(d):
            side = P[i, a] - 0.5 * (lo[arg, a] + hi[arg, a])
            sgn = 1.0 if side > 0 else (-1.0 if side < 0 else 0.0)
            if out > 0:
                grad[i, a] = (q[a] / np.sqrt(out) if q[a] > 0 else 0.0) * sgn
            elif a == axis:
                grad[i, a] = sgn
    return dist, grad
