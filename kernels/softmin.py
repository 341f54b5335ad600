"""The smooth surface distance of :class:`emmd_cli.geometry.clearance.SurfaceDistance` from its k nearest
samples, and its gradient, in one pass per point.

With the k nearest samples s_j of a point p at distances d_j (ascending): the upper soft minimum
(log-mean-exp) u = d_0 - tau log((1/k) sum_j exp(-(d_j - d_0) / tau)), which lies in [d_0, d_0 + tau log k]:
never below the nearest sample's distance d_0, so never below the distance to the surface the samples lie
on. Its gradient is sum_j w_j (p - s_j) / d_j with w_j = softmax(-d_j / tau). Serial: one call holds a few
hundred points (the clearance points of one trajectory), where threads cost more than they save.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MIN_DISTANCE = 1e-12  # a point on a sample: unit vectors from a distance of at least this


@njit(cache=True, nogil=True)
def smooth_distance(X, points, idx, d, tau):
    """Distance (n,) and gradient (n, 3) at the points X (n, 3) from their neighbours ``idx`` (n, k)
    at distances ``d`` (n, k, ascending) among ``points`` (m, 3); ``tau`` a length."""
    n, k = idx.shape
    dist = np.empty(n)
    grad = np.empty((n, 3))
    w = np.empty(k)
    for i in range(n):
        d0 = max(d[i, 0], MIN_DISTANCE)
        total = 0.0
        for j in range(k):
            w[j] = np.exp(-(max(d[i, j], MIN_DISTANCE) - d0) / tau)
            total += w[j]
        dist[i] = d0 - tau * np.log(total / k)
        for c in range(3):
            grad[i, c] = 0.0
        for j in range(k):
            dj = max(d[i, j], MIN_DISTANCE)
            s = idx[i, j]
            for c in range(3):
                grad[i, c] += (w[j] / total) * (X[i, c] - points[s, c]) / dj
    return dist, grad
