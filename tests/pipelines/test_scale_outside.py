"""The scalable spread points, bandwidth, tour and coverage give the results of the former
O(n^2) / O(M x T) code on small inputs (kept below as the reference), and large inputs finish
in bounded time and memory."""

import time
import tracemalloc

import numpy as np
import pytest

from emmd_cli import initial, metrics

from emmd_cli.geometry import polyline
from emmd_cli.kernels import tours


# --- the former implementations (reference) -------------------------------------------------------
def old_spread_points(points, weights, count, rng):
    m = len(points)
    ncand = min(m, max(4 * count, 64))
    cdf = np.cumsum(weights)
    cdf /= cdf[-1]
    u = (rng.random() + np.arange(ncand)) / ncand
    cand = np.unique(np.minimum(np.searchsorted(cdf, u, side="right"), m - 1))
    P = points[cand]
    count = min(count, len(cand))
    order = np.empty(count, dtype=np.int64)
    first = int(np.argmax(np.sum((P - P.mean(axis=0)) ** 2, axis=1)))
    order[0] = first
    dist = np.sum((P - P[first]) ** 2, axis=1)
    for i in range(1, count):
        nxt = int(np.argmax(dist))
        order[i] = nxt
        dist = np.minimum(dist, np.sum((P - P[nxt]) ** 2, axis=1))
    return cand[order]


def old_auto_bandwidth(points, weights, n_points, rng):
    idx = old_spread_points(points, weights, n_points, rng)
    P = np.unique(points[idx], axis=0)
    if len(P) < 2:
        return float(np.ptp(points, axis=0).max() or 1.0)
    d2 = np.sum((P[:, None] - P[None]) ** 2, axis=2)
    np.fill_diagonal(d2, np.inf)
    return 0.6 * float(np.median(np.sqrt(d2.min(axis=1))))


def old_tour(P, first, blocked=None):
    n = len(P)
    D = np.sqrt(np.sum((P[:, None] - P[None]) ** 2, axis=2))
    if blocked is not None:
        i, j = np.triu_indices(n, 1)
        bad = blocked(P[i], P[j])
        D[i[bad], j[bad]] *= 100.0
        D[j[bad], i[bad]] *= 100.0
    order = [first]
    left = np.ones(n, dtype=bool)
    left[first] = False
    for _ in range(n - 1):
        d = np.where(left, D[order[-1]], np.inf)
        nxt = int(np.argmin(d))
        order.append(nxt)
        left[nxt] = False
    order = np.array(order)
    for _ in range(50):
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


def old_initial_paths(points, weights, agents, horizon, step, rng, start=None, end=None, blocked=None):
    budget = 0.9 * step * (horizon - 1)
    order_all = old_spread_points(points, weights, 2 * agents * horizon, rng)
    k = min(len(order_all), agents * horizon)
    fewest = min(len(order_all), max(2, agents) if start is not None else 2 * agents)  # two stops an agent (e73cee4)
    for _ in range(8):
        P = points[order_all[:k]]
        first = int(np.argmin(np.sum((P - start[0]) ** 2, axis=1))) if start is not None else 0
        tour = P[old_tour(P, first, blocked)]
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
            path = path[0] + (path - path[0]) * (0.9 * step / longest)
        paths.append(path)
    return np.stack(paths)


def old_coverage(samples, weights, paths, radius, chunk=4096):
    segs_a = paths[:, :-1].reshape(-1, paths.shape[2])
    segs_b = paths[:, 1:].reshape(-1, paths.shape[2])
    if len(segs_a) == 0:
        segs_a = segs_b = paths.reshape(-1, paths.shape[2])
    ab = segs_b - segs_a
    ab2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    out = np.empty(len(samples))
    for i in range(0, len(samples), chunk):
        S = samples[i:i + chunk]
        ap = S[:, None, :] - segs_a[None]
        t = np.clip(np.sum(ap * ab[None], axis=2) / ab2, 0.0, 1.0)
        d = ap - t[..., None] * ab[None]
        out[i:i + chunk] = np.sqrt(np.min(np.sum(d * d, axis=2), axis=1))
    return out <= radius, float(np.sum(weights[out <= radius]) / np.sum(weights))


