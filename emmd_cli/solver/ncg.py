"""Nonlinear conjugate gradient with a strong-Wolfe line search (SciPy's ``line_search``).

The beta rules are small strategy functions in a table, as in pymanopt:
``BETA_RULES[name](g_new, g_old, d_old) -> beta``. Directions that are not
descent directions restart from steepest descent.

Scale-aware steps (``backtrack``): SciPy's search tries the step 1 first when it has no
previous decrease to go by (the first iteration, after a restart to steepest descent), and
its zoom cannot shrink that by more than about a thousand; where the gradient is 1e5 times
the useful step (a robot's joint angles under a large penalty) it fails every time, and the
outer loop stops making progress. With ``backtrack`` every search first tries at most the
step whose largest entry is twice that of the last step taken, and a search that still fails
along the steepest descent falls back to Armijo backtracking from that trial; while
backtracking has to shrink it, the next steps backtrack at once (SciPy's search would fail again).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import line_search

from emmd_cli.solver.settings import past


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
BACKTRACK_FACTOR = 0.1  # the fallback's step shrink ...
BACKTRACKS = 30         # ... at most this many times (down to 1e-30)

BETA_RULES = {
    "polak-ribiere": _polak_ribiere,
    "fletcher-reeves": _fletcher_reeves,
    "hestenes-stiefel": _hestenes_stiefel,
    "dai-yuan": _dai_yuan,
    "hager-zhang": _hager_zhang,
}


@dataclass
class NCGResult:
    z: np.ndarray
    f: float
    g: np.ndarray
    iterations: int
    evaluations: int
    reason: str
    step: float | None = None  # the largest entry of the last step taken (None: none taken)
    tiny_head: int = 0         # accepted steps below ``tiny`` in a row: the first run, ...
    tiny_longest: int = 0      # ... the longest, ...
    tiny_tail: int = 0         # ... and the run at the end


class _TimeUp(Exception):
    """The deadline passed during a line search (raised by :class:`_Memo` before a new evaluation)."""


class _Memo:
    """Evaluate (f, grad) once per point although the line search asks for them separately; past the
    ``deadline`` (after the first evaluation) a new point raises :class:`_TimeUp` instead: one evaluation
    of a huge problem can take minutes, so the clock is read before each."""

    def __init__(self, fun_grad, deadline: float | None = None):
        self.fun_grad = fun_grad
        self.deadline = deadline
        self.z = None
        self.evaluations = 0

    def __call__(self, z):
        if self.z is None or not np.array_equal(z, self.z):
            if self.evaluations and past(self.deadline):
                raise _TimeUp
            self.f, self.g = self.fun_grad(z)
            self.z = z.copy()
            self.evaluations += 1
        return self.f, self.g

    def f_(self, z):
        return self(z)[0]

    def g_(self, z):
        return self(z)[1]


def _backtrack(memo: _Memo, z: np.ndarray, d: np.ndarray, f: float, slope: float,
               trial: float) -> tuple[float | None, int]:
    """The largest step trial x BACKTRACK_FACTOR^k (k = 0..BACKTRACKS-1) with sufficient decrease
    (Armijo) and a strictly lower f (a step too small to change f in floating point is none), and k;
    (None, BACKTRACKS) if none."""
    for k in range(BACKTRACKS):
        alpha = trial * BACKTRACK_FACTOR ** k
        f_new = memo.f_(z + alpha * d)
        if f_new <= f + 1e-4 * alpha * slope and f_new < f:
            return alpha, k
    return None, BACKTRACKS


def _first_trial(f: float, f_old: float | None, g: np.ndarray, d: np.ndarray,
                 step: float | None) -> tuple[float | None, float]:
    """The scale-aware first trial step along d, and the ``f_old`` that makes SciPy's search try it.

    SciPy's first trial is min(1, 1.01 * 2 (f_old - f) / -g.d), 1 without f_old; here it is at most
    the step whose largest entry is twice the last one's (``step``; none taken yet: SciPy's)."""
    if step is None or step <= 0:
        return f_old, 1.0
    trial = min(1.0, 2.0 * step / float(np.max(np.abs(d))))
    if f_old is not None and f_old > f:
        trial = min(trial, 2.02 * (f_old - f) / float(-(g @ d)))
    return f - trial * float(g @ d) / 2.02, trial


def _search(memo: _Memo, z, d, g, f: float, previous, trial: float, stiff: bool,
            backtrack: bool) -> tuple[float | None, bool]:
    """The step along d (None: the search failed) and whether the next search goes straight to the
    fallback: SciPy's strong-Wolfe search (skipped while ``stiff``), then, along the steepest descent and
    with ``backtrack``, Armijo backtracking from ``trial``."""
    alpha = None
    if not stiff:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a failed search returns None
            alpha = line_search(memo.f_, memo.g_, z, d, g, f, previous, c1=1e-4, c2=WOLFE_C2, maxiter=20)[0]
    if alpha is None and backtrack and np.array_equal(d, -g):
        alpha, shrinks = _backtrack(memo, z, d, f, float(g @ d), trial)
        stiff = alpha is not None and shrinks > 0
    return alpha, stiff


def _stop_reason(history: list, f: float, f_new: float, ftol: float, rtol: float, window: int) -> str | None:
    """"no progress" when the step lowered f by less than ftol x max(1, |f|); else f_new joins the
    history, and "converged" when the last ``window`` steps together lowered it by less than rtol x
    max(1, |f_new|) (rtol > 0); else None."""
    if f - f_new <= ftol * max(1.0, abs(f)):
        return "no progress"
    history.append(f_new)
    if rtol > 0 and len(history) > window and history[-window - 1] - f_new <= rtol * max(1.0, abs(f_new)):
        return "converged"
    return None


def minimize(fun_grad, z0: np.ndarray, max_iter: int, gtol: float = 1e-6,
             beta: str = "polak-ribiere", ftol: float = 1e-12, rtol: float = 0.0,
             window: int = 10, backtrack: bool = False, step: float | None = None,
             deadline: float | None = None, tiny: float = 0.0, patience: int = 0) -> NCGResult:
    """Minimize a smooth function given as ``fun_grad(z) -> (f, grad)``.

    Stops when the largest gradient entry is <= ``gtol`` ("gradient"), when an
    iteration lowers f by less than ``ftol * max(1, |f|)`` ("no progress"), when the
    last ``window`` iterations together lowered it by less than ``rtol * max(1, |f|)``
    ("converged"), when
    the line search fails twice in a row ("line search failed") or after
    ``max_iter`` iterations ("iterations"), once ``deadline`` (``time.monotonic()``) has passed
    ("time limit"), or after ``patience`` accepted steps in a row whose largest entry is below ``tiny``
    ("stalled"; patience 0: never). ``backtrack``: scale-aware first steps from ``step``
    (the last step of the previous call) and a backtracking fallback, see the module docstring.
    """
    rule = BETA_RULES[beta]
    memo = _Memo(fun_grad, deadline)
    z = np.array(z0, dtype=float)
    f, g = memo(z)
    d = -g
    f_old = None
    reason = "iterations"
    it = 0
    history = [f]
    stiff = False  # backtrack: the last step needed the fallback, so this one goes straight to it
    small = head = longest = 0  # accepted steps in a row below ``tiny``: now, the first run, the longest
    while it < max_iter:
        if np.max(np.abs(g)) <= gtol:
            reason = "gradient"
            break
        if past(deadline):
            reason = "time limit"
            break
        if g @ d >= 0:
            d = -g
        previous, trial = _first_trial(f, f_old, g, d, step) if backtrack else (f_old, 1.0)
        try:
            alpha, stiff = _search(memo, z, d, g, f, previous, trial, stiff, backtrack)
            if alpha is None and not np.array_equal(d, -g):
                d = -g  # restart from steepest descent
                f_old = None
                continue
            if alpha is None:
                reason = "line search failed"
                break
            f_new, g_new = memo(z + alpha * d)
        except _TimeUp:  # the last accepted iterate stands
            reason = "time limit"
            break
        z = z + alpha * d
        step = alpha * float(np.max(np.abs(d)))
        it += 1
        small = small + 1 if step < tiny else 0
        head += small == it  # still the first run
        longest = max(longest, small)
        stop = "stalled" if patience and small >= patience else _stop_reason(history, f, f_new, ftol, rtol, window)
        if stop is not None:
            f, g, reason = f_new, g_new, stop
            break
        d = -g_new + rule(g_new, g, d) * d
        f_old, f, g = f, f_new, g_new
    return NCGResult(z=z, f=f, g=g, iterations=it, evaluations=memo.evaluations, reason=reason, step=step,
                     tiny_head=head, tiny_longest=longest, tiny_tail=small)
