"""Augmented Lagrangian (Birgin & Martinez) around nonlinear conjugate gradient.

Problem: minimize f(z) subject to h(z) = 0 and g(z) <= 0. The inner problem

    L(z) = f + lam.h + rho/2 |h|^2 + 1/(2 rho) sum(max(0, mu + rho g)^2 - mu^2)

is minimized by :func:`emmd_cli.solver.ncg.minimize`, warm-started from the last
iterate. Outer updates: lam += rho h, mu = max(0, mu + rho g), rho *= gamma when
the violation did not shrink by the factor tau. ``run(problem) -> Result`` with
iterations, evaluations and the stopping reason, as in pymanopt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from emmd_cli.solver.ncg import minimize

# A constraint block: z -> (values, vjp) where vjp(v) = J(z)^T v.
ConstraintFn = Callable[[np.ndarray], tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]]


@dataclass
class Problem:
    """Smooth cost, equality and inequality blocks, and the reported violation measure."""

    cost: Callable[[np.ndarray], tuple[float, np.ndarray]]
    equality: ConstraintFn | None = None
    inequality: ConstraintFn | None = None
    violation: Callable[[np.ndarray], float] | None = None
    recentre: Callable[[np.ndarray], np.ndarray] | None = None  # re-parametrize between outer iterations


@dataclass
class Options:
    max_iter: int = 400        # total NCG iterations over all outer iterations
    tol: float = 1e-3          # feasibility: problem.violation(z) <= tol
    gtol: float = 1e-5         # stationarity: largest entry of grad L
    rtol: float = 0.0          # convergence: relative decrease of L over ``window`` NCG iterations (0: off)
    window: int = 10
    inner_iter: int = 60       # NCG iterations per outer iteration at most
    rho0: float = 10.0
    gamma: float = 10.0
    tau: float = 0.5
    rho_max: float = 1e8
    max_outer: int = 50
    beta: str = "polak-ribiere"
    backtrack: bool = False    # scale-aware first trial steps, and a backtracking fallback (ncg.minimize)


@dataclass
class Multipliers:
    lam: np.ndarray | None = None
    mu: np.ndarray | None = None
    rho: float | None = None


@dataclass(frozen=True)
class Record:
    """One outer iteration, for progress and the ``-v`` log: NCG iterations so far, the augmented
    Lagrangian at the end of the inner solve, the violation, the penalty rho, the step |dz| (max norm),
    and which restart (:mod:`emmd_cli.solver.restarts`) it belongs to."""

    outer: int
    iterations: int
    cost: float
    violation: float
    rho: float
    step: float
    attempt: int = 0


@dataclass
class Result:
    z: np.ndarray
    cost: float
    max_violation: float
    iterations: int
    evaluations: int
    outer_iterations: int
    stop_reason: str
    seconds: float
    multipliers: Multipliers = field(default_factory=Multipliers)


def _block(fn, z):
    if fn is None:
        return np.zeros(0), (lambda v: np.zeros_like(z))
    return fn(z)


def max_violation(problem: Problem, z: np.ndarray) -> float:
    if problem.violation is not None:
        return float(problem.violation(z))
    h, _ = _block(problem.equality, z)
    g, _ = _block(problem.inequality, z)
    return float(max(np.max(np.abs(h), initial=0.0), np.max(g, initial=0.0)))


def run(problem: Problem, z0: np.ndarray, options: Options | None = None,
        start: Multipliers | None = None, callback: Callable[[Record], None] | None = None) -> Result:
    """Solve ``problem`` from ``z0``; ``callback(record)`` after each outer step."""
    opt = options or Options()
    t0 = time.perf_counter()
    z = np.array(z0, dtype=float)
    h, _ = _block(problem.equality, z)
    g, _ = _block(problem.inequality, z)
    start = start or Multipliers()
    lam = start.lam if start.lam is not None and start.lam.shape == h.shape else np.zeros_like(h)
    mu = start.mu if start.mu is not None and start.mu.shape == g.shape else np.zeros_like(g)
    rho = start.rho or opt.rho0

    def lagrangian(z):
        f, df = problem.cost(z)
        h, hvjp = _block(problem.equality, z)
        g, gvjp = _block(problem.inequality, z)
        val, grad = f, df.copy()
        if h.size:
            val += lam @ h + 0.5 * rho * (h @ h)
            grad += hvjp(lam + rho * h)
        if g.size:
            act = np.maximum(0.0, mu + rho * g)
            val += (act @ act - mu @ mu) / (2.0 * rho)
            grad += gvjp(act)
        return val, grad

    iterations = evaluations = outer = 0
    prev_viol = np.inf
    reason = "iterations"
    stalled = 0
    last_step = None
    while iterations < opt.max_iter and outer < opt.max_outer:
        inner = minimize(lagrangian, z, min(opt.inner_iter, opt.max_iter - iterations), opt.gtol, opt.beta,
                         rtol=opt.rtol, window=opt.window, backtrack=opt.backtrack, step=last_step)
        last_step = inner.step
        step = float(np.max(np.abs(inner.z - z), initial=0.0))
        z = inner.z if problem.recentre is None else problem.recentre(inner.z)
        iterations += inner.iterations
        evaluations += inner.evaluations
        outer += 1
        h, _ = _block(problem.equality, z)
        g, _ = _block(problem.inequality, z)
        viol = max_violation(problem, z)
        if callback is not None:
            callback(Record(outer, iterations, float(inner.f), viol, float(rho), step))
        lam = lam + rho * h
        mu = np.maximum(0.0, mu + rho * g)
        stationary = inner.reason in ("gradient", "no progress", "converged")
        if viol <= opt.tol and stationary:
            reason = "converged"
            break
        stalled = stalled + 1 if inner.iterations == 0 else 0
        if stalled >= 3:
            reason = "no progress"
            break
        if viol > opt.tau * prev_viol and viol > opt.tol:
            rho = min(rho * opt.gamma, opt.rho_max)
        prev_viol = viol
    f, _ = problem.cost(z)
    return Result(z=z, cost=float(f), max_violation=max_violation(problem, z), iterations=iterations,
                  evaluations=evaluations + 1, outer_iterations=outer, stop_reason=reason,
                  seconds=time.perf_counter() - t0, multipliers=Multipliers(lam, mu, rho))
