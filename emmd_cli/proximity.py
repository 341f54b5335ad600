"""Exact distances from points to a triangle mesh (NumPy, chunked), for reporting clearance.

The solver's inner loop uses a k-d tree over dense surface samples instead
(:mod:`emmd_cli.robots.drone`); this module checks the result exactly.
"""

from __future__ import annotations

import numpy as np


def _segment_distance2(P, A, B):
    """Squared distance (n, F) from points P (n, 3) to segments A-B (F, 3)."""
    AB = B - A
    AP = P[:, None, :] - A[None]
    t = np.clip(np.einsum("nfk,fk->nf", AP, AB) / np.maximum(np.einsum("fk,fk->f", AB, AB), 1e-300), 0.0, 1.0)
    D = AP - t[..., None] * AB[None]
    return np.einsum("nfk,nfk->nf", D, D)


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, chunk: int = 200_000) -> np.ndarray:
    """Distance (n,) from each point to the nearest triangle (its interior, edges or corners)."""
    points = np.asarray(points, dtype=float)
    tri = vertices[faces]
    A, B, C = tri[:, 0], tri[:, 1], tri[:, 2]
    nrm = np.cross(B - A, C - A)
    nn = np.einsum("fk,fk->f", nrm, nrm)
    keep = nn > 0
    A, B, C, nrm, nn = A[keep], B[keep], C[keep], nrm[keep], nn[keep]
    out = np.full(len(points), np.inf)
    step = max(1, chunk // max(1, len(A)))
    for i in range(0, len(points), step):
        P = points[i:i + step]
        AP = P[:, None, :] - A[None]
        h = np.einsum("nfk,fk->nf", AP, nrm) / nn          # signed height / |n|^2
        Q = P[:, None, :] - h[..., None] * nrm[None]       # projection onto each plane
        # inside test: the projection is on the inner side of all three edges
        inside = np.ones(h.shape, dtype=bool)
        for U, V in ((A, B), (B, C), (C, A)):
            inside &= np.einsum("nfk,fk->nf", np.cross(V - U, Q - U[None]), nrm) >= 0
        d2 = np.where(inside, h * h * nn, np.inf)
        for U, V in ((A, B), (B, C), (C, A)):
            d2 = np.minimum(d2, _segment_distance2(P, U, V))
        out[i:i + step] = np.sqrt(d2.min(axis=1))
    return out
