"""Keep-out zones and geofences: signed distances with gradients for the solver, exact segment tests for
the verdict. Lengths in domain units; ``dim`` is 2 (the plane) or 3.

Shapes (each a closed set; a path keeps out of a zone's interior and inside the fence):

- :class:`Box` ``lo, hi`` (d,): axis-aligned;
- :class:`Cylinder` ``center`` (2,), ``radius``, ``z = (z0, z1)``: vertical, 3-D;
- :class:`Prism` ``polygon`` (n, 2) (simple, either orientation, not necessarily convex), ``z = (z0, z1)``
  or None: a vertical extrusion in 3-D, or the polygon itself in the plane;
- :class:`MeshZone` a mesh's body grown by a clearance (3-D; exact triangle distances and winding numbers).

``signed(X) -> (d, grad)``: the signed distance (positive outside, negative inside; exact for boxes
and prisms, and for cylinders away from their rims, where it is the usual box-like combination of the
radial and vertical distances) and its gradient. ``segments_meet(A, B)``: whether each segment A_i B_i
meets the interior, decided exactly (slab clipping, the roots of the cylinder's quadratic, the polygon's
edge crossings).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emmd_cli.errors import InputError
from emmd_cli.kernels.polygon import polygon_signed


def _combine(q: np.ndarray, gq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The signed distance of the intersection of slabs/regions from per-part signed distances q (n, k)
    with gradients gq (n, k, d): |max(q, 0)| outside, max(q) inside (the box formula)."""
    pos = np.maximum(q, 0.0)
    out = np.sqrt(np.sum(pos * pos, axis=1))
    inside = out == 0.0
    d = np.where(inside, q.max(axis=1), out)
    safe = np.where(out > 0, out, 1.0)
    g_out = np.einsum("nk,nkd->nd", pos / safe[:, None], gq)
    g_in = gq[np.arange(len(q)), np.argmax(q, axis=1)]
    return d, np.where(inside[:, None], g_in, g_out)


