"""Closest points on triangles and exact point-mesh distances (NumPy, chunked).

The one home of the closest-point-on-triangle computation (Ericson, Real-Time Collision
Detection 5.1.5), used by the exact clearance checks, the metrics and the mesh baselines.
The solver's inner loop uses a smooth distance to dense surface samples instead
(:mod:`emmd_cli.clearance`); this module checks the result exactly. Lengths in the mesh's units.
"""

from __future__ import annotations

import numpy as np


def _dot(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    return np.sum(X * Y, axis=-1)


def closest_on_triangles(p: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Closest point to p on triangle (A, B, C); all (..., 3) and broadcast against each other
    (one point against many triangles, many against one, or pair by pair). Degenerate triangles
    give their closest edge or corner."""
    p, A, B, C = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (p, A, B, C)))
    ab, ac = B - A, C - A
    ap, bp, cp = p - A, p - B, p - C
    d1, d2, d3, d4, d5, d6 = _dot(ab, ap), _dot(ac, ap), _dot(ab, bp), _dot(ac, bp), _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        den = va + vb + vc
        Q = A + ab * (vb / den)[..., None] + ac * (vc / den)[..., None]               # interior
        cases = [  # lowest priority first; later rows override
            (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), B + (C - B) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[..., None],
            (vb <= 0) & (d2 >= 0) & (d6 <= 0), A + ac * (d2 / (d2 - d6))[..., None],
            (d6 >= 0) & (d5 <= d6), C,
            (vc <= 0) & (d1 >= 0) & (d3 <= 0), A + ab * (d1 / (d1 - d3))[..., None],
            (d3 >= 0) & (d4 <= d3), B,
            (d1 <= 0) & (d2 <= 0), A,
        ]
    for mask, value in zip(cases[::2], cases[1::2]):
        Q = np.where(mask[..., None], value, Q)
    return Q


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                        chunk: int = 200_000) -> np.ndarray:
    """Distance (n,) from each point to the nearest triangle (its interior, edges or corners)."""
    points = np.asarray(points, dtype=float)
    tri = np.asarray(vertices, dtype=float)[faces]
    A, B, C = tri[:, 0], tri[:, 1], tri[:, 2]
    out = np.full(len(points), np.inf)
    step = max(1, chunk // max(1, len(A)))
    for i in range(0, len(points), step):
        P = points[i:i + step, None, :]
        d = np.linalg.norm(closest_on_triangles(P, A[None], B[None], C[None]) - P, axis=-1)
        out[i:i + step] = np.min(np.where(np.isfinite(d), d, np.inf), axis=1)
    return out
