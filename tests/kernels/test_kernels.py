"""Kernel sums against plain NumPy references, and their gradients against finite differences."""

import numpy as np
import pytest

from emmd_cli.diagnostics import check_gradient
from emmd_cli.objective import EMMD
from emmd_cli.kernels import cells, rbf
from emmd_cli.kernels.common import CUTOFF_SIGMAS, sample_blocks


def numpy_emmd(X, W, p, s):
    n = len(X)
    K = np.exp(-((X[:, None] - X[None]) ** 2).sum(-1) / (2 * s * s))
    C = np.exp(-((X[:, None] - W[None]) ** 2).sum(-1) / (2 * s * s)) * p
    KW = np.exp(-((W[:, None] - W[None]) ** 2).sum(-1) / (2 * s * s))
    return K.sum() / n**2 - 2 * C.sum() / n, p @ KW @ p


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("sigma", [0.05, 0.3, 2.0])
def test_emmd_matches_numpy(rng, dim, sigma):
    X = rng.normal(size=(23, dim))
    W = rng.normal(size=(157, dim))
    p = rng.random(157)
    p /= p.sum()
    obj = EMMD(W, p, sigma)
    e_ref, c_ref = numpy_emmd(X, W, p, sigma)
    val, grad = obj.value_grad(X)
    assert val == pytest.approx(e_ref, rel=1e-12, abs=1e-14)
    assert obj.value(X) == pytest.approx(e_ref, rel=1e-12, abs=1e-14)
    assert obj.constant == pytest.approx(c_ref, rel=1e-12)
    assert obj.mmd2(X) >= -1e-12
    assert grad.shape == X.shape


@pytest.mark.parametrize("dim", [2, 3])
def test_emmd_gradient_finite_differences(rng, dim):
    X = rng.normal(size=(17, dim)) * 0.5
    W = rng.normal(size=(90, dim))
    p = np.full(90, 1 / 90)
    obj = EMMD(W, p, 0.4)

    def fg(z):
        v, g = obj.value_grad(z.reshape(X.shape))
        return v, g.ravel()

    assert check_gradient(fg, X.ravel(), rng) < 1e-6


def numpy_self(X, s):
    K = np.exp(-((X[:, None] - X[None]) ** 2).sum(-1) / (2 * s * s))
    return K.sum(), (-2 * K[:, :, None] * (X[:, None] - X[None]) / s**2).sum(1)


@pytest.mark.parametrize("spread", [1.0, 60.0])
def test_self_sum_gradient_matches_numpy(rng, spread):
    """The cell-list self term equals the exact sum: in one cell (spread 1) and on a grid of many
    cells (points 60 bandwidths apart at most, pairs beyond 8.49 sigma dropped)."""
    s = 0.6
    X = rng.random((300, 3)) * spread * s
    g = cells.grid(X, CUTOFF_SIGMAS * s)
    assert (int(np.prod(g.dims)) > 1) == (spread > 10)
    val, gs = rbf.self_sum_grad(np.ascontiguousarray(X[g.order].T), g.cell, g.starts, g.dims, s)
    grad = np.empty_like(gs)
    grad[g.order] = gs
    v_ref, g_ref = numpy_self(X, s)
    assert val == pytest.approx(v_ref, rel=1e-13)
    assert np.allclose(grad, g_ref, atol=1e-12)


def test_cell_grid_partition(rng):
    X = rng.random((500, 3)) * [5.0, 1.0, 0.01]
    g = cells.grid(X, 0.3)
    assert sorted(g.order.tolist()) == list(range(500))
    assert g.starts[-1] == 500 and len(g.starts) == np.prod(g.dims) + 1
    key = g.cell[0] + g.dims[0] * (g.cell[1] + g.dims[1] * g.cell[2])
    assert np.all(np.diff(key) >= 0)
    lo = X.min(axis=0)
    assert np.all(np.floor((X[g.order] - lo) / g.h).astype(int).T.clip(max=(g.dims - 1)[:, None]) == g.cell)
    tiny = cells.grid(rng.random((10, 3)) * 100, 1e-6)  # would be 1e24 cells: h grows instead
    assert np.prod(tiny.dims) <= cells.CELLS_PER_POINT * 10


