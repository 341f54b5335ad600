"""One solver loop for every robot and the baselines: stages, warm starts, progress, final projection.

``optimize(robot, cost_for, z0, settings, stages)`` runs the AL-NCG of
:mod:`emmd_cli.solver.lagrangian` once per stage (a stage scales the kernel bandwidth by
``factor`` for ``share`` of the iteration budget), warm-starting each from the
last iterate and multipliers, reports progress over the whole budget, and ends
with the projection onto the constraints (:func:`emmd_cli.solver.projection.project_linearized`)
and the robot's exact last pass. ``emmd_cost`` builds the usual cost: N^2 x E-MMD
of the robot's poses plus its running cost.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from emmd_cli.solver import lagrangian
from emmd_cli.solver.problem import Problem
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.solver.projection import project_linearized
from emmd_cli.robots import Robot

Cost = Callable[[np.ndarray], tuple[float, np.ndarray]]


@dataclass(frozen=True)
class Stage:
    """Kernel bandwidth x ``factor`` for ``share`` of the iteration budget."""

    factor: float = 1.0
    share: float = 1.0


@dataclass(frozen=True)
class OptimizeResult:
    """The final iterate, its violation (``robot.violation``), and what it took: NCG iterations, cost
    evaluations, the last stop reason; and the augmented Lagrangian's multipliers and penalty there (to
    continue the solve from, ``optimize(start=...)``)."""

    z: np.ndarray
    violation: float
    iterations: int
    evaluations: int
    stop_reason: str
    multipliers: lagrangian.Multipliers | None = None
    traces: tuple[lagrangian.Trace, ...] = ()  # one per stage solved


def emmd_cost(robot: Robot, objective, n: int) -> Cost:
    """``n^2 E(poses(z)) + running_cost(z)`` with its gradient; ``objective.value_grad_poses(P, R)``
    returns (E, dE/dP, dE/d(body increments) or None)."""
    n2 = float(n * n)

    def cost(z):
        if not np.all(np.isfinite(z)):  # a line search's trial past overflow: no kernel sum can take it
            return float("inf"), np.zeros_like(z)
        P, R = robot.poses(z)
        e, gP, gD = objective.value_grad_poses(P, R)
        r, gr = robot.running_cost(z)
        return n2 * e + r, n2 * robot.chain(z, gP, gD) + gr

    return cost


def exact_inequality(robot) -> Callable[[np.ndarray], np.ndarray] | None:
    """The robot's inequality values with its clearance surface's exact twin in place of the smooth one (None
    without a clearance surface that has one)."""
    surface = getattr(robot, "surface", None)
    if getattr(surface, "exact", None) is None:
        return None

    def values(z):
        saved = robot.surface
        robot.surface = saved.exact
        try:
            return robot.inequality(z)[0]
        finally:
            robot.surface = saved

    return values


def projected(robot: Robot, z: np.ndarray, settings: SolverSettings) -> np.ndarray:
    """The final projection onto the robot's constraints and its exact last pass (``robot.finish``)."""
    return robot.finish(project_linearized(robot, z, settings.tol, robot.projection_rounds, after=robot.recentre))


def optimize(robot: Robot, cost_for: Callable[[float], Cost], z0: np.ndarray, settings: SolverSettings,
             stages: tuple[Stage, ...] = (Stage(),), progress: Callable[[int, int], None] | None = None,
             log: Callable[[lagrangian.Record], None] | None = None, project: bool = True,
             start: lagrangian.Multipliers | None = None) -> OptimizeResult:
    """Minimize ``cost_for(factor)`` stage by stage under the robot's constraints, then project.

    settings: the whole budget (``max_iter``, shared out by the stages) and the solver's constants;
    progress(done, total) counts NCG iterations over all stages; log receives every outer step;
    ``project=False`` skips the final projection and exact pass (a restart's screening); ``start``: the
    multipliers and penalty to begin with (a continued solve's, :attr:`OptimizeResult.multipliers`).
    """
    z, multipliers = np.asarray(z0, dtype=float), start
    iterations = evaluations = 0
    traces = []
    barrier = robot.through_zones if getattr(robot, "crossings", None) is not None else None
    reason = "iterations"
    for stage in stages:
        problem = Problem(cost=cost_for(stage.factor), equality=robot.equality, inequality=robot.inequality,
                          violation=robot.violation, recentre=robot.recentre, layout=getattr(robot, "layout", None),
                          reroute=getattr(robot, "reroute", None), barrier=barrier, exact=exact_inequality(robot))
        options = replace(settings, max_iter=max(1, int(round(stage.share * settings.max_iter))))
        done = iterations

        def callback(record, done=done):
            record = replace(record, iterations=done + record.iterations)
            if progress is not None:
                progress(record.iterations, settings.max_iter)
            if log is not None:
                log(record)

        res = lagrangian.run(problem, z, options, start=multipliers, callback=callback,
                             fall_back=project and stage is stages[-1])
        z, multipliers = res.z, res.multipliers
        traces.append(res.trace)
        iterations += res.iterations
        evaluations += res.evaluations
        reason = res.stop_reason
        if reason == "time limit":  # the later stages would stop at once
            break
    if project:
        z = projected(robot, z, settings)
    return OptimizeResult(z=z, violation=float(robot.violation(z)), iterations=iterations, evaluations=evaluations,
                          stop_reason=reason, multipliers=multipliers, traces=tuple(traces))
