"""Augmented Lagrangian (Birgin & Martinez) around nonlinear conjugate gradient, with ALGENCAN's and IPOPT's
safeguards.

Problem: minimize f(z) subject to h(z) = 0 and g(z) <= 0. The inner problem

    L(z) = f + lam.h + rho/2 |h|^2 + 1/(2 rho) sum(max(0, mu + rho g)^2 - mu^2)

is minimized by :func:`emmd_cli.solver.ncg.minimize`, warm-started from the last iterate. Outer updates:
lam += rho h, mu = max(0, mu + rho g), and rho grows only when the violation did not shrink by the factor tau
(not after an inner solve that took no step: then nothing could shrink it, and a growing rho only stiffens the
next search), up to ``rho_max``: by gamma when it did not shrink by the factor STALL_DECREASE either, by
sqrt(gamma) when it shrank by less than tau asks (a violation falling steadily but slowly does not drive rho
to its cap in a few outer iterations, where NCG crawls).

A **stall** is an infeasible iterate the augmented Lagrangian cannot move towards feasibility: an inner
solve that takes no step, or STALL_PATIENCE accepted steps in a row smaller than STALL_STEP x max(1, |z|)
(NCG's "stalled"), or two penalty raises in a row (or a raise at the cap) that leave the violation above
STALL_DECREASE x its value before them. A stall starts a **feasibility phase** (IPOPT's restoration phase is
the model): minimize the squared constraint excess alone, 1/2 (|h|^2 + |max(0, g + tol)|^2), from the iterate,
and from ``problem.reroute(iterate)`` when the problem has one (a path rerouted around a wall it is stuck in),
and from the best iterate met so far; the least violated result wins. When it is at most half as violated as
the stalled iterate the solve resumes from it with fresh multipliers (at most MAX_PHASES phases a solve);
otherwise the solve ends with "stalled" and leaves the iterate to the restoration. A final solve
(``fall_back``) that ends FALL_BACK tolerances violated (more than the restoration is for) although it met an
iterate within tolerance (a phase's result, the start) returns the best such iterate (the least cost), its
trace marked ``fell_back``. ``STALLS`` inner solves in a
row without a step on a *feasible* iterate end the solve with "no progress", but in the first ``EARLY_SHARE``
of the budget only at a measured stationary point (the largest gradient entry at most gtol): a failed line
search is not convergence.

With a ``problem.barrier`` (what no step may add to: a path's chords through zones) a trial point that counts more
than the inner solve's start is refused (an infinite augmented Lagrangian: the line search shortens its step).

``run(problem, z0, settings) -> ALResult`` with iterations, evaluations, the stopping reason and a
:class:`Trace` (the ``-v`` log's and ``--json``'s ``solver_trace``), as in pymanopt.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from emmd_cli.solver.blocks import Worst, worst
from emmd_cli.solver.ncg import minimize
from emmd_cli.solver.problem import Problem
from emmd_cli.solver.settings import SolverSettings

STALLS = 3             # inner solves in a row that take no step end a feasible solve ...
EARLY_SHARE = 0.1      # ... but before this share of the budget only at a measured stationary point
STALL_STEP = 1e-7      # an accepted step below this x max(1, |z|) moves nothing ...
STALL_PATIENCE = 10    # ... and this many in a row while infeasible are a stall
STALL_DECREASE = 0.9   # two penalty raises that leave the violation above this x its value before: a stall
MAX_PHASES = 3         # feasibility phases in one solve at most
PHASE_SHARE = 0.25     # a phase takes at most this share of the budget (and PHASE_ITERATIONS) ...
PHASE_ITERATIONS = 300  # ... NCG iterations on the squared excess
FALL_BACK = 10         # a solve ending this many tolerances violated returns its best iterate within tolerance


@dataclass
class Multipliers:
    lam: np.ndarray | None = None
    mu: np.ndarray | None = None
    rho: float | None = None


@dataclass(frozen=True)
class Record:
    """One outer iteration, for progress and the ``-v`` log: NCG iterations so far, the augmented
    Lagrangian at the end of the inner solve, the violation, the penalty rho, the step |dz| (max norm),
    which restart (:mod:`emmd_cli.solver.restarts`) it belongs to, the most violated constraint entry
    (:class:`emmd_cli.solver.blocks.Worst`, None without a layout) and an ``event``: "" for an augmented
    Lagrangian step, "stall" when it stalled, "feasibility" for the feasibility phase's result."""

    outer: int
    iterations: int
    cost: float
    violation: float
    rho: float
    step: float
    attempt: int = 0
    worst: Worst | None = None
    event: str = ""


