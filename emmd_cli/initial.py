"""Initial trajectories and the automatic bandwidth: both start from well-spread samples.

- :func:`spread_points`: candidates drawn by weight (systematic resampling), then
  ordered by farthest-point sampling, so any prefix is spread out and follows p.
- :func:`initial_paths`: a short open tour (nearest neighbour + 2-opt) through K
  spread points, K chosen so the tour fits the step budget, resampled at equal
  arc length to T points per agent. It follows the domain instead of cutting
  straight through an object, which would trap the solver.
- :func:`auto_bandwidth`: sigma = 0.6 x the median nearest-neighbour distance of
  N = agents x horizon spread points (the spacing N points would have if they
  tiled the domain by its weights); repeated points count once.

Scale: memory is O(points) (but for the chord matrix of ``blocked`` tours, meant for few
points). Farthest-point sampling and the nearest-neighbour tour skip k-d blocks of points
that cannot matter (exact); the bandwidth uses a k-d tree; 2-opt computes distances on the
fly and, above ``FULL_TWO_OPT_POINTS`` points, tries only reversals towards each point's
``TWO_OPT_NEIGHBOURS`` nearest neighbours. Squared distances add their terms in NumPy's
order (:func:`tours.sum_sq`), so up to that size the results are those of plain dense NumPy
code (tests/test_scale_outside.py keeps it), ties included.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from emmd_cli.geometry import polyline
from emmd_cli.kernels import tours
from emmd_cli.kernels.common import kd_leaves

AUTO_BANDWIDTH_FACTOR = 0.6
BLOCK = 32  # points per k-d block (farthest-point sampling, nearest-neighbour tour)


def spread_points(points: np.ndarray, weights: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of up to ``count`` points: weighted candidates in farthest-point order.

    The first is the candidate farthest from their mean; each next one is the candidate
    with the largest squared distance to those chosen (the lowest index among ties).
    """
    m = len(points)
    ncand = min(m, max(4 * count, 64))
    cdf = np.cumsum(weights)
    cdf /= cdf[-1]
    u = (rng.random() + np.arange(ncand)) / ncand
    cand = np.unique(np.minimum(np.searchsorted(cdf, u, side="right"), m - 1))
    P = np.ascontiguousarray(points[cand], dtype=np.float64)
    count = min(count, len(cand))
    first = int(np.argmax(np.sum((P - P.mean(axis=0)) ** 2, axis=1)))  # an extreme point
    perm, starts = _kd_blocks(P, BLOCK)
    return cand[tours.farthest_point_order(P, perm, starts, first, count)]


