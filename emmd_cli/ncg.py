"""Nonlinear conjugate gradient with a strong-Wolfe line search (SciPy's ``line_search``).

The beta rules are small strategy functions in a table, as in pymanopt:
``BETA_RULES[name](g_new, g_old, d_old) -> beta``. Directions that are not
descent directions restart from steepest descent.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import line_search


def _fletcher_reeves(g, g0, d0):
    return (g @ g) / (g0 @ g0)


def _polak_ribiere(g, g0, d0):  # PR+: never negative, an automatic restart
    return max(0.0, g @ (g - g0) / (g0 @ g0))


def _hestenes_stiefel(g, g0, d0):
    y = g - g0
    den = d0 @ y
    return max(0.0, (g @ y) / den) if den != 0 else 0.0


def _dai_yuan(g, g0, d0):
    den = d0 @ (g - g0)
    return (g @ g) / den if den != 0 else 0.0


def _hager_zhang(g, g0, d0):
    y = g - g0
    den = d0 @ y
    if den == 0:
        return 0.0
    beta = (y - 2.0 * d0 * (y @ y) / den) @ g / den
    eta = -1.0 / (np.linalg.norm(d0) * min(0.01, np.linalg.norm(g0)))
    return max(beta, eta)


WOLFE_C2 = 0.1  # curvature condition of the strong Wolfe line search

BETA_RULES = {
    "polak-ribiere": _polak_ribiere,
    "fletcher-reeves": _fletcher_reeves,
    "hestenes-stiefel": _hestenes_stiefel,
    "dai-yuan": _dai_yuan,
    "hager-zhang": _hager_zhang,
}


@dataclass
class InnerResult:
    z: np.ndarray
    f: float
    g: np.ndarray
    iterations: int
    evaluations: int
    reason: str


class _Memo:
    """Evaluate (f, grad) once per point although the line search asks for them separately."""

    def __init__(self, fun_grad):
        self.fun_grad = fun_grad
        self.z = None
        self.evaluations = 0

    def __call__(self, z):
        if self.z is None or not np.array_equal(z, self.z):
            self.f, self.g = self.fun_grad(z)
            self.z = z.copy()
            self.evaluations += 1
        return self.f, self.g

    def f_(self, z):
        return self(z)[0]

    def g_(self, z):
        return self(z)[1]


def minimize(fun_grad, z0: np.ndarray, max_iter: int, gtol: float = 1e-6,
             beta: str = "polak-ribiere", ftol: float = 1e-12, rtol: float = 0.0,
             window: int = 10) -> InnerResult:
    """Minimize a smooth function given as ``fun_grad(z) -> (f, grad)``.

    Stops when the largest gradient entry is <= ``gtol`` ("gradient"), when an
    iteration lowers f by less than ``ftol * max(1, |f|)`` ("no progress"), when the
    last ``window`` iterations together lowered it by less than ``rtol * max(1, |f|)``
    ("converged"), when
    the line search fails twice in a row ("line search failed") or after
    ``max_iter`` iterations ("iterations").
    """
    rule = BETA_RULES[beta]
    memo = _Memo(fun_grad)
    z = np.array(z0, dtype=float)
    f, g = memo(z)
    d = -g
    f_old = None
    reason = "iterations"
    it = 0
    history = [f]
    while it < max_iter:
        if np.max(np.abs(g)) <= gtol:
            reason = "gradient"
            break
        if g @ d >= 0:
            d = -g
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a failed search returns None, handled below
            alpha = line_search(memo.f_, memo.g_, z, d, g, f, f_old, c1=1e-4, c2=WOLFE_C2, maxiter=20)[0]
        if alpha is None:
            if np.array_equal(d, -g):
                reason = "line search failed"
                break
            d = -g  # restart from steepest descent
            f_old = None
            continue
        z = z + alpha * d
        f_new, g_new = memo(z)
        it += 1
        if f - f_new <= ftol * max(1.0, abs(f)):
            f, g = f_new, g_new
            reason = "no progress"
            break
        history.append(f_new)
        if rtol > 0 and len(history) > window and history[-window - 1] - f_new <= rtol * max(1.0, abs(f_new)):
            f, g = f_new, g_new
            reason = "converged"
            break
        d = -g_new + rule(g_new, g, d) * d
        f_old, f, g = f, f_new, g_new
    return InnerResult(z=z, f=f, g=g, iterations=it, evaluations=memo.evaluations, reason=reason)
