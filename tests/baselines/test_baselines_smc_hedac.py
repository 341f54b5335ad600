"""SMC (Fourier ergodic metric and feedback law) and HEDAC (grid and mesh) baselines."""

import math

import numpy as np
import pytest
import trimesh

from emmd_cli.baselines import NotApplicable, Task, get, hedac, smc
from emmd_cli.domains.surface import surface_sampler
from emmd_cli.domains.repair import weld
from emmd_cli.metrics import mmd2
from emmd_cli.geometry.proximity import point_mesh_distance

UNIT = (np.zeros(2), np.ones(2))


def blob(rng, centre, spread, n):
    return np.clip(np.asarray(centre) + spread * rng.standard_normal((n, len(centre))), 0.0, 1.0)


def uniform(n):
    return np.full(n, 1.0 / n)


def step_lengths(path):
    return np.linalg.norm(np.diff(path, axis=0), axis=1)


# ---------------------------------------------------------------------- Fourier metric


def brute_force_metric(X, S, w, lo, hi, K):
    """sum_k Lambda_k (c_k - phi_k)^2 with explicit loops over k (2-D)."""
    L = hi - lo
    total = 0.0
    for k1 in range(K):
        for k2 in range(K):
            h = math.sqrt(L[0] * (1.0 if k1 == 0 else 0.5) * L[1] * (1.0 if k2 == 0 else 0.5))

            def f(x):
                return math.cos(k1 * math.pi * (x[0] - lo[0]) / L[0]) * math.cos(k2 * math.pi * (x[1] - lo[1]) / L[1]) / h

            c = sum(f(x) for x in X) / len(X)
            phi = sum(wj * f(s) for s, wj in zip(S, w))
            total += (1 + k1 * k1 + k2 * k2) ** -1.5 * (c - phi) ** 2
    return total


def test_fourier_metric_matches_brute_force(rng):
    lo, hi = np.array([-1.0, 0.5]), np.array([1.0, 2.0])
    paths = lo + (hi - lo) * rng.random((2, 7, 2))  # two agents, all 14 points averaged
    S = lo + (hi - lo) * rng.random((5, 2))
    w = rng.random(5)
    w /= w.sum()
    got = smc.fourier_metric(paths, S, w, (lo, hi), K=4)
    want = brute_force_metric(paths.reshape(-1, 2), S, w, lo, hi, 4)
    assert got > 0
    assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_fourier_metric_vanishes_on_the_target(rng):
    S = blob(rng, [0.65, 0.65], 0.1, 20_000)
    w = uniform(len(S))
    random_path = smc.fourier_metric(rng.random((1, 200, 2)), S, w, UNIT)
    assert smc.fourier_metric(S[None], S, w, UNIT) < 1e-12 * random_path
    fresh = blob(rng, [0.65, 0.65], 0.1, 20_000)  # an independent draw of the same density
    assert smc.fourier_metric(fresh[None], S, w, UNIT) < 1e-3 * random_path


@pytest.mark.parametrize("lo, hi, n, K, picks", [
    ([-1.0, 0.5], [1.0, 2.0], 300, 8, [(0, 0), (1, 0), (0, 3), (2, 5), (7, 7), (6, 1)]),
    ([0.0, 0.0, -2.0], [1.0, 3.0, 1.0], 36, 4, [(0, 0, 0), (1, 0, 0), (0, 2, 1), (3, 3, 3)]),
])
def test_basis_is_orthonormal_on_the_box(lo, hi, n, K, picks):
    lo, hi = np.array(lo), np.array(hi)
    axes = [a + (np.arange(n) + 0.5) * (b - a) / n for a, b in zip(lo, hi)]  # midpoint rule
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    F = smc.basis(X, (lo, hi), K)
    cols = np.stack([F[(slice(None),) + k] for k in picks], axis=1)
    gram = cols.T @ cols * np.prod(hi - lo) / len(X)
    np.testing.assert_allclose(gram, np.eye(len(picks)), atol=1e-9)


# ---------------------------------------------------------------------- SMC


def blob_task(rng, horizon=200, step=0.007, **kw):
    S = blob(rng, [0.65, 0.65], 0.1, 2000)
    return Task(samples=S, weights=uniform(len(S)), horizon=horizon, step=step, sigma=0.05, seed=0, bounds=UNIT, **kw)


