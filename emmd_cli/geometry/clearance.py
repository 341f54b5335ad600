"""Distances for the clearance constraint, in the solver's internal units, and where they are taken.

:class:`SurfaceDistance`, the solver's smooth signed distance to a surface known by dense samples:
with the k nearest samples s_j of a point p, u = the soft minimum of |p - s_j| (smooth where a hard minimum
has kinks that stall line searches; tau is half the median sample spacing;
:func:`emmd_cli.kernels.softmin.smooth_distance`), signed by the exact inside test of the mesh (libigl's
generalized winding number on a cached hierarchy, :meth:`emmd_cli.geometry.proximity.MeshQuery.inside`):
distance = u outside, -u inside, so a point that slipped into a thin part is pushed out instead of resting on
the part's axis, where an unsigned distance peaks. The test runs only for the points that lie behind the
tangent plane of one of their k nearest samples (inside, beside a rim, behind an open sheet, near an edge);
a point in front of all of them is outside (a winding number costs tens of microseconds a point near the
surface). Samples on faces hidden inside another body (bodies that touch or overlap, coincident faces) are
left out (:meth:`SurfaceDistance.on_mesh`): their tangent planes would call points inside that body outside.
A point cloud has no inside: there the distance is u.
Lengths in whatever units the samples are given.

How it agrees with the exact distance d to the triangles (its exact twin, :class:`ExactSurface`), outside:
u lies in [d_0 - tau log k, d_0], d_0 the nearest sample's distance, and every sample lies on the surface, so
d_0 >= d. The smooth distance is **conservative by at most the margin tau log k** (:meth:`SurfaceDistance.margin`):
where the exact distance has more slack than that, it reports no violation. It may exceed the exact distance
by d_0 - d (about rho^2 / (2 d) for a foot point rho from its nearest sample; at most the samples' covering
radius): that much the solver may be optimistic, and the restoration's exact projection repairs it. An earlier
form signed u by tanh(h / tau), h the height over the nearest samples' tangent planes: beside the edge of a
thin plate, in its plane, h vanishes and so did the distance, a violation no step could reduce (the phantom of
issue 33).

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
HIDDEN_PROBE = 1e-6  # a sample is on a hidden face when the point this x the mesh's extent along its normal is inside
SIGN_REACH = 0.5     # a point keeps its inside/outside sign while it moves less than this x its distance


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
    ``normals``: the samples' outward normals; ``inside(X) -> (n,) bool``: the exact inside test (None: a
    point cloud, nothing inside)."""

    def __init__(self, points: np.ndarray, normals: np.ndarray, inside=None):
        self.points = np.ascontiguousarray(points, dtype=float)
        self.normals = np.ascontiguousarray(normals, dtype=float)
        self.inside = inside
        # leaves of 64 on sliding-midpoint splits: 3x faster queries than the default tree, measured on
        # the turbine (benchmarks/robustness.py)
        self.tree = cKDTree(self.points, leafsize=64, balanced_tree=False, compact_nodes=False)
        probe = self.points[:: max(1, len(self.points) // 2000)]
        self.spacing = float(np.median(self.tree.query(probe, k=2)[0][:, 1]))
        self.tau = 0.5 * self.spacing
        self.exact = None  # its exact twin (ExactSurface), for the diagnostics
        self._key = None
        self._signs = {}  # number of points -> (points, signs, reach) of the last call with as many

    @classmethod
    def on_mesh(cls, points: np.ndarray, normals: np.ndarray, query, centre: np.ndarray,
                scale: float) -> "SurfaceDistance":
        """The smooth distance in internal units ((x - centre) / scale) to a mesh (``query``:
        :class:`emmd_cli.geometry.proximity.MeshQuery`, mesh units) known by samples on its faces, with its exact
        inside test; samples on faces hidden inside another body are left out."""
        extent = float(np.ptp(query.V, axis=0).max())
        seen = ~query.inside(points + HIDDEN_PROBE * extent * normals)
        return cls((points[seen] - centre) / scale, normals[seen], lambda X: query.inside(X * scale + centre))

    def copy(self) -> "SurfaceDistance":
        """The same surface (tree shared) with its own cache and linearization: one per concurrent solve."""
        twin = copy.copy(self)
        twin._key, twin._lin, twin._signs = None, None, {}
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
        u, g, height = smooth_distance(np.ascontiguousarray(X, dtype=float), self.points, self.normals, idx, d,
                                       self.tau)
        if self.inside is not None:
            sign = self._signs_of(X, u, np.flatnonzero(height <= 0))
            u, g = sign * u, sign[:, None] * g
        self._key, self._val = key, (u, g)
        return self._val

    def _signs_of(self, X: np.ndarray, u: np.ndarray, unclear: np.ndarray) -> np.ndarray:
        """+1 outside, -1 inside: the exact test for the ``unclear`` points, unless the last call with as many
        points found the same point's sign and it has moved less than SIGN_REACH x (its distance then less two
        sample spacings) since: it cannot have crossed the surface (the line searches move points little, and
        a winding number near the surface costs tens of microseconds)."""
        sign = np.ones(len(X))
        ask = unclear
        known = self._signs.get(len(X))
        if known is not None and len(unclear):
            X0, s0, reach = known
            still = np.linalg.norm(X[unclear] - X0[unclear], axis=1) < reach[unclear]
            sign[unclear[still]] = s0[unclear[still]]
            ask = unclear[~still]
        if len(ask):
            sign[ask[self.inside(X[ask])]] = -1.0
        self._signs[len(X)] = (X.copy(), sign, SIGN_REACH * np.maximum(0.0, np.abs(u) - 2.0 * self.spacing))
        return sign

    def margin(self) -> float:
        """How far the smooth distance may lie below the nearest sample's, tau log k (see the module docstring)."""
        return self.tau * float(np.log(NEIGHBOURS))
