"""HEDAC with the drone's camera (emmd_cli.baselines.hedac_camera): the 3-D field, the bounds, the views, the
sweep, and that it sees more than a random walk of the same length."""

import inspect

import numpy as np
import pytest
import trimesh

from emmd_cli.baselines import NotApplicable, Task, get
from emmd_cli.baselines import hedac_camera as hc
from emmd_cli.domains.surface import surface_sampler
from emmd_cli.geometry.sensor import DEFAULT_RANGE_FACTOR, camera_seen
from emmd_cli.geometry.proximity import MeshQuery

STANDOFF = 0.4


def structure():
    """Two separate bodies: a pillar 0.6 x 0.6 x 3 and a slab 2 x 1.2 x 0.4 beside it, 0.5 apart."""
    pillar = trimesh.creation.box([0.6, 0.6, 3.0], trimesh.transformations.translation_matrix([0, 0, 1.5]))
    slab = trimesh.creation.box([2.0, 1.2, 0.4], trimesh.transformations.translation_matrix([1.8, 0, 0.2]))
    m = trimesh.util.concatenate([pillar, slab])
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


@pytest.fixture
def task(monkeypatch):
    monkeypatch.setattr(hc, "VOXELS", 12_000)  # a coarser grid: a fast test
    V, F = structure()
    pts, nrm, _ = surface_sampler(V, F)(800, np.random.default_rng(3))
    w = np.full(len(pts), 1.0 / len(pts))
    return Task(samples=pts + STANDOFF * nrm, weights=w, horizon=60, step=0.3, sigma=0.15, seed=0,
                mesh=(V, F), standoff=STANDOFF, normals=nrm)


def test_space_laplacian_and_gradients(task):
    setup = hc.Setup(task)
    sp = setup.space
    L = sp.L
    assert abs(L - L.T).max() < 1e-12 and np.allclose(np.asarray(L.sum(axis=1)).ravel(), 0)
    assert L.diagonal().max() <= 6 / sp.h**2 + 1e-9  # 7-point stencil, free neighbours only
    # the free cells are in the band between the inner wall and the range
    idx = np.argwhere(sp.free)
    d = MeshQuery(*task.mesh).signed(sp.lo + (idx + 0.5) * sp.h)[0]
    assert np.all(d >= setup.inner) and np.all(d <= setup.range)
    s = np.random.default_rng(0).random(L.shape[0])
    u = sp.solver(0.3)(s)
    np.testing.assert_allclose(u + 0.3 * (L @ u), s, atol=1e-10)
    # gradients of a linear function are exact wherever a free neighbour exists
    a = np.array([0.3, -1.0, 2.0])
    G = sp.gradients((sp.lo + (idx + 0.5) * sp.h) @ a)
    ok = np.all(np.abs(G[sp.free]) > 0, axis=1)
    np.testing.assert_allclose(G[sp.free][ok], np.broadcast_to(a, (ok.sum(), 3)), atol=1e-9)


def test_turn_towards_is_bounded_and_exact():
    rng = np.random.default_rng(1)
    for _ in range(50):
        v, t = (x / np.linalg.norm(x) for x in rng.standard_normal((2, 3)))
        out = hc.turn_towards(v, t, 0.4)
        assert np.linalg.norm(out) == pytest.approx(1.0)
        angle = np.arccos(np.clip(v @ t, -1, 1))
        assert np.arccos(np.clip(v @ out, -1, 1)) == pytest.approx(min(angle, 0.4), abs=1e-9)
    np.testing.assert_allclose(hc.turn_towards(v, v, 0.4), v)


