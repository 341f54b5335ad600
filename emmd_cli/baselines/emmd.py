"""E-MMD (this project's planner) behind the baseline signature, for ``emmd compare``."""

from __future__ import annotations

import time

import numpy as np

from emmd_cli import defaults
from emmd_cli.baselines import Result, Task
from emmd_cli.domains import Domain
from emmd_cli.pipelines import point
from emmd_cli.pipelines.types import PlanProblem
from emmd_cli.solver.settings import SolverSettings
from emmd_cli.sampling import SampleSet


def run(task: Task) -> Result:
    domain = Domain(kind="samples", surface=task.samples, normals=task.normals, source="compare task")
    settings = SolverSettings(max_iter=defaults.MAX_ITER, tol=defaults.TOL, smoothness=defaults.SMOOTHNESS,
                              beta=defaults.BETA, schedule=False, seed=task.seed)
    problem = PlanProblem(robot="point", samples=SampleSet(domain, task.samples, task.weights, task.standoff),
                          sigma=task.sigma, step=task.step, horizon=task.horizon, agents=1, solver=settings,
                          start=None if task.start is None else np.asarray(task.start, dtype=float)[None],
                          bounds=task.bounds)
    t0 = time.perf_counter()
    plan = point.solve(problem)
    return Result(paths=plan.trajectory.states, seconds=time.perf_counter() - t0,
                  info={"mmd2_train": plan.metrics["mmd2"], "feasible": plan.metrics["feasible"]})