# --- equality on small inputs ---------------------------------------------------------------------
def cloud(rng, n, d, repeats=0):
    """n random points in [0, 1]^d, the first ``repeats`` rows copied to later rows (ties)."""
    P = rng.random((n, d))
    if repeats:
        P[n - repeats:] = P[:repeats]
    return P


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("n", [1, 5, 64, 300, 2500])
def test_spread_points_same_order(rng, d, n):
    P = cloud(rng, n, d, repeats=n // 5)
    w = rng.random(n) * (rng.random(n) > 0.2)
    w[0] = 1.0
    for count in {1, 3, n // 7 + 1, n // 2 + 1, n, 2 * n}:
        seed = int(rng.integers(1 << 30))
        ref = old_spread_points(P, w, count, np.random.default_rng(seed))
        assert np.array_equal(initial.spread_points(P, w, count, np.random.default_rng(seed)), ref), count


@pytest.mark.parametrize("d", [1, 3, 7, 8, 9, 100, 129, 300, 1000])
def test_squared_distances_add_in_numpys_order(rng, d):
    """The Numba distances give NumPy's bits (np.sum adds pairwise from 8 terms), so ties and
    near-ties resolve as in the former NumPy code in any dimension."""
    X = rng.normal(size=(200, d)) * rng.random((200, 1)) * 10
    ref = np.sum((X - X[0]) ** 2, axis=1)
    assert [tours.sum_sq(X, i, X, 0) for i in range(len(X))] == list(ref)


@pytest.mark.parametrize("d", [5, 8, 13, 100, 150])
def test_spread_points_same_order_in_more_dimensions(rng, d):
    """Distances add their terms in NumPy's order (pairwise from 8 terms), so the order stays the same."""
    P = cloud(rng, 400, d, repeats=20)
    w = rng.random(400)
    for count in (1, 40, 150):
        ref = old_spread_points(P, w, count, np.random.default_rng(count))
        assert np.array_equal(initial.spread_points(P, w, count, np.random.default_rng(count)), ref)


def test_spread_points_on_a_grid_ties(rng):
    """A lattice has many equal distances: ties go to the lowest candidate index, as np.argmax."""
    g = np.stack(np.meshgrid(np.arange(12.0), np.arange(9.0)), axis=-1).reshape(-1, 2)
    w = np.ones(len(g))
    for count in (10, 50, 108, 200):
        ref = old_spread_points(g, w, count, np.random.default_rng(count))
        assert np.array_equal(initial.spread_points(g, w, count, np.random.default_rng(count)), ref)


@pytest.mark.parametrize("d", [2, 3, 10, 100])
def test_auto_bandwidth_same_value(rng, d):
    for n, n_points in [(40, 10), (500, 100), (3000, 700)]:
        P = cloud(rng, n, d, repeats=n // 4)
        w = rng.random(n)
        ref = old_auto_bandwidth(P, w, n_points, np.random.default_rng(n))
        assert initial.auto_bandwidth(P, w, n_points, np.random.default_rng(n)) == ref
    one = np.zeros((20, d))  # a single distinct point
    assert initial.auto_bandwidth(one, np.ones(20), 5, rng) == old_auto_bandwidth(one, np.ones(20), 5, rng)


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("n", [1, 2, 3, 17, 250, 2000])
def test_tour_same_as_matrix_two_opt(rng, d, n):
    P = cloud(rng, n, d, repeats=min(3, n // 4))
    first = int(rng.integers(n))
    assert np.array_equal(initial.open_tour(P, first), old_tour(P, first))


@pytest.mark.parametrize("d", [5, 8, 30, 150])
@pytest.mark.parametrize("n", [40, 300])
def test_tour_same_as_matrix_two_opt_in_more_dimensions(rng, d, n):
    P = cloud(rng, n, d, repeats=min(3, n // 4))
    first = int(rng.integers(n))
    assert np.array_equal(initial.open_tour(P, first), old_tour(P, first))


def test_tour_with_blocked_chords_same_as_before(rng):
    P = cloud(rng, 150, 2)

    def blocked(A, B):  # chords passing within 0.2 of the centre
        ab = B - A
        t = np.clip(np.sum((0.5 - A) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
        return np.linalg.norm(A + t[:, None] * ab - 0.5, axis=1) < 0.2

    assert np.array_equal(initial.open_tour(P, 7, blocked), old_tour(P, 7, blocked))


def test_initial_paths_same_as_before(rng):
    P = cloud(rng, 3000, 3, repeats=100)
    w = rng.random(3000)
    start, end = rng.random((3, 3)), rng.random((3, 3))
    for kw in [{}, {"start": start}, {"start": start, "end": end}]:
        for step in (0.02, 0.3):
            ref = old_initial_paths(P, w, 3, 40, step, np.random.default_rng(9), **kw)
            assert np.array_equal(initial.initial_paths(P, w, 3, 40, step, np.random.default_rng(9), **kw), ref)


def test_large_tour_is_a_short_open_path(rng):
    """Above FULL_TWO_OPT_POINTS the neighbour-limited 2-opt stays close to the full one."""
    n = initial.FULL_TWO_OPT_POINTS + 1000
    P = cloud(rng, n, 2)
    order = initial.open_tour(P, 5)
    assert order[0] == 5 and np.array_equal(np.sort(order), np.arange(n))
    full = tours.nearest_neighbour_tour(P, np.empty((0, 0)), 5, *initial._kd_blocks(P, initial.BLOCK))
    nn_length = polyline.length(P[full])
    tours.two_opt(P, np.empty((0, 0)), full, initial.TWO_OPT_PASSES)
    assert polyline.length(P[order]) < min(0.95 * nn_length, 1.03 * polyline.length(P[full]))


@pytest.mark.parametrize("d", [2, 3])
def test_coverage_same_as_brute_force(rng, d):
    S = rng.random((3000, d))
    w = rng.random(3000)
    cases = [rng.random((1, 30, d)), rng.random((3, 12, d)), rng.random((2, 1, d)), rng.random((4, 1, d))]
    still = rng.random((2, 8, d))
    still[:, 3:6] = still[:, 3:4]  # zero-length segments
    cases.append(still)
    cases.append(np.repeat(rng.random((1, 1, d)), 5, axis=1))  # a path standing still
    cases.append(rng.random((1, 4, d)) * 40 - 20)  # long segments beyond the samples
    for paths in cases:
        for radius in (0.0, 1e-3, 0.03, 0.1, 0.4, 5.0):
            mask, cov = old_coverage(S, w, paths, radius)
            assert np.array_equal(metrics.covered(S, paths, radius), mask), (paths.shape, radius)
            assert metrics.coverage(S, w, paths, radius) == cov
            assert np.array_equal(metrics.distance_to_paths(S, paths) <= radius, mask)


def test_coverage_of_samples_on_the_path(rng):
    """Samples exactly on segments and at path points (distance 0) with radius 0."""
    paths = rng.random((2, 6, 3))
    a, b = paths[:, :-1].reshape(-1, 3), paths[:, 1:].reshape(-1, 3)
    S = np.vstack([paths.reshape(-1, 3), a + 0.25 * (b - a), rng.random((50, 3))])
    w = np.ones(len(S))
    for radius in (0.0, 1e-12):
        mask, cov = old_coverage(S, w, paths, radius)
        assert np.array_equal(metrics.covered(S, paths, radius), mask)
        assert metrics.coverage(S, w, paths, radius) == cov


# --- scale ----------------------------------------------------------------------------------------
def sphere(rng, m):
    """m points on the unit sphere (samples of a surface in 3-D)."""
    X = rng.normal(size=(m, 3))
    return X / np.linalg.norm(X, axis=1, keepdims=True)


def timed(fn, *args, **kw):
    """(result, seconds, peak MB of the allocations tracemalloc sees: NumPy's, not Numba's or SciPy's
    k-d trees, which are O(n) here)."""
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return out, seconds, peak


def test_twenty_thousand_point_initial_paths_and_bandwidth(rng):
    S, w = sphere(rng, 200_000), rng.random(200_000)
    initial.initial_paths(S[:500], w[:500], 2, 50, 0.5, np.random.default_rng(0))  # compile or load from cache
    initial.open_tour(S[:3000], 0)
    n = 20_000  # 4 agents x 5,000 steps: spread_points of 40,000, a tour of 20,000
    step = 2.0 * np.sqrt(4 * np.pi / n)
    paths, seconds, peak = timed(initial.initial_paths, S, w, 4, n // 4, step, np.random.default_rng(1))
    assert paths.shape == (4, n // 4, 3) and np.all(np.isfinite(paths))
    assert seconds < 30 and peak < 200, (seconds, peak)  # an n x n matrix alone would be 3.2 GB
    sigma, seconds, peak = timed(initial.auto_bandwidth, S, w, n, np.random.default_rng(2))
    assert 0.1 * np.sqrt(4 * np.pi / n) < sigma < np.sqrt(4 * np.pi / n)
    assert seconds < 30 and peak < 200, (seconds, peak)


def test_coverage_of_two_hundred_thousand_samples(rng):
    S, w = sphere(rng, 200_000), rng.random(200_000)
    walk = np.cumsum(rng.normal(scale=0.02, size=(2, 1000, 3)), axis=1) + sphere(rng, 2)[:, None]
    paths = walk / np.linalg.norm(walk, axis=2, keepdims=True)
    cov, seconds, peak = timed(metrics.coverage, S, w, paths, 0.05)
    assert 0 < cov < 1
    assert seconds < 30 and peak < 150, (seconds, peak)  # the brute force holds 4096 x 1,998 x 3 arrays (196 MB)
