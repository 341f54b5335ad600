"""Kernel throughput: billions of RBF kernel evaluations per second, value plus gradient, 3-D.

Cross term T x M with a bandwidth large enough that no block is skipped (raw
throughput), the symmetric self term (ordered pairs per second), and the same
cross term in NumPy broadcasting as a baseline measured in the same run.
Medians of several runs.
"""

from __future__ import annotations

import numpy as np

from _common import emit, timed

from emmd_cli.kernels import rbf
from emmd_cli.kernels.common import default_blocks, sample_blocks
from emmd_cli.kernels.warmup import warm_up


def numpy_cross(X, W, p, s):
    d = X[:, None, :] - W[None]
    k = p * np.exp(-np.sum(d * d, axis=2) / (2 * s * s))
    return k.sum(), -(k[:, :, None] * d).sum(axis=1) / (s * s)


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
    Xt = np.ascontiguousarray(rng.random((3, 3000)))
    selfs = lambda: rbf.self_sum_grad(Xt, default_blocks(), sigma)  # noqa: E731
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
        "objective_call_ms_T200_M1000_span1.4_sigma0.0707": t_obj * 1e3,
        "sizes": {"cross": [T, M], "self": 3000, "numpy": [Tn, Mn]},
        "repeats": repeats,
        "seconds": {"cross": all_cross, "self": all_self, "numpy": all_np},
    })


if __name__ == "__main__":
    main()
