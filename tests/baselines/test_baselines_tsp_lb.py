"""TSP and Laplace-Beltrami spectral baselines: tours, arc-length resampling, LB eigenpairs, metric, solver."""

import numpy as np
import pytest
import robust_laplacian
import trimesh

from emmd_cli.geometry import polyline
from emmd_cli.baselines import NotApplicable, Task, get
from emmd_cli.baselines import lb_spectral as lb
from emmd_cli.baselines import tsp

SECONDS = 0.3  # fast_tsp budget in these tests


def nearest_neighbour_length(P: np.ndarray) -> float:
    """Closed nearest-neighbour tour from point 0 (the reference a TSP heuristic must beat)."""
    left = np.ones(len(P), dtype=bool)
    order = [0]
    left[0] = False
    for _ in range(len(P) - 1):
        d = np.where(left, np.linalg.norm(P - P[order[-1]], axis=1), np.inf)
        order.append(int(np.argmin(d)))
        left[order[-1]] = False
    return tsp.closed_length(P, np.array(order))


def arc_positions(poly: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Arc-length position along ``poly`` of each point of X, which lie on it in order."""
    seg = np.diff(poly, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    out, j = [], 0
    for x in X:
        for k in range(j, len(seg)):
            t = np.clip((x - poly[k]) @ seg[k] / lengths[k] ** 2, 0.0, 1.0)
            if np.linalg.norm(poly[k] + t * seg[k] - x) < 1e-9:
                out.append(cum[k] + t * lengths[k])
                j = k
                break
        else:
            raise AssertionError(f"point {x} is not on the path after segment {j}")
    return np.array(out)


@pytest.fixture(scope="module")
def cloud():
    P = np.random.default_rng(7).random((60, 2))
    return P, tsp.tour(P, seconds=SECONDS)


def test_tour_is_a_permutation_and_beats_nearest_neighbour(cloud):
    P, order = cloud
    assert np.array_equal(np.sort(order), np.arange(len(P)))
    assert tsp.closed_length(P, order) <= nearest_neighbour_length(P) + 1e-12
    for n in (1, 2, 3, 5):
        assert np.array_equal(np.sort(tsp.tour(P[:n], seconds=SECONDS)), np.arange(n))


def test_open_path_drops_the_longest_edge(cloud):
    P, order = cloud
    path = tsp.open_path(P, order)
    Q = P[order]
    longest = np.max(np.linalg.norm(Q - np.roll(Q, -1, axis=0), axis=1))
    assert polyline.length(path) == pytest.approx(tsp.closed_length(P, order) - longest, abs=1e-12)


def test_resampled_path_is_equally_spaced_along_the_tour(cloud):
    P, order = cloud
    path = tsp.open_path(P, order)
    X = tsp.tsp_path(P, 50, order=order)
    assert X.shape == (50, 2)
    s = arc_positions(path, X)
    gaps = np.diff(s)
    assert np.ptp(gaps) < 1e-6
    assert s[0] == pytest.approx(0.0, abs=1e-12)
    assert s[-1] == pytest.approx(polyline.length(path), abs=1e-6)


def test_truncated_tsp_path_has_the_requested_length(cloud):
    P, order = cloud
    path = tsp.open_path(P, order)
    L = 0.37 * polyline.length(path)
    X = tsp.tsp_path(P, 30, length=L, order=order)
    assert polyline.length(X) == pytest.approx(L, abs=1e-6)    # its own length, steps as flown
    s = arc_positions(path, X)                                      # still equally spaced along the tour
    assert s[0] == pytest.approx(0.0, abs=1e-12) and s[-1] >= L - 1e-9
    assert np.ptp(np.diff(s)) < 1e-6
    whole = tsp.tsp_path(P, 30, length=10 * L, order=order)
    assert np.allclose(whole, tsp.tsp_path(P, 30, order=order))



def test_spread_tour_matches_the_length_and_reaches_the_whole_square():
    """The fair tour of a given length covers the square evenly; the cut tour leaves part of it out."""
    P = np.random.default_rng(3).random((400, 2))
    w = np.full(len(P), 1 / len(P))
    full = tsp.tsp_path(P, 100, weights=w)
    L = 0.3 * polyline.length(full)
    X, info = tsp.spread_path(P, w, 100, L, seconds=SECONDS)
    assert X.shape == (100, 2) and 2 < info["n"] < len(P)
    assert polyline.length(X) == pytest.approx(L, rel=0.15)
    cut = tsp.tsp_path(P, 100, length=L, weights=w)

    def farthest_gap(path):  # the largest distance from a point of the square to the path's points
        grid = np.stack(np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 1, 30)), -1).reshape(-1, 2)
        return np.max(np.min(np.linalg.norm(grid[:, None] - path[None], axis=2), axis=1))

    assert farthest_gap(X) < 0.6 * farthest_gap(cut)

def test_tours_are_shared_between_calls(cloud):
    P, order = cloud
    assert np.array_equal(tsp.tour(P.copy()), order)
    assert np.allclose(tsp.tsp_path(P, 20), tsp.tsp_path(P, 20, order=order))


def test_subsample_is_weighted_distinct_and_deterministic():
    w = np.random.default_rng(1).random(5000)
    w[:1000] = 0.0
    w /= w.sum()
    a, b, c = tsp.subsample(w, 2000, 3), tsp.subsample(w, 2000, 3), tsp.subsample(w, 2000, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert len(np.unique(a)) == 2000 and a.min() >= 1000


def test_run_reports_samples_and_step(monkeypatch):
    monkeypatch.setattr(tsp, "TSP_SECONDS", SECONDS)
    rng = np.random.default_rng(2)
    S = rng.random((2500, 2))
    task = Task(samples=S, weights=np.full(2500, 1 / 2500), horizon=40, step=0.05, sigma=0.1, seed=0)
    res = get("tsp")(task)
    assert res.paths.shape == (1, 40, 2)
    assert res.info["samples_used"] == 2000
    steps = np.linalg.norm(np.diff(res.paths[0], axis=0), axis=1)
    assert res.info["max_step"] == pytest.approx(steps.max())
    assert res.info["exceeds_step"] == (steps.max() > task.step)
    assert res.info["path_length"] < res.info["tour_length"]


# ----------------------------------------------------------------------------- Laplace-Beltrami


@pytest.fixture(scope="module")
def sphere():
    m = trimesh.creation.icosphere(subdivisions=2)
    return np.asarray(m.vertices), np.asarray(m.faces)


@pytest.fixture(scope="module")
def basis(sphere):
    return lb.eigenbasis(*sphere, K=120)


def uniform_sphere(n: int, seed: int) -> np.ndarray:
    x = np.random.default_rng(seed).normal(size=(n, 3))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def test_eigenvectors_are_mass_orthonormal_and_sorted(sphere, basis):
    _, M = robust_laplacian.mesh_laplacian(*sphere)
    Phi, lam = basis.vectors, basis.values
    assert basis.K == 120
    assert np.abs(Phi.T @ (M @ Phi) - np.eye(120)).max() < 1e-8
    assert np.all(np.diff(lam) >= -1e-10)
    assert abs(lam[0]) < 1e-8
    assert Phi[:, 0].mean() > 0 and Phi[:, 0].std() / Phi[:, 0].mean() < 1e-6


def test_unit_sphere_spectrum_is_l_times_l_plus_one(basis):
    assert np.allclose(basis.values[1:4], 2.0, rtol=0.05)   # l = 1
    assert np.allclose(basis.values[4:9], 6.0, rtol=0.05)   # l = 2
    assert basis.values[9] > 6.0 * 1.5


def test_small_mesh_uses_all_eigenpairs():
    m = trimesh.creation.icosahedron()
    B = lb.eigenbasis(m.vertices, m.faces, K=120)
    assert B.K == 12
    assert np.abs(B.vectors.T @ (B.mass @ B.vectors) - np.eye(12)).max() < 1e-8


def test_metric_of_samples_is_much_smaller_than_of_one_spot(sphere, basis):
    S = uniform_sphere(400, 0)
    w = np.full(400, 1 / 400)
    itself = lb.spectral_metric(S[None], S, w, *sphere, basis=basis)
    other = lb.spectral_metric(uniform_sphere(400, 1)[None], S, w, *sphere, basis=basis)
    spot = lb.spectral_metric(np.repeat(S[:1], 40, axis=0)[None], S, w, *sphere, basis=basis)
    assert itself < 1e-12
    assert other < 0.02 * spot


def test_standoff_along_the_normal_does_not_change_coefficients(sphere, basis):
    mesh = trimesh.Trimesh(*sphere, process=False)
    P, face = trimesh.sample.sample_surface(mesh, 300, seed=3)
    w = np.full(300, 1 / 300)
    pushed = P + 0.05 * mesh.face_normals[face]
    assert np.allclose(lb.target_coefficients(basis, pushed, w), lb.target_coefficients(basis, P, w), atol=1e-9)


def test_scoring_interpolation_is_exact_at_vertices(sphere, basis):
    V, _ = sphere
    assert np.allclose(lb.evaluate(basis, V), basis.vectors, atol=1e-12)
    assert np.allclose(lb.evaluate(basis, 1.1 * V), basis.vectors, atol=1e-12)  # outside a convex mesh


def test_smooth_metric_gradient_matches_finite_differences(basis):
    S = uniform_sphere(300, 4)
    phi = lb.target_coefficients(basis, S, np.full(300, 1 / 300), smooth=True)
    X = 1.02 * uniform_sphere(10, 5)
    _, g = lb._smooth_metric_grad(basis, X, phi, 1.5)
    h = 1e-7
    num = np.zeros_like(X)
    for i in range(len(X)):
        for d in range(3):
            e = np.zeros_like(X)
            e[i, d] = h
            up, down = lb._smooth_metric_grad(basis, X + e, phi, 1.5)[0], lb._smooth_metric_grad(basis, X - e, phi, 1.5)[0]
            num[i, d] = (up - down) / (2 * h)
    assert np.abs(num - g).max() < 1e-6 * np.abs(g).max() + 1e-12


def test_run_lowers_the_metric_within_the_step_bound(sphere):
    S = uniform_sphere(500, 0)
    w = np.full(500, 1 / 500)
    task = Task(samples=S, weights=w, horizon=40, step=0.3, sigma=0.2, seed=0, mesh=sphere)
    res = get("lb-spectral")(task)
    X = res.paths
    assert X.shape == (1, 40, 3)
    initial = lb.spectral_metric(lb.initial_path(task), S, w, *sphere)
    final = lb.spectral_metric(X, S, w, *sphere)
    assert final < initial
    assert res.info["metric"] == pytest.approx(final) and res.info["K"] == 120
    assert np.linalg.norm(np.diff(X[0], axis=0), axis=1).max() <= task.step * (1 + 1e-3)
    p, _, _ = lb.closest(lb.cached_basis(*sphere), X[0])
    assert np.linalg.norm(X[0] - p, axis=1).max() < 0.1  # the surface term keeps it on the mesh


def test_needs_a_mesh():
    task = Task(samples=np.zeros((5, 3)), weights=np.full(5, 0.2), horizon=10, step=0.1, sigma=0.1)
    with pytest.raises(NotApplicable):
        lb.run(task)


def test_a_memoized_tour_is_charged_its_search():
    P = np.random.default_rng(11).random((300, 2))
    task = Task(samples=P, weights=np.full(300, 1 / 300), horizon=50, step=1.0, sigma=0.05)
    first, second = tsp.run(task), tsp.run(task)
    assert np.array_equal(first.paths, second.paths)
    assert second.seconds >= tsp.tour_seconds(P) > 0


def _two_blobs(weight_a: float = 3.0):
    """Even samples on the unit square; the utility of the left half weight_a times the right half's."""
    S = np.random.default_rng(0).random((1800, 2))
    w = np.where(S[:, 0] < 0.5, weight_a, 1.0)
    return S, w / w.sum(), weight_a / (weight_a + 1.0)


def test_tour_time_follows_the_utility():
    """On a two-blob utility (3:1) the tour spends 3/4 of its time in the heavier half: the toured samples are
    thinned to density p^2 (a tour through n points of a region of area A is ~ sqrt(n A) long)."""
    S, w, share = _two_blobs()
    X = tsp.run(Task(samples=S, weights=w, horizon=300, step=0.05, sigma=0.03)).paths[0]
    assert abs(np.mean(X[:, 0] < 0.5) - share) < 0.05
    flat = tsp.run(Task(samples=S, weights=np.full(len(S), 1 / len(S)), horizon=300, step=0.05, sigma=0.03))
    assert abs(np.mean(flat.paths[0][:, 0] < 0.5) - 0.5) < 0.05  # a uniform utility: half and half


@pytest.mark.parametrize("length", [3.0, pytest.param(6.0, marks=pytest.mark.heavy),
                                    pytest.param(10.5, marks=pytest.mark.heavy)])  # 22 s each: make test-heavy
def test_spread_tour_time_follows_the_utility(length):
    S, w, share = _two_blobs()
    Y, info = tsp.spread_path(S, w, 300, length, seed=0)
    assert abs(info["length"] - length) < 0.05 * length
    assert abs(np.mean(Y[:, 0] < 0.5) - share) < 0.06


def test_tour_exponent_and_thinning():
    assert tsp.tour_exponent(2) == 2.0 and tsp.tour_exponent(3) == 1.5
    w = np.array([4.0, 2.0, 0.0, 4.0])
    assert list(tsp.thin(np.full(5, 0.2), 2.0, 0)) == [0, 1, 2, 3, 4]  # equal weights: all kept
    kept = [set(tsp.thin(w, 2.0, seed)) for seed in range(200)]
    assert all({0, 3} <= k and 2 not in k for k in kept)  # the heaviest always, zero weight never
    assert abs(np.mean([1 in k for k in kept]) - 0.25) < 0.1  # half the weight: kept a quarter of the time
