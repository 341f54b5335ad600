"""Occlusion in the camera coverage: one plate hides another, both ray engines agree, and a brute-force
segment-triangle test over all triangles (plain NumPy, no tree) gives the same seen samples."""

import json

import numpy as np
import pytest

from emmd_cli.geometry import visibility
from emmd_cli.geometry.sensor import camera_metrics, camera_seen, camera_visibility

ENGINES = ["igl", pytest.param("embree", marks=pytest.mark.skipif(not visibility.has_embree(),
                                                                   reason="embreex is not installed"))]


def plate(z: float, half: float = 1.0, flip: bool = False):
    """A square plate at height z (two triangles), wound counter-clockwise seen from +z unless ``flip``."""
    V = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return V, F[:, ::-1] if flip else F


def two_plates(flip_near: bool = False):
    (V0, F0), (V1, F1) = plate(0.0), plate(1.0, flip=flip_near)
    return np.vstack([V0, V1]), np.vstack([F0, F1 + len(V0)])


def grid(z: float, half: float = 0.8, n: int = 5) -> np.ndarray:
    g = np.linspace(-half, half, n)
    return np.array([[x, y, z] for x in g for y in g])


CAMERA = np.array([[0.0, 0.0, 3.0]])
DOWN = np.array([[0.0, 0.0, -1.0]])
SENSOR = dict(max_range=10.0, half_fov=1.0, max_incidence=1.3)


def scene():
    """Samples on the far plate, on the near plate, and one beside both plates; all facing up."""
    far, near, beside = grid(0.0), grid(1.0), np.array([[2.0, 0.0, 0.0]])
    S = np.vstack([far, near, beside])
    N = np.tile([0.0, 0.0, 1.0], (len(S), 1))
    parts = np.repeat([0, 1, 2], [len(far), len(near), 1])
    return S, N, parts


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("flip_near", [False, True])  # the ray meets the near plate's back or front face
def test_near_plate_hides_far_plate(engine, flip_near):
    S, N, parts = scene()
    mesh = two_plates(flip_near)
    free, seen = camera_visibility(S, N, CAMERA, DOWN, mesh=mesh, engine=engine, **SENSOR)
    assert free.all()                      # without occlusion every sample is in range, in view and facing
    assert not seen[parts == 0].any()      # the far plate lies behind the near one
    assert seen[parts == 1].all()          # the near plate faces the camera
    assert seen[parts == 2].all()          # beside the plates: nothing in the way
    assert np.array_equal(camera_seen(S, N, CAMERA, DOWN, mesh=mesh, engine=engine, **SENSOR), seen)
    assert np.array_equal(camera_seen(S, N, CAMERA, DOWN, **SENSOR), free)


def test_engines_agree_on_the_plates():
    if not visibility.has_embree():
        pytest.skip("embreex is not installed")
    S, N, _ = scene()
    got = [camera_seen(S, N, CAMERA, DOWN, mesh=two_plates(), engine=e, **SENSOR) for e in ("igl", "embree")]
    assert np.array_equal(*got)


def test_metrics_report_both_shares():
    S, N, parts = scene()
    w = np.where(parts == 0, 3.0, 1.0)     # the hidden far plate carries most of the utility
    m = camera_metrics(S, N, w, CAMERA, DOWN, mesh=two_plates(), **SENSOR)
    near = (parts > 0).mean()
    assert m["seen_area_share"] == pytest.approx(near) and m["seen_area_share_unoccluded"] == 1.0
    assert m["seen_utility_share"] == pytest.approx(w[parts > 0].sum() / w.sum())
    assert m["seen_utility_share_unoccluded"] == pytest.approx(1.0)
    assert m["sensor"]["occlusion"] is True
    plain = camera_metrics(S, N, w, CAMERA, DOWN, **SENSOR)  # no mesh: nothing occludes
    assert plain["sensor"]["occlusion"] is False
    assert plain["seen_area_share"] == plain["seen_area_share_unoccluded"] == 1.0


@pytest.mark.parametrize("engine", ENGINES)
def test_segments(engine):
    V, F = two_plates()
    O = np.array([[0, 0, 0.5], [0, 0, 0.5], [0, 0, 0.5], [0.3, 0.2, 2.0], [5, 5, 5]], float)
    T = np.array([[0, 0, 3.0], [0, 0, 0.9], [0, 0, -1.0], [0.3, 0.2, 2.0], [5, -5, 5]], float)
    assert visibility.visible(V, F, O, T, engine=engine).tolist() == [False, True, False, True, True]
    assert visibility.visible(V, F, np.zeros((0, 3)), np.zeros((0, 3)), engine=engine).shape == (0,)


def test_occluder_is_cached_by_content():
    V, F = two_plates()
    a = visibility.occluder(V, F, "igl")
    assert visibility.occluder(V, F, "igl") is a                    # the same arrays
    assert visibility.occluder(V.copy(), F.copy(), "igl") is a      # the same content
    assert visibility.occluder(V.tolist(), F.tolist(), "igl") is a
    assert visibility.occluder(V + 1.0, F, "igl") is not a
    S, N, _ = scene()  # an Occluder built once serves as the mesh of many calls
    assert np.array_equal(camera_seen(S, N, CAMERA, DOWN, mesh=a, **SENSOR),
                          camera_seen(S, N, CAMERA, DOWN, mesh=(V, F), engine="igl", **SENSOR))
    with pytest.raises(ValueError):
        visibility.resolve_engine("optix")


