"""Detours: the shortest clear polyline between two points on a lattice of free points, and a stretch of
a path rerouted along it at the same number of steps.

``distance(X) -> (n,)`` is a signed distance to the obstacles (1-Lipschitz: exact distances to triangles),
in the units of the points; ``clearance`` is the distance to keep, in the same units. A segment counts as
clear when points on it spaced ``delta`` apart all lie at least ``clearance + delta / 2`` from the
obstacles: every point of the segment is then at least ``clearance`` away (the Lipschitz bound), so the
test can refuse a clear segment but never passes one that is not.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from emmd_cli.geometry import polyline
from emmd_cli.geometry.clearance import clearance_points

# the lattices tried in turn, small and fine first: (how far the box reaches beyond the two ends in
# clearances, and in distances between them; the lattice spacing in clearances). A finer lattice passes
# gaps a coarser one cannot (its points must keep the clearance plus half a diagonal).
LATTICES = ((3.0, 0.0, 0.35), (3.0, 0.0, 0.25), (6.0, 0.0, 0.5), (6.0, 0.0, 0.25), (16.0, 0.0, 0.5),
            (16.0, 2.0, 0.5))
MAX_NODES = 150_000      # the spacing grows when the box would hold more lattice points
CHECK_SPACING = 0.25     # spacing of the points tested on a segment, in clearances


def clear_segments(A: np.ndarray, B: np.ndarray, distance, clearance: float) -> np.ndarray:
    """(n,) whether each segment A_i B_i (n, d) keeps ``clearance`` at every point (see the module)."""
    if len(A) == 0:
        return np.zeros(0, dtype=bool)
    delta = CHECK_SPACING * clearance
    count = int(np.clip(np.ceil(np.linalg.norm(B - A, axis=1).max() / delta), 1, 4096)) + 1
    u = np.linspace(0.0, 1.0, count)[None, :, None]
    gap = np.linalg.norm(B - A, axis=1) / (count - 1)  # each segment's own spacing of tested points
    on = (A[:, None] + u * (B - A)[:, None]).reshape(-1, A.shape[1])
    d = distance(on).reshape(len(A), count)
    return np.all(d >= clearance + 0.5 * gap[:, None], axis=1)


def _lattice(lo: np.ndarray, hi: np.ndarray, spacing: float):
    h = max(spacing, float(np.prod(hi - lo) / MAX_NODES) ** (1.0 / len(lo)))
    dims = np.maximum(np.ceil((hi - lo) / h).astype(int) + 1, 2)
    axes = [lo[k] + h * np.arange(dims[k]) for k in range(len(lo))]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo)), dims, h


def _edges(free: np.ndarray, dims: np.ndarray, h: float):
    """Edges (i, j, length) between free lattice neighbours (the 3^d - 1 offsets, each once)."""
    index = np.arange(free.size).reshape(tuple(dims))
    rows, cols, lengths = [], [], []
    for off in itertools.product((-1, 0, 1), repeat=len(dims)):
        if off <= (0,) * len(dims):  # each undirected edge once: offsets lexicographically above zero
            continue
        src = index[tuple(slice(max(0, -o), d - max(0, o)) for o, d in zip(off, dims))].ravel()
        dst = index[tuple(slice(max(0, o), d - max(0, -o)) for o, d in zip(off, dims))].ravel()
        keep = free[src] & free[dst]
        rows.append(src[keep])
        cols.append(dst[keep])
        lengths.append(np.full(keep.sum(), h * np.sqrt(np.count_nonzero(off))))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(lengths)


def clear_path(a: np.ndarray, b: np.ndarray, distance, clearance: float,
               box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray | None:
    """The shortest clear polyline (n, d) from a to b through lattice points (shortened afterwards by
    skipping corners while the straight cut stays clear), or None when no lattice holds one: the boxes
    and spacings of LATTICES in turn, then ``box`` (lo, hi) if given (the whole region a path may use).
    a and b must themselves keep the clearance."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if clear_segments(a[None], b[None], distance, clearance)[0]:
        return np.stack([a, b])
    span = float(np.linalg.norm(b - a))
    boxes = [(np.minimum(a, b) - m * clearance - f * span, np.maximum(a, b) + m * clearance + f * span,
              spacing * clearance) for m, f, spacing in LATTICES]
    if box is not None:
        boxes.append((np.minimum(np.asarray(box[0], float), np.minimum(a, b)),
                      np.maximum(np.asarray(box[1], float), np.maximum(a, b)), LATTICES[-1][2] * clearance))
    for lo, hi, spacing in boxes:
        G, dims, h = _lattice(lo, hi, spacing)
        free = distance(G) >= clearance + 0.5 * np.sqrt(len(lo)) * h  # lattice edges between them are clear
        rows, cols, lengths = _edges(free, dims, h)
        n = len(G)
        ends = []
        for p in (a, b):  # each end joins the free lattice points within two spacings it sees clearly
            near = np.flatnonzero(free & (np.sum((G - p) ** 2, axis=1) <= (2.0 * h) ** 2))
            near = near[clear_segments(np.broadcast_to(p, (len(near), len(p))), G[near], distance, clearance)]
            ends.append(near)
        if not len(ends[0]) or not len(ends[1]):
            continue
        rows = np.concatenate([rows, np.full(len(ends[0]), n), np.full(len(ends[1]), n + 1)])
        cols = np.concatenate([cols, ends[0], ends[1]])
        lengths = np.concatenate([lengths, np.linalg.norm(G[ends[0]] - a, axis=1),
                                  np.linalg.norm(G[ends[1]] - b, axis=1)])
        graph = coo_matrix((lengths, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
        dist, prev = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            continue
        nodes, k = [], n + 1
        while k != n:
            nodes.append(k)
            k = prev[k]
        pts = np.vstack([a, G[[k for k in reversed(nodes) if k < n]], b])
        return _shortcut(pts, distance, clearance)
    return None


def _shortcut(pts: np.ndarray, distance, clearance: float) -> np.ndarray:
    """The polyline with corners skipped: from each kept vertex, straight to the farthest later one in
    clear sight."""
    out, k = [pts[0]], 0
    while k < len(pts) - 1:
        later = np.arange(k + 1, len(pts))
        ok = clear_segments(np.broadcast_to(pts[k], (len(later), pts.shape[1])), pts[later], distance, clearance)
        k = int(later[np.flatnonzero(ok)[-1]]) if ok.any() else k + 1
        out.append(pts[k])
    return np.array(out)


def reroute(P: np.ndarray, first: int, last: int, detour: np.ndarray, step: float) -> np.ndarray | None:
    """The path P (T, d) with waypoints first..last replaced by ``detour`` (from P[first] to P[last]):
    the stretch is widened a waypoint at a time on each side until its polyline fits its steps at
    ``step`` each, then resampled at equal arc length over them. The stretch's two ends stay where they
    are (so does a fixed start), and so do the waypoints outside it. None when the whole path cannot
    hold the detour."""
    i, j = first, last
    while True:
        line = np.vstack([P[i:first], detour, P[last + 1:j + 1]])
        if polyline.length(line) <= (j - i) * step * (1.0 - 1e-3):
            out = P.copy()
            out[i:j + 1] = polyline.resample(line, j - i + 1)
            return out
        if i == 0 and j == len(P) - 1:
            return None
        i, j = max(i - 1, 0), min(j + 1, len(P) - 1)


ANCHOR_CLEARANCE = 1.25  # clearances a waypoint keeps to end a detour


def clear_stretches(P: np.ndarray, bad_of, ends_of, lattice_distance, clearance: float, step: float,
                    box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """P (T, d) with each stretch of bad segments replaced by the shortest clear detour between the nearest
    waypoints on either side that may end one, resampled over as many neighbouring steps as it needs
    (:func:`reroute`). ``bad_of(P)``: (T - 1,) the segments to replace; ``ends_of(P)``: (T,) the waypoints
    that may end a detour; ``lattice_distance``: the distance :func:`clear_path` searches with (``box``: its
    last, widest lattice). A stretch that no detour fits is left as it is."""
    tried = set()
    for _ in range(len(P)):
        ends = ends_of(P)
        runs = [r for r in (_around(seg, ends) for seg in np.flatnonzero(bad_of(P))) if r not in tried]
        if not runs:
            break
        i, j = runs[0]
        tried.add((i, j))
        if i < 0 or j < 0:
            continue
        path = clear_path(P[i], P[j], lattice_distance, clearance, box)
        moved = None if path is None else reroute(P, i, j, path, step)
        if moved is not None:
            P = moved
    return P


def around_surface(P: np.ndarray, surface, clearance: float, step: float, segment_u: np.ndarray | None = None) -> np.ndarray:
    """A camera path P (T, 3) with each stretch of segments too near a surface (``surface(X) -> (d, grad)``, its
    smooth signed distance at the waypoints and at each segment's point ``segment_u``, the midpoint by
    default; ``surface.unsigned`` the distance the lattice searches with) replaced by the shortest detour that
    keeps ``clearance``, between the nearest waypoints on either side that keep ANCHOR_CLEARANCE clearances,
    over as many steps of at most ``step`` as it needs (:func:`clear_stretches`): for an initial tour whose chords
    pass through the structure, and the restoration. Unsigned distances suffice off the path: a clear lattice
    edge never crosses the surface, so the lattice points joined to the (outside) ends are all outside."""
    T = len(P)

    def distances(P):  # waypoints, then each segment's point nearest the mesh
        return surface(clearance_points(P, segment_u))[0]

    def bad_of(P):
        d = distances(P)
        return (d[T:] < clearance) | (d[:T - 1] < clearance) | (d[1:T] < clearance)

    return clear_stretches(P, bad_of, lambda P: distances(P)[:T] >= ANCHOR_CLEARANCE * clearance, surface.unsigned,
                           clearance, step)


def _around(segment: int, ends: np.ndarray) -> tuple[int, int]:
    """The nearest waypoints before and after ``segment`` (its own ends included) in ``ends`` (-1: none)."""
    before = np.flatnonzero(ends[:segment + 1])
    after = segment + 1 + np.flatnonzero(ends[segment + 1:])
    return (int(before[-1]) if len(before) else -1), (int(after[0]) if len(after) else -1)