def test_smc_metric_decreases_and_beats_a_straight_line(rng):
    task = blob_task(rng)
    res = smc.run(task)
    T = task.horizon
    assert res.paths.shape == (1, T, 2) and res.info["K"] == 20 and res.seconds > 0
    path = res.paths[0]
    np.testing.assert_allclose(path[0], [0.5, 0.5])  # the box centre
    np.testing.assert_allclose(step_lengths(path), task.step, atol=1e-9)
    assert np.all((path >= 0) & (path <= 1))
    final = smc.fourier_metric(res.paths, task.samples, task.weights, UNIT)
    assert res.info["metric"] == pytest.approx(final)
    early = smc.fourier_metric(res.paths[:, : T // 4], task.samples, task.weights, UNIT)
    assert final < 0.5 * early
    # the box diagonal through the blob's centre, same length and number of points
    s = np.arange(T) * task.step / math.sqrt(2)
    line = np.stack([s, s], axis=1)[None]
    assert final < 0.2 * smc.fourier_metric(line, task.samples, task.weights, UNIT)


def test_smc_keeps_constant_speed_at_the_walls_in_3d(rng):
    S = blob(rng, [0.9, 0.1, 0.5], 0.15, 1000)
    task = Task(samples=S, weights=uniform(len(S)), horizon=150, step=0.03, sigma=0.05, seed=0,
                bounds=(np.zeros(3), np.ones(3)), start=np.array([0.99, 0.01, 0.5]))
    res = smc.run(task)
    path = res.paths[0]
    assert res.paths.shape == (1, 150, 3) and res.info["K"] == 8
    np.testing.assert_allclose(path[0], task.start)
    np.testing.assert_allclose(step_lengths(path), task.step, atol=1e-9)
    assert np.all((path >= 0) & (path <= 1))


# ---------------------------------------------------------------------- HEDAC grid


def neumann_laplacian(u, hx, hy):
    """5-point Laplacian with mirrored ghost cells (zero normal flux), written with np.pad."""
    p = np.pad(u, 1, mode="edge")
    return ((p[2:, 1:-1] - 2 * u + p[:-2, 1:-1]) / hx**2 +
            (p[1:-1, 2:] - 2 * u + p[1:-1, :-2]) / hy**2)


def test_source_is_the_squared_residual_with_unit_mass(rng):
    target = rng.random(40)
    coverage = rng.random(40)
    mass = 0.5 + rng.random(40)
    s = hedac.source_density(target, coverage, mass)
    want = np.where(target > coverage, (target - coverage) ** 2, 0.0)  # max(m - c, 0)^2, written out
    want /= np.sum(mass * want)
    np.testing.assert_allclose(s, want, rtol=1e-13)
    assert np.sum(mass * s) == pytest.approx(1.0)
    assert not np.allclose(s, np.maximum(target - coverage, 0) / np.sum(mass * np.maximum(target - coverage, 0)))
    np.testing.assert_allclose(hedac.source_density(target, target + 1), target / target.sum())  # nothing left


def test_grid_field_solves_its_pde(rng):
    shape, h, alpha, beta = (12, 9), (0.1, 0.2), 0.05, 1.0
    target = rng.random(shape)
    target /= target.sum()
    coverage = 0.5 * rng.random(shape) / target.size
    u = hedac.grid_field(target, coverage, alpha, beta, h)
    source = np.maximum(target - coverage, 0) ** 2
    source /= source.sum()
    residual = beta * u - alpha * neumann_laplacian(u, *h) - source
    assert np.linalg.norm(residual) < 1e-8 * np.linalg.norm(source)
    assert np.all(u > 0)  # an M-matrix with a non-negative right-hand side


def record_coverage(monkeypatch):
    """The coverage every call of source_density sees, with its mass weights."""
    seen = []
    original = hedac.source_density

    def spy(target, coverage, mass=1.0):
        seen.append((coverage.copy(), mass))
        return original(target, coverage, mass)

    monkeypatch.setattr(hedac, "source_density", spy)
    return seen


def test_grid_coverage_is_the_normalized_time_average(rng, monkeypatch):
    S = blob(rng, [0.4, 0.6], 0.1, 500)
    task = Task(samples=S, weights=uniform(len(S)), horizon=40, step=0.02, sigma=0.05, seed=0, bounds=UNIT)
    seen = record_coverage(monkeypatch)
    path, info = hedac.grid_path(task)
    assert len(seen) == task.horizon - 1
    for coverage, _ in seen:  # unit mass at every step, not t / T
        assert coverage.sum() == pytest.approx(1.0, rel=1e-12)
    # the last one is the mean of the footprints at every point but the last
    xc, yc, _ = hedac.cell_centres(np.zeros(2), np.ones(2), hedac.GRID)
    mean = np.mean([hedac.grid_footprint(x, xc, yc, info["footprint"]) for x in path[:-1]], axis=0)
    np.testing.assert_allclose(seen[-1][0], mean, atol=1e-15)


def test_hedac_grid_prefers_the_heavier_blob(rng):
    heavy, light = np.array([0.25, 0.5]), np.array([0.75, 0.5])
    S = np.vstack([blob(rng, heavy, 0.08, 700), blob(rng, light, 0.08, 300)])
    task = Task(samples=S, weights=uniform(len(S)), horizon=200, step=0.02, sigma=0.05, seed=0, bounds=UNIT)
    path, info = hedac.grid_path(task, length=0.2, footprint=0.05)
    assert path.shape == (200, 2)
    assert info["grid"] == [100, 100] and info["beta"] == 1.0 and info["alpha"] == pytest.approx(0.04)
    assert np.all(step_lengths(path) <= task.step * (1 + 1e-12))
    assert np.all((path >= 0) & (path <= 1))
    near_heavy = np.sum(np.linalg.norm(path - heavy, axis=1) < 0.2)
    near_light = np.sum(np.linalg.norm(path - light, axis=1) < 0.2)
    assert near_heavy > near_light > 0


def test_hedac_tuning_keeps_the_best_of_its_reported_sweep(rng):
    S = np.vstack([blob(rng, [0.3, 0.3], 0.08, 600), blob(rng, [0.75, 0.7], 0.06, 400)])
    task = Task(samples=S, weights=uniform(len(S)), horizon=60, step=0.04, sigma=0.03, seed=0, bounds=UNIT)
    res = hedac.run(task)
    sweep = res.info["sweep"]
    grid = [(a, f) for a in hedac.LENGTH_SWEEP for f in hedac.FOOTPRINT_SWEEP]
    assert [(r["length_fraction"], r["footprint_factor"]) for r in sweep] == grid
    assert res.info["sweep_runs"] == len(grid)
    scores = [r["mmd2"] for r in sweep]
    best = int(np.argmin(scores))
    assert res.info["mmd2"] == min(scores) and len(set(scores)) > 1  # the parameters matter
    assert (res.info["length_fraction"], res.info["footprint_factor"]) == grid[best]
    assert res.info["alpha"] == pytest.approx((grid[best][0] * 1.0) ** 2)  # sqrt(alpha / beta) = fraction x D, D = 1
    # the kept path is that run's, scored on the task's own samples
    assert mmd2(task.samples, task.weights, res.paths, task.sigma)[0] == pytest.approx(min(scores), rel=1e-12)
    again, _ = hedac.grid_path(task, length=grid[best][0], footprint=grid[best][1] * task.sigma)
    np.testing.assert_array_equal(res.paths[0], again)
    # seconds: the whole sweep (every run and the set-up)
    assert res.seconds >= sum(r["seconds"] for r in sweep) and res.info["sweep_seconds"] == res.seconds


# ---------------------------------------------------------------------- HEDAC mesh


def sphere():
    m = trimesh.creation.icosphere(subdivisions=3)
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces)


def test_face_gradients_are_exact_for_linear_functions(rng):
    V, F = sphere()
    a = rng.standard_normal(3)
    G = hedac.face_gradients(V, F, V @ a)
    N, _ = hedac.face_normals_areas(V, F)
    tangential = a - (N @ a)[:, None] * N  # the in-plane part of a on every face
    np.testing.assert_allclose(G, tangential, atol=1e-10)


def test_closest_point_is_on_the_mesh_and_nearest(rng):
    V, F = sphere()
    surface = hedac.Surface(V, F)
    X = rng.standard_normal((50, 3)) * 0.3 + rng.choice([-1, 1], (50, 3)) * 0.5
    exact = point_mesh_distance(X, V, F)
    P = np.array([surface.closest_point(x)[0] for x in X])  # all faces
    np.testing.assert_allclose(point_mesh_distance(P, V, F), 0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(P - X, axis=1), exact, atol=1e-12)
    near = 1.05 * X / np.linalg.norm(X, axis=1, keepdims=True)  # the local search, near the surface
    np.testing.assert_allclose(np.linalg.norm(surface.project(near) - near, axis=1),
                               point_mesh_distance(near, V, F), atol=1e-12)


def test_weld_turns_a_triangle_soup_back_into_the_mesh():
    V, F = sphere()
    soup_V, soup_F = V[F].reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3)  # every face its own corners
    W, G = weld(soup_V, soup_F)
    assert len(W) == len(V) and len(G) == len(F)
    np.testing.assert_array_equal(W[G], V[F])  # same triangles, same winding