@dataclass
class Trace:
    """What a solve went through: outer iterations, the penalty at the end, NCG iterations run at the penalty
    cap, stalls and feasibility phases (with their NCG iterations), the longest stall (a run of NCG steps in a
    row below STALL_STEP x max(1, |z|) on infeasible iterates, before a phase took over or the solve ended),
    the longest plateau (NCG iterations in a row on infeasible iterates without the violation falling by the
    factor STALL_DECREASE: a stricter measure, which counts slow progress too) and the most violated entry at
    the end."""

    outer: int = 0
    rho: float = 0.0
    rho_cap_iterations: int = 0
    stalls: int = 0
    phases: int = 0
    phase_iterations: int = 0
    longest_stall: int = 0
    longest_plateau: int = 0
    worst: Worst | None = None
    fell_back: bool = False  # the solve ended off tolerance and returned its best iterate within it

    def as_dict(self) -> dict:
        return {"outer": self.outer, "rho": self.rho, "rho_cap_iterations": self.rho_cap_iterations,
                "stalls": self.stalls, "feasibility_phases": self.phases, "phase_iterations": self.phase_iterations,
                "longest_stall": self.longest_stall, "longest_plateau": self.longest_plateau,
                "fell_back": self.fell_back,
                "worst": None if self.worst is None else self.worst.as_dict()}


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
    trace: Trace = field(default_factory=Trace)


def max_violation(problem: Problem, z: np.ndarray) -> float:
    if problem.violation is not None:
        return float(problem.violation(z))
    (h, _), (g, _) = problem.blocks(z)
    return float(max(np.max(np.abs(h), initial=0.0), np.max(g, initial=0.0)))


def worst_entry(problem: Problem, z: np.ndarray) -> Worst | None:
    """The most violated constraint entry at z, named by the problem's layout (None without one), with its exact
    value when it is a clearance entry and the problem has exact geometry."""
    if problem.layout is None:
        return None
    (h, _), (g, _) = problem.blocks(z)
    w = worst(problem.layout(), h, g)
    if w is not None and not w.equality and w.name.startswith("clearance") and problem.exact is not None:
        w = replace(w, exact=float(problem.exact(z)[w.index]))
    return w


@dataclass(frozen=True)
class Phase:
    z: np.ndarray
    violation: float
    iterations: int
    evaluations: int


def feasibility_phase(problem: Problem, z: np.ndarray, anchor: np.ndarray | None, settings: SolverSettings,
                      budget: int) -> Phase:
    """Minimize 1/2 (|h|^2 + |max(0, g + tol)|^2) from z, from ``problem.reroute(z)`` and from ``anchor``
    (the best iterate so far), within ``budget`` NCG iterations in all; the least violated result."""
    tol = settings.tol

    def excess(x):
        (h, hvjp), (g, gvjp) = problem.blocks(x)
        over = np.maximum(0.0, g + tol)
        grad = np.zeros_like(x)
        if h.size:
            grad += hvjp(h)
        if g.size:
            grad += gvjp(over)
        return 0.5 * float(h @ h + over @ over), grad

    starts = [z]
    if problem.reroute is not None:
        starts.append(problem.reroute(z))
    if anchor is not None:
        starts.append(anchor)
    best, iterations, evaluations = None, 0, 0
    for x in starts:
        left = budget - iterations
        if left <= 0:
            break
        res = minimize(excess, x, left, gtol=1e-12, beta=settings.beta, backtrack=True, deadline=settings.deadline,
                       tiny=STALL_STEP * max(1.0, float(np.max(np.abs(x), initial=0.0))), patience=STALL_PATIENCE)
        iterations += res.iterations
        evaluations += res.evaluations
        zr = res.z if problem.recentre is None else problem.recentre(res.z)
        v = max_violation(problem, zr)
        if best is None or v < best[1]:
            best = (zr, v)
        if v <= tol:
            break
    return Phase(best[0], best[1], iterations, evaluations)


