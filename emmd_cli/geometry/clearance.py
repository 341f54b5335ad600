"""Distances for the clearance constraint, in the solver's internal units, and where they are taken.

:class:`SurfaceDistance`, the solver's smooth signed distance to a surface known by dense
samples with outward normals:

With the k nearest samples s_k (normals n_k) of a point p and soft-min weights
w_k = softmax(-|p - s_k| / tau): u = soft-min of |p - s_k| (smooth where a hard
minimum has kinks that stall line searches), h = sum w_k (p - s_k).n_k (signed
height over the local tangent planes), distance = u tanh(h / tau). Inside a body
it is negative, so a point that slipped into a thin part is pushed out instead of
resting on the part's axis, where an unsigned distance peaks. tau is half the
median sample spacing. Lengths in whatever units the samples are given. The arithmetic is
:func:`emmd_cli.kernels.softmin.smooth_distance`.

:class:`ExactSurface`: the exact signed distance to the mesh's triangles (negative inside,
:class:`emmd_cli.geometry.proximity.MeshQuery`), used by the restoration after the solve and by the
verdict. Both offer ``freeze(X)``: the linearization at X from then on.

:func:`clearance_points`: the waypoints, and on each segment t -> t+1 the point at parameter
u_t (the midpoint by default; the restoration uses each segment's point nearest the mesh).
"""

from __future__ import annotations

import copy

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli.kernels.softmin import smooth_distance

NEIGHBOURS = 6


def clearance_points(P: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
    """Waypoints and one point per segment, (1 - u_t) P_t + u_t P_{t+1} (u = 1/2 by default):
    (2T - 1, 3). A straight flight between waypoints may not cut a thin part."""
    u = np.full(len(P) - 1, 0.5) if u is None else u
    return np.vstack([P, (1.0 - u)[:, None] * P[:-1] + u[:, None] * P[1:]])


def waypoint_gradient(g: np.ndarray, T: int, u: np.ndarray | None = None) -> np.ndarray:
    """The gradient in the T waypoints of a function of :func:`clearance_points` with gradient g."""
    u = np.full(T - 1, 0.5) if u is None else u
    out = g[:T].copy()
    out[:-1] += (1.0 - u)[:, None] * g[T:]
    out[1:] += u[:, None] * g[T:]
    return out


class _Linearizable:
    """``freeze(X)``: from then on the first-order model at X (None: the exact function again)."""

    _lin = None

    def freeze(self, X: np.ndarray | None) -> None:
        self._lin = None
        if X is not None:
            d, g = self(X)
            self._lin = (np.array(X, dtype=float), d.copy(), g.copy())

    def _linear(self, X: np.ndarray):
        X0, d0, g0 = self._lin
        return d0 + np.einsum("tj,tj->t", g0, X - X0), g0


class ExactSurface(_Linearizable):
    """``dist, grad = surface(X)``: exact signed distance to a mesh for internal points X (n, 3),
    x_internal = (x - centre) / scale; ``unsigned(X)`` without the sign."""

    def __init__(self, query, centre: np.ndarray, scale: float):
        self.query, self.centre, self.scale = query, np.asarray(centre, dtype=float), float(scale)

    def unsigned(self, X: np.ndarray) -> np.ndarray:
        return self.query.distance(X * self.scale + self.centre) / self.scale

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._lin is not None:
            return self._linear(X)
        d, g = self.query.signed(X * self.scale + self.centre)
        return d / self.scale, g


class SurfaceDistance(_Linearizable):
    """``dist, grad = surface(X)`` for points X (n, 3); ``freeze(X)`` switches to the linearization at X.
    ``inside(X) -> (n,) bool``: the exact inside test (None: a point cloud, nothing inside)."""

    def __init__(self, points: np.ndarray, inside=None):
        self.points = np.ascontiguousarray(points, dtype=float)
        self.inside = inside
        # leaves of 64 on sliding-midpoint splits: 3x faster queries than the default tree, measured on
        # the turbine (benchmarks/robustness.py)
        self.tree = cKDTree(self.points, leafsize=64, balanced_tree=False, compact_nodes=False)
        probe = self.points[:: max(1, len(self.points) // 2000)]
        self.spacing = float(np.median(self.tree.query(probe, k=2)[0][:, 1]))
        self.tau = 0.5 * self.spacing
        self._key = None

    def copy(self) -> "SurfaceDistance":
        """The same surface (tree shared) with its own cache and linearization: one per concurrent solve."""
        twin = copy.copy(self)
        twin._key, twin._lin = None, None
        return twin

    def unsigned(self, X: np.ndarray) -> np.ndarray:
        """Distance to the nearest sample (no smoothing, no sign)."""
        return self.tree.query(X)[0]

    def near(self, X: np.ndarray, r: float) -> np.ndarray:
        """Whether a sample lies within r of each point (a bounded search: much faster than distances)."""
        return np.isfinite(self.tree.query(X, distance_upper_bound=r)[0])

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._lin is not None:
            return self._linear(X)
        key = X.tobytes()
        if self._key == key:
            return self._val
        d, idx = self.tree.query(X, k=NEIGHBOURS)
        u, g = smooth_distance(np.ascontiguousarray(X, dtype=float), self.points, idx, d, self.tau)
        if self.inside is not None:
            sign = np.where(self.inside(X), -1.0, 1.0)
            u, g = sign * u, sign[:, None] * g
        self._key, self._val = key, (u, g)
        return self._val

    def margin(self) -> float:
        """The part of the smooth distance's excess over the nearest sample's distance that is known in advance,
        tau log k (see the module docstring)."""
        return self.tau * float(np.log(NEIGHBOURS))