def test_camera_run_respects_its_bounds_and_reports_the_sweep(task, monkeypatch):
    monkeypatch.setattr(hc, "LENGTH_SWEEP", (0.1, 0.4))
    monkeypatch.setattr(hc, "BLUR_SWEEP", (0.5, 1.0))
    res = get("hedac-camera")(task)
    P, views = res.paths[0], np.asarray(res.info["views"])
    assert res.paths.shape == (1, task.horizon, 3) and views.shape == (task.horizon, 3)
    np.testing.assert_allclose(np.linalg.norm(views, axis=1), 1.0, atol=1e-12)
    assert np.all(np.linalg.norm(np.diff(P, axis=0), axis=1) <= task.step * (1 + 1e-12))
    turns = np.arccos(np.clip(np.sum(views[1:] * views[:-1], axis=1), -1, 1))
    assert turns.max() <= res.info["turn"] + 1e-9
    # the stand-off: every segment keeps the clearance (half the stand-off), every waypoint within range
    q = MeshQuery(*task.mesh)
    assert res.info["clearance"] == pytest.approx(0.5 * STANDOFF)
    assert q.segments(P[:-1], P[1:])[0].min() >= res.info["clearance"]
    assert q.signed(P)[0].max() <= DEFAULT_RANGE_FACTOR * STANDOFF * (1 + 1e-9)
    # the sweep: every combination reported, the best seen utility share kept, its cost in the seconds
    sweep = res.info["sweep"]
    assert [(r["length_fraction"], r["blur_factor"]) for r in sweep] == [(0.1, 0.5), (0.1, 1.0), (0.4, 0.5),
                                                                         (0.4, 1.0)]
    best = max(r["seen_utility_share"] for r in sweep)
    assert res.info["seen_utility_share"] == pytest.approx(best)
    assert res.seconds >= sum(r["seconds"] for r in sweep)
    # the share reported is the drone's metric of these positions and views
    setup = hc.Setup(task)
    seen = setup.camera.seen(P, views)
    assert res.info["seen_utility_share"] == pytest.approx(task.weights[seen].sum() / task.weights.sum())


def random_walk_share(setup, seed):
    """A random walk with the same rules (band, step bound, turn bound), its camera on the nearest surface point."""
    rng = np.random.default_rng(seed)
    q, view = setup.start(), None
    P, views = [], []
    for _ in range(setup.task.horizon):
        c = setup.query.closest(q)[1][0]
        aim = (c - q) / np.linalg.norm(c - q)
        view = aim if view is None else hc.turn_towards(view, aim, setup.turn)
        P.append(q)
        views.append(view)
        q = setup.move(q, hc.unit_or_random(rng.standard_normal(3), rng), rng)
    P, views = np.array(P), np.array(views)
    steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
    assert np.median(steps) > 0.9 * setup.task.step  # a walk of about the same length
    return float(setup.weights[setup.camera.seen(P, views)].sum())


def test_camera_sees_more_than_a_random_walk(task):
    setup = hc.Setup(task)
    path, info = hc.camera_path(setup, 0.2 * setup.extent)  # one run, no sweep: no best-of-many advantage
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert np.median(steps) > 0.9 * task.step
    ours = float(setup.weights[setup.camera.seen(path, info["views"])].sum())
    walks = [random_walk_share(setup, seed) for seed in range(3)]
    assert ours > max(walks) + 0.05, (ours, walks)


def test_camera_needs_a_mesh_with_normals_and_a_standoff(task):
    box = Task(samples=task.samples[:, :2], weights=task.weights, horizon=10, step=0.1, sigma=0.1,
               bounds=(np.zeros(2), np.ones(2)))
    with pytest.raises(NotApplicable):
        get("hedac-camera")(box)
    flat = Task(**{**task.__dict__, "standoff": 0.0})
    with pytest.raises(NotApplicable):
        hc.run(flat)


def test_occlusion_is_used_when_the_metric_offers_it(task):
    setup = hc.Setup(task)
    assert ("mesh" in setup.camera.extra) == ("mesh" in inspect.signature(camera_seen).parameters)


def test_camera_coverage_is_a_unit_mass_time_average(task, monkeypatch):
    seen = []
    original = hc.source_density

    def spy(target, coverage, mass=1.0):
        seen.append(coverage.copy())
        return original(target, coverage, mass)

    monkeypatch.setattr(hc, "source_density", spy)
    setup = hc.Setup(task)
    hc.camera_path(setup, 0.2 * setup.extent)
    assert len(seen) == 2 * task.horizon - 1  # before each view and before each move
    assert seen[0].sum() == 0  # nothing seen yet
    for c in seen[1:]:
        assert c.sum() == pytest.approx(1.0, rel=1e-12) and np.all(c >= 0)
