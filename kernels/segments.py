"""Exact distances between line segments and triangles (Numba), for the clearance verdict.

The distance between a segment [a, b] and a triangle is 0 where the segment crosses the
triangle (Moller-Trumbore with the segment parameter in [0, 1]); otherwise the minimum of
the two endpoints to the triangle (closest point on a triangle, Ericson 5.1.5) and the
segment to each of the three triangle edges (closest points of two segments, Ericson
5.1.9). Every case is exact up to float64 rounding. Lengths in the caller's units.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

EPS = 1e-300


@njit(cache=True, inline="always")
def _closest_on_triangle(p, a, b, c):
    """Closest point to p on triangle (a, b, c) (Ericson's Voronoi-region method)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    den = va + vb + vc
    if abs(den) < EPS:  # degenerate triangle: the caller's edge tests find the closest point
        return a
    return a + ab * (vb / den) + ac * (vc / den)


@njit(cache=True, inline="always")
def _segment_segment(p1, q1, p2, q2):
    """Parameters (s, t) of the closest points p1 + s (q1 - p1) and p2 + t (q2 - p2)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= EPS and e <= EPS:
        return 0.0, 0.0
    if a <= EPS:
        return 0.0, min(max(f / e, 0.0), 1.0)
    c = d1 @ r
    if e <= EPS:
        return min(max(-c / a, 0.0), 1.0), 0.0
    b = d1 @ d2
    den = a * e - b * b
    s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > EPS * max(a * e, 1.0) else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t, s = 0.0, min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return s, t


@njit(cache=True, inline="always")
def _crossing(a, b, v0, v1, v2):
    """Segment parameter in [0, 1] where [a, b] crosses the triangle, or -1."""
    d = b - a
    e1, e2 = v1 - v0, v2 - v0
    h = np.cross(d, e2)
    det = e1 @ h
    if abs(det) < 1e-14 * max(np.sqrt((d @ d) * (e1 @ e1) * (e2 @ e2)), EPS):
        return -1.0  # parallel to the plane: the edge cases find any contact
    s = a - v0
    u = (s @ h) / det
    if u < 0.0 or u > 1.0:
        return -1.0
    q = np.cross(s, e1)
    v = (d @ q) / det
    if v < 0.0 or u + v > 1.0:
        return -1.0
    t = (e2 @ q) / det
    return t if 0.0 <= t <= 1.0 else -1.0


@njit(cache=True, nogil=True)
def segment_triangle(a, b, v0, v1, v2):
    """(distance, segment parameter u, closest point on the triangle) for one segment and one triangle."""
    t = _crossing(a, b, v0, v1, v2)
    if t >= 0.0:
        return 0.0, t, a + t * (b - a)
    best, bu, bq = np.inf, 0.0, v0
    for u in (0.0, 1.0):
        p = a + u * (b - a)
        q = _closest_on_triangle(p, v0, v1, v2)
        dist = np.sqrt(np.sum((p - q) ** 2))
        if dist < best:
            best, bu, bq = dist, u, q
    for k in range(3):
        e0 = v0 if k == 0 else (v1 if k == 1 else v2)
        e1 = v1 if k == 0 else (v2 if k == 1 else v0)
        s, w = _segment_segment(a, b, e0, e1)
        p = a + s * (b - a)
        q = e0 + w * (e1 - e0)
        dist = np.sqrt(np.sum((p - q) ** 2))
        if dist < best:
            best, bu, bq = dist, s, q
    return best, bu, bq


@njit(cache=True, parallel=True, nogil=True)
def segments_to_triangles(A, B, V, F, offsets, candidates):
    """For segment i, the smallest distance to the triangles ``candidates[offsets[i]:offsets[i+1]]``
    (CSR lists of face indices into F): distance (n,), segment parameter (n,), closest point (n, 3).
    A segment with no candidate gets distance inf."""
    n = A.shape[0]
    dist = np.full(n, np.inf)
    par = np.zeros(n)
    closest = np.zeros((n, 3))
    for i in prange(n):
        a, b = A[i], B[i]
        for j in range(offsets[i], offsets[i + 1]):
            f = candidates[j]
            d, u, q = segment_triangle(a, b, V[F[f, 0]], V[F[f, 1]], V[F[f, 2]])
            if d < dist[i]:
                dist[i], par[i], closest[i] = d, u, q
    return dist, par, closest