def _slab(x: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance to the interval [lo, hi] along one coordinate, and its derivative."""
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return np.abs(x - c) - h, np.sign(x - c)


def _clip(t0: np.ndarray, t1: np.ndarray, a: np.ndarray, u: np.ndarray, lo: float, hi: float):
    """Narrow the parameter intervals [t0, t1] of the lines a + t u to where lo < coordinate < hi."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (lo - a) / u, (hi - a) / u
    still = u == 0
    enter = np.where(still, np.where((a > lo) & (a < hi), -np.inf, np.inf), np.minimum(ta, tb))
    leave = np.where(still, np.where((a > lo) & (a < hi), np.inf, -np.inf), np.maximum(ta, tb))
    return np.maximum(t0, enter), np.minimum(t1, leave)


@dataclass(frozen=True)
class Box:
    lo: np.ndarray
    hi: np.ndarray

    @property
    def dim(self) -> int:
        return len(self.lo)

    def signed(self, X):
        n, d = X.shape
        q, g = _slab(X, self.lo, self.hi)
        gq = np.zeros((n, d, d))
        gq[:, np.arange(d), np.arange(d)] = g
        return _combine(q, gq)

    def segments_meet(self, A, B):
        t0, t1 = np.zeros(len(A)), np.ones(len(A))
        for k in range(self.dim):
            t0, t1 = _clip(t0, t1, A[:, k], B[:, k] - A[:, k], self.lo[k], self.hi[k])
        return t0 < t1


POINT_EDGE_PAIRS = 1 << 22  # (point, edge) pairs held at once by the polygon tests: bounds their memory


def _polygon_signed(P: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (n,) of 2-D points to a simple polygon (negative inside) and its gradient (n, 2):
    :func:`emmd_cli.kernels.polygon.polygon_signed` (the same arithmetic as :func:`_polygon_signed_chunk`)."""
    return polygon_signed(np.ascontiguousarray(P, dtype=np.float64), np.ascontiguousarray(poly, dtype=np.float64))


def _polygon_signed_numpy(P: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_polygon_signed` in NumPy, in chunks of points of at most POINT_EDGE_PAIRS pairs (the kernel's
    reference in tests)."""
    step = max(1, POINT_EDGE_PAIRS // len(poly))
    if len(P) <= step:
        return _polygon_signed_chunk(P, poly)
    parts = [_polygon_signed_chunk(P[i:i + step], poly) for i in range(0, len(P), step)]
    return np.concatenate([d for d, _ in parts]), np.concatenate([g for _, g in parts])


def _polygon_signed_chunk(P: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, e = poly, np.roll(poly, -1, axis=0) - poly
    rel = P[:, None, :] - a[None]
    t = np.clip(np.sum(rel * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
    diff = rel - t[..., None] * e
    dist2 = np.sum(diff * diff, axis=2)
    k = np.argmin(dist2, axis=1)
    rows = np.arange(len(P))
    dist = np.sqrt(dist2[rows, k])
    inside = _inside(P, poly)
    g = diff[rows, k] / np.where(dist > 0, dist, 1.0)[:, None]
    sign = np.where(inside, -1.0, 1.0)
    return sign * dist, sign[:, None] * g


def _inside(P: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule: whether each 2-D point lies strictly inside the polygon (boundary points may go
    either way; callers treat the boundary as outside through the distance)."""
    x, y = P[:, 0:1], P[:, 1:2]
    x0, y0 = poly[None, :, 0], poly[None, :, 1]
    x1, y1 = np.roll(poly, -1, axis=0)[None, :, 0], np.roll(poly, -1, axis=0)[None, :, 1]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (np.sum(crosses & (x < xc), axis=1) % 2) == 1


def _pieces(A: np.ndarray, B: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each 2-D segment A_i B_i split at its crossings with the polygon's edges: the signed distance of
    the middle of every piece (n, pieces) and which pieces have a length (the rest are padding); in chunks
    of segments (each chunk's pieces hold n x edges points)."""
    step = max(1, POINT_EDGE_PAIRS // (len(poly) * len(poly)))
    if len(A) > step:
        parts = [_pieces(A[i:i + step], B[i:i + step], poly) for i in range(0, len(A), step)]
        return np.concatenate([d for d, _ in parts]), np.concatenate([r for _, r in parts])
    e0, e = poly, np.roll(poly, -1, axis=0) - poly
    u = B - A
    den = u[:, None, 0] * e[None, :, 1] - u[:, None, 1] * e[None, :, 0]
    rel = e0[None] - A[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[..., 0] * e[None, :, 1] - rel[..., 1] * e[None, :, 0]) / den
        s = (rel[..., 0] * u[:, None, 1] - rel[..., 1] * u[:, None, 0]) / den
    hit = (den != 0) & (s >= 0) & (s <= 1) & (t > 0) & (t < 1)
    ts = np.sort(np.concatenate([np.zeros((len(A), 1)), np.where(hit, t, 1.0), np.ones((len(A), 1))], axis=1),
                 axis=1)
    mids = 0.5 * (ts[:, :-1] + ts[:, 1:])
    d, _ = _polygon_signed((A[:, None] + mids[..., None] * u[:, None]).reshape(-1, 2), poly)
    return d.reshape(mids.shape), ts[:, 1:] > ts[:, :-1]


def _polygon_meets(A: np.ndarray, B: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Whether each 2-D segment meets the open polygon (a piece between crossings strictly inside)."""
    d, real = _pieces(A, B, poly)
    return np.any(real & (d < 0), axis=1)


def polygon_leaves(A: np.ndarray, B: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Whether each 2-D segment has a part strictly outside the closed polygon."""
    d, real = _pieces(A, B, poly)
    return np.any(real & (d > 0), axis=1) | (_polygon_signed(A, poly)[0] > 0) | (_polygon_signed(B, poly)[0] > 0)


@dataclass(frozen=True)
class Prism:
    polygon: np.ndarray
    z: tuple[float, float] | None = None

    @property
    def dim(self) -> int:
        return 2 if self.z is None else 3

    def signed(self, X):
        d2, g2 = _polygon_signed(X[:, :2], self.polygon)
        if self.z is None:
            return d2, g2
        qz, gz = _slab(X[:, 2], *self.z)
        gq = np.zeros((len(X), 2, 3))
        gq[:, 0, :2], gq[:, 1, 2] = g2, gz
        return _combine(np.stack([d2, qz], axis=1), gq)

    def segments_meet(self, A, B):
        if self.z is None:
            return _polygon_meets(A, B, self.polygon)
        t0, t1 = _clip(np.zeros(len(A)), np.ones(len(A)), A[:, 2], B[:, 2] - A[:, 2], *self.z)
        live = t0 < t1
        out = np.zeros(len(A), dtype=bool)
        if live.any():
            a = A[live, :2] + t0[live, None] * (B[live, :2] - A[live, :2])
            b = A[live, :2] + t1[live, None] * (B[live, :2] - A[live, :2])
            out[live] = _polygon_meets(a, b, self.polygon)
        return out


@dataclass(frozen=True)
class Cylinder:
    center: np.ndarray
    radius: float
    z: tuple[float, float]

    @property
    def dim(self) -> int:
        return 3

    def signed(self, X):
        rel = X[:, :2] - self.center
        r = np.sqrt(np.sum(rel * rel, axis=1))
        gr = rel / np.where(r > 0, r, 1.0)[:, None]
        qz, gz = _slab(X[:, 2], *self.z)
        gq = np.zeros((len(X), 2, 3))
        gq[:, 0, :2], gq[:, 1, 2] = gr, gz
        return _combine(np.stack([r - self.radius, qz], axis=1), gq)

    def segments_meet(self, A, B):
        t0, t1 = _clip(np.zeros(len(A)), np.ones(len(A)), A[:, 2], B[:, 2] - A[:, 2], *self.z)
        u, rel = B[:, :2] - A[:, :2], A[:, :2] - self.center
        a, b, c = np.sum(u * u, axis=1), 2 * np.sum(u * rel, axis=1), np.sum(rel * rel, axis=1) - self.radius ** 2
        disc = b * b - 4 * a * c
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(disc, 0.0))
            lo, hi = (-b - root) / (2 * a), (-b + root) / (2 * a)
        lo = np.where(a == 0, np.where(c < 0, -np.inf, np.inf), np.where(disc > 0, lo, np.inf))
        hi = np.where(a == 0, np.where(c < 0, np.inf, -np.inf), np.where(disc > 0, hi, -np.inf))
        return np.maximum(t0, lo) < np.minimum(t1, hi)


@dataclass(frozen=True)
class MeshZone:
    """A mesh's body and everything within ``clearance`` of its surface (3-D): ``query`` a
    :class:`emmd_cli.geometry.proximity.MeshQuery` (exact distances to the triangles, winding numbers)."""

    query: object
    clearance: float = 0.0

    @property
    def dim(self) -> int:
        return 3

    def signed(self, X):
        d, g = self.query.signed(X)
        return d - self.clearance, g

    def segments_meet(self, A, B):
        return (self.query.segments(A, B)[0] < self.clearance) | self.query.inside(A)


Zone = Box | Cylinder | Prism | MeshZone


def check_polygon(poly, what: str) -> np.ndarray:
    """A simple polygon (n >= 3 distinct vertices, no edge crossing another), else InputError."""
    P = np.asarray(poly, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
        raise InputError(f"{what}: a polygon needs at least 3 [x, y] vertices")
    if not np.all(np.isfinite(P)):
        raise InputError(f"{what}: the polygon has NaN or infinite coordinates")
    if np.allclose(P[0], P[-1]) and len(P) > 3:
        P = P[:-1]  # a closed ring written with its first vertex again
    n = len(P)
    e = np.roll(P, -1, axis=0) - P
    if np.any(np.all(e == 0, axis=1)):
        raise InputError(f"{what}: the polygon repeats a vertex")
    for i in range(n):
        others = [j for j in range(n) if j not in (i, (i - 1) % n, (i + 1) % n)]
        if others and _edges_cross(P[i], P[(i + 1) % n], P[others], P[[(j + 1) % n for j in others]]).any():
            raise InputError(f"{what}: the polygon crosses itself (edge {i} meets another edge)")
    if 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]) == 0:
        raise InputError(f"{what}: the polygon has no area")
    return P


def _edges_cross(a, b, C, D) -> np.ndarray:
    """Whether segment ab touches or crosses each segment C_j D_j (closed segments)."""
    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    o1, o2 = orient(a, b, C), orient(a, b, D)
    o3, o4 = orient(C, D, a), orient(C, D, b)
    proper = (o1 * o2 <= 0) & (o3 * o4 <= 0)
    collinear = (o1 == 0) & (o2 == 0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    overlap = collinear & np.all((np.maximum(C, D) >= lo) & (np.minimum(C, D) <= hi), axis=1)
    return (proper & ~collinear) | overlap


SEGMENT_SAMPLES = 9    # parameters tried on each segment before refining the lowest ...
SEGMENT_REFINE = 24    # ... by this many golden-section steps in the bracket around it (to 2e-6 of the segment)


def lowest_on_segments(signed, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lowest value of ``signed`` (X -> (d, grad)) on each segment A_i B_i: (d (n,), its parameter u
    (n,), the gradient there (n, dim)). The lowest of SEGMENT_SAMPLES parameters, refined by golden
    sections in the bracket around it: the minimum for a convex shape (to 0.618^SEGMENT_REFINE of a quarter
    of the segment), a local one in that bracket for a non-convex one."""
    n, dim = A.shape
    u = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
    on = (A[:, None] + u[None, :, None] * (B - A)[:, None]).reshape(-1, dim)
    d0 = signed(on)[0].reshape(n, SEGMENT_SAMPLES)
    best = np.argmin(d0, axis=1)
    lo, hi = u[np.maximum(best - 1, 0)], u[np.minimum(best + 1, SEGMENT_SAMPLES - 1)]
    r = 0.5 * (np.sqrt(5.0) - 1.0)

    def f(t):
        return signed(A + t[:, None] * (B - A))[0]

    c, e = hi - r * (hi - lo), lo + r * (hi - lo)
    fc, fe = f(c), f(e)
    for _ in range(SEGMENT_REFINE):
        left = fc < fe  # the minimum lies in [lo, e]
        lo, hi = np.where(left, lo, c), np.where(left, e, hi)
        keep_x, keep_f = np.where(left, c, e), np.where(left, fc, fe)
        new_x = np.where(left, hi - r * (hi - lo), lo + r * (hi - lo))
        new_f = f(new_x)
        c, fc = np.where(left, new_x, keep_x), np.where(left, new_f, keep_f)
        e, fe = np.where(left, keep_x, new_x), np.where(left, keep_f, new_f)
    rows = np.arange(n)
    cand = np.stack([u[best], c, e], axis=1)
    t = cand[rows, np.argmin(np.stack([d0[rows, best], fc, fe], axis=1), axis=1)]
    dmin, g = signed(A + t[:, None] * (B - A))
    return dmin, t, g
