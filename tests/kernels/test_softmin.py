"""The smooth surface distance kernel against a plain NumPy reference and finite differences, and the
smooth signed distance against its exact twin on adversarial geometry: below the exact distance outside by at
most the documented margin (so no phantom violation where the exact test has more slack), above it by no more
than the nearest sample is, signed by the exact inside test."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from emmd_cli.geometry.clearance import NEIGHBOURS, ExactSurface, SurfaceDistance
from emmd_cli.geometry.proximity import MeshQuery
from emmd_cli.kernels.softmin import smooth_distance


def reference(X, points, tau):
    """The formula of the kernel's docstring in NumPy."""
    d, idx = cKDTree(points).query(X, k=NEIGHBOURS)
    d = np.maximum(d, 1e-12)
    e = np.exp(-(d - d[:, :1]) / tau)
    w = e / e.sum(axis=1, keepdims=True)
    unit = (X[:, None, :] - points[idx]) / d[..., None]
    return d[:, 0] - tau * np.log(e.sum(axis=1)), np.einsum("tk,tkj->tj", w, unit)


@pytest.fixture(scope="module")
def sphere():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(3000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return SurfaceDistance(2.0 * n, n, lambda X: np.linalg.norm(X, axis=1) < 2.0)


@pytest.mark.parametrize("radius", [0.5, 1.97, 2.0, 2.03, 4.0])
def test_matches_the_numpy_reference(sphere, radius):
    rng = np.random.default_rng(int(radius * 100))
    X = rng.normal(size=(40, 3))
    X *= radius / np.linalg.norm(X, axis=1, keepdims=True)
    d, g = sphere(X)
    u, gu = reference(X, sphere.points, sphere.tau)
    sign = np.where(np.linalg.norm(X, axis=1) < 2.0, -1.0, 1.0)
    np.testing.assert_allclose(d, sign * u, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(g, sign[:, None] * gu, rtol=1e-10, atol=1e-12)


def test_gradient_matches_finite_differences(sphere):
    rng = np.random.default_rng(5)
    X = rng.normal(size=(30, 3))
    X *= rng.uniform(1.9, 2.1, size=(30, 1)) / np.linalg.norm(X, axis=1, keepdims=True)
    _, idx = sphere.tree.query(X, k=NEIGHBOURS)
    _, g, _ = smooth_distance(X, sphere.points, sphere.normals, idx,
                              np.linalg.norm(X[:, None] - sphere.points[idx], axis=2), sphere.tau)
    h = 1e-6 * sphere.tau
    for c in range(3):
        E = np.zeros_like(X)
        E[:, c] = h
        # the same neighbours on both sides: differentiate the kernel at fixed neighbour sets
        plus, minus = (smooth_distance(Y, sphere.points, sphere.normals, idx,
                                       np.linalg.norm(Y[:, None] - sphere.points[idx], axis=2), sphere.tau)[0]
                       for Y in (X + E, X - E))
        np.testing.assert_allclose((plus - minus) / (2 * h), g[:, c], rtol=1e-5, atol=1e-6)


def test_sign_inside_and_outside(sphere):
    d, _ = sphere(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 3.0]]))
    assert d[0] < -0.5 and d[1] > 0.5


def test_a_point_cloud_has_no_inside():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(500, 3))
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    surface = SurfaceDistance(n, n)
    assert surface(np.zeros((1, 3)))[0][0] > 0.5


def _plates():
    """Two thin plates meeting at an angle (0.02 thick), a needle and a sliver."""
    a = trimesh.creation.box([2.0, 1.0, 0.02])
    b = trimesh.creation.box([2.0, 1.0, 0.02])
    b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 3, [1, 0, 0], [0, 0.5, 0]))
    needle = trimesh.creation.cylinder(radius=0.005, height=1.5, sections=6)
    needle.apply_translation([0.0, -1.2, 0.3])
    return trimesh.util.concatenate([a, b, needle])


def _coincident():
    """Two boxes sharing a face (coincident, opposite faces), the shared face duplicated once more."""
    a = trimesh.creation.box([1.0, 1.0, 1.0])
    b = trimesh.creation.box([1.0, 1.0, 1.0])
    b.apply_translation([1.0, 0.0, 0.0])
    m = trimesh.util.concatenate([a, b])
    shared = m.faces[np.isclose(m.vertices[m.faces].mean(axis=1)[:, 0], 0.5)]
    return trimesh.Trimesh(m.vertices, np.vstack([m.faces, shared]), process=False)


def _sliver():
    """A needle-thin triangle fan (slivers) on a plate: faces of aspect ratio 1e4."""
    plate = trimesh.creation.box([1.0, 1.0, 0.05])
    V = np.array([[0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [1.0, 1e-4, 0.5], [1.0, 2e-4, 0.5]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    return trimesh.util.concatenate([plate, trimesh.Trimesh(V, F, process=False)])


def _sheet():
    """An open square sheet, outward normal +z only (an open shell's piece)."""
    return trimesh.Trimesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)


RIM = np.array([[1.0 + t, 0.0, 0.0] for t in (0.05, 0.1, 0.2)])     # beside the first plate's rim, in its plane
BEHIND = np.array([[0.2, 0.1, -t] for t in (0.05, 0.1, 0.2)])       # behind the open sheet, where the old
                                                                     # tangent-plane sign said "inside"


@pytest.mark.parametrize("build,beside", [(_plates, RIM), (_sheet, BEHIND), (_coincident, None), (_sliver, None)],
                         ids=["plates-needle", "open-sheet", "coincident", "slivers"])
def test_within_the_margin_of_the_exact_distance(build, beside):
    """At points near edges, corners, plate rims and beside a plate in its own plane (where the tangent-plane
    sign vanished): outside points get at least the exact distance less the documented margin tau log k, at most
    the nearest sample's distance; inside points are negative."""
    mesh = build()
    rng = np.random.default_rng(7)
    dense, faces = trimesh.sample.sample_surface(mesh, 20_000, seed=2)
    query = MeshQuery(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    surface = SurfaceDistance.on_mesh(dense, mesh.face_normals[faces], query, np.zeros(3), 1.0)
    exact = ExactSurface(query, np.zeros(3), 1.0)
    V = np.asarray(mesh.vertices)
    edges = V[mesh.edges_unique]
    on_edges = edges[:, 0] + rng.uniform(size=(len(edges), 1)) * (edges[:, 1] - edges[:, 0])
    near = np.vstack([V, on_edges])[rng.choice(len(V) + len(on_edges), 600)]
    c = 0.1
    X = near + rng.normal(size=near.shape) * rng.uniform(0.2, 3.0, size=(len(near), 1)) * c
    X = X if beside is None else np.vstack([X, beside])
    d_s, _ = surface(X)
    d_e, _ = exact(X)
    outside = d_e > 0
    d0 = surface.tree.query(X)[0]
    assert np.all(d_s[outside] >= d_e[outside] - surface.margin() - 1e-12)
    assert np.all(d_s[outside] <= d0[outside] + 1e-12)
    assert np.all(d_s[d_e < -surface.margin()] < 0)  # inside (nearer the surface u may be negative itself)
    if beside is not None:  # the phantom: the clearance c holds with more slack than the margin, and d_s says so
        holds = d_e[-len(beside):] >= c + surface.margin()
        assert holds.any() and np.all(d_s[-len(beside):][holds] >= c)