def run(problem: Problem, z0: np.ndarray, settings: SolverSettings | None = None,
        start: Multipliers | None = None, callback: Callable[[Record], None] | None = None,
        fall_back: bool = False) -> ALResult:
    """Solve ``problem`` from ``z0``; ``callback(record)`` after each outer step and each feasibility phase;
    ``fall_back``: a final solve, which returns its best iterate within tolerance rather than end FALL_BACK
    tolerances violated (a screening or an early stage ends where it is)."""
    opt = settings or SolverSettings()
    t0 = time.perf_counter()
    z = np.array(z0, dtype=float)
    (h, _), (g, _) = problem.blocks(z)
    start = start or Multipliers()
    lam = start.lam if start.lam is not None and start.lam.shape == h.shape else np.zeros_like(h)
    mu = start.mu if start.mu is not None and start.mu.shape == g.shape else np.zeros_like(g)
    rho = start.rho or opt.rho0

    base = None  # the barrier's count at the start of the inner solve

    def lagrangian(z):
        if base is not None and problem.barrier(z) > base:
            return float("inf"), np.zeros_like(z)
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

    trace = Trace()
    iterations = evaluations = outer = 0
    prev_viol = np.inf
    reason = "iterations"
    no_step = 0
    raises = []        # the violation before each penalty raise in a row (cleared by one that was not needed)
    stalled_for = 0    # NCG iterations since the violation last fell by the factor STALL_DECREASE
    tiny_for = 0       # tiny NCG steps in a row on infeasible iterates
    anchor, anchor_viol = z.copy(), max_violation(problem, z)
    kept = None  # (cost, z) of the best iterate within tolerance met so far: never ended worse than it

    def keep(z, viol):
        nonlocal kept, evaluations
        if fall_back and viol <= opt.tol:  # only a final solve falls back: the others need not pay for it
            f = float(problem.cost(z)[0])
            evaluations += 1
            if kept is None or f < kept[0]:
                kept = (f, z.copy())

    keep(z, anchor_viol)
    last_step = None
    while iterations < opt.max_iter and outer < opt.max_outer:
        tiny = STALL_STEP * max(1.0, float(np.max(np.abs(z), initial=0.0)))
        base = None if problem.barrier is None else problem.barrier(z)
        inner = minimize(lagrangian, z, min(opt.inner_iter, opt.max_iter - iterations), opt.gtol, opt.beta,
                         rtol=opt.rtol, window=opt.window, backtrack=opt.backtrack, step=last_step,
                         deadline=opt.deadline, tiny=tiny, patience=STALL_PATIENCE)
        last_step = inner.step
        step = float(np.max(np.abs(inner.z - z), initial=0.0))
        z = inner.z if problem.recentre is None else problem.recentre(inner.z)
        iterations += inner.iterations
        evaluations += inner.evaluations
        if rho >= opt.rho_max:
            trace.rho_cap_iterations += inner.iterations
        outer += 1
        (h, _), (g, _) = problem.blocks(z)
        viol = max_violation(problem, z)
        if viol < anchor_viol:
            anchor, anchor_viol = z.copy(), viol
        keep(z, viol)
        stalled_for = 0 if viol <= STALL_DECREASE * min(prev_viol, np.inf) or viol <= opt.tol \
            else stalled_for + inner.iterations
        if viol > opt.tol:  # a run of tiny steps measured across inner solves (NCG's patience counts its own)
            trace.longest_stall = max(trace.longest_stall, tiny_for + inner.tiny_head, inner.tiny_longest)
            tiny_for = tiny_for + inner.iterations if inner.tiny_head == inner.iterations else inner.tiny_tail
        else:
            tiny_for = 0
        lam = lam + rho * h
        mu = np.maximum(0.0, mu + rho * g)
        stationary = inner.reason in ("gradient", "no progress", "converged")
        if viol <= opt.tol and (stationary or inner.reason == "stalled"):
            reason = "converged"
            _report(callback, problem, z, outer, iterations, inner.f, viol, rho, step)
            break
        if inner.reason == "time limit":
            reason = "time limit"
            _report(callback, problem, z, outer, iterations, inner.f, viol, rho, step)
            break
        raise_rho = viol > opt.tau * prev_viol and viol > opt.tol and inner.iterations > 0
        if raise_rho:
            raises.append(prev_viol)
        else:
            raises.clear()
        stall = viol > opt.tol and (inner.iterations == 0 or inner.reason == "stalled"
                                    or (len(raises) >= 2 and viol > STALL_DECREASE * raises[-2])
                                    or (raise_rho and rho >= opt.rho_max))
        _report(callback, problem, z, outer, iterations, inner.f, viol, rho, step, "stall" if stall else "")
        if stall:
            trace.stalls += 1
            trace.longest_plateau = max(trace.longest_plateau, stalled_for)
            budget = min(PHASE_ITERATIONS, int(PHASE_SHARE * opt.max_iter), opt.max_iter - iterations)
            if trace.phases >= MAX_PHASES or budget <= 0:
                reason = "stalled"
                break
            phase = feasibility_phase(problem, z, anchor if anchor_viol < viol else None, opt, budget)
            trace.phases += 1
            trace.phase_iterations += phase.iterations
            iterations += phase.iterations
            evaluations += phase.evaluations
            _report(callback, problem, phase.z, outer, iterations, float(problem.cost(phase.z)[0]),
                    phase.violation, rho, float(np.max(np.abs(phase.z - z), initial=0.0)), "feasibility")
            if phase.violation > 0.5 * viol:
                reason = "stalled"
                break
            z, prev_viol, stalled_for, tiny_for, last_step, no_step = phase.z, phase.violation, 0, 0, None, 0
            lam, mu = np.zeros_like(lam), np.zeros_like(mu)
            raises.clear()
            if phase.violation < anchor_viol:
                anchor, anchor_viol = z.copy(), phase.violation
            keep(z, phase.violation)
            continue
        if inner.iterations == 0:  # no step on a feasible iterate: rho stays
            no_step += 1
            last_step = None  # the next search starts from SciPy's unit step, not the last scale
            if no_step >= STALLS and (iterations >= EARLY_SHARE * opt.max_iter or inner.reason == "gradient"):
                reason = "no progress"
                break
            continue
        no_step = 0
        if raise_rho:
            rho = min(rho * (opt.gamma if viol > STALL_DECREASE * prev_viol else np.sqrt(opt.gamma)), opt.rho_max)
        prev_viol = viol
    if no_step:  # the outer iterations ran out while no inner solve could take a step
        reason = "no progress"
    if kept is not None and max_violation(problem, z) > FALL_BACK * opt.tol:  # it wandered off a kept iterate
        z = kept[1]
        trace.fell_back = True
    trace.longest_plateau = max(trace.longest_plateau, stalled_for if reason != "converged" else 0)
    trace.outer, trace.rho, trace.worst = outer, float(rho), worst_entry(problem, z)
    f, _ = problem.cost(z)
    return ALResult(z=z, cost=float(f), max_violation=max_violation(problem, z), iterations=iterations,
                    evaluations=evaluations + 1, outer_iterations=outer, stop_reason=reason,
                    seconds=time.perf_counter() - t0, multipliers=Multipliers(lam, mu, rho), trace=trace)


def _report(callback, problem, z, outer, iterations, cost, viol, rho, step, event=""):
    if callback is not None:
        callback(Record(outer, iterations, float(cost), viol, float(rho), step,
                        worst=worst_entry(problem, z) if viol > 0 else None, event=event))