def _kd_blocks(P: np.ndarray, leaf: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the points P (n, d) in compact blocks of at most ``leaf`` (k-d leaves: median splits
    along the widest side), increasing within a block: (perm (n,), block starts (B + 1,)); block b
    holds perm[starts[b]:starts[b + 1]], and consecutive blocks are near each other."""
    leaves = [np.sort(idx) for idx in kd_leaves(P, leaf)]
    starts = np.concatenate([[0], np.cumsum([len(leaf_rows) for leaf_rows in leaves])]).astype(np.int64)
    return np.concatenate(leaves).astype(np.int64), starts


def auto_bandwidth(points: np.ndarray, weights: np.ndarray, n_points: int, rng: np.random.Generator) -> float:
    """The documented rule: 0.6 x median nearest-neighbour spacing of n spread points."""
    idx = spread_points(points, weights, n_points, rng)
    P = np.unique(points[idx], axis=0)  # repeated samples (few distinct points) would give a spacing of 0
    if len(P) < 2:
        return float(np.ptp(points, axis=0).max() or 1.0)
    _, nearest = cKDTree(P).query(P, k=2)  # column 0: the point itself
    spacing = np.sqrt(np.sum((P - P[nearest[:, 1]]) ** 2, axis=1))  # NumPy's sum order in any dimension
    return AUTO_BANDWIDTH_FACTOR * float(np.median(spacing))


def moment_bandwidth(points: np.ndarray, weights: np.ndarray, n_points: int, dim: int | None = None) -> float:
    """The moment-matched rule (``--bandwidth moments``), one length scale for every method: the utility
    (the weighted samples) is matched by the Gaussian with its first and second moments, and sigma is
    the bandwidth that minimizes the asymptotic mean integrated squared error of a Gaussian kernel
    estimate of that density from ``n_points`` points (the trajectory's time average as a kernel mean):

        sigma = (4 / (d + 2))^(1 / (d + 4)) n^(-1 / (d + 4)) s,

    s the root mean of the d largest variances of the weighted samples' principal axes, each the
    smaller of the standard deviation and the interquartile range / 1.349 (robust to heavy tails,
    Silverman's form). ``dim``: the domain's own dimension d (2 for a surface), default the samples'.
    """
    P = np.asarray(points, dtype=float)
    w = np.asarray(weights, dtype=float)
    w = w / w.sum()
    d = P.shape[1] if dim is None else int(dim)
    centred = P - w @ P
    _, axes = np.linalg.eigh((centred * w[:, None]).T @ centred)
    spreads = []
    for axis in axes.T[::-1][:d]:  # the d principal axes of largest variance
        u = centred @ axis
        order = np.argsort(u, kind="stable")
        cdf = np.cumsum(w[order])
        q1, q3 = u[order][np.searchsorted(cdf, [0.25, 0.75])]
        spreads.append(min(float(np.sqrt(w @ (u * u))), float(q3 - q1) / 1.349))
    s = float(np.sqrt(np.mean(np.square(spreads))))
    return (4.0 / (d + 2)) ** (1.0 / (d + 4)) * n_points ** (-1.0 / (d + 4)) * s


BLOCKED_FACTOR = 100.0  # a chord through an obstacle counts as a hundred times its length
TWO_OPT_PASSES = 50
FULL_TWO_OPT_POINTS = 2000  # up to this many points, 2-opt tries every reversal (O(n^2) per pass)
TWO_OPT_NEIGHBOURS = 10     # beyond, only reversals that join a point to one of its nearest neighbours


def open_tour(P: np.ndarray, first: int, blocked=None, D: np.ndarray | None = None) -> np.ndarray:
    """Open path through all of P (n, d) from ``first``: nearest neighbour, then 2-opt; indices (n,).

    ``blocked(A, B) -> bool array`` marks chords A-B that pass too close to an
    obstacle; they count ``BLOCKED_FACTOR`` times their length (an n x n distance
    matrix: meant for small n). ``D``: the (n, n) distances to use instead (at least the Euclidean ones:
    geodesics). Otherwise distances are Euclidean, computed on the fly.
    """
    P = np.ascontiguousarray(P, dtype=np.float64)
    if D is None:
        D = np.empty((0, 0)) if blocked is None else _blocked_distances(P, blocked)
    D = np.ascontiguousarray(D, dtype=np.float64)
    perm, starts = _kd_blocks(P, BLOCK)
    order = tours.nearest_neighbour_tour(P, D, first, perm, starts)
    if D.size or len(P) <= FULL_TWO_OPT_POINTS:
        tours.two_opt(P, D, order, TWO_OPT_PASSES)
    else:
        _, near = cKDTree(P).query(P, k=TWO_OPT_NEIGHBOURS + 1)  # column 0: mostly the point itself
        tours.two_opt_near(P, D, order, near.astype(np.int64), TWO_OPT_PASSES)
    return order


def _blocked_distances(P: np.ndarray, blocked) -> np.ndarray:
    """(n, n) Euclidean distances, chords through an obstacle times ``BLOCKED_FACTOR``."""
    n = len(P)
    D = np.sqrt(np.sum((P[:, None] - P[None]) ** 2, axis=2))
    i, j = np.triu_indices(n, 1)
    bad = blocked(P[i], P[j])
    D[i[bad], j[bad]] *= BLOCKED_FACTOR
    D[j[bad], i[bad]] *= BLOCKED_FACTOR
    return D


def initial_paths(points, weights, agents: int, horizon: int, step: float, rng,
                  start: np.ndarray | None = None, end: np.ndarray | None = None, blocked=None,
                  roadmap=None) -> np.ndarray:
    """(A, T, d) initial positions whose tour fits in 90 % of the step budget (see :func:`open_tour` for
    ``blocked``); with a ``roadmap`` (:class:`emmd_cli.geometry.roadmap.Roadmap`) the tour runs around the
    obstacles instead (:func:`roadmap_paths`)."""
    budget = 0.9 * step * (horizon - 1)
    if roadmap is not None:
        paths = roadmap_paths(points, weights, agents, horizon, budget, rng, start, end, roadmap)
        if paths is not None:
            return paths
    order_all = spread_points(points, weights, 2 * agents * horizon, rng)
    k = min(len(order_all), agents * horizon)
    # two stops per agent at least without a start: one stop would be a path standing still
    fewest = min(len(order_all), max(2, agents) if start is not None else 2 * agents)
    for _ in range(8):
        P = points[order_all[:k]]
        first = int(np.argmin(np.sum((P - start[0]) ** 2, axis=1))) if start is not None else 0
        tour = P[open_tour(P, first, blocked)]
        length = polyline.length(tour)
        if length <= agents * budget or k <= fewest:
            break
        k = max(fewest, int(k * (agents * budget / length) ** 2 * 0.9))
    pieces = np.array_split(np.arange(len(tour)), agents)
    paths = []
    for a, piece in enumerate(pieces):
        seg = tour[piece] if len(piece) else tour[-1:]
        if start is not None:
            seg = np.vstack([start[a], seg])
        if end is not None:
            seg = np.vstack([seg, end[a]])
        path = polyline.resample(seg, horizon)
        longest = float(np.max(np.linalg.norm(np.diff(path, axis=0), axis=1), initial=0.0))
        if longest > 0.9 * step and start is None and end is None:
            # even two points are too far apart for the budget: shrink the path towards its first point
            # (a sample or target, so a camera stays outside the body it circles)
            path = path[0] + (path - path[0]) * (0.9 * step / longest)
        paths.append(path)
    return np.stack(paths)


def most_that_fit(tour_of, fewest: int, most: int, budget: float):
    """The tour of ``tour_of(k) -> (tour, length)`` for the largest k from ``fewest`` to ``most`` whose length
    fits ``budget``, by bisection on k (tours through more spread points are longer); that of ``fewest``
    when none fits."""
    tour, length = tour_of(most)
    if length <= budget or most <= fewest:
        return tour
    lo, hi = fewest, most  # hi does not fit
    best, length = tour_of(lo)
    if length > budget:
        return best
    while hi - lo > 1:
        mid = (lo + hi) // 2
        tour, length = tour_of(mid)
        if length <= budget:
            lo, best = mid, tour
        else:
            hi = mid
    return best


ROADMAP_SOURCES = 200  # tour points at most on a roadmap (each a shortest-path tree over the lattice)


def roadmap_paths(points, weights, agents: int, horizon: int, budget: float, rng, start, end,
                  roadmap) -> np.ndarray | None:
    """(A, T, d) paths on the ``roadmap``'s lattice: spread points among those the starts reach within the
    budget (all it reaches when none does; every point without a start), in an open tour by geodesic distance,
    shared out among the agents (each from its start, to its end), as many points as the longest agent's path
    fits in ``budget``; each path the lattice's shortest paths between its stops, cut at ``budget`` (without a
    fixed end), resampled to T points. None when a start or an end is off the roadmap (the caller tours
    without it)."""
    fixed = [x for x in (start, end) if x is not None]
    ends = np.vstack(fixed) if fixed else np.zeros((0, points.shape[1]))
    end_nodes = roadmap.snap(ends)
    if np.any(end_nodes < 0):
        return None
    weights = np.asarray(weights, dtype=float)
    if start is not None:  # where the starts can get to: the tour's stops are drawn from there
        home = np.min(roadmap.shortest(end_nodes[:agents])[0], axis=0)
        nodes = roadmap.snap(points)
        reach = np.where(nodes >= 0, home[np.maximum(nodes, 0)], np.inf)
        for limit in (budget, np.inf):
            near = np.where(np.isfinite(reach) & (reach <= limit), weights, 0.0)
            if near.sum() > 0:
                weights = near
                break
    cand = spread_points(points, weights, min(ROADMAP_SOURCES, 2 * agents * horizon), rng)
    nodes = roadmap.snap(points[cand])
    cand, nodes = cand[nodes >= 0], nodes[nodes >= 0]
    sources, where = np.unique(np.concatenate([nodes, end_nodes]), return_inverse=True)
    dist, pred = roadmap.shortest(sources)
    A = agents
    first_end = len(nodes) + (A if start is not None else 0)

    def legs_of(k):
        """Each agent's rows of ``where`` through the first k stops in an open tour (geodesic order), and the
        longest agent's geodesic length."""
        stops = where[:k]
        G = dist[stops][:, sources[stops]]
        first = 0
        if start is not None and k:
            first = int(np.argmin(dist[where[len(nodes)]][sources[stops]]))
        order = open_tour(roadmap.points[sources[stops]], first, D=G) if k else np.zeros(0, dtype=int)
        legs = []
        for a, piece in enumerate(np.array_split(order, A)):
            rows = ([where[len(nodes) + a]] if start is not None else []) + [stops[i] for i in piece]
            if end is not None:
                rows.append(where[first_end + a])
            legs.append(rows)
        return legs, max((sum(dist[i][sources[j]] for i, j in zip(r[:-1], r[1:])) for r in legs), default=0.0)

    # without a start, two stops per agent at least: one stop would be a path standing still
    fewest = min(len(nodes), A if start is not None else 2 * A)
    legs = most_that_fit(legs_of, fewest, min(len(nodes), agents * horizon), budget)
    paths = []
    for a, rows in enumerate(legs):
        if not rows:
            rows = [where[0]]
        pieces = [ends[a:a + 1]] if start is not None else [roadmap.points[sources[rows[:1]]]]
        for i, j in zip(rows[:-1], rows[1:]):
            pieces.append(roadmap.path(pred[i], int(sources[j])))
        if end is not None:
            pieces.append(ends[len(ends) - A + a:len(ends) - A + a + 1])
        seg = np.vstack(pieces)
        if end is None:
            seg = polyline.truncate(seg, budget)
        paths.append(polyline.resample(seg, horizon))
    return np.stack(paths)
