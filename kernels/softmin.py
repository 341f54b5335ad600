"""The smooth surface distance of :class:`emmd_cli.geometry.clearance.SurfaceDistance` from its k nearest
samples, and its gradient, in one pass per point.

With the k nearest samples s_j of a point p at distances d_j (ascending): the soft minimum
u = d_0 - tau log(sum_j exp(-(d_j - d_0) / tau)), which lies in [d_0 - tau log k, d_0]: at most tau log k
below the nearest sample's distance d_0, never above it. Its gradient is sum_j w_j (p - s_j) / d_j with
w_j = softmax(-d_j / tau). With the samples' outward normals n_j it also returns the least height
min_j (p - s_j).n_j of the point over their tangent planes: positive, the point lies in front of all of
them (outside, as far as the samples can tell). Serial: one call holds a few
hundred points (the clearance points of one trajectory), where threads cost more than they save.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MIN_DISTANCE = 1e-12  # a point on a sample: unit vectors from a distance of at least this


@njit(cache=True, nogil=True)
def smooth_distance(X, points, normals, idx, d, tau):
    """Distance (n,), gradient (n, 3) and least tangent-plane height (n,) at the points X (n, 3) from their
    neighbours ``idx`` (n, k) at distances ``d`` (n, k, ascending) among ``points`` (m, 3) with ``normals``
    (m, 3); ``tau`` a length."""
    n, k = idx.shape
    dist = np.empty(n)
    grad = np.empty((n, 3))
    height = np.empty(n)
    w = np.empty(k)
    for i in range(n):
        d0 = max(d[i, 0], MIN_DISTANCE)
        total = 0.0
        for j in range(k):
            w[j] = np.exp(-(max(d[i, j], MIN_DISTANCE) - d0) / tau)
            total += w[j]
        dist[i] = d0 - tau * np.log(total)
        for c in range(3):
            grad[i, c] = 0.0
        low = np.inf
        for j in range(k):
            dj = max(d[i, j], MIN_DISTANCE)
            s = idx[i, j]
            h = 0.0
            for c in range(3):
                diff = X[i, c] - points[s, c]
                grad[i, c] += (w[j] / total) * diff / dj
                h += diff * normals[s, c]
            low = min(low, h)
        height[i] = low
    return dist, grad, height
