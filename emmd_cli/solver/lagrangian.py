"""Augmented Lagrangian (Birgin & Martinez) around nonlinear conjugate gradient.

Problem: minimize f(z) subject to h(z) = 0 and g(z) <= 0. The inner problem

    L(z) = f + lam.h + rho/2 |h|^2 + 1/(2 rho) sum(max(0, mu + rho g)^2 - mu^2)

is minimized by :func:`emmd_cli.solver.ncg.minimize`, warm-started from the last
iterate. Outer updates: lam += rho h, mu = max(0, mu + rho g), rho *= gamma when
the violation did not shrink by the factor tau (not after an inner solve that took no step: then nothing
could shrink it, and a growing rho only stiffens the next search). ``STALLS`` inner solves in a row without a
step end the solve with "no progress", but in the first ``EARLY_SHARE`` of the budget only at a measured
stationary point (the largest gradient entry at most gtol): a failed line search is not convergence.
``run(problem, z0, settings) -> ALResult`` with iterations, evaluations and the stopping reason, as in pymanopt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from emmd_cli.solver.ncg import minimize
from emmd_cli.solver.problem import Problem
from emmd_cli.solver.settings import SolverSettings

STALLS = 3          # inner solves in a row that take no step end the solve ...
EARLY_SHARE = 0.1   # ... but before this share of the budget only at a measured stationary point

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
class ALResult:
    z: np.ndarray
    cost: float
    max_violation: float
    iterations: int
    evaluations: int
    outer_iterations: int
    stop_reason: str
    seconds: float
    multipliers: Multipliers = field(default_factory=Multipliers)


def max_violation(problem: Problem, z: np.ndarray) -> float:
    if problem.violation is not None:
        return float(problem.violation(z))
    (h, _), (g, _) = problem.blocks(z)
    return float(max(np.max(np.abs(h), initial=0.0), np.max(g, initial=0.0)))


def run(problem: Problem, z0: np.ndarray, settings: SolverSettings | None = None,
        start: Multipliers | None = None, callback: Callable[[Record], None] | None = None) -> ALResult:
    """Solve ``problem`` from ``z0``; ``callback(record)`` after each outer step."""
    opt = settings or SolverSettings()
    t0 = time.perf_counter()
    z = np.array(z0, dtype=float)
    (h, _), (g, _) = problem.blocks(z)
    start = start or Multipliers()
    lam = start.lam if start.lam is not None and start.lam.shape == h.shape else np.zeros_like(h)
    mu = start.mu if start.mu is not None and start.mu.shape == g.shape else np.zeros_like(g)
    rho = start.rho or opt.rho0

    def lagrangian(z):
        f, df = problem.cost(z)
        (h, hvjp), (g, gvjp) = problem.blocks(z)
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
                         rtol=opt.rtol, window=opt.window, backtrack=opt.backtrack, step=last_step,
                         deadline=opt.deadline)
        last_step = inner.step
        step = float(np.max(np.abs(inner.z - z), initial=0.0))
        z = inner.z if problem.recentre is None else problem.recentre(inner.z)
        iterations += inner.iterations
        evaluations += inner.evaluations
        outer += 1
        (h, _), (g, _) = problem.blocks(z)
        viol = max_violation(problem, z)
        if callback is not None:
            callback(Record(outer, iterations, float(inner.f), viol, float(rho), step))
        lam = lam + rho * h
        mu = np.maximum(0.0, mu + rho * g)
        stationary = inner.reason in ("gradient", "no progress", "converged")
        if viol <= opt.tol and stationary:
            reason = "converged"
            break
        if inner.reason == "time limit":
            reason = "time limit"
            break
        if inner.iterations == 0:  # no step: the violation could not shrink, so rho stays
            stalled += 1
            last_step = None  # the next search starts from SciPy's unit step, not the last scale
            if stalled >= STALLS and (iterations >= EARLY_SHARE * opt.max_iter or inner.reason == "gradient"):
                reason = "no progress"
                break
            continue
        stalled = 0
        if viol > opt.tau * prev_viol and viol > opt.tol:
            rho = min(rho * opt.gamma, opt.rho_max)
        prev_viol = viol
    if stalled:  # the outer iterations ran out while no inner solve could take a step
        reason = "no progress"
    f, _ = problem.cost(z)
    return ALResult(z=z, cost=float(f), max_violation=max_violation(problem, z), iterations=iterations,
                  evaluations=evaluations + 1, outer_iterations=outer, stop_reason=reason,
                  seconds=time.perf_counter() - t0, multipliers=Multipliers(lam, mu, rho))
