"""Metrics against plain NumPy references on small inputs."""

import numpy as np
import pytest

from emmd_cli import metrics

from emmd_cli.geometry import polyline


def brute_distance(S, paths):
    best = np.full(len(S), np.inf)
    for P in paths:
        for a, b in zip(P[:-1], P[1:]):
            for i, s in enumerate(S):
                ab = b - a
                t = np.clip((s - a) @ ab / (ab @ ab), 0, 1)
                best[i] = min(best[i], np.linalg.norm(s - (a + t * ab)))
    return best


def test_distance_and_coverage(rng):
    S = rng.random((60, 2))
    w = rng.random(60)
    paths = rng.random((2, 5, 2))
    d = metrics.distance_to_paths(S, paths, chunk=7)
    assert np.allclose(d, brute_distance(S, paths))
    r = 0.1
    assert metrics.coverage(S, w, paths, r) == pytest.approx(w[d <= r].sum() / w.sum())


def test_length_and_max_step():
    P = np.array([[[0, 0], [3, 4], [3, 5]]], dtype=float)
    assert polyline.length(P) == pytest.approx(6.0)
    assert metrics.max_step(P) == pytest.approx(5.0)


def test_mmd2_reference(rng):
    S = rng.normal(size=(80, 3))
    w = np.full(80, 1 / 80)
    paths = rng.normal(size=(1, 12, 3))
    s = 0.7
    X = paths[0]
    k = lambda A, B: np.exp(-((A[:, None] - B[None]) ** 2).sum(-1) / (2 * s * s))  # noqa: E731
    ref = k(X, X).mean() - 2 * (k(X, S) @ w).mean() + w @ k(S, S) @ w
    m2, e = metrics.mmd2(S, w, paths, s)
    assert m2 == pytest.approx(ref, rel=1e-11)
    assert e == pytest.approx(ref - w @ k(S, S) @ w, rel=1e-11)


def test_mmd2_zero_when_trajectory_equals_samples(rng):
    S = rng.normal(size=(30, 2))
    m2, _ = metrics.mmd2(S, np.full(30, 1 / 30), S[None], 0.5)
    assert abs(m2) < 1e-13
