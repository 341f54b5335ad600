"""Several initial tours, the best one solved to the end (``--restarts K``).

The E-MMD objective has many local minima, and which one a single run finds depends on
its initial tour. ``run(prepare, settings, stages)`` builds K starts (tour seeds
:func:`tour_seeds`: the first is the plan's own seed, so K = 1 is the single run),
solves each for ``SCREEN_ITERATIONS`` iterations, and continues the one with the lowest
objective for the rest of the budget (among those violating no bound by more than
``SCREEN_VIOLATION``, which the continuation and the restoration remove; the least
violated if none). Every step is deterministic, so the choice is too. Default K by
problem size: :func:`default_restarts`.

``solve_each(prepare, settings, stages, finish)`` (the Panda's) instead solves every start
for an equal share of the budget, and keeps the feasible one with the lowest objective:
``finish`` (the restoration and the exact verdict) is run on the starts in order of their
objective, until no unfinished start's objective is below that of the best feasible one.

With ``settings.workers`` > 1 the starts are screened side by side on threads: the Numba
kernels release the GIL, and Numba's OpenMP threading layer (the one installed here) is
safe for concurrent calls. Each kernel keeps all its threads, so the sums, and the plan,
do not depend on the number of workers.
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from emmd_cli.solver.optimize import OptimizeResult, Stage, optimize

SEED_STRIDE = 1_000_003  # tour seeds seed + k * stride never collide with the next plan seeds
SCREEN_ITERATIONS = 50   # each start's iterations before the best is chosen (at most a quarter of the cap)
SCREEN_VIOLATION = 0.5   # after screening, violations up to half a bound are left to the continuation
WORK_LARGE = 2e7         # horizon x agents x samples above which the default is one start


@dataclass
class Start:
    """One initial tour, ready to solve: the robot (its own, with its own caches), the cost for a
    bandwidth factor, the initial variables, and whatever the pipeline needs to report it."""

    robot: object
    cost_for: Callable
    z0: np.ndarray
    context: object = None
    stages: tuple[Stage, ...] | None = None  # this start's own stages (None: the run's)


@dataclass(frozen=True)
class RestartsResult:
    """The start kept, its outcome over screening and continuation, and every start's screening
    objective and violation."""

    start: Start
    outcome: OptimizeResult
    kept: int
    screen_objectives: list[float]
    screen_violations: list[float]


def tour_seeds(seed: int, k: int) -> list[int]:
    return [seed + i * SEED_STRIDE for i in range(k)]


def default_restarts(work: float) -> int:
    """2 initial tours up to T x A x M = 2e7, then 1 (see README "Restarts" for the measurements)."""
    return 2 if work <= WORK_LARGE else 1


class _Progress:
    """Iterations done by each of ``slots`` solves, reported to ``progress`` as their sum over ``total``."""

    def __init__(self, slots: int, total: int, progress=None):
        self.done, self.total, self.progress = [0] * slots, total, progress
        self.lock = threading.Lock()

    def slot(self, i: int):
        def report(iterations, _):
            with self.lock:
                self.done[i] = iterations
                if self.progress is not None:
                    self.progress(sum(self.done), self.total)
        return report


def _logged(log, i: int):
    """``log`` with each record marked as start ``i``'s (None without a log)."""
    return None if log is None else (lambda record: log(replace(record, attempt=i)))


def _each(solve: Callable[[int], OptimizeResult], k: int, settings) -> list[OptimizeResult]:
    """``solve(i)`` for i < k, side by side on ``settings.workers`` threads (in order with one)."""
    workers = max(1, min(int(settings.workers), k))
    if workers == 1:
        return [solve(i) for i in range(k)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(solve, range(k)))


def _objective(start: Start, z: np.ndarray) -> float:
    """The start's cost at the full bandwidth (factor 1)."""
    return float(start.cost_for(1.0)(z)[0])


def run(prepare: Callable[[int], Start], settings, stages: tuple[Stage, ...] = (Stage(),),
        progress=None, log=None) -> RestartsResult:
    """Screen ``settings.restarts`` starts, continue the best; progress counts iterations over all."""
    k = max(1, int(settings.restarts))
    starts = [prepare(seed) for seed in tour_seeds(settings.seed, k)]
    if k == 1:
        out = optimize(starts[0].robot, starts[0].cost_for, starts[0].z0, settings, starts[0].stages or stages,
                       progress, log)
        return RestartsResult(starts[0], out, 0, [_objective(starts[0], out.z)], [out.violation])
    screen = max(1, min(SCREEN_ITERATIONS, math.ceil(0.25 * settings.max_iter)))
    rest = max(1, settings.max_iter - screen)
    counter = _Progress(k + 1, k * screen + rest, progress)

    def one(i):
        s = starts[i]
        return optimize(s.robot, s.cost_for, s.z0, replace(settings, max_iter=screen), s.stages or stages,
                        counter.slot(i), _logged(log, i), project=False)

    screened = _each(one, k, settings)
    objectives = [_objective(s, o.z) for s, o in zip(starts, screened)]
    violations = [o.violation for o in screened]
    least = min(violations)
    kept = min((i for i in range(k) if violations[i] <= max(least, SCREEN_VIOLATION)), key=lambda i: (objectives[i], i))
    s, first = starts[kept], screened[kept]
    final = optimize(s.robot, s.cost_for, first.z, replace(settings, max_iter=rest), ((s.stages or stages)[-1],),
                     counter.slot(k), _logged(log, kept))
    out = replace(final, iterations=first.iterations + final.iterations,
                  evaluations=first.evaluations + final.evaluations)
    return RestartsResult(s, out, kept, objectives, violations)


def solve_each(prepare: Callable[[int], Start], settings, stages: tuple[Stage, ...], finish: Callable,
               progress=None, log=None) -> tuple[RestartsResult, tuple]:
    """Solve each of ``settings.restarts`` starts for ceil(max_iter / K) iterations (a start's own
    stages, or ``stages``) and keep the feasible one with the lowest objective (the least violated
    if none is). ``finish(start, z) -> (z, verdict, rounds)``: the exact verdict after restoration,
    taken on the starts in order of their objective after the solve, until no unfinished start's
    objective is below the best feasible one's. Returns the RestartsResult (its objectives and violations:
    each start's after the solve, before ``finish``) and the kept start's ``finish``."""
    k = max(1, int(settings.restarts))
    starts = [prepare(seed) for seed in tour_seeds(settings.seed, k)]
    budget = max(1, math.ceil(settings.max_iter / k))
    counter = _Progress(k, k * budget, progress)

    def one(i):
        s = starts[i]
        return optimize(s.robot, s.cost_for, s.z0, replace(settings, max_iter=budget), s.stages or stages,
                        counter.slot(i), _logged(log, i))

    outcomes = _each(one, k, settings)
    objectives = [_objective(s, o.z) for s, o in zip(starts, outcomes)]
    finished = {}
    best = None  # (objective after finish, index) of the best feasible start so far
    for i in sorted(range(k), key=lambda i: (objectives[i], i)):
        if best is not None and objectives[i] >= best[0]:
            break
        finished[i] = finish(starts[i], outcomes[i].z)
        if finished[i][1].feasible:
            value = _objective(starts[i], finished[i][0])
            if best is None or (value, i) < best:
                best = (value, i)
    kept = best[1] if best is not None else min(finished, key=lambda i: (finished[i][1].worst, objectives[i], i))
    result = RestartsResult(starts[kept], outcomes[kept], kept, objectives, [o.violation for o in outcomes])
    return result, finished[kept]
