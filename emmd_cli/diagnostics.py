"""``check_gradient``: compare an analytic gradient with central finite differences.

Used by the tests for every cost and constraint block (as pymanopt's checker).
"""

from __future__ import annotations

import numpy as np


def check_gradient(fun_grad, z: np.ndarray, rng: np.random.Generator | None = None,
                   directions: int = 6, eps: float = 1e-6) -> float:
    """Largest relative error between ``grad . v`` and the central difference along random v.

    ``fun_grad(z) -> (f, grad)``; a correct gradient gives about 1e-8 or less.
    """
    rng = rng or np.random.default_rng(0)
    _, g = fun_grad(z)
    worst = 0.0
    for _ in range(directions):
        v = rng.normal(size=z.shape)
        v /= np.linalg.norm(v)
        fp, _ = fun_grad(z + eps * v)
        fm, _ = fun_grad(z - eps * v)
        fd = (fp - fm) / (2 * eps)
        an = float(g @ v)
        worst = max(worst, abs(fd - an) / max(abs(fd), abs(an), 1e-8))
    return worst


def check_jacobian(block, z: np.ndarray, rng: np.random.Generator | None = None, eps: float = 1e-6) -> float:
    """For a constraint block ``z -> (c, vjp)``: relative error of ``vjp`` against differences of w.c(z)."""
    rng = rng or np.random.default_rng(1)
    c, _ = block(z)
    w = rng.normal(size=c.shape)

    def scalar(x):
        cx, vjp = block(x)
        return float(w @ cx), vjp(w)

    return check_gradient(scalar, z, rng, eps=eps)