# --- brute force --------------------------------------------------------------------------------------
def brute_force_seen(S, N, own, P, views, V, F, max_range, half_fov, max_incidence, eps=1e-7):
    """Seen samples by plain Moller-Trumbore over every triangle (the sample's own triangle skipped),
    and the samples whose answer some hit within ``eps`` of an edge or an end could flip."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = B - A, C - A
    seen = np.zeros(len(S), dtype=bool)
    unsure = np.zeros(len(S), dtype=bool)
    for i in range(len(S)):
        ray = S[i] - P
        dist = np.linalg.norm(ray, axis=1)
        unit = ray / dist[:, None]
        in_view = np.einsum("tk,tk->t", unit, views) >= np.cos(half_fov)
        cams = np.flatnonzero((dist <= max_range) & in_view & (-(unit @ N[i]) >= np.cos(max_incidence)))
        for c in cams:
            d = P[c] - S[i]                                   # sample -> camera, t in [0, 1]
            p = np.cross(d, e2)
            det = np.einsum("fk,fk->f", e1, p)
            tv = S[i] - A
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.einsum("fk,fk->f", tv, p) / det
                q = np.cross(tv, e1)
                v = (q @ d) / det
                t = np.einsum("fk,fk->f", e2, q) / det
            others = np.arange(len(F)) != own[i]
            margin = np.minimum.reduce([u, v, 1 - u - v, t, 1 - t])
            hit = others & (margin > eps)
            near = others & (np.abs(margin) <= eps)
            unsure[i] |= near.any()
            if not hit.any():
                seen[i] = True
    return seen, unsure


def random_scene(seed: int, scale: float, shift: float):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (40, 3))
    tri = centres[:, None, :] + 0.35 * rng.normal(size=(40, 3, 3))
    V = tri.reshape(-1, 3)
    F = np.arange(len(V)).reshape(-1, 3)
    own = rng.integers(0, len(F), 400)
    r1, r2 = np.sqrt(rng.random(len(own))), rng.random(len(own))
    bary = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
    S = np.einsum("nk,nkd->nd", bary, tri[own])
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    N = n[own] * rng.choice([-1.0, 1.0], len(own))[:, None]  # either side of the triangle
    P = rng.uniform(-2.5, 2.5, (30, 3))
    views = rng.normal(size=(30, 3))
    views /= np.linalg.norm(views, axis=1, keepdims=True)
    move = lambda X: X * scale + shift  # noqa: E731
    return move(S), N, own, move(P), views, move(V), F


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("seed,scale,shift", [(0, 1.0, 0.0), (1, 1e-3, 0.0), (2, 40.0, 1e4)])
def test_brute_force_agrees(engine, seed, scale, shift):
    """Random triangles, samples on both sides of them, random cameras; millimetre-sized and far-off meshes
    too (libigl's ray test has an absolute tolerance, Embree works in float32)."""
    S, N, own, P, views, V, F = random_scene(seed, scale, shift)
    sensor = dict(max_range=4.0 * scale, half_fov=0.9, max_incidence=1.3)
    expected, unsure = brute_force_seen(S, N, own, P, views, V, F, **sensor)
    free, got = camera_visibility(S, N, P, views, mesh=(V, F), engine=engine, **sensor)
    assert unsure.sum() <= 4                                # grazing rays are rare here
    assert 0.2 < expected.mean() < free.mean()              # occlusion matters in this scene
    assert np.array_equal(got[~unsure], expected[~unsure])


# --- the command line ---------------------------------------------------------------------------------
def test_evaluate_occludes_by_default(tmp_path):
    import trimesh
    from typer.testing import CliRunner

    from emmd_cli.cli.app import app

    (V0, F0), (V1, F1) = plate(0.0), plate(0.5)
    mesh = tmp_path / "plates.stl"
    trimesh.Trimesh(np.vstack([V0, V1]), np.vstack([F0, F1 + 4]), process=False).export(str(mesh))
    g = [-0.7, 0.0, 0.7]
    rows = ["t,x,y,z,qw,qx,qy,qz"] + [f"{i},{x},{y},1.5,0,1,0,0" for i, (x, y) in
                                      enumerate((x, y) for x in g for y in g)]  # looking down
    cams = tmp_path / "cams.csv"
    cams.write_text("\n".join(rows) + "\n")
    runner = CliRunner()
    args = ["evaluate", str(cams), str(mesh), "--standoff", "1", "--count", "400", "--json"]
    on, off = (json.loads(runner.invoke(app, args + extra).stdout) for extra in ([], ["--no-occlusion"]))
    assert on["sensor"]["occlusion"] is True and off["sensor"]["occlusion"] is False
    assert on["seen_area_share_unoccluded"] == off["seen_area_share"] == 1.0
    assert 0.4 < on["seen_area_share"] < 0.6 and on["coverage"] == on["seen_area_share"]  # the lower plate is hidden
