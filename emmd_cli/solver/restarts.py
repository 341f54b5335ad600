"""Several initial tours, the best one solved to the end (``--restarts K``).

The E-MMD objective has many local minima, and which one a single run finds depends on
its initial tour. ``run(prepare, settings, stages)`` builds K starts (tour seeds
:func:`tour_seeds`: the first is the plan's own seed, so K = 1 is the single run),
solves each for ``SCREEN_ITERATIONS`` iterations, and continues the one with the lowest
objective for the rest of the budget (among those violating no bound by more than
``SCREEN_VIOLATION``, which the continuation and the restoration remove; the least
violated if none). A start whose screening stalled (:mod:`emmd_cli.solver.lagrangian`: its feasibility
phases could not free it) has failed: it is kept only when every start stalled. A continuation that ends
stalled or FALLBACK_VIOLATION tolerances violated hands the budget on: the next start (by the same order) is
continued too, and the less violated of the two (then the lower objective) is kept. Every step is
deterministic, so the choice is too. Default K by
problem size: :func:`default_restarts`.

``solve_each(prepare, settings, stages, finish)`` (the Panda's) instead solves the starts by
successive halving (all for a share of the budget, the better half on for as much again, and so on to
one), and keeps the last standing if the final projection and ``finish`` (the restoration and the exact
verdict) find it feasible, else the next in the order they were dropped: the losers stop early and only
starts that can win are projected.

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

from emmd_cli.solver.optimize import OptimizeResult, Stage, optimize, projected

SEED_STRIDE = 1_000_003  # tour seeds seed + k * stride never collide with the next plan seeds
SCREEN_ITERATIONS = 50   # each start's iterations before the best is chosen (at most a quarter of the cap)
SCREEN_VIOLATION = 0.5   # after screening, violations up to half a bound are left to the continuation
WORK_LARGE = 2e7         # horizon x agents x samples above which the default is one start
FALLBACK_VIOLATION = 10  # a continuation ending this many tolerances violated (or stalled) tries the next start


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
    """The start kept, its outcome over screening and continuation, every start's screening
    objective and violation, and the solver traces (:func:`trace_rows`)."""

    start: Start
    outcome: OptimizeResult
    kept: int
    screen_objectives: list[float]
    screen_violations: list[float]
    traces: tuple = ()


def trace_rows(outcomes: list[tuple[int, str, OptimizeResult]]) -> tuple[dict, ...]:
    """One row per (start, part of the solve) and stage: ``restart``, ``part`` ("screen", "continue", "solve"
    or "round r"), the stop reason and the :class:`emmd_cli.solver.lagrangian.Trace` fields."""
    return tuple({"restart": i, "part": part, "stop_reason": out.stop_reason, **t.as_dict()}
                 for i, part, out in outcomes for t in out.traces)


def _failed(out: OptimizeResult) -> bool:
    return out.stop_reason == "stalled"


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
        return RestartsResult(starts[0], out, 0, [_objective(starts[0], out.z)], [out.violation],
                              trace_rows([(0, "solve", out)]))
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
    alive = [i for i in range(k) if not _failed(screened[i])] or list(range(k))
    least = min(violations[i] for i in alive)
    kept = min((i for i in alive if violations[i] <= max(least, SCREEN_VIOLATION)), key=lambda i: (objectives[i], i))
    def proceed(i):
        s = starts[i]
        return optimize(s.robot, s.cost_for, screened[i].z, replace(settings, max_iter=rest),
                        ((s.stages or stages)[-1],), counter.slot(k), _logged(log, i))

    final, done = proceed(kept), [(kept, "continue")]
    finals = {kept: final}
    others = sorted((i for i in alive if i != kept), key=lambda i: (violations[i] > max(least, SCREEN_VIOLATION),
                                                                     objectives[i], i))
    for i in others:  # a continuation that stalled infeasible hands its budget on to the next start
        if not (_failed(final) or final.violation > FALLBACK_VIOLATION * settings.tol):
            break
        finals[i] = proceed(i)
        done.append((i, "fallback"))
        if (finals[i].violation, _objective(starts[i], finals[i].z)) < (final.violation, _objective(starts[kept], final.z)):
            kept, final = i, finals[i]
    s, first = starts[kept], screened[kept]
    out = replace(final, iterations=first.iterations + sum(f.iterations for f in finals.values()),
                  evaluations=first.evaluations + sum(f.evaluations for f in finals.values()))
    rows = trace_rows([(i, "screen", o) for i, o in enumerate(screened)] + [(i, part, finals[i]) for i, part in done])
    return RestartsResult(s, out, kept, objectives, violations, rows)


def halving_rounds(k: int) -> int:
    """Rounds of :func:`solve_each` for k starts: k, ceil(k/2), ..., 1 alive."""
    return 1 + math.ceil(math.log2(k)) if k > 1 else 1


def solve_each(prepare: Callable[[int], Start], settings, stages: tuple[Stage, ...], finish: Callable,
               progress=None, log=None) -> tuple[RestartsResult, tuple]:
    """Successive halving over ``settings.restarts`` starts, then the best feasible one kept.

    Round r solves each start still alive for max_iter / (rounds x alive) iterations (the first round a
    start's own stages, or ``stages``; later ones its last stage, from the iterate and multipliers where it
    stopped), then keeps the better half by objective, so every round costs the same and the last start
    standing gets the most.
    ``finish(start, z) -> (z, verdict, rounds)``: the exact verdict after restoration of the projected z,
    taken on the starts in order (the last one standing first, then those dropped later before those
    dropped earlier, each group by objective) until one is feasible. Returns the RestartsResult (its
    objectives and violations: each start's where it stopped, before the projection) and the kept start's
    ``finish``."""
    k = max(1, int(settings.restarts))
    starts = [prepare(seed) for seed in tour_seeds(settings.seed, k)]
    rounds = halving_rounds(k)
    plan, alive = [], k
    for _ in range(rounds):
        plan.append((alive, max(1, math.ceil(settings.max_iter / (rounds * alive)))))
        alive = math.ceil(alive / 2)
    counter = _Progress(sum(n for n, _ in plan), sum(n * b for n, b in plan), progress)
    outcomes: dict[int, OptimizeResult] = {}
    scores: dict[int, float] = {}  # each start's objective where it stopped
    reached = [0] * k  # the last round each start was solved in
    alive_ids, slot = list(range(k)), 0
    for r, (n, budget) in enumerate(plan):
        alive_ids = alive_ids[:n]

        def one(j, budget=budget, base=slot):
            i = alive_ids[j]
            s, before = starts[i], outcomes.get(i)
            z0, own = (s.z0, s.stages or stages) if before is None else (before.z, ((s.stages or stages)[-1],))
            out = optimize(s.robot, s.cost_for, z0, replace(settings, max_iter=budget), own, counter.slot(base + j),
                           _logged(log, i), project=False, start=None if before is None else before.multipliers)
            if before is not None:
                out = replace(out, iterations=before.iterations + out.iterations,
                              evaluations=before.evaluations + out.evaluations, traces=before.traces + out.traces)
            return out

        for j, out in enumerate(_each(one, len(alive_ids), settings)):
            outcomes[alive_ids[j]] = out
            reached[alive_ids[j]] = r
        slot += len(alive_ids)
        scores.update({i: _objective(starts[i], outcomes[i].z) for i in alive_ids})
        alive_ids = sorted(alive_ids, key=lambda i: (scores[i], i))
    objectives = [scores[i] for i in range(k)]
    rows = trace_rows([(i, f"rounds 0-{reached[i]}", outcomes[i]) for i in range(k)])
    finished = {}
    for i in sorted(range(k), key=lambda i: (-reached[i], objectives[i], i)):
        finished[i] = finish(starts[i], projected(starts[i].robot, outcomes[i].z, settings))
        if finished[i][1].feasible:
            break
    kept = next((i for i in finished if finished[i][1].feasible),
                min(finished, key=lambda i: (finished[i][1].worst, objectives[i], i)))
    result = RestartsResult(starts[kept], outcomes[kept], kept, objectives, [outcomes[i].violation for i in range(k)],
                            rows)
    return result, finished[kept]
