"""Kernel throughput: billions of RBF kernel evaluations per second, value plus gradient, 3-D.

Cross term T x M with a bandwidth large enough that no block is skipped (raw
throughput), the self term (ordered pairs per second, all in one cell), and the same
cross term in NumPy broadcasting as a baseline measured in the same run. The
practical limit, also in the same run: a tight Numba loop over the same pairs
(samples as three flat arrays, no blocks, the same polynomial exponential), written
here and nowhere else. Medians of several runs.
"""

from __future__ import annotations

import numpy as np

from numba import njit, prange

from _common import emit, timed

from emmd_cli.kernels import cells, rbf
from emmd_cli.kernels.common import CUTOFF_HALF_R2, CUTOFF_SIGMAS, exp_neg, sample_blocks
from emmd_cli.kernels.warmup import warm_up


def numpy_cross(X, W, p, s):
    d = X[:, None, :] - W[None]
    k = p * np.exp(-np.sum(d * d, axis=2) / (2 * s * s))
    return k.sum(), -(k[:, :, None] * d).sum(axis=1) / (s * s)


@njit(parallel=True, fastmath=True, cache=True)
def tight_cross(X, w0, w1, w2, p, inv2s2):
    """The cross term value and gradient with nothing but the arithmetic: the loop the kernels aim at."""
    n, m = X.shape[0], w0.shape[0]
    out = np.zeros(n)
    g = np.zeros((n, 3))
    for a in prange(n):
        x0, x1, x2 = X[a, 0], X[a, 1], X[a, 2]
        acc = g0 = g1 = g2 = 0.0
        for j in range(m):
            d0, d1, d2 = x0 - w0[j], x1 - w1[j], x2 - w2[j]
            e = (d0 * d0 + d1 * d1 + d2 * d2) * inv2s2
            kv = p[j] * exp_neg(min(e, CUTOFF_HALF_R2))
            kv = kv if e < CUTOFF_HALF_R2 else 0.0
            acc += kv
            g0 += kv * d0
            g1 += kv * d1
            g2 += kv * d2
        out[a] = acc
        g[a, 0], g[a, 1], g[a, 2] = g0, g1, g2
    return out.sum(), g


def main(repeats: int = 7) -> None:
    rng = np.random.default_rng(0)
    T, M = 1000, 20000
    X = rng.random((T, 3))
    W = rng.random((M, 3))
    p = np.full(M, 1.0 / M)
    order, blo, bhi, bstart = sample_blocks(W, M)  # one block: raw throughput
    Wt = np.ascontiguousarray(W[order].T)
    pp = p[order].copy()
    sigma = 1.0  # the unit cube is well inside the cutoff: every pair is evaluated
    warm_up("rbf")
    cross = lambda: rbf.cross_sum_grad(X, Wt, pp, blo, bhi, bstart, sigma)  # noqa: E731
    cross()
    t_cross, all_cross, _ = timed(cross, repeats)
    flat = [np.ascontiguousarray(W[:, k]) for k in range(3)]
    tight = lambda: tight_cross(X, *flat, p, 0.5 / sigma**2)  # noqa: E731
    assert abs(tight()[0] - cross()[0]) <= 1e-9 * abs(cross()[0])  # the same sum
    t_tight, all_tight, _ = timed(tight, repeats)
    Xs = rng.random((3000, 3))
    g = cells.grid(Xs, CUTOFF_SIGMAS * sigma)  # one cell: every ordered pair is evaluated
    Xt = np.ascontiguousarray(Xs[g.order].T)
    selfs = lambda: rbf.self_sum_grad(Xt, g.cell, g.starts, g.dims, sigma)  # noqa: E731
    selfs()
    t_self, all_self, _ = timed(selfs, repeats)
    Tn, Mn = 200, 5000  # NumPy baseline on a smaller problem (memory T*M*3)
    t_np, all_np, _ = timed(lambda: numpy_cross(X[:Tn], W[:Mn], p[:Mn], sigma), repeats)
    # the bunny-sized objective call (T=200, M=1000) with block skipping, as in the solver
    from emmd_cli.objective import EMMD

    Wb = rng.random((1000, 3)) * 1.4  # about the span of the unit bunny pushed out by 0.2
    obj = EMMD(Wb, np.full(1000, 1e-3), 0.0707)
    Xb = rng.random((200, 3)) * 1.4
    obj.value_grad(Xb)
    t_obj, _, _ = timed(lambda: obj.value_grad(Xb), 50)
    emit("kernel_throughput", {
        "cross_value_grad_gevals_per_s": T * M / t_cross / 1e9,
        "self_value_grad_ordered_pairs_per_s_e9": 3000 * 3000 / t_self / 1e9,
        "numpy_cross_value_grad_gevals_per_s": Tn * Mn / t_np / 1e9,
        "speedup_vs_numpy": (T * M / t_cross) / (Tn * Mn / t_np),
        "tight_loop_gevals_per_s": T * M / t_tight / 1e9,
        "share_of_tight_loop": t_tight / t_cross,
        "objective_call_ms_T200_M1000_span1.4_sigma0.0707": t_obj * 1e3,
        "sizes": {"cross": [T, M], "self": 3000, "numpy": [Tn, Mn]},
        "repeats": repeats,
        "seconds": {"cross": all_cross, "self": all_self, "numpy": all_np, "tight": all_tight},
    })


if __name__ == "__main__":
    main()
