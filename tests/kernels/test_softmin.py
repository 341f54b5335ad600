"""The smooth signed surface distance kernel against a plain NumPy reference and finite differences."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from emmd_cli.geometry.clearance import NEIGHBOURS, SurfaceDistance
from emmd_cli.kernels.softmin import smooth_distance


def reference(X, points, normals, tau):
    """The formula of the kernel's docstring in NumPy (the code SurfaceDistance ran before the kernel)."""
    d, idx = cKDTree(points).query(X, k=NEIGHBOURS)
    d = np.maximum(d, 1e-12)
    e = np.exp(-(d - d[:, :1]) / tau)
    w = e / e.sum(axis=1, keepdims=True)
    diff = X[:, None, :] - points[idx]
    unit = diff / d[..., None]
    u = d[:, 0] - tau * np.log(e.sum(axis=1))
    gu = np.einsum("tk,tkj->tj", w, unit)
    hk = np.einsum("tkj,tkj->tk", diff, normals[idx])
    h = np.sum(w * hk, axis=1)
    gh = np.einsum("tk,tkj->tj", w, normals[idx]) + np.einsum("tk,tkj->tj", w * hk, gu[:, None, :] - unit) / tau
    th = np.tanh(h / tau)
    return u * th, th[:, None] * gu + (u * (1.0 - th * th) / tau)[:, None] * gh


@pytest.fixture(scope="module")
def sphere():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(3000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return SurfaceDistance(2.0 * n, n)


@pytest.mark.parametrize("radius", [0.5, 1.97, 2.0, 2.03, 4.0])
def test_matches_the_numpy_reference(sphere, radius):
    rng = np.random.default_rng(int(radius * 100))
    X = rng.normal(size=(40, 3))
    X *= radius / np.linalg.norm(X, axis=1, keepdims=True)
    d, g = sphere(X)
    d_ref, g_ref = reference(X, sphere.points, sphere.normals, sphere.tau)
    np.testing.assert_allclose(d, d_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10, atol=1e-12)


def test_gradient_matches_finite_differences(sphere):
    rng = np.random.default_rng(5)
    X = rng.normal(size=(30, 3))
    X *= rng.uniform(1.9, 2.1, size=(30, 1)) / np.linalg.norm(X, axis=1, keepdims=True)
    _, g = sphere(X)
    h = 1e-6 * sphere.tau
    for c in range(3):
        E = np.zeros_like(X)
        E[:, c] = h
        # the same neighbours on both sides: differentiate the kernel at fixed neighbour sets
        d, idx = sphere.tree.query(X, k=NEIGHBOURS)
        plus = smooth_distance(X + E, sphere.points, sphere.normals, idx, np.linalg.norm(
            (X + E)[:, None, :] - sphere.points[idx], axis=2), sphere.tau)[0]
        minus = smooth_distance(X - E, sphere.points, sphere.normals, idx, np.linalg.norm(
            (X - E)[:, None, :] - sphere.points[idx], axis=2), sphere.tau)[0]
        np.testing.assert_allclose((plus - minus) / (2 * h), g[:, c], rtol=1e-5, atol=1e-6)


def test_sign_inside_and_outside(sphere):
    d, _ = sphere(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 3.0]]))
    assert d[0] < -0.5 and d[1] > 0.5
