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
"""

from __future__ import annotations

import numpy as np

from emmd_cli import polyline

AUTO_BANDWIDTH_FACTOR = 0.6


def spread_points(points: np.ndarray, weights: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of up to ``count`` points: weighted candidates in farthest-point order."""
    m = len(points)
    ncand = min(m, max(4 * count, 64))
    cdf = np.cumsum(weights)
    cdf /= cdf[-1]
    u = (rng.random() + np.arange(ncand)) / ncand
    cand = np.unique(np.minimum(np.searchsorted(cdf, u, side="right"), m - 1))
    P = points[cand]
    count = min(count, len(cand))
    order = np.empty(count, dtype=np.int64)
    first = int(np.argmax(np.sum((P - P.mean(axis=0)) ** 2, axis=1)))  # an extreme point
    order[0] = first
    dist = np.sum((P - P[first]) ** 2, axis=1)
    for i in range(1, count):
        nxt = int(np.argmax(dist))
        order[i] = nxt
        dist = np.minimum(dist, np.sum((P - P[nxt]) ** 2, axis=1))
    return cand[order]


def auto_bandwidth(points: np.ndarray, weights: np.ndarray, n_points: int, rng: np.random.Generator) -> float:
    """The documented rule: 0.6 x median nearest-neighbour spacing of n spread points."""
    idx = spread_points(points, weights, n_points, rng)
    P = np.unique(points[idx], axis=0)  # repeated samples (few distinct points) would give a spacing of 0
    if len(P) < 2:
        return float(np.ptp(points, axis=0).max() or 1.0)
    d2 = np.sum((P[:, None] - P[None]) ** 2, axis=2)
    np.fill_diagonal(d2, np.inf)
    return AUTO_BANDWIDTH_FACTOR * float(np.median(np.sqrt(d2.min(axis=1))))


BLOCKED_FACTOR = 100.0  # a chord through an obstacle counts as a hundred times its length


def _tour(P: np.ndarray, first: int, blocked=None) -> np.ndarray:
    """Open path through all of P from ``first``: nearest neighbour, then 2-opt.

    ``blocked(A, B) -> bool array`` marks chords A-B that pass too close to an
    obstacle; they count ``BLOCKED_FACTOR`` times their length.
    """
    n = len(P)
    D = np.sqrt(np.sum((P[:, None] - P[None]) ** 2, axis=2))
    if blocked is not None:
        i, j = np.triu_indices(n, 1)
        bad = blocked(P[i], P[j])
        D[i[bad], j[bad]] *= BLOCKED_FACTOR
        D[j[bad], i[bad]] *= BLOCKED_FACTOR
    order = [first]
    left = np.ones(n, dtype=bool)
    left[first] = False
    for _ in range(n - 1):
        d = np.where(left, D[order[-1]], np.inf)
        nxt = int(np.argmin(d))
        order.append(nxt)
        left[nxt] = False
    order = np.array(order)
    for _ in range(50):  # 2-opt passes on an open path (reverse order[i:j+1])
        improved = False
        for i in range(1, n - 1):
            a, b = order[i - 1], order[i]
            js = np.arange(i + 1, n)
            c = order[js]
            dnext = np.where(js + 1 < n, D[c, order[np.minimum(js + 1, n - 1)]], 0.0)
            nnext = np.where(js + 1 < n, D[b, order[np.minimum(js + 1, n - 1)]], 0.0)
            gain = D[a, b] + dnext - D[a, c] - nnext
            k = int(np.argmax(gain))
            if gain[k] > 1e-12:
                j = js[k]
                order[i:j + 1] = order[i:j + 1][::-1]
                improved = True
        if not improved:
            break
    return order


def initial_paths(points, weights, agents: int, horizon: int, step: float, rng,
                  start: np.ndarray | None = None, end: np.ndarray | None = None, blocked=None) -> np.ndarray:
    """(A, T, d) initial positions whose tour fits in 90 % of the step budget (see :func:`_tour` for ``blocked``)."""
    budget = 0.9 * step * (horizon - 1)
    order_all = spread_points(points, weights, 2 * agents * horizon, rng)
    k = min(len(order_all), agents * horizon)
    for _ in range(8):
        P = points[order_all[:k]]
        first = int(np.argmin(np.sum((P - start[0]) ** 2, axis=1))) if start is not None else 0
        tour = P[_tour(P, first, blocked)]
        length = polyline.length(tour)
        if length <= agents * budget or k <= 2:
            break
        k = max(2, int(k * (agents * budget / length) ** 2 * 0.9))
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
