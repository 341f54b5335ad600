"""Exact geometry of a triangle mesh: closest points, distances, inside/outside, segment distances.

- :func:`closest_on_triangles`: NumPy closest point on triangles (Ericson, Real-Time Collision
  Detection 5.1.5), broadcasting; the mesh baselines use it on a few candidate triangles.
- :class:`MeshQuery`: queries that scale to millions of faces: point-mesh distance through
  libigl's AABB tree, inside/outside from the generalized winding number (libigl's fast winding
  number: w > 1/2 is inside, which holds for triangle soups, open and self-intersecting meshes),
  and the exact distance of line segments to the mesh (:mod:`emmd_cli.kernels.segments` on the
  triangles a k-d tree of face centres shortlists).

The solver's inner loop uses a smooth distance to dense surface samples
(:mod:`emmd_cli.geometry.clearance`); this module checks and repairs results exactly. Lengths in the
mesh's units.
"""

from __future__ import annotations

from functools import cached_property

import igl
import numpy as np
from scipy.spatial import cKDTree

from emmd_cli.kernels.segments import segments_to_triangles

INSIDE = 0.5  # generalized winding number above which a point is inside the body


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


class MeshQuery:
    """Exact queries on one mesh (vertices (n, 3), faces (m, 3)); trees are built on first use."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.V = np.ascontiguousarray(vertices, dtype=np.float64)
        self.F = np.ascontiguousarray(faces, dtype=np.int64)

    @cached_property
    def _aabb(self):
        tree = igl.AABB()
        tree.init(self.V, self.F)
        return tree

    @cached_property
    def _winding(self):
        tree = igl.FastWindingNumberBVH()
        tree.init(self.V, self.F)
        return tree

    @cached_property
    def _centres(self) -> tuple[cKDTree, np.ndarray]:
        tri = self.V[self.F]
        c = tri.mean(axis=1)
        return cKDTree(c), np.max(np.linalg.norm(tri - c[:, None], axis=2), axis=1)

    def closest(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (n,) of each point to the nearest triangle and that nearest point (n, 3)."""
        X = np.ascontiguousarray(np.reshape(X, (-1, 3)), dtype=np.float64)
        if len(X) == 0:
            return np.zeros(0), np.zeros((0, 3))
        d2, _, C = self._aabb.squared_distance(self.V, self.F, X)
        return np.sqrt(np.maximum(d2, 0.0)), C

    def distance(self, X: np.ndarray) -> np.ndarray:
        return self.closest(X)[0]

    def winding(self, X: np.ndarray) -> np.ndarray:
        """Generalized winding number of each point (1 inside a closed outward body, 0 outside): libigl's fast
        winding number on a hierarchy built once (the same numbers as ``igl.fast_winding_number``)."""
        X = np.ascontiguousarray(np.reshape(X, (-1, 3)), dtype=np.float64)
        return self._winding.winding_number(X) if len(X) else np.zeros(0)

    def inside(self, X: np.ndarray) -> np.ndarray:
        return self.winding(X) > INSIDE

    def signed(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (negative inside) and its gradient, the unit direction away from the surface
        outside and towards it inside (zero on the surface)."""
        X = np.reshape(np.asarray(X, dtype=float), (-1, 3))
        d, C = self.closest(X)
        sign = np.where(self.inside(X), -1.0, 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            grad = np.where(d[:, None] > 0, (X - C) / d[:, None], 0.0) * sign[:, None]
        return sign * d, grad

    def segments(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact distance of each segment [A_i, B_i] to the mesh, the parameter u in [0, 1] of the
        segment's closest point A + u (B - A), and the closest point on the mesh.

        Candidates: a segment's distance is at most that of its nearer endpoint, so only triangles
        within (half its length + that distance) of its midpoint can hold the minimum."""
        A = np.ascontiguousarray(np.reshape(A, (-1, 3)), dtype=np.float64)
        B = np.ascontiguousarray(np.reshape(B, (-1, 3)), dtype=np.float64)
        if len(A) == 0:
            return np.zeros(0), np.zeros(0), np.zeros((0, 3))
        ends = np.minimum(self.distance(A), self.distance(B))
        mid, half = 0.5 * (A + B), 0.5 * np.linalg.norm(B - A, axis=1)
        tree, radius = self._centres
        reach = half + ends * (1.0 + 1e-9) + 1e-12
        lists = tree.query_ball_point(mid, reach + radius.max())
        kept = [np.asarray(c, dtype=np.int64) for c in lists]
        kept = [c[np.linalg.norm(tree.data[c] - m, axis=1) <= r + radius[c]] for c, m, r in zip(kept, mid, reach)]
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in kept])]).astype(np.int64)
        candidates = np.concatenate(kept).astype(np.int64) if offsets[-1] else np.zeros(0, dtype=np.int64)
        return segments_to_triangles(A, B, self.V, self.F, offsets, candidates)


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Distance (n,) from each point to the nearest triangle (its interior, edges or corners)."""
    return MeshQuery(vertices, faces).distance(points)


class SampleQuery:
    """The :class:`MeshQuery` interface for a surface known only by samples (point clouds): distances
    to the nearest sample, nobody inside, segments checked at SEGMENT_CHECKS points each. Exact to
    the samples, not to a surface between them."""

    SEGMENT_CHECKS = 16

    def __init__(self, points: np.ndarray):
        self.tree = cKDTree(np.asarray(points, dtype=float))

    def closest(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.reshape(np.asarray(X, dtype=float), (-1, 3))
        d, i = self.tree.query(X)
        return d, self.tree.data[i]

    def distance(self, X: np.ndarray) -> np.ndarray:
        return self.closest(X)[0]

    def inside(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(len(np.reshape(X, (-1, 3))), dtype=bool)

    def signed(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.reshape(np.asarray(X, dtype=float), (-1, 3))
        d, C = self.closest(X)
        with np.errstate(invalid="ignore", divide="ignore"):
            return d, np.where(d[:, None] > 0, (X - C) / d[:, None], 0.0)

    def segments(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = np.linspace(0.0, 1.0, self.SEGMENT_CHECKS + 1)
        X = A[:, None] + u[None, :, None] * (B - A)[:, None]
        d, C = self.closest(X.reshape(-1, 3))
        d, C = d.reshape(len(A), -1), C.reshape(len(A), -1, 3)
        k = np.argmin(d, axis=1)
        rows = np.arange(len(A))
        return d[rows, k], u[k], C[rows, k]