def test_refine_keeps_the_surface_and_bounds_the_edges():
    V, F = sphere()
    V2, F2 = hedac.refine(V, F, 0.1)
    P = V2[F2]
    assert np.max(np.linalg.norm(P - np.roll(P, 1, axis=1), axis=2)) <= 0.1
    np.testing.assert_allclose(point_mesh_distance(V2, V, F), 0, atol=1e-12)  # same (flat) triangles
    _, A = hedac.face_normals_areas(V, F)
    _, A2 = hedac.face_normals_areas(V2, F2)
    assert A2.sum() == pytest.approx(A.sum(), rel=1e-12)
    assert hedac.refine(V, F, 1.0)[0] is V  # already fine enough: unchanged


def test_hedac_mesh_flies_at_the_standoff_and_travels(rng):
    V, F = sphere()
    pts, nrm, _ = surface_sampler(V, F)(1000, rng)
    s = 0.1
    task = Task(samples=pts + s * nrm, weights=uniform(1000), horizon=150, step=0.05, sigma=0.15, seed=0,
                mesh=(V, F), standoff=s, normals=nrm)
    path, info = hedac.mesh_path(task)  # sqrt(alpha / beta) = 0.2 D, footprint sigma
    assert path.shape == (150, 3) and info["input_vertices"] == len(V)
    assert info["vertices"] > len(V)  # edges up to ~0.17 refined to sigma = 0.15
    # s along the blended vertex normal: at most s from the icosphere, and at least s times
    # the cosine between vertex and face normals (> 0.99 at this resolution)
    dist = point_mesh_distance(path, V, F)
    assert np.all(dist <= s + 1e-9) and np.all(dist >= 0.99 * s)
    # radius check: between the offset inscribed sphere (flat faces) and the offset unit sphere
    N, _ = hedac.face_normals_areas(V, F)
    inradius = np.min(np.einsum("fk,fk->f", N, V[F[:, 0]]))
    r = np.linalg.norm(path, axis=1)
    assert np.all(r >= inradius + 0.99 * s) and np.all(r <= 1 + s + 1e-9)
    # at the start (a sample's surface point pushed out) the flying point is s above p
    assert abs(dist[0] - s) < 1e-2 * s
    assert np.all(step_lengths(path) <= task.step)
    assert np.median(step_lengths(path)) > 0.9 * task.step
    # it goes round: reaches the hemisphere opposite its start and several octants
    u = path / r[:, None]
    assert np.min(u @ u[0]) < -0.5
    assert len({tuple(o) for o in (u > 0).astype(int)}) >= 4


