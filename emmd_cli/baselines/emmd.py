"""E-MMD (this project's planner) behind the baseline signature, for ``emmd compare``."""

from __future__ import annotations

import time

import numpy as np

from emmd_cli.baselines import Result, Task


def run(task: Task) -> Result:
    from emmd_cli.domains import Domain
    from emmd_cli.planner import DEFAULT_MAX_ITER, DEFAULT_SMOOTHNESS, PlanProblem, solve

    domain = Domain(kind="samples", surface=task.samples, normals=task.normals, source="compare task")
    settings = {"max_iter": DEFAULT_MAX_ITER, "tol": 1e-3, "smoothness": DEFAULT_SMOOTHNESS,
                "beta": "polak-ribiere", "schedule": False, "seed": task.seed}
    prob = PlanProblem(domain=domain, targets=task.samples, weights=task.weights, normals=task.normals,
                       sigma=task.sigma, step=task.step, standoff=task.standoff, horizon=task.horizon, agents=1,
                       start=None if task.start is None else np.asarray(task.start, dtype=float)[None],
                       end=None, bounds=task.bounds, settings=settings)
    t0 = time.perf_counter()
    plan = solve(prob)
    return Result(paths=plan.paths, seconds=time.perf_counter() - t0,
                  info={"mmd2_train": plan.metrics["mmd2"], "feasible": plan.metrics["feasible"]})
