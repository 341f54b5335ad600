"""The smooth signed distance of :class:`emmd_cli.geometry.clearance.SurfaceDistance` from its k nearest
samples, and its gradient, in one pass per point.

With the k nearest samples s_k (normals n_k, distances d_k ascending) of a point p:
w_k = softmax(-d_k / tau), u = d_0 - tau log sum_k exp(-(d_k - d_0) / tau) (the soft minimum of the
d_k), h = sum_k w_k (p - s_k).n_k, distance = u tanh(h / tau). The gradient uses dw_k/dp =
w_k (gu - unit_k) / tau with gu = sum_k w_k unit_k. Serial: one call holds a few hundred points
(the clearance points of one trajectory), where threads cost more than they save.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MIN_DISTANCE = 1e-12  # a point on a sample: unit vectors from a distance of at least this


@njit(cache=True, nogil=True)
def smooth_distance(X, points, normals, idx, d, tau):
    """Distance (n,) and gradient (n, 3) at the points X (n, 3) from their neighbours ``idx`` (n, k)
    at distances ``d`` (n, k, ascending) among ``points`` with ``normals`` (m, 3); ``tau`` a length."""
    n, k = idx.shape
    dist = np.empty(n)
    grad = np.empty((n, 3))
    w = np.empty(k)
    hk = np.empty(k)
    unit = np.empty((k, 3))
    for i in range(n):
        d0 = max(d[i, 0], MIN_DISTANCE)
        total = 0.0
        for j in range(k):
            dj = max(d[i, j], MIN_DISTANCE)
            w[j] = np.exp(-(dj - d0) / tau)
            total += w[j]
            s = idx[i, j]
            h = 0.0
            for c in range(3):
                diff = X[i, c] - points[s, c]
                unit[j, c] = diff / dj
                h += diff * normals[s, c]
            hk[j] = h
        u = d0 - tau * np.log(total)
        gu = np.zeros(3)
        hsum = 0.0
        for j in range(k):
            w[j] /= total
            hsum += w[j] * hk[j]
            for c in range(3):
                gu[c] += w[j] * unit[j, c]
        th = np.tanh(hsum / tau)
        scale = u * (1.0 - th * th) / tau
        for c in range(3):
            gh = 0.0
            for j in range(k):
                gh += w[j] * normals[idx[i, j], c] + w[j] * hk[j] * (gu[c] - unit[j, c]) / tau
            grad[i, c] = th * gu[c] + scale * gh
        dist[i] = u * th
    return dist, grad