def test_hedac_mesh_coverage_has_unit_area_mass_and_the_sweep_is_kept(rng, monkeypatch):
    V, F = sphere()
    pts, nrm, _ = surface_sampler(V, F)(600, rng)
    s = 0.1
    task = Task(samples=pts + s * nrm, weights=uniform(600), horizon=25, step=0.05, sigma=0.15, seed=0,
                mesh=(V, F), standoff=s, normals=nrm)
    seen = record_coverage(monkeypatch)
    res = hedac.run(task)
    assert len(seen) == len(res.info["sweep"]) * (task.horizon - 1)
    for coverage, mass in seen:
        assert np.sum(mass * coverage) == pytest.approx(1.0, rel=1e-12)
    scores = [r["mmd2"] for r in res.info["sweep"]]
    assert res.info["mmd2"] == min(scores)
    assert mmd2(task.samples, task.weights, res.paths, task.sigma)[0] == pytest.approx(min(scores), rel=1e-12)
    assert res.seconds >= sum(r["seconds"] for r in res.info["sweep"])


# ---------------------------------------------------------------------- applicability


def test_not_applicable_without_a_suitable_domain(rng):
    S = rng.random((50, 2))
    free = Task(samples=S, weights=uniform(50), horizon=10, step=0.02, sigma=0.05)
    with pytest.raises(NotApplicable):
        smc.run(free)
    with pytest.raises(NotApplicable):
        get("hedac")(free)
    box3 = Task(samples=rng.random((50, 3)), weights=uniform(50), horizon=10, step=0.02, sigma=0.05,
                bounds=(np.zeros(3), np.ones(3)))
    with pytest.raises(NotApplicable):  # the grid version is 2-D only, and there is no mesh
        hedac.run(box3)
