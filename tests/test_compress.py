"""Sample compression: its MMD bound holds against exact NumPy sums, and the planner uses it by default."""

import json

import numpy as np
import pytest

from emmd_cli import compress
from cli_run import run_recording_warnings


def kmat(A, B, s):
    return np.exp(-((A[:, None] - B[None]) ** 2).sum(-1) / (2 * s * s))


def mmd(A, a, B, b, s):
    return float(np.sqrt(max(a @ kmat(A, A, s) @ a - 2 * a @ kmat(A, B, s) @ b + b @ kmat(B, B, s) @ b, 0.0)))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("fraction", [1.0, 0.5, 0.25, 0.125])
def test_bound_holds_against_exact_mmd(rng, dim, fraction):
    P = rng.normal(size=(1500, dim)) * [1.0, 0.5, 0.2][:dim]
    w = rng.random(1500)
    w[:100] = 0.0  # zero-weight samples are dropped with their empty cells
    w /= w.sum()
    s = 0.3
    c = compress.compress_at(P, w, s, fraction * s)
    assert c.weights.sum() == pytest.approx(1.0) and np.all(c.weights > 0)
    assert len(c.points) < len(P)
    exact = mmd(P, w, c.points, c.weights, s)
    assert exact <= c.bound
    X = rng.normal(size=(40, dim))
    u = np.full(40, 1 / 40)
    assert abs(mmd(X, u, P, w, s) - mmd(X, u, c.points, c.weights, s)) <= c.bound
    if fraction <= 0.25:  # the bound is second order: it shrinks as h^2
        assert c.bound < 0.1 and exact < c.bound


def test_centroids_lie_in_their_cells(rng):
    P = rng.random((5000, 3))
    c = compress.compress_at(P, np.full(5000, 1 / 5000), 1.0, 0.1)
    cells = np.unique(np.floor((P - P.min(axis=0)) / 0.1), axis=0)
    assert len(c.points) == len(cells)
    own = np.unique(np.floor((c.points - P.min(axis=0)) / 0.1), axis=0)
    assert len(own) == len(cells)  # each centroid inside its own cube


def test_choice_of_cell_size(rng, monkeypatch):
    P = rng.random((20_000, 3))
    w = np.full(20_000, 1 / 20_000)
    assert compress.compress(P, w, 0.4) is None  # fewer than MIN_SAMPLES
    monkeypatch.setattr(compress, "MIN_SAMPLES", 1000)
    c = compress.compress(P, w, 0.4, tolerance=1.0)
    assert c is not None and c.cell == pytest.approx(0.1)  # the coarsest, sigma / 4: 1,000 cells
    finer = compress.compress(P, w, 0.4, tolerance=0.5 * c.bound)
    assert finer is not None and finer.cell == pytest.approx(0.05) and finer.bound <= 0.5 * c.bound
    assert compress.compress(P, w, 0.4, tolerance=1e-12) is None  # nothing fine enough
    assert compress.compress(P, w, 0.01, tolerance=1.0) is None  # cells as many as samples: not worth it


@pytest.mark.heavy
def test_plan_compresses_many_samples_by_default(tmp_path):
    rng = np.random.default_rng(0)
    v = rng.normal(size=(60_000, 3))
    np.save(tmp_path / "cloud.npy", v / np.linalg.norm(v, axis=1, keepdims=True))
    args = ["plan", str(tmp_path / "cloud.npy"), "--horizon", "30", "--bandwidth", "0.3", "--max-iter", "40",
            "--json", "-o", str(tmp_path / "p.csv")]
    res = run_recording_warnings(*args)
    assert res.exit_code == 0, res.stderr
    m = json.loads(res.stdout)
    c = m["compression"]
    assert c["samples"] == 60_000 and c["cells"] < 30_000 and 0 < c["mmd_bound"] <= compress.TOLERANCE
    assert abs(c["objective_change"]) <= 2 * c["mmd_bound"] * np.sqrt(2) + c["mmd_bound"] ** 2  # |dE| bound
    assert set(m["wall_seconds"]) >= {"load", "prepare", "solve", "metrics", "write", "total"}
    res = run_recording_warnings(*args, "--no-compress")
    assert res.exit_code == 0, res.stderr
    assert "compression" not in json.loads(res.stdout)