@pytest.mark.parametrize("dim", [1, 4, 7, 30])
def test_emmd_any_dimension_matches_numpy(rng, dim):
    X = rng.normal(size=(19, dim))
    W = rng.normal(size=(1100, dim))  # more than one chunk of the generic loop
    p = rng.random(1100)
    p /= p.sum()
    sigma = 0.4 * np.sqrt(dim)
    obj = EMMD(W, p, sigma)
    e_ref, c_ref = numpy_emmd(X, W, p, sigma)
    val, grad = obj.value_grad(X)
    assert val == pytest.approx(e_ref, rel=1e-12, abs=1e-14)
    assert obj.constant == pytest.approx(c_ref, rel=1e-12)
    K = np.exp(-((X[:, None] - X[None]) ** 2).sum(-1) / (2 * sigma**2))
    C = np.exp(-((X[:, None] - W[None]) ** 2).sum(-1) / (2 * sigma**2)) * p
    g_ref = (-2 * (K[:, :, None] * (X[:, None] - X[None])).sum(1) / len(X) ** 2
             + 2 * (C[:, :, None] * (X[:, None] - W[None])).sum(1) / len(X)) / sigma**2
    assert np.allclose(grad, g_ref, rtol=1e-10, atol=1e-14)
    if dim == 4:
        def fg(z):
            v, gz = obj.value_grad(z.reshape(X.shape))
            return v, gz.ravel()

        assert check_gradient(fg, X.ravel(), rng) < 1e-6


def test_block_skipping_is_exact_for_far_samples(rng):
    """Samples far beyond the cutoff contribute nothing; near ones are all counted."""
    W = np.vstack([rng.normal(size=(64, 3)) * 0.1, rng.normal(size=(64, 3)) * 0.1 + 50.0])
    p = np.full(128, 1 / 128)
    X = rng.normal(size=(5, 3)) * 0.1
    obj = EMMD(W, p, 0.2)
    e_ref, c_ref = numpy_emmd(X, W, p, 0.2)
    assert obj.value(X) == pytest.approx(e_ref, rel=1e-13)
    assert obj.constant == pytest.approx(c_ref, rel=1e-13)


def test_sample_blocks_partition(rng):
    W = rng.random((1001, 3))
    order, blo, bhi, bstart = sample_blocks(W, 8)
    assert sorted(order.tolist()) == list(range(1001))
    assert bstart[0] == 0 and bstart[-1] == 1001
    for b in range(len(bstart) - 1):
        blk = W[order[bstart[b]:bstart[b + 1]]]
        assert 0 < len(blk) <= 8
        assert np.all(blk >= blo[:, b] - 1e-15) and np.all(blk <= bhi[:, b] + 1e-15)


def test_cache_dir_fallback(tmp_path, monkeypatch):
    from emmd_cli.kernels import cache_dir

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(cache_dir, "_writable", lambda p: str(p).startswith(str(tmp_path)))
    monkeypatch.setenv("EMMD_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir.ensure_writable_cache() == str(tmp_path / "c")
    import os

    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "c")


def test_polynomial_exponential_against_numpy():
    from emmd_cli.kernels.common import CUTOFF_HALF_R2, exp_neg

    e = np.concatenate([np.linspace(0.0, CUTOFF_HALF_R2, 20001), np.geomspace(1e-12, 1.0, 2001)])
    approx = np.array([exp_neg(x) for x in e])
    exact = np.exp(-e)
    rel = np.abs(approx - exact) / exact
    assert np.max(np.abs(approx - exact)) < 1e-14            # absolute, over the whole range used
    assert np.max(rel[e <= 4.0]) < 1e-14                      # relative, where the kernel matters
    assert np.max(rel) < 1e-7                                 # relative, out to the cut-off (truncation)
